set(GRAINFORK_CLI_SOURCES main.cpp MaterialFlags.cpp Signals.cpp cmd_md.cpp cmd_run.cpp cmd_analyze.cpp cmd_branch.cpp cmd_replay.cpp cmd_info.cpp cmd_archive.cpp cmd_campaign.cpp cmd_laws.cpp cmd_export.cpp
    cmd_events.cpp)
add_executable(grainfork ${GRAINFORK_CLI_SOURCES})
target_link_libraries(grainfork PRIVATE grainfork_run_analysis grainfork_campaign grainfork_branches grainfork_engine grainfork_io grainfork_run grainfork_snapshot CLI11::CLI11)

# The executable links Cap'n Proto, kj, zstd, libcrypto and libgomp from Debian's static
# archives where they are installed: every process (each branch job is one) then maps and
# relocates five shared objects fewer and starts ~2.3 ms sooner (`grainfork --version` 8.0 ->
# 5.7 ms on the reference VM). The archives resolve the symbols first; --as-needed drops the
# shared copies. Tests, benchmarks and the Python module keep the shared libraries.
option(GRAINFORK_STATIC_CLI "link the grainfork executable's C libraries statically where available" ON)
if(GRAINFORK_STATIC_CLI AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(grainfork_static_libs)
  foreach(lib capnp kj zstd crypto)
    find_library(GRAINFORK_STATIC_${lib} NAMES lib${lib}.a)
    list(APPEND grainfork_static_libs ${GRAINFORK_STATIC_${lib}})
  endforeach()
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libgomp.a
                  OUTPUT_VARIABLE GRAINFORK_STATIC_gomp OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(IS_ABSOLUTE "${GRAINFORK_STATIC_gomp}" AND EXISTS "${GRAINFORK_STATIC_gomp}")
    list(APPEND grainfork_static_libs ${GRAINFORK_STATIC_gomp})
  endif()
  list(LENGTH grainfork_static_libs n_static)
  if(n_static EQUAL 5 AND NOT grainfork_static_libs MATCHES "NOTFOUND")
    target_link_libraries(grainfork PRIVATE ${grainfork_static_libs} ${CMAKE_DL_LIBS} Threads::Threads)
    target_link_options(grainfork PRIVATE -Wl,--as-needed)
    message(STATUS "grainfork executable: static ${grainfork_static_libs}")
  else()
    message(STATUS "grainfork executable: shared libraries (static archives not all found)")
  endif()
endif()
