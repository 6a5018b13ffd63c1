set(GRAINFORK_CLI_SOURCES main.cpp MaterialFlags.cpp Signals.cpp cmd_md.cpp cmd_run.cpp cmd_analyze.cpp cmd_branch.cpp cmd_replay.cpp cmd_info.cpp cmd_archive.cpp cmd_campaign.cpp cmd_laws.cpp cmd_export.cpp
    cmd_events.cpp)
add_executable(grainfork ${GRAINFORK_CLI_SOURCES})
target_link_libraries(grainfork PRIVATE grainfork_run_analysis grainfork_campaign grainfork_branches grainfork_engine grainfork_io grainfork_run grainfork_snapshot CLI11::CLI11)
