#pragma once
// Shared helpers of the engine tests: quick dense packings (built in memory, never cached on
// disk), parameter sets, and by-id comparisons. Preparation fidelity is deliberately low (coarse
// Δt, fast compression): the tests need a dense, overlapping, disordered configuration, not a
// well-equilibrated one.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

#include "engine/Packing.hpp"
#include "engine/Random.hpp"
#include "engine/Simulation.hpp"
#include "engine/State.hpp"

namespace grainfork::test {

/// Uniform doubles in [0, 1) from a fixed seed (xorshift64): the tests' sample points.
struct Uniform {
    std::uint64_t s;
    double operator()() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        return static_cast<double>(s >> 11) * 0x1.0p-53;
    }
};

/// The parameters of the paper's law (Hertz/history); the helpers below derive from them.
using PaperParams = HertzHistory::Params;

/// Paper table parameters (MODEL.md §3).
inline PaperParams paper_params() {
    return PaperParams{};
}

/// Tangential force off (μ_g = 0, K_T = 0, as in the preparation of MODEL.md §3), paper normal law.
inline PaperParams frictionless_params() {
    PaperParams p;
    p.kt = 0.0;
    p.mu = 0.0;
    return p;
}

/// What the test packings are made with: frictionless, and normal damping reduced to Γ_N = 10.
/// With the paper's Γ_N = 99.8 overlaps relax viscously in m_eff Γ_N/K_N ≈ 18 τ, so a fast
/// compression or shear leaves rate-driven overlaps (up to 15% of a diameter after shear_to);
/// with Γ_N = 10 that time is ~2 τ, close to the elastic one, and the overlaps are set by
/// φ − φ_J instead (at φ = 0.86: mean 2%, largest 5% of a diameter; 3% and 7% after shear_to).
inline PaperParams preparation_params() {
    PaperParams p = frictionless_params();
    p.gamma_n = 10.0;
    return p;
}

/// No dissipation at all and no tangential force: a Hamiltonian pair potential.
inline PaperParams conservative_params() {
    PaperParams p = frictionless_params();
    p.gamma_n = 0.0;
    p.gamma_t = 0.0;
    return p;
}

/// Replaces the contact law; the stored forces no longer belong to it.
inline void set_law(State& s, const ContactLawSpec& law) {
    s.dynamics.law = law;
    s.forces_valid = false;
}

/// Law L's parameters with the values of the parameters of `from` that L has too (by key),
/// L's defaults for the others: e.g. Hooke/history with the paper's table.
inline ContactLawSpec params_like_named(const std::string& law, const ContactLawSpec& from);
template <class L>
typename L::Params params_like(const ContactLawSpec& from) {
    return std::get<typename L::Params>(params_like_named(L::name, from));
}

/// The same by law name.
inline ContactLawSpec params_like_named(const std::string& law, const ContactLawSpec& from) {
    ContactLawSpec to = law_spec(law, "law");
    for_each_param(to, [&](const ParamInfo& q, double& v) {
        for_each_param(from, [&](const ParamInfo& f, double w) {
            if (std::string(f.key) == q.key) v = w;
        });
    });
    return to;
}

/// The law with friction off and every damping parameter at its undamped value: a
/// Hamiltonian pair potential whose energy is normal_energy().
inline ContactLawSpec conservative(ContactLawSpec law) {
    law = without_friction(law);
    for_each_param(law, [](const ParamInfo& q, double& v) {
        if (!std::isnan(q.undamped)) v = q.undamped;
    });
    return law;
}

/// A law name as a test-name identifier ("hertz-tsuji" -> "hertz_tsuji").
inline std::string identifier(std::string name) {
    for (char& c : name)
        if (c == '-') c = '_';
    return name;
}

/// Zeroes velocities and spins; forces are recomputed by the next Simulation.
inline void zero_motion(State& s) {
    for (auto* v : {&s.particles.vx, &s.particles.vy, &s.particles.omega})
        std::fill(v->begin(), v->end(), 0.0);
    s.forces_valid = false;
}

struct PackingSpec {
    std::size_t n = 128;
    std::uint64_t seed = 1;
    double phi = 0.86;   ///< packing fraction reached by the compression (φ_J ≈ 0.84 in 2D)
    double rate = 5e-3;  ///< compression true strain rate per axis, 1/τ
    double dt = 1.4e-2;  ///< 10× the production step, as in MODEL.md §4 preparation
    std::uint64_t relax_steps = 2000;  ///< frictionless damped relaxation at fixed volume after
};

/// Random gas at φ = 0.23 (MODEL.md §7.1), frictionless damped affine compression at a constant
/// rate to `phi` (preparation_params()), then a short relaxation at fixed volume. The number of
/// compression steps is computed in advance from φ(n) = φ_0 (1 + rate Δt)^(−2n), so the result
/// depends on nothing but the spec.
inline State dense_packing(const PackingSpec& spec = {}) {
    State s = random_gas(spec.n, 0.23, spec.seed);
    set_law(s, preparation_params());
    s.dynamics.dt = spec.dt;
    s.dynamics.deformation.x = AxisDrive::with_rate(-spec.rate);
    s.dynamics.deformation.y = AxisDrive::with_rate(-spec.rate);
    const double shrink = std::log1p(-spec.rate * spec.dt);  // ln L per step
    const auto nsteps =
        static_cast<std::uint64_t>(std::ceil(std::log(spec.phi / 0.23) / (-2.0 * shrink)));
    Simulation sim(std::move(s));
    StepStatus st = sim.run(nsteps);
    if (!st) throw std::runtime_error("dense_packing compression: " + st.message);
    Dynamics d = sim.state().dynamics;
    d.deformation = Deformation{};
    sim.set_dynamics(d);
    st = sim.run(spec.relax_steps);
    if (!st) throw std::runtime_error("dense_packing relaxation: " + st.message);
    return sim.state();
}

/// Frictionless simple shear at constant volume with the coarse preparation step until the
/// accumulated strain reaches `strain` (the engine flips the cell when |xy| > L_x/2).
inline State shear_to(State s, double strain, double rate = 1e-2) {
    set_law(s, preparation_params());
    s.dynamics.dt = PackingSpec{}.dt;
    s.dynamics.deformation = Deformation{};
    s.dynamics.deformation.xy = AxisDrive::with_rate(rate);
    const double remaining = strain - s.strain;
    Simulation sim(std::move(s));
    if (remaining > 0.0) {
        const auto n =
            static_cast<std::uint64_t>(std::ceil(remaining / (rate * sim.state().dynamics.dt)));
        const StepStatus st = sim.run(n);
        if (!st) throw std::runtime_error("shear_to: " + st.message);
    }
    State out = sim.state();
    out.dynamics.deformation = Deformation{};
    return out;
}

/// Storage index of every id (ids are 1..N in the packings built here).
inline std::vector<std::size_t> index_by_id(const Particles& p) {
    std::uint64_t max_id = 0;
    for (auto id : p.id) max_id = std::max(max_id, id);
    std::vector<std::size_t> idx(max_id + 1, static_cast<std::size_t>(-1));
    for (std::size_t k = 0; k < p.size(); ++k) idx[p.id[k]] = k;
    return idx;
}

inline bool same_bits(double a, double b) {
    return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

/// Bitwise comparison of the dynamical state of two particle sets, matched by id (storage order
/// may differ). Reports the first few mismatches with their values.
inline ::testing::AssertionResult particles_bitwise_equal(const Particles& a, const Particles& b,
                                                          bool forces_only = false) {
    if (a.size() != b.size())
        return ::testing::AssertionFailure() << "sizes differ: " << a.size() << " vs " << b.size();
    const auto ib = index_by_id(b);
    std::size_t bad = 0;
    std::string msg;
    for (std::size_t k = 0; k < a.size(); ++k) {
        if (a.id[k] >= ib.size() || ib[a.id[k]] == static_cast<std::size_t>(-1))
            return ::testing::AssertionFailure() << "id " << a.id[k] << " missing";
        const std::size_t q = ib[a.id[k]];
        struct Field {
            const char* name;
            const std::vector<double>* va;
            const std::vector<double>* vb;
        };
        const Field all[] = {{"fx", &a.fx, &b.fx},
                             {"fy", &a.fy, &b.fy},
                             {"torque", &a.torque, &b.torque},
                             {"x", &a.x, &b.x},
                             {"y", &a.y, &b.y},
                             {"vx", &a.vx, &b.vx},
                             {"vy", &a.vy, &b.vy},
                             {"omega", &a.omega, &b.omega}};
        const std::size_t nfields = forces_only ? 3 : 8;
        for (std::size_t f = 0; f < nfields; ++f)
            if (!same_bits((*all[f].va)[k], (*all[f].vb)[q])) {
                if (++bad <= 5) {
                    char buf[160];
                    std::snprintf(buf, sizeof buf, "\n  id %llu %s: %.17g vs %.17g",
                                  static_cast<unsigned long long>(a.id[k]), all[f].name,
                                  (*all[f].va)[k], (*all[f].vb)[q]);
                    msg += buf;
                }
            }
    }
    if (bad) return ::testing::AssertionFailure() << bad << " values differ:" << msg;
    return ::testing::AssertionSuccess();
}

/// Bitwise comparison of two contact histories (both canonical: sorted by (lo, hi)).
inline ::testing::AssertionResult contacts_bitwise_equal(const ContactHistory& a,
                                                         const ContactHistory& b) {
    if (a.size() != b.size())
        return ::testing::AssertionFailure()
               << "contact counts differ: " << a.size() << " vs " << b.size();
    for (std::size_t k = 0; k < a.size(); ++k)
        if (a[k].lo != b[k].lo || a[k].hi != b[k].hi || !same_bits(a[k].sx, b[k].sx) ||
            !same_bits(a[k].sy, b[k].sy))
            return ::testing::AssertionFailure()
                   << "contact " << k << " differs: (" << a[k].lo << "," << a[k].hi << ") s=("
                   << a[k].sx << "," << a[k].sy << ") vs (" << b[k].lo << "," << b[k].hi << ") s=("
                   << b[k].sx << "," << b[k].sy << ")";
    return ::testing::AssertionSuccess();
}

/// Whole-state bitwise comparison matched by id: particles, contacts, box, clocks.
inline ::testing::AssertionResult states_bitwise_equal(const State& a, const State& b) {
    if (!(a.box == b.box))
        return ::testing::AssertionFailure()
               << "boxes differ: (" << a.box.lx << "," << a.box.ly << "," << a.box.xy << ") vs ("
               << b.box.lx << "," << b.box.ly << "," << b.box.xy << ")";
    if (a.step != b.step || !same_bits(a.time, b.time) || !same_bits(a.strain, b.strain))
        return ::testing::AssertionFailure() << "step/time/strain differ";
    auto r = particles_bitwise_equal(a.particles, b.particles);
    if (!r) return r;
    return contacts_bitwise_equal(a.contacts, b.contacts);
}

/// Records a measured quantity (XML report) and prints it, so the margin of every tolerance is
/// visible in the test log.
inline void report(const std::string& name, double value) {
    ::testing::Test::RecordProperty(name, std::to_string(value));
    std::printf("[ measured ] %s = %.6g\n", name.c_str(), value);
}

/// Uniform in [lo, hi) from a counter-based stream (reproducible on any platform).
inline double uniform(const Philox& rng, std::uint64_t id, std::uint32_t draw, double lo,
                      double hi) {
    return lo + (hi - lo) * rng.uniform(id, draw);
}

/// A reproducible random permutation of 0..n-1 (Fisher–Yates on Philox draws).
inline std::vector<std::size_t> random_permutation(std::size_t n, std::uint64_t seed) {
    std::vector<std::size_t> perm(n);
    std::iota(perm.begin(), perm.end(), std::size_t{0});
    const Philox rng(seed, 0x7065u);
    for (std::size_t k = n; k > 1; --k) {
        const auto j = static_cast<std::size_t>(rng.uniform(k, 0) * static_cast<double>(k));
        std::swap(perm[k - 1], perm[std::min(j, k - 1)]);
    }
    return perm;
}

}  // namespace grainfork::test
