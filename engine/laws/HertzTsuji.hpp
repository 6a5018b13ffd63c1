#pragma once
// Hertz with Tsuji-type normal damping (Tsuji, Tanaka & Ishida 1992; LAMMPS pair granular
// `damping tsuji`): the paper's law with its normal dashpot replaced by one whose coefficient
// grows with the overlap as δ^{1/4}, so that a head-on collision has the coefficient of
// restitution e whatever the impact velocity. Elastic part, tangential spring, Coulomb limit and
// torques are those of the paper's law (HertzHistory).
//
// Normal force on i:   F_n = (K_N h δ/r − η_n (v_r·l)/r²) l,   h = sqrt(δ r_i r_j/(r_i + r_j)),
//                      η_n = α(e) sqrt(2 m_eff K_N h),
// with LAMMPS's fit α(e) = 1.2728 − 4.2783 e + 11.087 e² − 22.348 e³ + 27.467 e⁴ − 18.022 e⁵
// + 4.8218 e⁶, except α(1) = 0 (the fit leaves 3e-4 at e = 1, where a collision is elastic).
// The factor 2 under the root is not in LAMMPS's documented η_n = α sqrt(m_eff k_n a): without
// it a collision rebounds with 0.34 for e = 0.2, 0.62 for 0.5, 0.85 for 0.8; with it the fit
// gives e to 1.1e-3 for e in [0.2, 0.95] (tests/engine/BinaryCollisionTest.cpp, TsujiCollision),
// as LAMMPS's developers found against Tsuji's data (lammps/lammps#5113).
// Relation to the paper's law: there the coefficient is m_eff Γ_N h ∝ δ^{1/2}, so slow impacts
// are damped more than fast ones (e depends on the impact velocity); at the contacts of a packing
// at P ≈ 1e-4 (δ ≈ 2e-3) the paper's Γ_N = 99.8 amounts to α ≈ 4, beyond α(0) = 1.27, so no e
// reproduces it. Unlike LAMMPS's tsuji option (whose tangential damping is a multiple of η_n),
// the tangential damping stays the paper's m_eff Γ_T h.
#include <array>

#include "engine/laws/TangentialHistory.hpp"

namespace grainfork {

struct HertzTsuji {
    static constexpr const char* name = "hertz-tsuji";
    static constexpr unsigned schema_id = 2;  // stable: stored in snapshots and hashes
    static constexpr const char* summary =
        "Hertz/history with Tsuji normal damping (LAMMPS granular `damping tsuji`): "
        "η_n = α(e) sqrt(2 m_eff K_N h), restitution e whatever the impact velocity";
    using History = TangentialSpring;

    struct Params {
        double kn = 2.2;           ///< normal stiffness K_N
        double kt = 1.81;          ///< tangential stiffness K_T
        double restitution = 0.5;  ///< normal coefficient of restitution e
        double gamma_t = 94.2;     ///< tangential damping Γ_T [1/τ]
        double mu = 0.7;           ///< Coulomb friction coefficient μ_g
        bool operator==(const Params&) const = default;
    };
    static constexpr std::array<LawParam<Params>, 5> params{{
        {&Params::kn, {"kn", "K_N", "E", 0.0, true, kNoMax, kNotDamping, "normal stiffness"}},
        {&Params::kt,
         {"kt", "K_T", "E", 0.0, false, kNoMax, kNotDamping,
          "tangential stiffness (0: no tangential force, as in the preparation)"}},
        {&Params::restitution,
         {"restitution", "e", "1", 0.0, false, 1.0, 1.0,
          "normal coefficient of restitution of a head-on collision"}},
        {&Params::gamma_t,
         {"gamma_t", "Γ_T", "1/τ", 0.0, false, kNoMax, 0.0,
          "tangential damping per unit effective mass"}},
        {&Params::mu,
         {"mu", "μ_g", "1", 0.0, false, kNoMax, kNotDamping, "grain-grain friction coefficient"}},
    }};

    /// α(e) of the header comment.
    static double alpha(double e) {
        if (e == 1.0) return 0.0;
        return 1.2728 +
               e * (-4.2783 +
                    e * (11.087 + e * (-22.348 + e * (27.467 + e * (-18.022 + e * 4.8218)))));
    }

    Params p;
    double a;       ///< α(e)
    double two_kn;  ///< 2 K_N
    TangentialHistory tangential;

    explicit HertzTsuji(const Params& params_)
        : p(params_),
          a(alpha(params_.restitution)),
          two_kn(2.0 * params_.kn),
          tangential(params_.kt, params_.gamma_t, params_.mu) {}

    template <Coulomb C = Coulomb::Exact, class V>
    ContactForceT<V> force(const ContactGeometryT<V>& g, V sx, V sy, bool advance,
                           double dt) const {
        using lanes::sqrt;
        return tangential.force<C>(g, sx, sy, advance, dt, [&](const ContactKinematicsT<V>& k) {
            const V h = sqrt(k.delta * g.ri * g.rj / (g.ri + g.rj));
            const V eta = V(a) * sqrt(V(two_kn) * g.meff * h);
            return NormalForceT<V>{h, h * V(p.kn) * k.delta * k.rinv - eta * k.vnnr * k.rsqinv};
        });
    }

    /// (2/5) K_N sqrt(R) δ^{5/2}, as HertzHistory.
    double normal_energy(double delta, double ri, double rj) const {
        return 0.4 * p.kn * std::sqrt(ri * rj / (ri + rj)) * delta * delta * std::sqrt(delta);
    }
};

}  // namespace grainfork
