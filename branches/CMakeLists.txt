# branches/: tests forked from saved states (MODEL.md §7.6–7.7, docs/branches.md) — job specs
# and content addressing of the kinds of kinds/, the branch process, executors (the local
# process pool) and the scheduler that runs (snapshot × kind) jobs, pipelined with the shear.
add_library(grainfork_branches
  BranchSpec.cpp BranchRunner.cpp FaultHook.cpp BranchJobs.cpp
  LocalPoolExecutor.cpp Scheduler.cpp AtStrain.cpp RunBranches.cpp)
target_link_libraries(grainfork_branches
  PUBLIC grainfork_run grainfork_kinds grainfork_engine grainfork_snapshot grainfork_io
         Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json)
