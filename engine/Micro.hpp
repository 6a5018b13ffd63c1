#pragma once
// Micro-mechanical fields of one configuration (per contact, per grain) and the non-affine
// motion between two configurations of the same run (docs/micro.md has every formula). No I/O:
// the exports are in io/MicroExport.hpp.
#include <cstdint>
#include <string>
#include <vector>

#include "engine/Box.hpp"
#include "engine/State.hpp"

namespace grainfork {

/// One touching pair (i = lower id), from the contact law's own evaluation.
struct ContactField {
    std::uint64_t i = 0, j = 0;  ///< grain ids, i < j
    std::uint32_t a = 0, b = 0;  ///< their storage indices in the State
    double lx = 0, ly = 0;       ///< branch vector l = x_i − x_j (minimum image) [d̄]
    double overlap = 0;          ///< δ = r_i + r_j − |l| [d̄]
    double fnx = 0, fny = 0;     ///< normal force on i [E d̄]; j gets the opposite
    double ftx = 0, fty = 0;     ///< tangential force on i, after the Coulomb limit
    double fn = 0, ft = 0;       ///< |F_n|, |F_t|
    double sx = 0, sy = 0;       ///< tangential spring (ContactRecord convention) [d̄]
    /// At the Coulomb limit: the law's trial force exceeded μ|F_n| and F_t was scaled to it, so
    /// |F_t| = μ|F_n| to round-off (1e-12 relative, tested); no other contact is that close.
    bool sliding = false;
};

/// One grain (the State's storage order).
struct GrainField {
    std::uint32_t z = 0;   ///< contacts Z_i
    bool rattler = false;  ///< removed by the rule of Z_nr (engine/ObservablesCompute.hpp)
    /// The grain's share of the virial, W_αβ = m v_α v_β + ½ Σ_c l_α F_β over its contacts c
    /// (l, F of the pair's lower id), so that σ_αβ = Σ_i W_αβ / A [E d̄³].
    double wxx = 0, wxy = 0, wyx = 0, wyy = 0;
    double kinetic = 0;  ///< ½ m |v|² (non-affine velocity)
    double spin = 0;     ///< ½ J ω²
};

struct MicroFields {
    std::vector<GrainField> grains;      ///< per grain, the State's storage order
    std::vector<ContactField> contacts;  ///< by (i, j)
};

/// The fields of `state` as a run starting from it sees it: the run-start force evaluation of a
/// Simulation (contact law, the state's springs, not advanced), so Σ_i W_i / A equals the
/// stress of Simulation(state).observe() to round-off.
MicroFields micro_fields(const State& state);

/// The non-affine displacement of every grain from `from` to `to`, two states of the same run
/// (same ids): u_i = x_i(to) − F x_i(from), reduced to its minimum image in the cell of `to`,
/// with F = H'_to H_from^{-1} the cell's deformation, H'_to being to's cell with the tilt flips
/// between the two undone (their number from the accumulated strain). Exact (round-off) as long
/// as every |u_i| is below half the cell; chain consecutive frames for longer spans
/// (cumulative_nonaffine).
struct NonAffine {
    std::vector<double> ux, uy;        ///< per grain, storage order of `to` [d̄]
    double f00 = 1, f01 = 0, f11 = 1;  ///< F (upper triangular, as the cells)
};
/// Throws grainfork::Error if the two states do not hold the same grain ids.
NonAffine nonaffine_displacement(const State& from, const State& to);

/// `total`, the cumulative field at `prev` (prev's storage order), continued to `now`: the
/// displacement from `prev` to `now` added grain by grain, F multiplied.
NonAffine continue_nonaffine(const NonAffine& total, const State& prev, const State& now);

/// Σ of the frame-to-frame non-affine displacements along `frames` (frames[0] first): entry k
/// is the cumulative field at frame k (zero at frame 0), in frame k's storage order.
std::vector<NonAffine> cumulative_nonaffine(const std::vector<State>& frames);

/// Falk–Langer D²_min of every grain between `from` and `to` over its contact neighbourhood in
/// `from` (`from_contacts`, micro_fields(from).contacts): with d_j = x_j − x_i in `from` and
/// d'_j = F d_j + u_j − u_i its image in `to`, D²_i = min_J Σ_j |d'_j − J d_j|² [d̄²], J the
/// best local 2×2 deformation. NaN for a grain whose neighbours do not span the plane (fewer
/// than 2, or all collinear). Per grain of `to`'s storage order, as `u`.
std::vector<double> d2_min(const State& from, const State& to, const NonAffine& u,
                           const std::vector<ContactField>& from_contacts);

/// The motion of `state` since `ref`, a state of the same run, as an export with a reference
/// writes it (`export --ref`, Python's Snapshot.micro(ref)): u = nonaffine_displacement(ref,
/// state) and D²_min over ref's contacts, per grain of `state`'s storage order.
struct MicroMotion {
    NonAffine u;
    std::vector<double> d2min;
};
/// Throws grainfork::Error "<ref_name> and <name> are not states of the same run: <why>" if the
/// two hold different grains.
MicroMotion micro_motion(const State& ref, const State& state, const std::string& ref_name,
                         const std::string& name);

}  // namespace grainfork
