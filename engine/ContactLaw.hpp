#pragma once
#include <cmath>
#include <string>
#include <variant>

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

/// Geometry and kinematics of one touching pair (i = lower id, j = higher id).
struct ContactGeometry {
    double lx, ly;    ///< branch vector l = x_i − x_j (minimum image)
    double rsq;       ///< |l|², strictly below (r_i + r_j)²
    double ri, rj;    ///< radii
    double meff;      ///< m_i m_j / (m_i + m_j)
    double vrx, vry;  ///< relative velocity v_i − v_j (plus the affine part in "consistent" mode)
    double wsum;      ///< r_i ω_i + r_j ω_j
};

/// What a law returns for one pair: the force on i (j gets the opposite), the torque factor
/// (torque on i is r_i·tq and on j is r_j·tq, same sign), the updated spring, and whether the
/// Coulomb limit was hit.
struct ContactForce {
    double fx, fy;
    double tq;
    double sx, sy;
    bool sliding;
};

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
        const double r = std::sqrt(g.rsq);
        const double rinv = 1.0 / r;
        const double rsqinv = 1.0 / g.rsq;
        const double delta = (g.ri + g.rj) - r;
        // normal: F_n = h (K_N δ/r − m_eff Γ_N (v_r·l)/r²) l
        const double vnnr = g.vrx * g.lx + g.vry * g.ly;
        const double vtx = g.vrx - g.lx * vnnr * rsqinv;
        const double vty = g.vry - g.ly * vnnr * rsqinv;
        const double h = Shape::h(delta, g.ri, g.rj);
        const double ccel = h * (p.kn * delta * rinv - g.meff * p.gamma_n * vnnr * rsqinv);
        // sliding velocity of the contact point: u = v_t − w (ẑ × l), w = (r_i ω_i + r_j ω_j)/r
        const double w = g.wsum * rinv;
        const double ux = vtx + g.ly * w;
        const double uy = vty - g.lx * w;
        if (advance) {
            sx += ux * dt;
            sy += uy * dt;
        }
        // |s|² before the projection: the Coulomb branch only asks whether |s| = 0, and
        // sqrt(a) != 0 exactly when a != 0, so the square root is not taken.
        const double smag2 = sx * sx + sy * sy;
        if (advance) {  // keep the spring in the tangent plane of the current normal
            const double proj = (sx * g.lx + sy * g.ly) * rsqinv;
            sx -= proj * g.lx;
            sy -= proj * g.ly;
        }
        const double mg = g.meff * p.gamma_t;
        double ftx = -h * (p.kt * sx + mg * ux);
        double fty = -h * (p.kt * sy + mg * uy);
        const double ft = std::sqrt(ftx * ftx + fty * fty);
        const double fn = p.mu * std::abs(ccel * r);
        bool sliding = false;
        if (ft > fn) {  // Coulomb: scale the force to μ|F_n| and the spring consistently
            sliding = true;
            if (smag2 != 0.0) {
                const double scale = fn / ft;
                // With K_T = 0 the spring carries no force and is reset below (LAMMPS would
                // divide by zero here).
                if (p.kt > 0.0) {
                    const double dx = g.meff * gt_over_kt * ux;
                    const double dy = g.meff * gt_over_kt * uy;
                    sx = scale * (sx + dx) - dx;
                    sy = scale * (sy + dy) - dy;
                }
                ftx *= scale;
                fty *= scale;
            } else {
                ftx = 0.0;
                fty = 0.0;
            }
        }
        if (p.kt == 0.0) {
            // No tangential spring (K_T = 0: the preparation's "tangential force off"), so no
            // memory either. Otherwise the sliding distance accumulated while the spring carried
            // no force (~0.2 d̄ after a compaction) would load nearly every contact to the
            // Coulomb limit the moment friction is switched on, in a packing at rest.
            sx = 0.0;
            sy = 0.0;
        }
        return {g.lx * ccel + ftx, g.ly * ccel + fty, -(g.lx * fty - g.ly * ftx) * rinv, sx, sy,
                sliding};
    }
};

struct HertzShape {
    static double h(double delta, double ri, double rj) { return std::sqrt(delta * ri * rj / (ri + rj)); }
    /// ∫ K_N sqrt(R) δ^{3/2} dδ = (2/5) K_N sqrt(R) δ^{5/2}, R = r_i r_j/(r_i + r_j)
    static double energy(double kn, double delta, double ri, double rj) {
        return 0.4 * kn * std::sqrt(ri * rj / (ri + rj)) * delta * delta * std::sqrt(delta);
    }
};
struct HookeShape {
    static double h(double, double, double) { return 1.0; }
    static double energy(double kn, double delta, double, double) { return 0.5 * kn * delta * delta; }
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
        case LawKind::Hooke: return HookeHistory(spec.params);
        case LawKind::Hertz: break;
    }
    return HertzHistory(spec.params);
}

}  // namespace grainfork
