# Numerical analysis of recorded series: pure functions on vectors, no I/O (MODEL.md §6-§8).
add_library(grainfork_analysis
  LeastSquaresCovariance.cpp Oscillation.cpp RelaxationFit.cpp MuIFit.cpp Ensemble.cpp
  ShearCurve.cpp)
target_include_directories(grainfork_analysis PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(grainfork_analysis PUBLIC Eigen3::Eigen)
