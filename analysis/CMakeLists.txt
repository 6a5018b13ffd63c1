# Numerical analysis of recorded series: pure functions on vectors, no I/O (MODEL.md §6-§8).
add_library(grainfork_analysis
  LeastSquaresCovariance.cpp Oscillation.cpp RelaxationFit.cpp MuIFit.cpp Ensemble.cpp
  ShearCurve.cpp)
target_include_directories(grainfork_analysis PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(grainfork_analysis PUBLIC Eigen3::Eigen)

# The run-directory layer on top of it (docs/analysis.md): reads a run's manifest, config,
# thermo table and branch outputs, fits with grainfork_analysis and writes analysis/ tables;
# ensembles over runs; the figure script launcher. Kept apart so the library above stays free
# of I/O.
add_library(grainfork_run_analysis CsvTable.cpp RunAnalysis.cpp EnsembleAnalysis.cpp Plot.cpp)
target_link_libraries(grainfork_run_analysis PUBLIC grainfork_analysis grainfork_kinds grainfork_io
                      nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus)
target_compile_definitions(grainfork_run_analysis PRIVATE
                           GRAINFORK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
