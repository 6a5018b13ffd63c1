# Engine throughput on dense sheared packings, 1 thread vs all cores (bench/bench_engine.cpp).
add_executable(grainfork_bench bench_engine.cpp)
target_link_libraries(grainfork_bench PRIVATE grainfork_engine CLI11::CLI11 nlohmann_json::nlohmann_json)

# Snapshot write/read speed and bytes per particle (bench/bench_snapshot.cpp).
add_executable(grainfork_bench_snapshot bench_snapshot.cpp)
target_link_libraries(grainfork_bench_snapshot PRIVATE grainfork_snapshot grainfork_engine)

# Branch launch overhead: process start + snapshot load until the first step (bench/bench_branch.cpp).
add_executable(grainfork_bench_branch bench_branch.cpp)
target_link_libraries(grainfork_bench_branch PRIVATE grainfork_branches CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(grainfork_bench_branch PRIVATE GRAINFORK_BINARY_DIR="${CMAKE_BINARY_DIR}")

# Cost of the event detectors on the shear, off vs on (bench/bench_events.cpp; target < 5%).
add_executable(grainfork_bench_events bench_events.cpp)
target_link_libraries(grainfork_bench_events PRIVATE grainfork_run CLI11::CLI11 nlohmann_json::nlohmann_json)
