# targets of bench/ are added as the layer lands

# Snapshot write/read speed and bytes per particle (bench/bench_snapshot.cpp).
add_executable(grainfork_bench_snapshot bench_snapshot.cpp)
target_link_libraries(grainfork_bench_snapshot PRIVATE grainfork_snapshot grainfork_engine)
