# tests of analysis/ (grainfork_add_test)
grainfork_add_test(NAME test_analysis
  SOURCES OscillationTest.cpp RelaxationFitTest.cpp MuIFitTest.cpp EnsembleTest.cpp
          ShearCurveTest.cpp
  LIBS grainfork_analysis
  LABELS analysis)

# tests of the run-directory layer (analysis/RunAnalysis, EnsembleAnalysis, Plot) on synthetic
# run directories written to the docs/branches.md contract
grainfork_add_test(NAME test_run_analysis
  SOURCES RunAnalysisTest.cpp PlotTest.cpp RunFixture.cpp
  LIBS grainfork_run_analysis
  LABELS analysis)

# the quickstart pipeline end to end through the CLI (minutes; label "slow")
if(GRAINFORK_CLI)
  grainfork_add_test(NAME test_quickstart_analysis
    SOURCES QuickstartTest.cpp
    LIBS grainfork_run_analysis
    LABELS analysis slow)
  add_dependencies(test_quickstart_analysis grainfork)
endif()
