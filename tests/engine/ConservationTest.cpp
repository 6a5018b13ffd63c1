// Conservation laws of the undamped dynamics (MODEL.md §3–4, velocity Verlet):
//  - frictionless, undamped: total energy (kinetic + normal elastic) bounded, no secular drift,
//    and the error is second order in Δt; linear momentum conserved to round-off;
//  - frictional, undamped, isolated cluster: angular momentum (orbital + spin) balance.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "TestPackings.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {
namespace {

/// Gives every grain a random velocity (zero total momentum) and a random spin, scaled so that
/// the kinetic energy equals the elastic energy: contacts open and close all the time.
void thermalize(State& s, std::uint64_t seed) {
    Particles& p = s.particles;
    const Philox rng(seed, 0x7468u);
    double px = 0, py = 0, m = 0;
    for (std::size_t k = 0; k < p.size(); ++k) {
        p.vx[k] = test::uniform(rng, p.id[k], 0, -1.0, 1.0);
        p.vy[k] = test::uniform(rng, p.id[k], 1, -1.0, 1.0);
        p.omega[k] = test::uniform(rng, p.id[k], 2, -1.0, 1.0);
        px += p.mass[k] * p.vx[k];
        py += p.mass[k] * p.vy[k];
        m += p.mass[k];
    }
    for (std::size_t k = 0; k < p.size(); ++k) {
        p.vx[k] -= px / m;
        p.vy[k] -= py / m;
    }
    s.forces_valid = false;
    Simulation probe(s);
    const double u = probe.normal_energy();
    const double ke = probe.observe().ke;
    const double scale = std::sqrt(u / ke);
    for (std::size_t k = 0; k < p.size(); ++k) {
        p.vx[k] *= scale;
        p.vy[k] *= scale;
        p.omega[k] *= scale;
    }
}

State conservative_packing(double dt) {
    test::PackingSpec spec;
    spec.n = 64;
    spec.seed = 11;
    spec.phi = 0.87;
    State s = test::dense_packing(spec);
    test::set_law(s, test::conservative_params());
    s.dynamics.dt = dt;
    s.dynamics.deformation = Deformation{};
    thermalize(s, 5);
    return s;
}

struct EnergyRecord {
    double e0 = 0, max_dev = 0, first_mean = 0, last_mean = 0;
};

/// Runs `steps` steps and records the energy E = KE + U every 5th step (observe() is the costly
/// part; the fluctuation is resolved: the fastest contact period is ~300 steps).
EnergyRecord run_energy(State s, std::uint64_t steps) {
    Simulation sim(std::move(s));
    EnergyRecord r;
    r.e0 = sim.observe().ke + sim.normal_energy();
    const std::uint64_t window = steps / 10;
    for (std::uint64_t n = 1; n <= steps; ++n) {
        const StepStatus st = sim.step();
        if (!st) {
            ADD_FAILURE() << st.message;
            return r;
        }
        if (n % 5 != 0) continue;
        const double e = sim.observe().ke + sim.normal_energy();
        r.max_dev = std::max(r.max_dev, std::abs(e - r.e0));
        if (n <= window) r.first_mean += 5.0 * e / static_cast<double>(window);
        if (n > steps - window) r.last_mean += 5.0 * e / static_cast<double>(window);
    }
    return r;
}

TEST(Conservation, EnergyBoundedFrictionlessUndamped) {
    // Δt = 0.02: the stiffest contact here has ω = sqrt(k_eff/m_eff) ≈ 1 (k_eff = 1.5 K_N h at
    // the largest overlaps, δ ≈ 5e-2), so ωΔt ≈ 0.02 and Verlet's energy error is of order (ωΔt)²/8
    // ≈ 5e-5 of the energy in the stiffest contacts; contact opening/closing (h ∝ sqrt(δ) is not
    // smooth at δ = 0) adds a little. Bound on the excursion: 2e-4 E (4x that estimate; measured
    // 3e-5). A symplectic integrator has no secular drift: the mean over the last 10% must equal
    // that over the first 10% within 2e-5 E (a drift of 1e-9 E per step, e.g. from a force not
    // derived from the energy or a mis-ordered half kick, gives 1e-4 over 1e5 steps).
    const double dt = 0.02;
    const EnergyRecord r = run_energy(conservative_packing(dt), 100000);
    EXPECT_LT(r.max_dev, 2e-4 * r.e0);
    EXPECT_LT(std::abs(r.last_mean - r.first_mean), 2e-5 * r.e0);
    test::report("max_rel_dev", r.max_dev / r.e0);
    test::report("rel_drift", (r.last_mean - r.first_mean) / r.e0);
}

TEST(Conservation, EnergyErrorIsSecondOrderInDt) {
    // Same physical time with Δt and Δt/2: a second-order integrator divides the energy
    // excursion by 4. Contact events (non-analytic at δ = 0) and the finite sample make the
    // measured ratio scatter (measured 4.0); require 3.2 … 5 (a first-order scheme gives 2).
    const double dt = 0.04;
    const EnergyRecord a = run_energy(conservative_packing(dt), 5000);
    const EnergyRecord b = run_energy(conservative_packing(0.5 * dt), 10000);
    ASSERT_GT(b.max_dev, 0.0);
    EXPECT_GT(a.max_dev / b.max_dev, 3.2) << a.max_dev << " vs " << b.max_dev;
    EXPECT_LT(a.max_dev / b.max_dev, 5.0) << a.max_dev << " vs " << b.max_dev;
    test::report("ratio", a.max_dev / b.max_dev);
}

TEST(Conservation, LinearMomentumFrictionalDamped) {
    // Pair forces are equal and opposite bitwise (j gets −F), so Σ m v changes only by the
    // rounding of the per-grain sums: after 2e4 steps of a thermalized, damped, frictional dense
    // packing under no deformation it must be conserved to 1e-14 of the initial Σ m|v|
    // (rounding per step is ~1e-16 Δt Σ|F|, and a random walk of 2e4 such terms stays far
    // below; measured: 2e-16).
    test::PackingSpec spec;
    spec.n = 64;
    spec.seed = 12;
    State s = test::dense_packing(spec);
    thermalize(s, 6);
    test::set_law(s, test::paper_params());
    s.dynamics.dt = 5e-3;
    Simulation sim(std::move(s));
    auto momentum = [&](double& px, double& py, double& scale) {
        const Particles& p = sim.state().particles;
        px = py = scale = 0.0;
        for (std::size_t k = 0; k < p.size(); ++k) {
            px += p.mass[k] * p.vx[k];
            py += p.mass[k] * p.vy[k];
            scale += p.mass[k] * std::hypot(p.vx[k], p.vy[k]);
        }
    };
    double px0, py0, scale0;
    momentum(px0, py0, scale0);
    std::uint64_t sliding = 0;
    double worst = 0.0;
    for (int chunk = 0; chunk < 200; ++chunk) {
        ASSERT_TRUE(sim.run(100));
        double px, py, scale;
        momentum(px, py, scale);
        EXPECT_NEAR(px, px0, 1e-14 * scale0);
        EXPECT_NEAR(py, py0, 1e-14 * scale0);
        worst = std::max({worst, std::abs(px - px0), std::abs(py - py0)});
        sliding += sim.observe().sliding;
    }
    test::report("max_momentum_change_over_scale", worst / scale0);
    EXPECT_GT(sliding, 0u) << "friction should have been active";
}

// ---- angular momentum of an isolated frictional cluster --------------------------------------
//
// MODEL.md §3 puts the torque arm at the full radius r_k (as LAMMPS gran/*/history does), while
// the tangential force acts at branch distance r = r_i + r_j − δ. Per contact the torques
// therefore sum to (r_i + r_j)·tq = −(1 + δ/r)·(l × F_t) instead of −(l × F_t): total angular
// momentum is not an exact invariant of this law; it changes at the rate
//     D = Σ_contacts −(δ/r) (l × F_t)_z.
// With Γ_T = 0 the tangential force is F_t = −h K_T s exactly (also after a Coulomb rescale,
// which rescales s itself), so D can be computed from the exported state. Velocity Verlet
// applies the forces in two half kicks and drifts conserve x × v, so the discrete balance is
//     L(n) − L(0) = Σ_{k<n} (Δt/2) (D(k) + D(k+1))   to round-off.
// The test checks that balance (which fails for a wrong torque sign, arm, spin half kick, or a
// missing reaction torque) and that the defect is a small fraction of the angular momentum
// exchanged between orbit and spins.

struct AngularMomentum {
    double orbital = 0, spin = 0, scale = 0;
};

AngularMomentum angular_momentum(const State& s, double cx, double cy) {
    AngularMomentum a;
    const Particles& p = s.particles;
    for (std::size_t k = 0; k < p.size(); ++k) {
        const double x = p.x[k] - cx, y = p.y[k] - cy;
        a.orbital += p.mass[k] * (x * p.vy[k] - y * p.vx[k]);
        a.spin += p.inertia[k] * p.omega[k];
        a.scale += p.mass[k] * std::hypot(x, y) * std::hypot(p.vx[k], p.vy[k]) +
                   p.inertia[k] * std::abs(p.omega[k]);
    }
    return a;
}

double torque_arm_defect(const State& s, const test::PaperParams& cp) {
    const Particles& p = s.particles;
    const auto idx = test::index_by_id(p);
    double d = 0.0;
    for (const ContactRecord& c : s.contacts) {
        const std::size_t i = idx[c.lo], j = idx[c.hi];
        double lx = p.x[i] - p.x[j], ly = p.y[i] - p.y[j];
        s.box.minimum_image(lx, ly);
        const double r = std::hypot(lx, ly);
        const double delta = p.radius[i] + p.radius[j] - r;
        const double h = std::sqrt(delta * p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]));
        const double ftx = -h * cp.kt * c.sx, fty = -h * cp.kt * c.sy;
        d += -(delta / r) * (lx * fty - ly * ftx);
    }
    return d;
}

TEST(Conservation, AngularMomentumBalanceIsolatedFrictionalCluster) {
    test::PaperParams cp = test::paper_params();
    cp.gamma_n = 0.0;
    cp.gamma_t = 0.0;
    cp.mu = 0.4;
    const double L = 60.0, c = 30.0;
    State s;
    s.box = Box{L, L, 0.0};
    s.dynamics.law = cp;
    s.dynamics.dt = 4e-3;  // Hertz contact time at these speeds is ~4 τ: ~1000 steps each
    // 8 grains at random non-overlapping positions within 2.2 of the centre, converging
    // (v = −0.02 (x − c)) with random extra velocities and spins, zero total momentum.
    const Philox rng(77, 0x616du);
    const Bidisperse bd;
    for (std::uint64_t id = 1; s.particles.size() < 8; ++id) {
        const double r = s.particles.size() % 2 ? 0.5 * bd.d_small() : 0.5 * bd.d_large();
        const double x = c + test::uniform(rng, id, 0, -2.2, 2.2);
        const double y = c + test::uniform(rng, id, 1, -2.2, 2.2);
        bool free = true;
        for (std::size_t q = 0; q < s.particles.size(); ++q)
            free = free && std::hypot(x - s.particles.x[q], y - s.particles.y[q]) >
                               r + s.particles.radius[q] + 0.05;
        if (!free) continue;
        s.particles.add(s.particles.size() + 1, r, x, y);
        const std::size_t k = s.particles.size() - 1;
        s.particles.vx[k] = -0.02 * (x - c) + test::uniform(rng, id, 2, -0.01, 0.01);
        s.particles.vy[k] = -0.02 * (y - c) + test::uniform(rng, id, 3, -0.01, 0.01);
        s.particles.omega[k] = test::uniform(rng, id, 4, -0.1, 0.1);
    }
    {
        Particles& p = s.particles;
        double px = 0, py = 0, m = 0;
        for (std::size_t k = 0; k < p.size(); ++k) {
            px += p.mass[k] * p.vx[k];
            py += p.mass[k] * p.vy[k];
            m += p.mass[k];
        }
        for (std::size_t k = 0; k < p.size(); ++k) {
            p.vx[k] -= px / m;
            p.vy[k] -= py / m;
        }
    }
    SimulationOptions opt;
    opt.search = NeighborSearch::BruteForce;
    Simulation sim(std::move(s), opt);
    const double dt = sim.state().dynamics.dt;
    const AngularMomentum a0 = angular_momentum(sim.state(), c, c);
    double budget = 0.0, exchanged = 0.0;
    double d_prev = torque_arm_defect(sim.state(), cp);
    double spin_prev = a0.spin;
    std::uint64_t contact_steps = 0, sliding_steps = 0;
    for (int n = 0; n < 25000; ++n) {
        const StepStatus status = sim.step();
        ASSERT_TRUE(status) << status.message;
        const State& st = sim.state();
        const double d = torque_arm_defect(st, cp);
        budget += 0.5 * dt * (d_prev + d);
        d_prev = d;
        const AngularMomentum a = angular_momentum(st, c, c);
        exchanged += std::abs(a.spin - spin_prev);
        spin_prev = a.spin;
        const Observables o = sim.observe();
        contact_steps += o.contacts;
        sliding_steps += o.sliding;
        // the cluster must stay far from the periodic boundaries (orbital L is not defined
        // across them)
        for (std::size_t k = 0; k < st.particles.size(); ++k) {
            ASSERT_LT(std::abs(st.particles.x[k] - c), 0.4 * L);
            ASSERT_LT(std::abs(st.particles.y[k] - c), 0.4 * L);
        }
    }
    const AngularMomentum a1 = angular_momentum(sim.state(), c, c);
    const double change = (a1.orbital + a1.spin) - (a0.orbital + a0.spin);
    // The run must exercise sticking and sliding contacts and exchange real angular momentum.
    EXPECT_GT(contact_steps, 2000u);
    EXPECT_GT(sliding_steps, 100u);
    EXPECT_LT(sliding_steps, contact_steps);
    EXPECT_GT(exchanged, 1e-2 * a0.scale);
    // Balance to round-off: positions ~30 carry absolute rounding ~4e-15 per drift, and 2.5e4
    // steps of it accumulate in m x × v (measured: 3e-12 of the scale Σ m|x||v| + Σ J|ω|).
    // 2e-11 of the scale is still ~1e-8 of the torque-arm defect, so any error in the torque
    // formula (an arm off by δ, a lost reaction torque, a wrong sign) is caught.
    EXPECT_NEAR(change, budget, 2e-11 * a0.scale)
        << "dL = " << change << ", torque-arm defect = " << budget;
    // The defect itself is of relative order δ/r, small against what orbit and spins exchange.
    EXPECT_LT(std::abs(budget), 0.05 * exchanged);
    test::report("dL", change);
    test::report("defect", budget);
    test::report("balance_error_over_scale", (change - budget) / a0.scale);
    test::report("exchanged_over_scale", exchanged / a0.scale);
    test::report("contact_steps", static_cast<double>(contact_steps));
    test::report("sliding_steps", static_cast<double>(sliding_steps));
}

}  // namespace
}  // namespace grainfork
