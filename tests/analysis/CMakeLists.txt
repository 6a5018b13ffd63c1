# tests of analysis/ (grainfork_add_test)
grainfork_add_test(NAME test_analysis
  SOURCES OscillationTest.cpp RelaxationFitTest.cpp MuIFitTest.cpp EnsembleTest.cpp
          ShearCurveTest.cpp
  LIBS grainfork_analysis
  LABELS analysis)
