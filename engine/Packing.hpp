#pragma once
#include <cstddef>
#include <cstdint>

#include "engine/State.hpp"

namespace grainfork {

/// Bidisperse disks (MODEL.md §2): diameters d_L = ratio·d_S with (d_L + d_S)/2 = 1.
struct Bidisperse {
    double size_ratio = 1.4;
    double d_small() const { return 2.0 / (1.0 + size_ratio); }
    double d_large() const { return size_ratio * d_small(); }
};

/// A granular gas (MODEL.md §7.1): n grains at rest at random non-overlapping positions in a
/// square periodic cell of packing fraction `phi`; the first (n+1)/2 ids (1-based) are large.
/// Positions come from counter-based random numbers keyed by (seed, grain id, attempt), so the
/// packing is the same on every platform. Throws grainfork::Error if it cannot place a grain.
State random_gas(std::size_t n, double phi, std::uint64_t seed, Bidisperse sizes = {});

/// A triangular (hexagonal) crystal of equal disks of diameter d, nx × ny sites (ny even), with
/// lattice spacing a < d so that every disk touches its 6 neighbours with overlap d − a.
State hexagonal_crystal(std::size_t nx, std::size_t ny, double d, double a);

}  // namespace grainfork
