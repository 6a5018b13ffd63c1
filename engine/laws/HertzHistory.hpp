#pragma once
// The paper's contact law (MODEL.md §3): Hertz normal force with the tangential spring history,
// LAMMPS pair gran/hertz/history with dampflag 1.
#include <cmath>

#include "engine/laws/HistoryLaw.hpp"

namespace grainfork {

struct HertzShape {
    static constexpr const char* name = "hertz";
    static constexpr unsigned schema_id = 0;  // stable: stored in snapshots and hashes
    static constexpr const char* summary =
        "Hertz/history, the paper's law (LAMMPS gran/hertz/history, dampflag 1): "
        "h = sqrt(δ r_i r_j/(r_i + r_j))";
    static constexpr const char* kn_unit = "E";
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
using HertzHistory = HistoryLaw<HertzShape>;

}  // namespace grainfork
