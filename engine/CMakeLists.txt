add_library(grainfork_engine
  Error.cpp Particles.cpp ContactLaw.cpp Deformation.cpp State.cpp NeighborList.cpp
  PairForces.cpp Drift.cpp BoxControl.cpp ObservablesCompute.cpp Simulation.cpp Packing.cpp Micro.cpp
  protocol/Protocol.cpp protocol/Stages.cpp)
target_include_directories(grainfork_engine PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(grainfork_engine PUBLIC OpenMP::OpenMP_CXX)
# file by file whatever GRAINFORK_UNITY says: the hot loops' code generation stays that of
# their own translation unit
set_target_properties(grainfork_engine PROPERTIES UNITY_BUILD OFF)
