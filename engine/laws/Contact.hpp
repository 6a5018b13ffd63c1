#pragma once
// The vocabulary every contact law speaks (engine/laws/*.hpp): what the pair loop gives a law,
// what a law gives back, its per-contact history and the description of its parameters.
#include <limits>

#include "engine/Lanes.hpp"

namespace grainfork {

/// Geometry and kinematics of one touching pair (i = lower id, j = higher id). `V` is double, or
/// lanes::D2 for two pairs at once.
template <class V>
struct ContactGeometryT {
    V lx, ly;    ///< branch vector l = x_i − x_j (minimum image)
    V rsq;       ///< |l|², strictly below (r_i + r_j)²
    V ri, rj;    ///< radii
    V meff;      ///< m_i m_j / (m_i + m_j)
    V vrx, vry;  ///< relative velocity v_i − v_j (plus the affine part in "consistent" mode)
    V wsum;      ///< r_i ω_i + r_j ω_j
};
using ContactGeometry = ContactGeometryT<double>;

/// The per-contact history a law keeps: the tangential spring s in d̄, expressed for the branch
/// vector l = x_i − x_j (ContactRecord's convention). It is the only history State, snapshots
/// and the pair arrays store; a law that needs another must extend those first (the registry in
/// engine/ContactLaw.hpp refuses it at compile time).
struct TangentialSpring {
    double sx = 0.0, sy = 0.0;
};

/// How an evaluation meets the Coulomb limit. Exact: applied where it binds. Deferred: not
/// applied; the result's `sliding` marks instead the lanes where it may bind
/// (TangentialHistory::may_slide), whose results are not final — the pair loop evaluates those
/// pairs again with Exact, packed densely, so the pass over all pairs has no branch on the
/// rare, unpredictable sliding contact. Every unmarked lane has Exact's bits.
enum class Coulomb { Exact, Deferred };

/// What a law returns for one pair. Everything a per-contact analysis needs comes out of the one
/// evaluation (an unused member costs nothing once the law is inlined into the pair loop):
/// - the normal and tangential forces on i, F_n = (fnx, fny) and F_t = (ftx, fty) (after the
///   Coulomb limit); j gets the opposite. fx() and fy() are their sums, the force on i;
/// - the torque factor tq: the torque on i is r_i·tq and on j r_j·tq, same sign;
/// - the updated spring (sx, sy), whether the Coulomb limit was hit, and the overlap
///   δ = r_i + r_j − r (the pair loop's blow-up test reads it instead of taking the root again).
template <class V>
struct ContactForceT {
    V fnx, fny;
    V ftx, fty;
    V tq;
    V sx, sy;
    lanes::Mask<V> sliding;
    V delta;
    V fx() const { return fnx + ftx; }
    V fy() const { return fny + fty; }
};
using ContactForce = ContactForceT<double>;

/// One parameter of a contact law. The law's table of these is the single description from which
/// the `[material]` config keys, the `md`/`import` flags (`--` + key with '-' for '_'), the docs
/// table, the snapshot and state-hash encodings (in table order) and validation are derived.
/// Every parameter is a double; its default is the law's `Params{}` value.
struct ParamInfo {
    const char* key;     ///< config key, e.g. "gamma_n"
    const char* symbol;  ///< as in MODEL.md, e.g. "Γ_N"
    const char* unit;    ///< reduced units, e.g. "1/τ" ("1" for dimensionless)
    double min;          ///< allowed values: finite, >= min (> min if min_open), <= max
    bool min_open;
    double max;
    /// The value at which this parameter's dissipation vanishes (damping parameters only; NaN
    /// otherwise). The typed tests use it to switch a law's damping off.
    double undamped;
    const char* help;  ///< one line, for --help and the docs table
};

inline constexpr double kNoMax = std::numeric_limits<double>::infinity();
inline constexpr double kNotDamping = std::numeric_limits<double>::quiet_NaN();

/// A ParamInfo bound to its member of the law's parameter struct.
template <class Params>
struct LawParam {
    double Params::*field;
    ParamInfo info;
};

}  // namespace grainfork
