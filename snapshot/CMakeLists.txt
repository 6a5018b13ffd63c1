# snapshot/: the only layer that knows Cap'n Proto, zstd and libarchive.
capnp_generate_cpp(GRAINFORK_CAPNP_SRCS GRAINFORK_CAPNP_HDRS grainfork.capnp)

add_library(grainfork_snapshot
  Snapshot.cpp SnapshotInfo.cpp StateHash.cpp Archive.cpp ${GRAINFORK_CAPNP_SRCS})
# The generated header is included as "snapshot/grainfork.capnp.h".
target_include_directories(grainfork_snapshot PUBLIC ${CMAKE_SOURCE_DIR} PRIVATE ${CMAKE_BINARY_DIR})
target_link_libraries(grainfork_snapshot
  PUBLIC grainfork_engine grainfork_io
  PRIVATE CapnProto::capnp zstd::libzstd_shared OpenSSL::Crypto nlohmann_json::nlohmann_json
          ${CMAKE_DL_LIBS})
# libarchive is loaded by Archive.cpp when first needed (snapshot/LibArchive.hpp): its headers
# here, the library by its soname at run time, not linked.
target_include_directories(grainfork_snapshot PRIVATE ${LibArchive_INCLUDE_DIRS})
file(REAL_PATH "${LibArchive_LIBRARIES}" _grainfork_la_real)
get_filename_component(_grainfork_la_name "${_grainfork_la_real}" NAME)
if(NOT _grainfork_la_name MATCHES "^(libarchive\\.so\\.[0-9]+)")
  message(FATAL_ERROR "libarchive: cannot tell the soname of ${_grainfork_la_real}")
endif()
target_compile_definitions(grainfork_snapshot
  PRIVATE GRAINFORK_LIBARCHIVE_SONAME="${CMAKE_MATCH_1}")
