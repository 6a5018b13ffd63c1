// Seed corpus for fuzz_snapshot from a fixture snapshot:
//   grainfork_fuzz_seeds FIXTURE.gfsnap OUTDIR
// writes the file itself, its bare Cap'n Proto message (for the fuzzer's second decoding), a
// smaller state's file and message, and a few damaged copies.
#include <cstdio>
#include <exception>
#include <filesystem>

#include "io/AtomicFile.hpp"
#include "snapshot/Snapshot.hpp"

int main(int argc, char** argv) {
    using namespace grainfork;
    if (argc != 3) {
        std::fprintf(stderr, "usage: %s FIXTURE.gfsnap OUTDIR\n", argv[0]);
        return 2;
    }
    try {
        const std::filesystem::path out = argv[2];
        std::filesystem::create_directories(out);
        const std::vector<std::uint8_t> file = read_file_bytes(argv[1]);
        const Snapshot snap = decode_snapshot(file, argv[1]);
        write_file_atomic(out / "fixture.gfsnap", file);
        write_file_atomic(out / "fixture.message",
                          encode_snapshot_message(snap.state, snap.provenance));
        State small = snap.state;  // 3 grains, 1 contact: short inputs reach deep paths quickly
        for (auto* v : {&small.particles.radius, &small.particles.mass, &small.particles.inertia,
                        &small.particles.x, &small.particles.y, &small.particles.vx,
                        &small.particles.vy, &small.particles.omega, &small.particles.fx,
                        &small.particles.fy, &small.particles.torque})
            v->resize(3);
        small.particles.id = {1, 2, 8};
        small.contacts = {snap.state.contacts.front()};
        write_file_atomic(out / "small.gfsnap", encode_snapshot(small, Provenance{}));
        write_file_atomic(out / "small.message", encode_snapshot_message(small, Provenance{}));
        State turned = small;  // schema version 2: with the rotation angles
        turned.particles.theta = {0.5, -1.25, 6.5};
        write_file_atomic(out / "small-v2.gfsnap", encode_snapshot(turned, Provenance{}));
        write_file_atomic(out / "small-v2.message", encode_snapshot_message(turned, Provenance{}));
        auto damaged = file;
        damaged.resize(file.size() / 2);
        write_file_atomic(out / "truncated.gfsnap", damaged);
        damaged = file;
        damaged[damaged.size() / 2] ^= 0x40;
        write_file_atomic(out / "flipped.gfsnap", damaged);
        std::printf("%s: 8 seeds\n", out.c_str());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 2;
    }
    return 0;
}
