// Writes a schema compatibility fixture: grainfork_make_fixture tests/data/snapshot-v1.gfsnap
// (or -v2.gfsnap: the version is read from the file name). Only for creating the fixture of a
// new schema version; a released fixture stays as it is.
#include <cstdio>
#include <exception>
#include <string>

#include "snapshot/Snapshot.hpp"
#include "tests/snapshot/FixtureState.hpp"

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s OUTPUT.gfsnap\n", argv[0]);
        return 2;
    }
    try {
        const bool v2 = std::string(argv[1]).find("-v2") != std::string::npos;
        const grainfork::State s =
            v2 ? grainfork::test::fixture_state_v2() : grainfork::test::fixture_state();
        grainfork::save_snapshot(
            argv[1], s,
            v2 ? grainfork::test::fixture_provenance_v2() : grainfork::test::fixture_provenance());
        std::printf("%s: %zu grains, %zu contacts, state hash %s\n", argv[1], s.particles.size(),
                    s.contacts.size(), grainfork::state_hash(s).c_str());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 2;
    }
    return 0;
}
