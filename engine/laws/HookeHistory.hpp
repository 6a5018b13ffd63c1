#pragma once
// The linear sibling of the paper's law (MODEL.md §3): the same with h = 1, LAMMPS pair
// gran/hooke/history with dampflag 1.
#include "engine/laws/HistoryLaw.hpp"

namespace grainfork {

struct HookeShape {
    static constexpr const char* name = "hooke";
    static constexpr unsigned schema_id = 1;  // stable: stored in snapshots and hashes
    static constexpr const char* summary =
        "Hooke/history (LAMMPS gran/hooke/history, dampflag 1): the same with h = 1";
    static constexpr const char* kn_unit = "E d̄";
    template <class V>
    static V h(V, V, V) {
        return V(1.0);
    }
    static double energy(double kn, double delta, double, double) {
        return 0.5 * kn * delta * delta;
    }
};
using HookeHistory = HistoryLaw<HookeShape>;

}  // namespace grainfork
