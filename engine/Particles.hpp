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
    /// Rotation angle θ (radians, counter-clockwise, not wrapped): the sum of dt·ω over the
    /// steps since the grain was added (or imported). Nothing depends on it (a disk's contacts
    /// see its spin, not its angle); it is kept for the exports (OVITO's Orientation). Empty:
    /// not tracked — a state from a snapshot written before grainfork tracked it, which then
    /// continues, and hashes, exactly as under the version that wrote it.
    std::vector<double> theta;

    std::size_t size() const { return id.size(); }
    bool tracks_theta() const { return !theta.empty(); }

    /// Appends a uniform disk of areal density `density` at rest.
    void add(std::uint64_t grain_id, double r, double px, double py, double density = 1.0);

    /// Reorders storage: new index k holds old index perm[k].
    void permute(const std::vector<std::size_t>& perm);

    bool operator==(const Particles&) const = default;
    /// Bytes of the arrays (their capacity).
    std::size_t memory_bytes() const;
};

/// Bytes of a vector's storage (its capacity).
template <class T>
std::size_t vector_bytes(const std::vector<T>& v) {
    return v.capacity() * sizeof(T);
}

}  // namespace grainfork
