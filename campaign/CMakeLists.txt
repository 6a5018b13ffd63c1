# campaign/: a study as a task graph (loading table × seeds → shear runs, branch arrays,
# ensemble analyses, mu(I)), driven on the local process pool or through Slurm
# (docs/campaigns.md).
add_library(grainfork_campaign Campaign.cpp Tasks.cpp Driver.cpp LocalBackend.cpp SlurmBackend.cpp)
target_link_libraries(grainfork_campaign
  PUBLIC grainfork_branches grainfork_run grainfork_run_analysis grainfork_io
  PRIVATE nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus)
