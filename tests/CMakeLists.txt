# grainfork_add_test(NAME <target> SOURCES <files...> LIBS <libs...> [LABELS <labels...>])
# One GoogleTest executable per layer area; every TEST() becomes its own ctest test.
function(grainfork_add_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest_main GTest::gmock)
  target_compile_definitions(${T_NAME} PRIVATE
    GRAINFORK_SOURCE_DIR="${CMAKE_SOURCE_DIR}" GRAINFORK_BINARY_DIR="${CMAKE_BINARY_DIR}")
  # One thread unless a test sets its own count: ctest may run tests side by side, and
  # oversubscribed OpenMP barriers are very slow. Results do not depend on the count. The
  # areas whose tests use both cores (thread-count comparisons, branch processes, whole runs)
  # claim two processors, so `ctest -j2` runs them alone.
  set(_processors 1)
  if(T_LABELS MATCHES "engine|branches|slow")
    set(_processors 2)
  endif()
  gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS "${T_LABELS}" ENVIRONMENT "OMP_NUM_THREADS=1"
                                  PROCESSORS ${_processors})
endfunction()

add_subdirectory(engine)
add_subdirectory(io)
add_subdirectory(snapshot)
add_subdirectory(run)
add_subdirectory(analysis)
add_subdirectory(branches)
add_subdirectory(cli)
add_subdirectory(lammps)
add_subdirectory(campaign)
