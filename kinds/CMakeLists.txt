# kinds/: the branch test kinds, one descriptor each (parameters, start state, stage, recorder,
# result summary, analysis columns, figures) and the registry that lists them. Pure: no files,
# no formats; run/ (config keys), branches/ (specs, jobs, processes) and the run analysis
# (tables, figures) derive everything from it (docs/architecture.md).
add_library(grainfork_kinds
  KindParam.cpp Record.cpp BranchKind.cpp KindRegistry.cpp Oscillation.cpp Relaxation.cpp
  Creep.cpp)
target_link_libraries(grainfork_kinds PUBLIC grainfork_engine grainfork_analysis)
