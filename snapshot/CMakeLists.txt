# snapshot/: the only layer that knows Cap'n Proto, zstd and libarchive.
capnp_generate_cpp(GRAINFORK_CAPNP_SRCS GRAINFORK_CAPNP_HDRS grainfork.capnp)

add_library(grainfork_snapshot
  Snapshot.cpp SnapshotInfo.cpp StateHash.cpp Archive.cpp ${GRAINFORK_CAPNP_SRCS})
# The generated header is included as "snapshot/grainfork.capnp.h".
target_include_directories(grainfork_snapshot PUBLIC ${CMAKE_SOURCE_DIR} PRIVATE ${CMAKE_BINARY_DIR})
target_link_libraries(grainfork_snapshot
  PUBLIC grainfork_engine grainfork_io
  PRIVATE CapnProto::capnp zstd::libzstd_shared OpenSSL::Crypto LibArchive::LibArchive
          nlohmann_json::nlohmann_json)
