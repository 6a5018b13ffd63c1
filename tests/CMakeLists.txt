# grainfork_add_test(NAME <target> SOURCES <files...> LIBS <libs...> [LABELS <labels...>]
#                    [TWO_CORES <gtest filter>])
# One GoogleTest executable per layer area; every TEST() becomes its own ctest test.
function(grainfork_add_test)
  cmake_parse_arguments(T "" "NAME;TWO_CORES" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest_main GTest::gmock)
  target_compile_definitions(${T_NAME} PRIVATE
    GRAINFORK_SOURCE_DIR="${CMAKE_SOURCE_DIR}" GRAINFORK_BINARY_DIR="${CMAKE_BINARY_DIR}")
  # The test bodies at -O1 in a Release tree (a third less compile time for the heavy
  # GoogleTest TUs): the code under test is the libraries', compiled as released; IEEE
  # operations give the same bits at any -O (no fast-math, no contraction), so oracles computed
  # here compare bit for bit as before.
  if(CMAKE_BUILD_TYPE STREQUAL "Release")
    target_compile_options(${T_NAME} PRIVATE -O1)
  endif()
  # One thread unless a test sets its own count: ctest may run tests side by side, and
  # oversubscribed OpenMP barriers are very slow. Results do not depend on the count. The tests
  # that use both cores (thread-count comparisons, branch processes: the TWO_CORES filter;
  # whole runs: label "slow") claim two processors, so `ctest -j2` runs them alone.
  set(_props LABELS "${T_LABELS}" ENVIRONMENT "OMP_NUM_THREADS=1")
  if(T_LABELS MATCHES "slow")
    gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES ${_props} PROCESSORS 2)
  elseif(T_TWO_CORES)
    gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 TEST_FILTER "${T_TWO_CORES}"
                         PROPERTIES ${_props} PROCESSORS 2)
    gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${T_TWO_CORES}"
                         PROPERTIES ${_props} PROCESSORS 1)
  else()
    gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES ${_props} PROCESSORS 1)
  endif()
endfunction()

add_subdirectory(engine)
add_subdirectory(io)
add_subdirectory(snapshot)
add_subdirectory(run)
add_subdirectory(analysis)
add_subdirectory(branches)
if(GRAINFORK_CLI)  # tests through the grainfork executable
  add_subdirectory(cli)
  add_subdirectory(lammps)
endif()
add_subdirectory(campaign)

# The engine benchmark still runs and its final states still agree (it exits 1 if not): A/B of
# one run against single steps, and 1 against 2 threads, on a tiny packing (not a timing).
if(GRAINFORK_BENCH)
  add_test(NAME bench.engine_smoke COMMAND grainfork_bench --sizes 300 --steps 60 --warmup 20
           --versus-single-steps --versus-threads 2)
  add_test(NAME bench.engine_threads_smoke COMMAND grainfork_bench --sizes 300 --steps 60
           --warmup 20 --threads 2)
  set_tests_properties(bench.engine_smoke bench.engine_threads_smoke PROPERTIES
                       LABELS "bench" TIMEOUT 120 PROCESSORS 2)
endif()
