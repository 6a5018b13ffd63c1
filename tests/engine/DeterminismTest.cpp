// Determinism as a design property (STYLE.md): results are bitwise independent of storage
// order, thread count, neighbor-list rebuild schedule and skin.
#include <gtest/gtest.h>
#include <omp.h>

#include "TestPackings.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {
namespace {

/// A dense frictional packing set up for simple shear with σ_yy stress control, starting at
/// strain 0.35 so that a 1e4-step run at γ̇ = 2e-2, Δt = 1.4e-3 (strain +0.28) crosses the cell
/// flip at 0.5 and rebuilds the neighbor list several times.
State sheared_frictional(std::uint64_t seed, std::size_t n = 256) {
    test::PackingSpec spec;
    spec.n = n;
    spec.seed = seed;
    State s = test::shear_to(test::dense_packing(spec), 0.35);
    test::set_law(s, test::paper_params());
    s.dynamics.dt = 1.4e-3;
    s.dynamics.deformation.xy = AxisDrive::with_rate(2e-2);
    Simulation probe(s);
    s.dynamics.deformation.y =
        AxisDrive::stress(probe.stress_sample().yy, StressComponent::YY, 2.0, 1e-2);
    return s;
}

struct RunResult {
    State state;
    std::uint64_t builds;
    std::uint64_t sliding;
};

RunResult run(const State& s, std::uint64_t steps, SimulationOptions opt = {}) {
    Simulation sim(s, opt);
    const StepStatus st = sim.run(steps);
    EXPECT_TRUE(st) << st.message;
    return {sim.state(), sim.neighbor_builds(), sim.observe().sliding};
}

class ThreadCount {
  public:
    explicit ThreadCount(int n) : saved_(omp_get_max_threads()) { omp_set_num_threads(n); }
    ~ThreadCount() { omp_set_num_threads(saved_); }

  private:
    int saved_;
};

TEST(Determinism, StorageOrderDoesNotChangeForces) {
    test::PackingSpec spec;
    spec.n = 200;
    spec.seed = 51;
    State s = test::shear_to(test::dense_packing(spec), 0.2);
    test::set_law(s, test::paper_params());
    State shuffled = s;
    shuffled.particles.permute(test::random_permutation(s.particles.size(), 8));
    ASSERT_NE(shuffled.particles.id, s.particles.id);
    Simulation a(s), b(shuffled);
    EXPECT_TRUE(test::particles_bitwise_equal(a.state().particles, b.state().particles, true));
    EXPECT_TRUE(test::contacts_bitwise_equal(a.state().contacts, b.state().contacts));
    // and the trajectories stay identical under frictional shear
    for (State* st : {&s, &shuffled}) {
        st->dynamics.deformation.xy = AxisDrive::with_rate(0.02);
        st->dynamics.dt = 5e-3;
    }
    const RunResult ra = run(s, 1000), rb = run(shuffled, 1000);
    EXPECT_TRUE(test::states_bitwise_equal(ra.state, rb.state));
    EXPECT_GT(ra.sliding, 0u);
}

TEST(Determinism, OneAndTwoThreadsBitwiseIdentical) {
    const State s = sheared_frictional(52);
    RunResult one, two;
    {
        ThreadCount t(1);
        one = run(s, 10000);
    }
    {
        ThreadCount t(2);
        ASSERT_EQ(omp_get_max_threads(), 2);
        two = run(s, 10000);
    }
    EXPECT_TRUE(test::states_bitwise_equal(one.state, two.state));
    EXPECT_EQ(one.builds, two.builds);
    // the run must have exercised what it claims to
    EXPECT_LT(one.state.box.xy, 0.0) << "no flip happened";
    EXPECT_GT(one.builds, 4u);  // construction + flip + at least 3 skin-triggered rebuilds
    test::report("neighbor_builds", static_cast<double>(one.builds));
    EXPECT_GT(one.sliding, 0u);
    EXPECT_NE(one.state.box.ly, s.box.ly) << "stress control inactive";
}

TEST(Determinism, RebuildEveryStepBitwiseIdentical) {
    const State s = sheared_frictional(53, 160);  // 7 cells across: the cell path is used
    SimulationOptions every;
    every.rebuild_every_step = true;
    const RunResult normal = run(s, 10000), always = run(s, 10000, every);
    EXPECT_TRUE(test::states_bitwise_equal(normal.state, always.state));
    EXPECT_GE(always.builds, 10001u);  // one at construction, one per step (+ flips)
    EXPECT_LT(normal.builds, 1000u);
}

TEST(Determinism, SkinDoesNotChangeResults) {
    const State s = sheared_frictional(54, 160);
    SimulationOptions thin, thick;
    thin.skin = 0.08;
    thick.skin = 0.6;
    const RunResult a = run(s, 10000, thin), b = run(s, 10000, thick);
    EXPECT_TRUE(test::states_bitwise_equal(a.state, b.state));
    EXPECT_GT(a.builds, 2 * b.builds) << "the skins should give different rebuild schedules";
}

// The export copy (state(), particles()) is made when asked and freed by the next run(): while
// a simulation runs it holds no second copy of the grains or the contacts, and what state()
// gives after any sequence of runs is the state a simulation run straight through reaches.
TEST(Determinism, TheExportCopyIsFreedByRunAndMadeAgainExactly) {
    const State s = sheared_frictional(55, 160);
    Simulation a(s), b(s);
    EXPECT_EQ(a.memory().state, 0u) << "construction keeps no export copy";
    const State first = a.state();
    EXPECT_TRUE(test::states_bitwise_equal(first, Simulation(s).state()));
    EXPECT_GT(a.memory().state, 0u);
    ASSERT_TRUE(a.run(300));
    EXPECT_EQ(a.memory().state, 0u) << "run() frees the export copy";
    EXPECT_EQ(a.particles().size(), s.particles.size());  // particles() alone: grains, no contacts
    ASSERT_TRUE(a.run(200));
    ASSERT_TRUE(a.run(1));
    ASSERT_TRUE(b.run(501));
    EXPECT_TRUE(test::states_bitwise_equal(a.state(), b.state()));
    EXPECT_FALSE(a.state().contacts.empty());
}

TEST(Determinism, LaneWidthsGiveTheSameBits) {
    // The contact law four pairs at a time (AVX2, where the CPU has it; again with the
    // AVX-512VL registers where it has those) and the drift four grains at a time, against two
    // pairs and one grain at a time (SSE2): a frictional shear with sliding contacts, rebuilds
    // and a cell flip, on 1 and on 2 threads (so the lanes meet different remainders of
    // touching pairs and grains per thread).
    if (!avx2_available()) GTEST_SKIP() << "no AVX2 on this CPU: only the SSE2 lanes run";
    const State s = sheared_frictional(55, 160);
    SimulationOptions sse2;
    sse2.lanes = LaneWidth::Sse2;
    EXPECT_FALSE(Simulation(s, sse2).wide_lanes());
    std::vector<LaneWidth> wide = {LaneWidth::Avx2};
    if (avx512vl_available()) wide.push_back(LaneWidth::Avx512vl);
    for (LaneWidth w : wide) {
        SimulationOptions o;
        o.lanes = w;
        EXPECT_TRUE(Simulation(s, o).wide_lanes());
        for (int threads : {1, 2}) {
            const ThreadCount tc(threads);
            const RunResult a = run(s, 10000, sse2), b = run(s, 10000, o);
            EXPECT_TRUE(test::states_bitwise_equal(a.state, b.state))
                << lanes_name(w) << ", " << threads << " threads";
            EXPECT_GT(a.sliding, 0u);
            EXPECT_GT(a.builds, 2u);
        }
    }
}

TEST(Lanes, NamesAndAvailability) {
    for (LaneWidth w : {LaneWidth::Auto, LaneWidth::Sse2, LaneWidth::Avx2, LaneWidth::Avx512vl})
        EXPECT_EQ(parse_lanes(lanes_name(w), "--lanes"), w);
    EXPECT_THROW(parse_lanes("avx512", "--lanes"), Error);
    EXPECT_EQ(resolve_lanes(LaneWidth::Sse2), LaneWidth::Sse2);
    EXPECT_NE(resolve_lanes(LaneWidth::Auto), LaneWidth::Auto);
    if (!avx512vl_available()) {
        EXPECT_THROW(resolve_lanes(LaneWidth::Avx512vl), Error);
    }
    if (!avx2_available()) {
        EXPECT_THROW(resolve_lanes(LaneWidth::Avx2), Error);
    }
}

/// A run's steps give the next step's first half kick in their gather when the next step is
/// sure to follow (engine/Simulation.hpp, Kick): one run of n steps, n runs of one step (each the
/// last of its run, so none gives it ahead) and runs of uneven lengths end in the same state, on
/// one and two threads, θ tracked, through the flip and rebuilds.
void expect_runs_of_any_length_agree(const State& s, std::uint64_t steps, bool flips) {
    ASSERT_TRUE(s.particles.tracks_theta());
    const std::uint64_t lengths[] = {1, 7, 2, 31, 1, 64, 5};
    for (int threads : {1, 2}) {
        ThreadCount tc(threads);
        Simulation whole(s), single(s), uneven(s);
        ASSERT_TRUE(whole.run(steps));
        for (std::uint64_t k = 0; k < steps; ++k) ASSERT_TRUE(single.run(1));
        for (std::uint64_t done = 0, k = 0; done < steps; ++k) {
            const std::uint64_t len = std::min(lengths[k % std::size(lengths)], steps - done);
            ASSERT_TRUE(uneven.run(len));
            done += len;
        }
        EXPECT_TRUE(test::states_bitwise_equal(whole.state(), single.state()))
            << threads << " threads: one run against single steps";
        EXPECT_TRUE(test::states_bitwise_equal(whole.state(), uneven.state()))
            << threads << " threads: one run against uneven runs";
        EXPECT_EQ(whole.observe().pressure, single.observe().pressure);
        if (flips) {
            EXPECT_LT(whole.state().box.xy, 0.0) << "no flip happened";
            EXPECT_GT(whole.neighbor_builds(), 2u);
        }
    }
}

TEST(Determinism, RunsOfAnyLengthGiveTheSameBits) {
    State s = sheared_frictional(57, 128);
    expect_runs_of_any_length_agree(s, 6000, true);
    // a stress-controlled tilt reads the velocities of every step's end (its σ_xy): no kick
    // ahead there
    s.dynamics.deformation.xy = AxisDrive::stress(Simulation(s).stress_sample().xy * -1.0,
                                                  StressComponent::Shear, 2.0, 1e-2);
    expect_runs_of_any_length_agree(s, 1500, false);
}

/// A run stopped by a blow-up: the step that blew up gives no kick ahead (the run ends there),
/// so the state it stops in is the one single steps stop in. One grain thrown at its
/// neighbours makes an overlap beyond the allowed fraction some steps in.
TEST(Determinism, ARunStoppedByABlowUpStopsInTheStateOfSingleSteps) {
    State s = sheared_frictional(55, 128);
    s.dynamics.max_overlap_fraction = 0.05;
    s.particles.vx[17] = 6.0;
    s.particles.vy[17] = -4.0;
    Simulation whole(s), single(s);
    const StepStatus a = whole.run(1000);
    ASSERT_FALSE(a);
    StepStatus b;
    while ((b = single.run(1))) ASSERT_LT(single.step_count(), 1000u);
    EXPECT_EQ(a.message, b.message);
    EXPECT_GT(whole.step_count(), 2u) << "the blow-up should come some steps into the run";
    EXPECT_TRUE(test::states_bitwise_equal(whole.state(), single.state()));
}

/// A run stopped by a box error (the controller took the cell out of its valid range) after
/// steps whose gather kicked ahead and so stored no forces (Simulation.hpp, Kick): the grains'
/// forces are those of the last evaluation, as after single steps. (Its velocities may have the
/// next step's half kick: Simulation::run.) Four grains in a row, pressed together, at one
/// height in a cell whose height shrinks until it is less than two contact diameters.
TEST(Determinism, ARunStoppedByABoxErrorHasTheForcesOfItsLastEvaluation) {
    State s;
    s.box = Box{20.0, 20.0, 0.0};
    for (std::uint64_t k = 0; k < 4; ++k)
        s.particles.add(k + 1, 0.5, 5.0 + 0.98 * static_cast<double>(k), 10.0);
    test::set_law(s, test::paper_params());
    s.dynamics.dt = 1.4e-3;
    s.dynamics.deformation.y = AxisDrive::with_rate(-80.0);  // L_y x 0.888 per step
    for (int threads : {1, 2}) {
        ThreadCount tc(threads);
        Simulation whole(s), single(s);
        const Particles start = whole.particles();
        EXPECT_THROW(whole.run(1000), Error);
        bool threw = false;
        while (!threw && single.step_count() < 1000) {
            try {
                ASSERT_TRUE(single.run(1));
            } catch (const Error&) {
                threw = true;
            }
        }
        ASSERT_TRUE(threw);
        EXPECT_GT(whole.step_count(), 10u) << "the box error should come some steps in";
        EXPECT_EQ(whole.step_count(), single.step_count());
        EXPECT_TRUE(test::particles_bitwise_equal(whole.particles(), single.particles(), true))
            << threads << " threads";
        EXPECT_FALSE(test::particles_bitwise_equal(whole.particles(), start, true))
            << "the forces should have changed since the start";
    }
}

/// The central promise of snapshots: a Simulation built from the state of a running one at any
/// step continues exactly like it, although the saved positions are those after the step's
/// affine remap and the contacts were decided before it. Checked one step after a restart at
/// every step of a stress-controlled frictional shear that crosses the cell flip and rebuilds
/// its list (contacts open and close somewhere at almost every step), in both kinematics.
void expect_restart_at_every_step(State s, std::uint64_t steps) {
    Simulation running(std::move(s));
    for (std::uint64_t k = 0; k < steps; ++k) {
        Simulation restarted(running.state());
        ASSERT_TRUE(test::states_bitwise_equal(running.state(), restarted.state()))
            << "the state changed at load, step " << running.state().step;
        ASSERT_TRUE(running.run(1));
        ASSERT_TRUE(restarted.run(1));
        ASSERT_TRUE(test::states_bitwise_equal(running.state(), restarted.state()))
            << "the restart at step " << running.state().step - 1 << " diverged";
    }
    EXPECT_LT(running.state().box.xy, 0.0) << "no flip happened";
    EXPECT_GT(running.neighbor_builds(), 2u);
    EXPECT_GT(running.observe().sliding, 0u);
}

TEST(Determinism, RestartAtEveryStepContinuesBitwise) {
    expect_restart_at_every_step(sheared_frictional(55, 128), 6000);
}

// at constant volume: the stress-controlled height would feed its own rate back through the
// affine damping here (a loop this controller gain does not keep stable)
TEST(Determinism, RestartAtEveryStepContinuesBitwiseConsistentKinematics) {
    State s = sheared_frictional(56, 128);
    s.dynamics.kinematics = Kinematics::Consistent;
    s.dynamics.deformation.y = AxisDrive{};
    expect_restart_at_every_step(std::move(s), 6000);
}

}  // namespace
}  // namespace grainfork
