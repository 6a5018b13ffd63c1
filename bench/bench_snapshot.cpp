// Snapshot write/read speed and size for dense states (a benchmark, not a test).
//
//   grainfork_bench_snapshot [--n 10000,100000] [--reps R] [--json FILE] [--dir DIR]
//   grainfork_bench_snapshot --load-file SNAP [--reps R]
//
// --load-file: only the load of an existing file, median of R, as one JSON object on stdout
// (the C++ side of bench/bench_python.py).
//
// For each N: a state shaped like a dense packing (N bidisperse grains at random positions in a
// periodic box of area 0.93 N, velocities ~1e-4, spins ~1e-3, forces ~1e-2 valid, 2 contacts per
// grain between random partners with springs ~1e-3), every double with a full random mantissa,
// which is the worst case for compression and what a sheared state looks like. Reported: median
// of R repetitions of encode (build message + shuffle + zstd), save (encode + atomic write with
// fsync), decode (zstd + unshuffle + checks + hash verification) and load (read + decode, file
// in the page cache); bytes per particle on disk; the same for variants that show what the size
// is made of (no valid forces, no contacts, unshuffled columns, other zstd levels).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include "io/AtomicFile.hpp"
#include "snapshot/Snapshot.hpp"

namespace {

using namespace grainfork;
using Clock = std::chrono::steady_clock;

struct Mix {  // splitmix64: test data only
    std::uint64_t s;
    std::uint64_t next() {
        std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
    double symmetric() { return 2.0 * uniform() - 1.0; }
};

State dense_state(std::size_t n, std::uint64_t seed) {
    Mix rng{seed};
    State s;
    const double L = std::sqrt(0.93 * static_cast<double>(n));
    s.box = Box{L, L, 0.1 * L};
    s.box_rate = Box{0.0, 0.0, 1e-3 * L};
    const double rs = 0.5 * 2.0 / 2.4, rl = 1.4 * rs;
    for (std::size_t k = 0; k < n; ++k) {
        const double r = k < (n + 1) / 2 ? rl : rs;
        s.particles.add(k + 1, r, rng.uniform() * L, rng.uniform() * L);
    }
    Particles& p = s.particles;
    for (std::size_t k = 0; k < n; ++k) {
        p.vx[k] = 1e-4 * rng.symmetric();
        p.vy[k] = 1e-4 * rng.symmetric();
        p.omega[k] = 1e-3 * rng.symmetric();
        p.fx[k] = 1e-2 * rng.symmetric();
        p.fy[k] = 1e-2 * rng.symmetric();
        p.torque[k] = 1e-3 * rng.symmetric();
    }
    s.forces_valid = true;
    std::vector<ContactRecord> c;
    c.reserve(2 * n);
    for (std::uint64_t id = 1; id <= n; ++id)
        for (int j = 0; j < 2; ++j) {
            std::uint64_t other = 1 + rng.next() % n;
            if (other == id) continue;
            c.push_back({std::min(id, other), std::max(id, other), 1e-3 * rng.symmetric(),
                         1e-3 * rng.symmetric()});
        }
    std::sort(c.begin(), c.end(), [](const ContactRecord& a, const ContactRecord& b) {
        return a.lo != b.lo ? a.lo < b.lo : a.hi < b.hi;
    });
    c.erase(std::unique(c.begin(), c.end(),
                        [](const ContactRecord& a, const ContactRecord& b) {
                            return a.lo == b.lo && a.hi == b.hi;
                        }),
            c.end());
    s.contacts = std::move(c);
    s.step = 1000000;
    s.time = 1400.0;
    s.strain = 1.0;
    s.dynamics.deformation.xy = AxisDrive::with_rate(1e-3);
    s.protocol.stage = "shear";
    return s;
}

double thread_cpu_ms() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

/// Median wall-clock and median thread-CPU time of `reps` calls, in ms. On a shared machine the
/// CPU time is the steadier figure (it leaves out time the thread spent descheduled); the wall
/// time of a file write includes waiting for fsync.
struct Timing {
    double wall = 0, cpu = 0;
};
template <class F>
Timing median_ms(int reps, F f) {
    std::vector<double> wall, cpu;
    for (int r = 0; r < reps; ++r) {
        const double c0 = thread_cpu_ms();
        const auto t0 = Clock::now();
        f();
        wall.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        cpu.push_back(thread_cpu_ms() - c0);
    }
    std::sort(wall.begin(), wall.end());
    std::sort(cpu.begin(), cpu.end());
    return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

struct Row {
    std::size_t n = 0;
    std::string variant;
    Timing encode, save, decode, load;
    std::size_t bytes = 0;
    double bytes_per_particle() const {
        return static_cast<double>(bytes) / static_cast<double>(n);
    }
};

std::vector<std::size_t> parse_list(const std::string& s) {
    std::vector<std::size_t> out;
    std::size_t pos = 0;
    while (pos < s.size()) {
        const std::size_t end = std::min(s.find(',', pos), s.size());
        out.push_back(static_cast<std::size_t>(std::stod(s.substr(pos, end - pos))));
        pos = end + 1;
    }
    return out;
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::size_t> sizes = {10000, 100000};
    int reps = 0;
    std::string json_path = "bench_snapshot.json";
    std::filesystem::path dir = std::filesystem::temp_directory_path();
    std::string load_file;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "%s needs a value\n", a.c_str());
                std::exit(2);
            }
            return argv[++i];
        };
        if (a == "--n")
            sizes = parse_list(value());
        else if (a == "--reps")
            reps = std::stoi(value());
        else if (a == "--json")
            json_path = value();
        else if (a == "--dir")
            dir = value();
        else if (a == "--load-file")
            load_file = value();
        else {
            std::fprintf(stderr,
                         "usage: %s [--n 10000,100000] [--reps R] [--json FILE] [--dir DIR]\n"
                         "       %s --load-file SNAP [--reps R]\n",
                         argv[0], argv[0]);
            return 2;
        }
    }
    if (!load_file.empty()) {
        std::size_t n = 0;
        const Timing t = median_ms(reps > 0 ? reps : 31,
                                   [&] { n = load_snapshot(load_file).state.particles.size(); });
        std::printf(
            "{\"file\": \"%s\", \"n\": %zu, \"load_ms_wall\": %.6f, \"load_ms_cpu\": %.6f}\n",
            load_file.c_str(), n, t.wall, t.cpu);
        return 0;
    }

    std::vector<Row> rows;
    for (std::size_t n : sizes) {
        const State full = dense_state(n, 42);
        const int r = reps > 0 ? reps : (n <= 20000 ? 31 : 9);
        const Provenance prov = current_provenance();
        const std::filesystem::path file =
            dir / ("grainfork-bench-" + std::to_string(n) + ".gfsnap");

        auto measure = [&](const std::string& variant, const State& s, EncodeOptions o, bool io) {
            Row row;
            row.n = n;
            row.variant = variant;
            std::vector<std::uint8_t> bytes;
            row.encode = median_ms(r, [&] { bytes = encode_snapshot(s, prov, o); });
            row.bytes = bytes.size();
            row.decode = median_ms(r, [&] {
                const Snapshot d = decode_snapshot(bytes, "bench");
                if (d.state.particles.size() != n) std::abort();
            });
            if (io) {
                row.save =
                    median_ms(r, [&] { write_file_atomic(file, encode_snapshot(s, prov, o)); });
                row.load = median_ms(r, [&] {
                    const Snapshot d = load_snapshot(file);
                    if (d.state.particles.size() != n) std::abort();
                });
                std::filesystem::remove(file);
            }
            std::printf("N=%-7zu %-26s encode %6.2f (cpu %6.2f) decode %6.2f (cpu %6.2f)", n,
                        variant.c_str(), row.encode.wall, row.encode.cpu, row.decode.wall,
                        row.decode.cpu);
            if (io)
                std::printf(" save %6.2f (cpu %6.2f) load %6.2f (cpu %6.2f)", row.save.wall,
                            row.save.cpu, row.load.wall, row.load.cpu);
            std::printf("  %6.1f B/particle\n", row.bytes_per_particle());
            std::fflush(stdout);
            rows.push_back(row);
        };

        measure("default", full, EncodeOptions{}, true);
        State no_forces = full;
        no_forces.forces_valid = false;
        for (auto* v :
             {&no_forces.particles.fx, &no_forces.particles.fy, &no_forces.particles.torque})
            std::fill(v->begin(), v->end(), 0.0);
        measure("forces not valid (zeros)", no_forces, EncodeOptions{}, false);
        State no_contacts = full;
        no_contacts.contacts.clear();
        measure("no contacts", no_contacts, EncodeOptions{}, false);
        EncodeOptions plain;
        plain.shuffle = false;
        measure("unshuffled columns", full, plain, false);
        for (int level : {-3, 3, 9}) {
            EncodeOptions o;
            o.zstd_level = level;
            measure("zstd level " + std::to_string(level), full, o, false);
        }
        // What the hash check costs inside decode.
        const Timing hash = median_ms(r, [&] {
            if (state_hash(full).empty()) std::abort();
        });
        std::printf("N=%-7zu state_hash alone %.2f ms (cpu %.2f); %zu contacts\n", n, hash.wall,
                    hash.cpu, full.contacts.size());
    }

    std::string json =
        "{\n  \"benchmark\": \"snapshot\",\n  \"targets\": {\"write_ms_1e4\": 5, "
        "\"read_ms_1e4\": 5, \"bytes_per_particle\": 64},\n  \"rows\": [\n";
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const Row& w = rows[i];
        char buf[768];
        std::snprintf(buf, sizeof buf,
                      "    {\"n\": %zu, \"variant\": \"%s\", \"encode_ms\": %.4f, "
                      "\"encode_cpu_ms\": %.4f, \"decode_ms\": %.4f, \"decode_cpu_ms\": %.4f, "
                      "\"save_ms\": %.4f, \"save_cpu_ms\": %.4f, \"load_ms\": %.4f, "
                      "\"load_cpu_ms\": %.4f, \"bytes\": %zu, \"bytes_per_particle\": %.3f}%s\n",
                      w.n, w.variant.c_str(), w.encode.wall, w.encode.cpu, w.decode.wall,
                      w.decode.cpu, w.save.wall, w.save.cpu, w.load.wall, w.load.cpu, w.bytes,
                      w.bytes_per_particle(), i + 1 < rows.size() ? "," : "");
        json += buf;
    }
    json += "  ]\n}\n";
    write_file_atomic(json_path, std::string_view(json));
    std::printf("wrote %s\n", json_path.c_str());
    return 0;
}
