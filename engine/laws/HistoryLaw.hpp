#pragma once
// The paper's law and its linear sibling (MODEL.md §3): a normal spring-dashpot scaled by the
// shape factor h(δ) and the shared tangential spring with history (TangentialHistory). `Shape`
// gives h, the normal elastic energy, the law's name, schema id and the unit of K_N; the
// parameters, their table and the force are written once here.
#include <array>

#include "engine/laws/TangentialHistory.hpp"

namespace grainfork {

template <class Shape>
struct HistoryLaw {
    static constexpr const char* name = Shape::name;
    static constexpr unsigned schema_id = Shape::schema_id;
    static constexpr const char* summary = Shape::summary;
    using History = TangentialSpring;

    /// The paper's table by default (MODEL.md §3).
    struct Params {
        double kn = 2.2;        ///< normal stiffness K_N
        double kt = 1.81;       ///< tangential stiffness K_T
        double gamma_n = 99.8;  ///< normal damping Γ_N (per unit effective mass) [1/τ]
        double gamma_t = 94.2;  ///< tangential damping Γ_T [1/τ]
        double mu = 0.7;        ///< Coulomb friction coefficient μ_g
        bool operator==(const Params&) const = default;
    };
    static constexpr std::array<LawParam<Params>, 5> params{{
        {&Params::kn,
         {"kn", "K_N", Shape::kn_unit, 0.0, true, kNoMax, kNotDamping, "normal stiffness"}},
        {&Params::kt,
         {"kt", "K_T", Shape::kn_unit, 0.0, false, kNoMax, kNotDamping,
          "tangential stiffness (0: no tangential force, as in the preparation)"}},
        {&Params::gamma_n,
         {"gamma_n", "Γ_N", "1/τ", 0.0, false, kNoMax, 0.0,
          "normal damping per unit effective mass"}},
        {&Params::gamma_t,
         {"gamma_t", "Γ_T", "1/τ", 0.0, false, kNoMax, 0.0,
          "tangential damping per unit effective mass"}},
        {&Params::mu,
         {"mu", "μ_g", "1", 0.0, false, kNoMax, kNotDamping, "grain-grain friction coefficient"}},
    }};

    Params p;
    TangentialHistory tangential;

    explicit HistoryLaw(const Params& params_)
        : p(params_), tangential(params_.kt, params_.gamma_t, params_.mu) {}

    /// F_n = h (K_N δ/r − m_eff Γ_N (v_r·l)/r²) l, then TangentialHistory (one pair, or two as
    /// lanes::D2: the same bits per lane).
    template <Coulomb C = Coulomb::Exact, class V>
    ContactForceT<V> force(const ContactGeometryT<V>& g, V sx, V sy, bool advance,
                           double dt) const {
        return tangential.force<C>(g, sx, sy, advance, dt, [&](const ContactKinematicsT<V>& k) {
            const V h = Shape::h(k.delta, g.ri, g.rj);
            return NormalForceT<V>{
                h, h * (V(p.kn) * k.delta * k.rinv - g.meff * V(p.gamma_n) * k.vnnr * k.rsqinv)};
        });
    }

    /// Elastic energy stored in the normal spring at overlap δ (for conservation checks).
    double normal_energy(double delta, double ri, double rj) const {
        return Shape::energy(p.kn, delta, ri, rj);
    }
};

}  // namespace grainfork
