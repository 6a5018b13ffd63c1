# tests of branches/ (grainfork_add_test). The process tests (BranchProcessTest.cpp,
# BranchAtStrainTest.cpp) spawn the real grainfork binary, build/cli/grainfork: they depend on
# that target and skip if it is missing.
grainfork_add_test(NAME test_branches
  SOURCES BranchConfigTest.cpp BranchPhysicsTest.cpp CreepTest.cpp KindRegistryTest.cpp
          SchedulerTest.cpp BranchProcessTest.cpp BranchAtStrainTest.cpp BranchFramesTest.cpp
  LIBS grainfork_branches grainfork_run_analysis
  LABELS branches
  TWO_CORES "BranchProcess.*:BranchAtStrain.*:Frames.ARunWhose*")
if(TARGET grainfork)
  add_dependencies(test_branches grainfork)
endif()
