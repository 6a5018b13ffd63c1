# The shear-run pipeline: configuration, run directory, observers, prepare/shear.
add_library(grainfork_run RunConfig.cpp RunDirectory.cpp Observers.cpp Pipeline.cpp Replay.cpp
            EventDetectors.cpp EventRewind.cpp MicroTables.cpp)
target_link_libraries(grainfork_run PUBLIC grainfork_engine grainfork_kinds grainfork_io grainfork_snapshot
                      tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
