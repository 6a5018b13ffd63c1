#pragma once
// The part of a contact law the built-in laws share (MODEL.md §3): the pair kinematics, the
// tangential spring with its history and the Coulomb limit. A law supplies its normal model as a
// callable and calls TangentialHistory::force (LAMMPS GranularModel: normal, damping and
// tangential sub-models composed per law).
#include "engine/laws/Contact.hpp"

namespace grainfork {

/// Kinematics of a pair, computed once for the law's normal model.
template <class V>
struct ContactKinematicsT {
    V r;       ///< |l|
    V rinv;    ///< 1/r
    V rsqinv;  ///< 1/r²
    V delta;   ///< overlap δ = r_i + r_j − r
    V vnnr;    ///< v_r·l (normal relative velocity times r)
};

/// A law's normal model for one pair: the factor h that also scales the tangential spring and
/// damping (Hertz sqrt(δ r_i r_j/(r_i + r_j)), Hooke 1), and the normal force per unit branch
/// vector, F_n = fnl·l (fnl > 0 is repulsive).
template <class V>
struct NormalForceT {
    V h;
    V fnl;
};

/// Tangential spring s with history and Coulomb limit (LAMMPS gran/*/history, dampflag 1):
/// s += u Δt then projected onto the tangent plane, F_t = −h (K_T s + m_eff Γ_T u), and
/// |F_t| <= μ|F_n| with the spring rescaled consistently. `advance` = false is the evaluation
/// that starts a run: the spring is not incremented nor rotated (only the Coulomb rescale
/// applies), as LAMMPS does in its setup.
struct TangentialHistory {
    double kt;          ///< K_T
    double gamma_t;     ///< Γ_T [1/τ]
    double mu;          ///< μ_g
    double gt_over_kt;  ///< Γ_T/K_T, used by the Coulomb rescale of the spring (0 if K_T = 0)

    /// False only where the Coulomb test sqrt(ft2) > fn must fail (fn >= 0), without the
    /// root: ft2 <= fn²(1 − 2^-40) (both products rounded, fn² a normal double) gives
    /// sqrt(ft2) < fn (1 − 2^-42), whose rounding is at most fn. Where fn² is not normal
    /// (under- or overflow, NaN) it is true, and the exact test decides.
    template <class V>
    static lanes::Mask<V> may_slide(V ft2, V fn) {
        const V fn2 = fn * fn;
        const lanes::Mask<V> normal = (fn2 > V(std::numeric_limits<double>::min())) &
                                      (V(std::numeric_limits<double>::max()) > fn2);
        return ft2 > lanes::select(normal, fn2 * V(1.0 - 0x1p-40), V(-1.0));
    }

    TangentialHistory(double kt_, double gamma_t_, double mu_)
        : kt(kt_), gamma_t(gamma_t_), mu(mu_), gt_over_kt(kt_ > 0.0 ? gamma_t_ / kt_ : 0.0) {}

    /// The whole contact force for one pair (V = double) or two side by side (V = lanes::D2),
    /// with the same operations in the same order per pair, so the lanes agree with the scalar
    /// bit for bit. `normal(const ContactKinematicsT<V>&)` returns the law's NormalForceT<V>.
    /// The Coulomb branch is a per-lane select; selecting between the results of identical
    /// operations gives the bits the branch would.
    template <Coulomb C = Coulomb::Exact, class V, class Normal>
    ContactForceT<V> force(const ContactGeometryT<V>& g, V sx, V sy, bool advance, double dt,
                           Normal&& normal) const {
        using namespace lanes;
        using M = Mask<V>;
        ContactKinematicsT<V> k;
        k.r = sqrt(g.rsq);
        k.rinv = V(1.0) / k.r;
        k.rsqinv = V(1.0) / g.rsq;
        k.delta = (g.ri + g.rj) - k.r;
        k.vnnr = g.vrx * g.lx + g.vry * g.ly;
        const V vtx = g.vrx - g.lx * k.vnnr * k.rsqinv;
        const V vty = g.vry - g.ly * k.vnnr * k.rsqinv;
        const NormalForceT<V> n = normal(k);
        const V h = n.h;
        // sliding velocity of the contact point: u = v_t − w (ẑ × l), w = (r_i ω_i + r_j ω_j)/r
        const V w = g.wsum * k.rinv;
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
            const V proj = (sx * g.lx + sy * g.ly) * k.rsqinv;
            sx = sx - proj * g.lx;
            sy = sy - proj * g.ly;
        }
        const V mg = g.meff * V(gamma_t);
        V ftx = -h * (V(kt) * sx + mg * ux);
        V fty = -h * (V(kt) * sy + mg * uy);
        const V ft2 = ftx * ftx + fty * fty;
        const V fn = V(mu) * abs(n.fnl * k.r);
        M sliding = V(0.0) > V(0.0);  // none
        if constexpr (C == Coulomb::Deferred) {
            sliding = may_slide(ft2, fn);
        } else if (any(may_slide(ft2, fn))) {  // else |F_t| = sqrt(ft2) <= fn in every lane
            const V ft = sqrt(ft2);
            sliding = ft > fn;
            if (any(sliding)) {  // Coulomb: scale the force to μ|F_n| and the spring consistently
                const M scaled = sliding & (smag2 != V(0.0));  // |s| = 0: F_t = 0 instead
                const V scale = fn / ft;
                // With K_T = 0 the spring carries no force and is reset below (LAMMPS would
                // divide by zero here).
                if (kt > 0.0) {
                    const V dx = g.meff * V(gt_over_kt) * ux;
                    const V dy = g.meff * V(gt_over_kt) * uy;
                    sx = select(scaled, scale * (sx + dx) - dx, sx);
                    sy = select(scaled, scale * (sy + dy) - dy, sy);
                }
                ftx = select(scaled, ftx * scale, select(sliding, V(0.0), ftx));
                fty = select(scaled, fty * scale, select(sliding, V(0.0), fty));
            }
        }
        if (kt == 0.0) {
            // No tangential spring (K_T = 0: the preparation's "tangential force off"), so no
            // memory either. Otherwise the sliding distance accumulated while the spring carried
            // no force (~0.2 d̄ after a compaction) would load nearly every contact to the
            // Coulomb limit the moment friction is switched on, in a packing at rest.
            sx = V(0.0);
            sy = V(0.0);
        }
        return {g.lx * n.fnl, g.ly * n.fnl, ftx,     fty,    -(g.lx * fty - g.ly * ftx) * k.rinv,
                sx,           sy,           sliding, k.delta};
    }
};

}  // namespace grainfork
