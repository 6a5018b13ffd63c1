#pragma once
#include <cmath>
#include <string>
#include <variant>

#include "engine/Lanes.hpp"

namespace grainfork {

/// Parameters of the frictional contact laws (MODEL.md §3), in reduced units.
struct ContactParams {
    double kn = 2.2;        ///< normal stiffness K_N
    double kt = 1.81;       ///< tangential stiffness K_T
    double gamma_n = 99.8;  ///< normal damping Γ_N (per unit effective mass)
    double gamma_t = 94.2;  ///< tangential damping Γ_T
    double mu = 0.7;        ///< Coulomb friction coefficient μ_g
    bool operator==(const ContactParams&) const = default;

    /// Throws grainfork::Error naming the first field out of range.
    void validate() const;
};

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

/// What a law returns for one pair: the force on i (j gets the opposite), the torque factor
/// (torque on i is r_i·tq and on j is r_j·tq, same sign), the updated spring, whether the
/// Coulomb limit was hit, and the overlap δ = r_i + r_j − r it computed (for the caller's
/// blow-up test, which would otherwise take the square root again).
template <class V>
struct ContactForceT {
    V fx, fy;
    V tq;
    V sx, sy;
    lanes::Mask<V> sliding;
    V delta;
};
using ContactForce = ContactForceT<double>;

/// The history law of MODEL.md §3 (LAMMPS gran/*/history, dampflag 1), parameterised by the
/// normal shape factor h(δ): Hertz h = sqrt(δ r_i r_j/(r_i + r_j)), Hooke h = 1.
/// `advance` = false is the evaluation that starts a run: the spring is not incremented nor
/// rotated (only the Coulomb rescale applies), as LAMMPS does in its setup.
template <class Shape>
struct HistoryLaw {
    ContactParams p;
    double gt_over_kt;  ///< Γ_T/K_T, used by the Coulomb rescale of the spring (0 if K_T = 0)

    explicit HistoryLaw(const ContactParams& params)
        : p(params), gt_over_kt(params.kt > 0.0 ? params.gamma_t / params.kt : 0.0) {}

    static double shape(double delta, double ri, double rj) { return Shape::h(delta, ri, rj); }

    /// Elastic energy stored in the normal spring at overlap δ (for conservation checks).
    double normal_energy(double delta, double ri, double rj) const {
        return Shape::energy(p.kn, delta, ri, rj);
    }

    ContactForce force(const ContactGeometry& g, double sx, double sy, bool advance,
                       double dt) const {
        return force_lanes<double>(g, sx, sy, advance, dt);
    }

    /// force() for one pair (V = double) or two side by side (V = lanes::D2), with the same
    /// operations in the same order per pair, so the lanes agree with the scalar bit for bit.
    /// The Coulomb branch is a per-lane select; selecting between the results of identical
    /// operations gives the bits the branch would.
    template <class V>
    ContactForceT<V> force_lanes(const ContactGeometryT<V>& g, V sx, V sy, bool advance,
                                 double dt) const {
        using namespace lanes;
        using M = Mask<V>;
        const V r = sqrt(g.rsq);
        const V rinv = V(1.0) / r;
        const V rsqinv = V(1.0) / g.rsq;
        const V delta = (g.ri + g.rj) - r;
        // normal: F_n = h (K_N δ/r − m_eff Γ_N (v_r·l)/r²) l
        const V vnnr = g.vrx * g.lx + g.vry * g.ly;
        const V vtx = g.vrx - g.lx * vnnr * rsqinv;
        const V vty = g.vry - g.ly * vnnr * rsqinv;
        const V h = Shape::h(delta, g.ri, g.rj);
        const V ccel = h * (V(p.kn) * delta * rinv - g.meff * V(p.gamma_n) * vnnr * rsqinv);
        // sliding velocity of the contact point: u = v_t − w (ẑ × l), w = (r_i ω_i + r_j ω_j)/r
        const V w = g.wsum * rinv;
        const V ux = vtx + g.ly * w;
        const V uy = vty - g.lx * w;
        if (advance) {
            sx = sx + ux * V(dt);
            sy = sy + uy * V(dt);
        }
        // |s|² before the projection: the Coulomb branch only asks whether |s| = 0, and
        // sqrt(a) != 0 exactly when a != 0, so the square root is not taken.
        const V smag2 = sx * sx + sy * sy;
        if (advance) {  // keep the spring in the tangent plane of the current normal
            const V proj = (sx * g.lx + sy * g.ly) * rsqinv;
            sx = sx - proj * g.lx;
            sy = sy - proj * g.ly;
        }
        const V mg = g.meff * V(p.gamma_t);
        V ftx = -h * (V(p.kt) * sx + mg * ux);
        V fty = -h * (V(p.kt) * sy + mg * uy);
        const V ft = sqrt(ftx * ftx + fty * fty);
        const V fn = V(p.mu) * abs(ccel * r);
        const M sliding = ft > fn;
        if (any(sliding)) {  // Coulomb: scale the force to μ|F_n| and the spring consistently
            const M scaled = sliding & (smag2 != V(0.0));  // |s| = 0: F_t = 0 instead
            const V scale = fn / ft;
            // With K_T = 0 the spring carries no force and is reset below (LAMMPS would
            // divide by zero here).
            if (p.kt > 0.0) {
                const V dx = g.meff * V(gt_over_kt) * ux;
                const V dy = g.meff * V(gt_over_kt) * uy;
                sx = select(scaled, scale * (sx + dx) - dx, sx);
                sy = select(scaled, scale * (sy + dy) - dy, sy);
            }
            ftx = select(scaled, ftx * scale, select(sliding, V(0.0), ftx));
            fty = select(scaled, fty * scale, select(sliding, V(0.0), fty));
        }
        if (p.kt == 0.0) {
            // No tangential spring (K_T = 0: the preparation's "tangential force off"), so no
            // memory either. Otherwise the sliding distance accumulated while the spring carried
            // no force (~0.2 d̄ after a compaction) would load nearly every contact to the
            // Coulomb limit the moment friction is switched on, in a packing at rest.
            sx = V(0.0);
            sy = V(0.0);
        }
        return {g.lx * ccel + ftx,
                g.ly * ccel + fty,
                -(g.lx * fty - g.ly * ftx) * rinv,
                sx,
                sy,
                sliding,
                delta};
    }
};

struct HertzShape {
    template <class V>
    static V h(V delta, V ri, V rj) {
        using lanes::sqrt;
        return sqrt(delta * ri * rj / (ri + rj));
    }
    /// ∫ K_N sqrt(R) δ^{3/2} dδ = (2/5) K_N sqrt(R) δ^{5/2}, R = r_i r_j/(r_i + r_j)
    static double energy(double kn, double delta, double ri, double rj) {
        return 0.4 * kn * std::sqrt(ri * rj / (ri + rj)) * delta * delta * std::sqrt(delta);
    }
};
struct HookeShape {
    template <class V>
    static V h(V, V, V) {
        return V(1.0);
    }
    static double energy(double kn, double delta, double, double) {
        return 0.5 * kn * delta * delta;
    }
};

using HertzHistory = HistoryLaw<HertzShape>;
using HookeHistory = HistoryLaw<HookeShape>;

enum class LawKind { Hertz, Hooke };
std::string to_string(LawKind kind);
/// "hertz" or "hooke"; throws grainfork::Error naming `field` otherwise.
LawKind law_kind_from_string(const std::string& name, const std::string& field);

/// Which law with which parameters: the serializable description of the contact model.
struct ContactLawSpec {
    LawKind kind = LawKind::Hertz;
    ContactParams params;
    bool operator==(const ContactLawSpec&) const = default;
};

/// The registry of built-in laws: one explicit table, here.
using ContactLaw = std::variant<HertzHistory, HookeHistory>;
inline ContactLaw make_law(const ContactLawSpec& spec) {
    spec.params.validate();
    switch (spec.kind) {
        case LawKind::Hooke:
            return HookeHistory(spec.params);
        case LawKind::Hertz:
            break;
    }
    return HertzHistory(spec.params);
}

}  // namespace grainfork
