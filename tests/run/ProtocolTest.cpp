// The preparation and shear protocol (MODEL.md §7.1–7.5) and its events, on small systems.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "engine/Packing.hpp"
#include "io/Sha256.hpp"
#include "io/ThermoCsv.hpp"
#include "run/RunConfig.hpp"

using namespace grainfork;

namespace {

/// A quickstart-like configuration, scaled down so the whole test takes seconds.
std::string small_config(int n, int seed) {
    return "[system]\nn = " + std::to_string(n) + "\nseed = " + std::to_string(seed) +
           "\n[preparation]\ncompaction_rate = 4e-3\nrelax_time = 100.0\ncheck_every = "
           "250\nke_per_grain = 1e-8\n"
           "[shear]\ndt = 5e-3\nrate = 2e-4\ngamma_max = 0.15\n"
           "[snapshots]\nstrains = [0.0, 1e-3, 0.01, 0.1, 0.15]\n";
}

State gas(const RunConfig& c) {
    State s = random_gas(c.system.n, c.preparation.phi_initial, c.system.seed,
                         Bidisperse{c.system.size_ratio});
    s.dynamics.law = c.preparation_law();
    s.dynamics.dt = c.preparation.dt;
    return s;
}

/// Records every event with the step and strain at which it fired, and the observables at
/// each Every event.
struct Recorder : Observer {
    std::uint64_t period = 0;
    std::uint64_t every() const override { return period; }
    struct Fired {
        Event e;
        std::uint64_t step;
        double strain;
    };
    std::vector<Fired> fired;
    std::vector<Observables> samples;
    std::string thermo;
    void on_event(const Event& e, Simulation& sim) override {
        fired.push_back({e, sim.step_count(), sim.strain()});
        if (e.kind == Event::Kind::Every) {
            samples.push_back(sim.observe());
            thermo += ThermoCsv::row(samples.back(), true, e.stage, 0.0);
        }
    }
};

}  // namespace

// One preparation, then a shear: both sets of checks share it (preparing is the slow part).
TEST(Protocol, PreparationReachesTargetsAndShearHoldsSigmaYY) {
    const RunConfig c = RunConfig::from_string(small_config(200, 3), "test.toml");
    Simulation sim(gas(c));
    Recorder prep;
    ASSERT_EQ(run_protocol(c.preparation_protocol(), sim, {&prep}).kind,
              RunOutcome::Kind::Finished);
    const Observables o = sim.observe();
    // The stage stops only when |P − P_t| <= tolerance·P_t (1%); 2% is the bound.
    EXPECT_NEAR(o.pressure, c.preparation.pressure, 0.02 * c.preparation.pressure);
    // Frictionless jammed bidisperse disks: φ_J ≈ 0.84, isostatic Z = 4 (rattlers lower Z).
    EXPECT_GE(o.phi, 0.80);
    EXPECT_LE(o.phi, 0.87);
    EXPECT_GE(o.z, 3.5);
    EXPECT_LE(o.z, 4.3);
    EXPECT_LT(o.ke / static_cast<double>(sim.size()), c.preparation.ke_per_grain);
    // stages in order, each started and finished once
    std::vector<std::string> order;
    for (const auto& f : prep.fired)
        if (f.e.kind == Event::Kind::StageFinished) order.push_back(f.e.stage);
    EXPECT_EQ(order, (std::vector<std::string>{"compaction", "relaxation", "pressure"}));

    sim.protocol() = ProtocolState{};  // a new protocol starts at its first stage
    const double lx0 = sim.box().lx;
    const std::uint64_t step0 = sim.step_count();
    Recorder shear;
    shear.period = 50;
    ASSERT_EQ(run_protocol(c.shear_protocol(), sim, {&shear}).kind, RunOutcome::Kind::Finished);
    EXPECT_EQ(sim.box().lx, lx0);  // L_x is not driven: bitwise constant
    // the strain rate is the configured one: γ = n γ̇ Δt up to rounding of the sum
    const double n_steps = static_cast<double>(sim.step_count() - step0);
    EXPECT_NEAR(sim.strain(), n_steps * c.shear.rate * c.shear.dt, 1e-9);
    EXPECT_GE(sim.strain(), c.shear.gamma_max);
    EXPECT_LT(sim.strain() - c.shear.rate * c.shear.dt, c.shear.gamma_max);
    // σ_yy held: the mean over the run within 2% of the target (first-order feedback with
    // t_p = 6 τ tracks it closely; fluctuations of a 256-grain system average out over the run)
    double syy = 0.0;
    for (const auto& s : shear.samples) syy += s.syy;
    syy /= static_cast<double>(shear.samples.size());
    EXPECT_NEAR(syy, c.shear.sigma_yy, 0.02 * c.shear.sigma_yy);
    // μ = τ/σ_yy rises to a peak, then softens: the peak of the early curve (γ < 0.05, binned
    // to damp fluctuations) exceeds the late plateau (γ in [0.1, 0.15]) by a clear margin.
    auto mean_mu = [&](double g0, double g1) {
        double s = 0.0;
        int k = 0;
        for (const auto& o2 : shear.samples)
            if (o2.strain >= g0 && o2.strain < g1) {
                s += o2.tau / o2.syy;
                ++k;
            }
        return k ? s / k : NAN;
    };
    double peak = 0.0;
    for (double g = 0.0; g < 0.05; g += 0.005) peak = std::max(peak, mean_mu(g, g + 0.005));
    const double late = mean_mu(0.1, 0.15);
    EXPECT_GT(mean_mu(0.0, 0.0005), -0.05);  // starts near zero (isotropic packing)
    EXPECT_GT(peak, 0.2);
    EXPECT_GT(peak, late * 1.1) << "peak " << peak << " late " << late;
    EXPECT_GT(late, 0.1);
}

namespace {
/// A stage that only tilts the box, in large strain steps, for event bookkeeping.
struct TiltStage final : Stage {
    double per_step = 5e-6;
    double end = 2e-5;
    std::vector<double> targets{0.0, 1e-6, 2e-6, 3e-6, 1.05e-5, 1.75e-5};
    std::string name() const override { return "tilt"; }
    void begin(Simulation& sim) const override {
        Dynamics d = sim.dynamics();
        d.dt = 1e-3;
        d.deformation = Deformation{};
        d.deformation.xy = AxisDrive::with_rate(per_step / d.dt);
        sim.set_dynamics(d);
    }
    bool done(Simulation& sim) const override { return sim.strain() >= end; }
    const std::vector<double>& strain_targets() const override { return targets; }
};
}  // namespace

TEST(Protocol, StrainEventsFireOnceInOrderAtTheFirstStepPastTheTarget) {
    Protocol p;
    p.push_back(std::make_unique<TiltStage>());
    const auto& targets = static_cast<const TiltStage&>(*p[0]).targets;
    Simulation sim(random_gas(40, 0.3, 5));
    Recorder rec;
    rec.period = 1;
    ASSERT_EQ(run_protocol(p, sim, {&rec}).kind, RunOutcome::Kind::Finished);
    std::vector<std::size_t> seen;
    double prev_strain = 0.0, cur_strain = 0.0;  // strain after the previous / current step
    for (const auto& f : rec.fired) {
        if (f.e.kind == Event::Kind::Every) {  // fired after every step, before its strain events
            prev_strain = cur_strain;
            cur_strain = f.strain;
        }
        if (f.e.kind != Event::Kind::StrainReached) continue;
        seen.push_back(f.e.index);
        EXPECT_EQ(f.e.target_strain, targets[f.e.index]);
        EXPECT_GE(f.strain, targets[f.e.index]);
        if (f.step > 0) {
            EXPECT_LT(prev_strain, targets[f.e.index]) << "fired late: " << f.e.index;
        }
    }
    EXPECT_EQ(seen, (std::vector<std::size_t>{0, 1, 2, 3, 4, 5}));
    // 1e-6, 2e-6 and 3e-6 are crossed by the same (first) step
    EXPECT_EQ(rec.fired[0].e.kind, Event::Kind::StageStarted);
    int at_step1 = 0;
    for (const auto& f : rec.fired)
        if (f.e.kind == Event::Kind::StrainReached && f.step == 1) ++at_step1;
    EXPECT_EQ(at_step1, 3);
}

TEST(Protocol, ResumedRunFiresOnlyWhatRemains) {
    auto make = [] {
        Protocol p;
        p.push_back(std::make_unique<TiltStage>());
        return p;
    };
    const Protocol p = make();
    Simulation whole(random_gas(40, 0.3, 5));
    Recorder all;
    run_protocol(p, whole, {&all});

    Simulation first(random_gas(40, 0.3, 5));
    // stop after the event at 1.05e-5 (step 3) by interrupting from an observer
    std::atomic<bool> stop{false};
    struct Stopper : Observer {
        std::atomic<bool>* flag;
        void on_event(const Event& e, Simulation&) override {
            if (e.kind == Event::Kind::StrainReached && e.index == 4) flag->store(true);
        }
    } stopper;
    stopper.flag = &stop;
    Recorder part1;
    EXPECT_EQ(run_protocol(p, first, {&part1, &stopper}, &stop).kind,
              RunOutcome::Kind::Interrupted);
    Simulation second(first.state());  // as if loaded from a snapshot
    Recorder part2;
    EXPECT_EQ(run_protocol(p, second, {&part2}).kind, RunOutcome::Kind::Finished);
    std::vector<std::size_t> a, b;
    for (const auto& f : all.fired)
        if (f.e.kind == Event::Kind::StrainReached) a.push_back(f.e.index);
    for (const auto* r : {&part1, &part2})
        for (const auto& f : r->fired)
            if (f.e.kind == Event::Kind::StrainReached) b.push_back(f.e.index);
    EXPECT_EQ(a, b);
    EXPECT_TRUE(whole.state() == second.state());
}

// The run loop hands the engine runs of steps (Stage::quiet_steps, Observer::steps_to_next):
// every event, every sampled state and the end are those of one step at a time, bit for bit.
// Fails if a stage's bound runs past a strain target, a pressure check or the stage's end, or
// if an observer misses a step it asked for.
TEST(Protocol, RunsOfStepsGiveTheEventsAndStatesOfOneStepAtATime) {
    RunConfig c = RunConfig::from_string(small_config(64, 7), "runs.toml");
    c.shear.gamma_max = 0.02;
    // targets close together and one a step apart from the next (γ̇ Δt = 1e-6)
    c.snapshot_strains = {0.0, 2e-6, 3e-6, 1e-3, 1.0005e-3, 0.0101, 0.02};
    struct Outcome {
        std::vector<Recorder::Fired> fired;
        std::string thermo;
        State end;
        std::uint64_t steps = 0, runs = 0;
    };
    auto run = [&](std::uint64_t max_run) {
        Simulation sim(gas(c));
        Recorder rec;
        rec.period = 37;  // not a divisor of the stages' lengths or checks
        Outcome out;
        const RunOutcome a = run_protocol(c.preparation_protocol(), sim, {&rec}, nullptr, max_run);
        EXPECT_EQ(a.kind, RunOutcome::Kind::Finished);
        sim.protocol() = ProtocolState{};
        const RunOutcome b = run_protocol(c.shear_protocol(), sim, {&rec}, nullptr, max_run);
        EXPECT_EQ(b.kind, RunOutcome::Kind::Finished);
        out.fired = rec.fired;
        out.thermo = rec.thermo;
        out.end = sim.state();
        out.steps = sim.step_count();
        out.runs = a.runs + b.runs;
        return out;
    };
    const Outcome single = run(1), runs = run(0);
    EXPECT_EQ(single.runs, single.steps);
    EXPECT_LT(runs.runs * 10, runs.steps) << "the steps were not handed over in runs";
    ASSERT_EQ(runs.fired.size(), single.fired.size());
    for (std::size_t k = 0; k < runs.fired.size(); ++k) {
        const Recorder::Fired &a = runs.fired[k], &b = single.fired[k];
        SCOPED_TRACE(k);
        EXPECT_EQ(a.e.kind, b.e.kind);
        EXPECT_EQ(a.e.stage, b.e.stage);
        EXPECT_EQ(a.e.index, b.e.index);
        EXPECT_EQ(a.step, b.step);
        EXPECT_EQ(a.strain, b.strain);
    }
    EXPECT_EQ(runs.thermo, single.thermo);
    EXPECT_TRUE(runs.end == single.end);
    int reached = 0;
    for (const auto& f : runs.fired) reached += f.e.kind == Event::Kind::StrainReached;
    EXPECT_EQ(reached, 7);
}

TEST(Protocol, SameSeedIsBitwiseIdenticalAndAnotherSeedDiffers) {
    auto run = [](int seed) {
        RunConfig c = RunConfig::from_string(small_config(64, seed), "det.toml");
        c.shear.gamma_max = 0.01;
        c.snapshot_strains = {0.0, 0.005, 0.01};
        Simulation sim(gas(c));
        Recorder rec;
        rec.period = 100;
        run_protocol(c.preparation_protocol(), sim, {&rec});
        sim.protocol() = ProtocolState{};
        run_protocol(c.shear_protocol(), sim, {&rec});
        return std::make_pair(sha256_hex(rec.thermo), sim.state());
    };
    const auto a = run(11), b = run(11), c = run(12);
    EXPECT_EQ(a.first, b.first);
    EXPECT_TRUE(a.second == b.second);
    EXPECT_NE(a.first, c.first);
    EXPECT_NE(random_gas(64, 0.23, 11).particles.x, random_gas(64, 0.23, 12).particles.x);
}
