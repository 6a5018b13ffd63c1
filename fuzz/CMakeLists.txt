# libFuzzer targets (configure with -DGRAINFORK_FUZZ=ON and clang; scripts/fuzz.sh does both):
# the snapshot reader, the TOML run config, the campaign file, LAMMPS data files and archive
# manifests. Coverage feedback comes from the parsing libraries, built with
# -fsanitize=fuzzer-no-link.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "GRAINFORK_FUZZ needs clang (CC=clang CXX=clang++), not ${CMAKE_CXX_COMPILER_ID}")
endif()
set(GRAINFORK_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined)
foreach(lib grainfork_io grainfork_run grainfork_snapshot)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link ${GRAINFORK_FUZZ_SANITIZERS})
endforeach()

# grainfork_fuzz_target(NAME SOURCES... LIBS...)
function(grainfork_fuzz_target name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${GRAINFORK_FUZZ_SANITIZERS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${GRAINFORK_FUZZ_SANITIZERS})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
endfunction()

grainfork_fuzz_target(fuzz_snapshot SOURCES fuzz_snapshot.cpp LIBS grainfork_snapshot grainfork_engine)
grainfork_fuzz_target(fuzz_run_config SOURCES fuzz_run_config.cpp LIBS grainfork_run)
grainfork_fuzz_target(fuzz_lammps_data SOURCES fuzz_lammps_data.cpp LIBS grainfork_io)
grainfork_fuzz_target(fuzz_archive_manifest SOURCES fuzz_archive_manifest.cpp LIBS grainfork_snapshot)
# The campaign file's parser without the rest of grainfork_campaign (the task runner pulls in
# the branch engine and the analysis, which the parser does not need).
grainfork_fuzz_target(fuzz_campaign SOURCES fuzz_campaign.cpp ${CMAKE_SOURCE_DIR}/campaign/Campaign.cpp
                      LIBS grainfork_run tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)

# Seed corpus of fuzz_snapshot from the checked-in fixture (a plain program, but linked with
# the sanitizer runtimes the instrumented library needs); the text formats' seeds are files in
# fuzz/seeds/<target>/.
add_executable(grainfork_fuzz_seeds make_seeds.cpp)
target_link_options(grainfork_fuzz_seeds PRIVATE ${GRAINFORK_FUZZ_SANITIZERS})
target_link_libraries(grainfork_fuzz_seeds PRIVATE grainfork_snapshot grainfork_engine)
