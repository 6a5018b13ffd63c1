#pragma once
// States for the snapshot tests: every field set to something other than its default.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "engine/State.hpp"

namespace grainfork::test {

/// splitmix64: a tiny deterministic generator for test data (not the engine's RNG).
struct Mix {
    std::uint64_t s;
    std::uint64_t next() {
        std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
    double symmetric() { return 2.0 * uniform() - 1.0; }                        // [-1, 1)
};

inline double bits_to_double(std::uint64_t b) {
    return std::bit_cast<double>(b);
}

/// A state of n grains with about `contacts_per_grain` contacts each, all fields non-default.
/// Grains are stored in a shuffled order of their ids 1..n.
inline State sample_state(std::size_t n, std::uint64_t seed = 1,
                          std::size_t contacts_per_grain = 2) {
    Mix rng{seed};
    State s;
    const double L = std::sqrt(0.93 * static_cast<double>(std::max<std::size_t>(n, 1)));
    s.box = Box{L, 1.05 * L, 0.17 * L};
    s.box_rate = Box{-1e-4, 2e-5, 1e-3 * L};
    Particles& p = s.particles;
    for (std::size_t k = 0; k < n; ++k) {
        const double r = (k % 2) ? 0.4166666666666667 : 0.5833333333333334;
        p.id.push_back(k + 1);
        p.radius.push_back(r);
        p.mass.push_back(3.141592653589793 * r * r);
        p.inertia.push_back(0.5 * p.mass.back() * r * r);
        p.x.push_back(rng.uniform() * L);
        p.y.push_back(rng.uniform() * 1.05 * L);
        p.vx.push_back(1e-4 * rng.symmetric());
        p.vy.push_back(1e-4 * rng.symmetric());
        p.omega.push_back(1e-3 * rng.symmetric());
        p.fx.push_back(1e-2 * rng.symmetric());
        p.fy.push_back(1e-2 * rng.symmetric());
        p.torque.push_back(1e-3 * rng.symmetric());
    }
    // storage order differs from id order
    std::vector<std::size_t> perm(n);
    for (std::size_t k = 0; k < n; ++k) perm[k] = k;
    for (std::size_t k = n; k > 1; --k) std::swap(perm[k - 1], perm[rng.next() % k]);
    p.permute(perm);
    // contacts with nearby ids, sorted by (lo, hi)
    for (std::uint64_t lo = 1; lo <= n; ++lo)
        for (std::size_t c = 0; c < contacts_per_grain; ++c) {
            const std::uint64_t hi = lo + 1 + c * 7 + rng.next() % 5;
            if (hi > n) continue;
            if (!s.contacts.empty() && s.contacts.back().lo == lo && s.contacts.back().hi >= hi)
                continue;
            s.contacts.push_back({lo, hi, 1e-3 * rng.symmetric(), 1e-3 * rng.symmetric()});
        }
    s.step = 987654321;
    s.time = 1382.7160494;
    s.strain = 0.7531;
    s.forces_valid = true;
    Dynamics& d = s.dynamics;
    d.law = HookeHistory::Params{2.5, 2.0, 50.0, 25.0, 0.5};
    d.dt = 1.1e-3;
    d.kinematics = Kinematics::Consistent;
    d.deformation.x = AxisDrive::stress(0.01, StressComponent::Pressure, 5.0, 0.2);
    d.deformation.y = AxisDrive::stress(0.02, StressComponent::YY, 6.0, 0.3);
    d.deformation.xy = AxisDrive::oscillate(0.4, 0.05, 200.0, 10.0);
    d.deformation.xy.rate = 1e-3;
    d.max_overlap_fraction = 0.3;
    s.protocol = ProtocolState{"shear", 2, 100000, 140.0, 0.0093, 3, 0.25};
    s.seed = 0x5eed1234abcdull;
    return s;
}

inline std::vector<std::uint8_t> read_bytes(const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

inline void write_bytes(const std::filesystem::path& p, const std::vector<std::uint8_t>& b) {
    std::ofstream f(p, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

/// A fresh empty directory under the build tree (each ctest test runs in its own process).
inline std::filesystem::path scratch_dir(const std::string& name) {
    const auto d = std::filesystem::path(GRAINFORK_BINARY_DIR) / "test-scratch" / "snapshot" / name;
    std::filesystem::remove_all(d);
    std::filesystem::create_directories(d);
    return d;
}

}  // namespace grainfork::test
