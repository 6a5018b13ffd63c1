#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

namespace grainfork {

/// Grains in structure-of-arrays form. `id` is the stable identity (contact history and every
/// per-grain sum are keyed by it); the storage index is only where a grain happens to live.
/// Units: lengths in d̄, mass in ρ d̄², time in τ. Velocities are relative to the imposed affine
/// flow of the box (§5 of MODEL.md); `omega` is the out-of-plane spin, counter-clockwise positive.
struct Particles {
    std::vector<std::uint64_t> id;
    std::vector<double> radius, mass, inertia;  // inertia J = m r²/2 for a uniform disk
    std::vector<double> x, y, vx, vy, omega;
    std::vector<double> fx, fy,
        torque;  // from the last force evaluation (used by the next half kick)

    std::size_t size() const { return id.size(); }

    /// Appends a uniform disk of areal density `density` at rest.
    void add(std::uint64_t grain_id, double r, double px, double py, double density = 1.0);

    /// Reorders storage: new index k holds old index perm[k].
    void permute(const std::vector<std::size_t>& perm);

    bool operator==(const Particles&) const = default;
};

}  // namespace grainfork
