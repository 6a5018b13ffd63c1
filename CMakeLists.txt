cmake_minimum_required(VERSION 3.20)
# C is enabled besides CXX because Debian 12's CapnProtoConfig.cmake probes libatomic with a C test.
project(grainfork VERSION 0.2.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(GRAINFORK_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(GRAINFORK_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(GRAINFORK_TESTS "Build the unit tests" ON)
option(GRAINFORK_WERROR "Treat compiler warnings as errors (CI)" OFF)
option(GRAINFORK_BENCH "Build the benchmarks (bench/)" ON)
# The Python module (python/, docs/python.md): ON when pybind11 and numpy are found.
option(GRAINFORK_PYTHON "Build the Python module (needs pybind11, numpy)" ON)
# The grainfork executable and the tests that run it (end-to-end scripts, process tests). The
# sanitized tree (scripts/sanitized-build.sh) leaves it out: its pass runs the unit tests.
option(GRAINFORK_CLI "Build the grainfork executable and the tests that run it" ON)
# A static library's objects need not wait for the libraries it links (only the final links
# do), so the whole build keeps both cores busy along the library chain.
set(CMAKE_OPTIMIZE_DEPENDENCIES ON)

# ccache, when installed, makes rebuilds (other build trees, other worktrees) cheap; it changes
# no compiler flag, so no bit of the results.
find_program(GRAINFORK_CCACHE ccache)
if(GRAINFORK_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER ${GRAINFORK_CCACHE} CACHE STRING "")
  set(CMAKE_CXX_COMPILER_LAUNCHER ${GRAINFORK_CCACHE} CACHE STRING "")
endif()

# Determinism: no FMA contraction, no fast-math, no -march=native. The same binary flags are
# recorded in every snapshot's provenance.
set(GRAINFORK_DETERMINISM_FLAGS -ffp-contract=off -fno-fast-math)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
add_compile_options(${GRAINFORK_DETERMINISM_FLAGS} -Wall -Wextra)
# GCC 12's -Wrestrict reports impossible overlaps inside libstdc++ for `"text" + std::string`
# (GCC bug 105329, fixed in GCC 13); where it fires depends on inlining, so it is turned off
# there rather than worked around call by call.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-restrict)
endif()
if(GRAINFORK_WERROR)
  add_compile_options(-Werror)
endif()
# Unity builds: most translation units outside the engine spend their time in the same heavy
# headers (CLI11, toml++, nlohmann/json, GoogleTest), so compiling them a few files at a time
# halves the build. The engine library is compiled file by file as ever (engine/CMakeLists.txt):
# its code generation, and so its speed, does not depend on this option. GCC's
# -Wsubobject-linkage reads every file of a unity source as a header, so it is off then.
option(GRAINFORK_UNITY "Unity builds of everything but the engine library" ON)
if(GRAINFORK_UNITY)
  set(CMAKE_UNITY_BUILD ON)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-subobject-linkage)
  endif()
endif()
if(GRAINFORK_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CapnProto REQUIRED)
find_package(zstd REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(LibArchive REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)

# Provenance: version, git commit and flags are baked into the binary.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE GRAINFORK_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT GRAINFORK_GIT_COMMIT)
  set(GRAINFORK_GIT_COMMIT "unknown")
else()
  # A new commit (or checkout) reconfigures at the next build, so that the commit baked in is
  # the one built, not the one configured first.
  execute_process(COMMAND git rev-parse --git-path HEAD --git-path packed-refs --symbolic-full-name HEAD
                  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE _git_refs
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  string(REPLACE "\n" ";" _git_refs "${_git_refs}")
  list(GET _git_refs 0 _git_head)
  list(GET _git_refs 1 _git_packed)
  set(_git_watch ${_git_head} ${_git_packed})
  list(LENGTH _git_refs _n)
  if(_n GREATER 2)
    list(GET _git_refs 2 _git_ref)
    execute_process(COMMAND git rev-parse --git-path ${_git_ref} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                    OUTPUT_VARIABLE _git_ref_file OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    if(_git_ref_file)
      list(APPEND _git_watch ${_git_ref_file})
    endif()
  endif()
  foreach(_f IN LISTS _git_watch)
    get_filename_component(_f "${_f}" ABSOLUTE BASE_DIR ${CMAKE_SOURCE_DIR})
    if(EXISTS "${_f}")
      set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_f}")
    endif()
  endforeach()
endif()
string(TOUPPER "${CMAKE_BUILD_TYPE}" _bt)
set(GRAINFORK_COMPILER "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
string(REPLACE ";" " " _detflags "${GRAINFORK_DETERMINISM_FLAGS}")
set(GRAINFORK_FLAGS "${CMAKE_CXX_FLAGS_${_bt}} ${_detflags}")
configure_file(engine/BuildInfo.hpp.in ${CMAKE_BINARY_DIR}/generated/grainfork/BuildInfo.hpp @ONLY)

include_directories(${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)

# The Python module links the same libraries as the CLI, so they are built position
# independent (without semantic interposition, which would cost inlining across a library's
# own functions: the code is then the same as the executables' -fPIE code). PIC changes no
# floating-point operation, so no bit of the results.
if(GRAINFORK_PYTHON)
  # Debian's interpreter (python3-numpy, python3-pybind11), not an earlier python3 on PATH
  # (pyenv and the like), unless Python3_EXECUTABLE is given.
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
  if(Python3_FOUND)
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 CONFIG)
  endif()
  if(NOT Python3_FOUND OR NOT pybind11_FOUND)
    message(STATUS "grainfork: Python module off (pybind11-dev, python3-numpy, python3-dev not found)")
    set(GRAINFORK_PYTHON OFF)
  endif()
endif()
if(GRAINFORK_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  add_compile_options(-fno-semantic-interposition)
endif()

add_subdirectory(engine)
add_subdirectory(io)
add_subdirectory(snapshot)
add_subdirectory(run)
add_subdirectory(analysis)
add_subdirectory(kinds)
add_subdirectory(branches)
add_subdirectory(campaign)
if(GRAINFORK_CLI)
  add_subdirectory(cli)
endif()
if(GRAINFORK_PYTHON)
  add_subdirectory(python)
endif()
if(GRAINFORK_BENCH)
  add_subdirectory(bench)
endif()
if(GRAINFORK_FUZZ)
  add_subdirectory(fuzz)
endif()

if(GRAINFORK_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
  if(GRAINFORK_PYTHON AND GRAINFORK_CLI)
    add_subdirectory(python/tests)
  endif()
endif()
