# tests of snapshot/ (grainfork_add_test)
add_library(grainfork_snapshot_fixture STATIC FixtureState.cpp)
target_link_libraries(grainfork_snapshot_fixture PUBLIC grainfork_snapshot grainfork_engine)

# Writes the compatibility fixture (tests/data/snapshot-v1.gfsnap); see FixtureState.hpp.
add_executable(grainfork_make_fixture make_fixture.cpp)
target_link_libraries(grainfork_make_fixture PRIVATE grainfork_snapshot_fixture)

grainfork_add_test(NAME test_snapshot
  SOURCES RoundTripTest.cpp StateHashTest.cpp BadInputTest.cpp MalformedMessageTest.cpp
          AtomicFileTest.cpp ArchiveTest.cpp FixtureTest.cpp LargeStateTest.cpp
  LIBS grainfork_snapshot grainfork_engine grainfork_snapshot_fixture
       CapnProto::capnp LibArchive::LibArchive
  LABELS snapshot)
# MalformedMessageTest builds messages with the generated schema header.
target_include_directories(test_snapshot PRIVATE ${CMAKE_BINARY_DIR})
