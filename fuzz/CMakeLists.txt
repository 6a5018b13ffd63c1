# libFuzzer targets (configure with -DGRAINFORK_FUZZ=ON and clang; scripts/fuzz.sh does both).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "GRAINFORK_FUZZ needs clang (CC=clang CXX=clang++), not ${CMAKE_CXX_COMPILER_ID}")
endif()
set(GRAINFORK_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined)

add_executable(fuzz_snapshot fuzz_snapshot.cpp)
target_compile_options(fuzz_snapshot PRIVATE -fsanitize=fuzzer ${GRAINFORK_FUZZ_SANITIZERS})
target_link_options(fuzz_snapshot PRIVATE -fsanitize=fuzzer ${GRAINFORK_FUZZ_SANITIZERS})
target_link_libraries(fuzz_snapshot PRIVATE grainfork_snapshot grainfork_engine)

# Seed corpus from the checked-in fixture (a plain program, but linked with the sanitizer
# runtimes the instrumented library needs).
add_executable(grainfork_fuzz_seeds make_seeds.cpp)
target_link_options(grainfork_fuzz_seeds PRIVATE ${GRAINFORK_FUZZ_SANITIZERS})
target_link_libraries(grainfork_fuzz_seeds PRIVATE grainfork_snapshot grainfork_engine)
