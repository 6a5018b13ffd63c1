// The grains' rotation angle θ (Particles::theta, docs/micro.md): θ ← θ + Δt·ω at each drift,
// with the half-step spin; nothing depends on it; a state that does not track it (read from a
// schema-v1 snapshot) steps exactly as one that does, and keeps not tracking it.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "TestPackings.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {
namespace {

/// A frictional dense packing under simple shear with random spins: contacts, torques and
/// sliding all change the spins along the run.
State sheared_spinning_packing() {
    test::PackingSpec spec;
    spec.n = 64;
    spec.seed = 3;
    State s = test::dense_packing(spec);
    test::set_law(s, test::paper_params());
    s.dynamics.dt = 1.4e-3;
    s.dynamics.deformation.xy = AxisDrive::with_rate(1e-2);
    const Philox rng(9, 0x7468u);
    for (std::size_t k = 0; k < s.particles.size(); ++k)
        s.particles.omega[k] = test::uniform(rng, s.particles.id[k], 0, -0.05, 0.05);
    s.forces_valid = false;
    return s;
}

TEST(RotationAngle, AFreeGrainTurnsByItsSpinTimesTheTime) {
    State s;
    s.box = Box{40.0, 40.0, 0.0};
    s.particles.add(1, 0.5, 10.0, 10.0);
    s.particles.add(2, 0.7, 30.0, 30.0);
    ASSERT_TRUE(s.particles.tracks_theta());
    s.particles.omega = {0.3, -0.7};
    s.dynamics.dt = 1e-3;
    Simulation sim(std::move(s));
    ASSERT_TRUE(sim.run(4000));
    const Particles& p = sim.particles();
    // no torque: ω stays, θ = ω t to the round-off of 4000 additions
    EXPECT_EQ(p.omega[0], 0.3);
    EXPECT_NEAR(p.theta[0], 0.3 * 4.0, 4000 * 1e-16 * 1.2);
    EXPECT_NEAR(p.theta[1], -0.7 * 4.0, 4000 * 1e-16 * 2.8);
}

// Brute-force oracle: the half kick of ω from the stored torque, then θ += Δt·ω, per grain by
// id, in the engine's own arithmetic — equal bit for bit over a run with contacts, sliding and
// neighbor-list rebuilds (storage reordering).
TEST(RotationAngle, EachStepAddsTheHalfStepSpinTimesDt) {
    Simulation sim(sheared_spinning_packing());
    std::map<std::uint64_t, double> theta;
    const double dt = sim.state().dynamics.dt;
    for (std::size_t k = 0; k < sim.particles().size(); ++k)
        theta[sim.particles().id[k]] = sim.particles().theta[k];
    double turned = 0.0;
    for (int n = 0; n < 1500; ++n) {
        const Particles& before = sim.particles();
        for (std::size_t k = 0; k < before.size(); ++k) {
            const double w = before.omega[k] + (0.5 * dt / before.inertia[k]) * before.torque[k];
            theta[before.id[k]] += dt * w;
        }
        ASSERT_TRUE(sim.step());
        const Particles& after = sim.particles();
        for (std::size_t k = 0; k < after.size(); ++k)
            ASSERT_EQ(after.theta[k], theta[after.id[k]])
                << "grain " << after.id[k] << " step " << n;
    }
    for (const auto& [id, t] : theta) turned = std::max(turned, std::abs(t));
    EXPECT_GT(turned, 1e-3);  // the grains did turn
}

TEST(RotationAngle, NothingDependsOnItAndAnUntrackedStateStaysUntracked) {
    const State start = sheared_spinning_packing();
    State untracked = start;
    untracked.particles.theta.clear();
    State shifted = start;  // another starting angle: the same motion
    for (double& t : shifted.particles.theta) t += 2.5;
    Simulation a(start), b(untracked), c(shifted);
    for (Simulation* sim : {&a, &b, &c}) ASSERT_TRUE(sim->run(2000));
    State sa = a.state(), sb = b.state(), sc = c.state();
    EXPECT_TRUE(sb.particles.theta.empty());
    for (State* st : {&sa, &sc}) {
        ASSERT_EQ(st->particles.theta.size(), st->particles.size());
        st->particles.theta.clear();
    }
    EXPECT_TRUE(sa == sb);
    EXPECT_TRUE(sa == sc);
    // and a state whose angle array does not match its grains is refused
    State bad = start;
    bad.particles.theta.pop_back();
    EXPECT_THROW(Simulation{bad}, Error);
}

}  // namespace
}  // namespace grainfork
