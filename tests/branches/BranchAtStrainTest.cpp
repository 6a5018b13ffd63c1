// --at-strain: the state at the first shear step with γ >= G, replayed from the nearest earlier
// snapshot, is bitwise the state an uninterrupted run had at that step.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "BranchTestUtil.hpp"
#include "branches/AtStrain.hpp"
#include "branches/BranchRunner.hpp"
#include "snapshot/Snapshot.hpp"

using namespace grainfork;
using namespace grainfork::test;

namespace {

/// The shear of `run` from prepared.gfsnap without interruption, noting the state hash (and
/// step) at the first step whose strain is >= each target.
struct FirstCrossing final : Observer {
    std::vector<double> targets;
    std::vector<std::string> hashes;
    std::vector<std::uint64_t> steps;
    std::uint64_t every() const override { return 1; }
    void on_event(const Event& e, Simulation& sim) override {
        if (e.kind != Event::Kind::Every && e.kind != Event::Kind::StageStarted) return;
        while (hashes.size() < targets.size() && sim.strain() >= targets[hashes.size()]) {
            hashes.push_back(state_hash(sim.state()));
            steps.push_back(sim.step_count());
        }
    }
};

}  // namespace

TEST(BranchAtStrain, ReplayedStateHasTheHashOfTheUninterruptedRun) {
    TempDir dir("at-strain");
    const fs::path run = dir / "run";
    make_tiny_run(run);
    // Targets between the snapshots (0, 1e-3, 3e-3): at those steps no snapshot event fires,
    // so the observer sees the state exactly as the run loop leaves it after the step.
    const std::vector<double> targets{5e-4, 1.7e-3, 3.6e-3};
    FirstCrossing obs;
    obs.targets = targets;
    {
        const RunConfig c = RunConfig::from_file(run / "config.toml");
        State s = load_snapshot(run / "prepared.gfsnap").state;
        s.protocol = ProtocolState{};
        Simulation sim(std::move(s));
        ASSERT_EQ(run_protocol(c.shear_protocol(), sim, {&obs}).kind, RunOutcome::Kind::Finished);
    }
    ASSERT_EQ(obs.hashes.size(), targets.size());
    for (std::size_t k = 0; k < targets.size(); ++k) {
        SCOPED_TRACE(targets[k]);
        const AtStrainState a = state_at_strain(run, targets[k]);
        EXPECT_EQ(a.state_hash, obs.hashes[k]);
        EXPECT_EQ(a.step, obs.steps[k]);
        EXPECT_GE(a.strain, targets[k]);
        EXPECT_FALSE(a.reused);
        EXPECT_TRUE(fs::exists(run / a.file));
        EXPECT_EQ(state_hash(load_snapshot(run / a.file).state), obs.hashes[k]);
        // asked again: the saved state is reused
        EXPECT_TRUE(state_at_strain(run, targets[k]).reused);
    }
    // G = 0 is the first shear state, snapshot 00
    const Manifest m = Manifest::read(run);
    EXPECT_EQ(state_at_strain(run, 0.0).state_hash, m.snapshots.at(0).state_hash);
    // beyond the end of the shear: an error naming it
    EXPECT_THROW(state_at_strain(run, 0.5), Error);
}

TEST(BranchAtStrain, CommandLineBranchesFromTheReplayedState) {
    GRAINFORK_REQUIRE_BINARY();
    TempDir dir("at-strain-cli");
    const fs::path run = dir / "run";
    make_tiny_run(run);
    ASSERT_EQ(run_grainfork("branch '" + run.string() +
                                "' --at-strain 1.7e-3 --kinds relaxation,oscillatory-shear",
                            "", dir / "log"),
              0)
        << slurp(dir / "log");
    const fs::path at = run / "branches/at_gamma_1.7e-03";
    const std::string hash = state_hash(load_snapshot(at / "state.gfsnap").state);
    for (const char* k : {"relaxation", "oscillatory-shear"}) {
        const auto spec = nlohmann::json::parse(slurp(at / k / "spec.json"));
        EXPECT_EQ(spec["parent_snapshot"], "branches/at_gamma_1.7e-03/state.gfsnap");
        EXPECT_EQ(spec["parent_hash"], hash);
        EXPECT_EQ(nlohmann::json::parse(slurp(at / k / "result.json"))["status"], "ok");
    }
    // listed by --status with the run's own jobs (which were not run: missing)
    EXPECT_EQ(run_grainfork("branch '" + run.string() + "' --status", "", dir / "status"), 1);
    const std::string status = slurp(dir / "status");
    EXPECT_NE(status.find("at_gamma_1.7e-03/relaxation"), std::string::npos) << status;
    EXPECT_NE(status.find("14 jobs: 2 done, 0 running, 0 failed, 12 missing"), std::string::npos)
        << status;
}

// A run that must not be written to (a colleague's unpacked archive): with --out the replayed
// state and the jobs go to OUTDIR and the run directory is left exactly as it was; the results
// are those of the same test inside the run.
TEST(BranchAtStrain, OutDirectoryLeavesTheRunUntouched) {
    GRAINFORK_REQUIRE_BINARY();
    TempDir dir("at-strain-out");
    const fs::path run = dir / "run";
    make_tiny_run(run);
    auto listing = [&] {
        std::vector<std::string> files;
        for (const auto& e : fs::recursive_directory_iterator(run))
            files.push_back(e.path().string() + " " +
                            (e.is_regular_file() ? std::to_string(fs::file_size(e.path())) : "/"));
        std::sort(files.begin(), files.end());
        return files;
    };
    const auto before = listing();
    const fs::path out = dir / "out";
    ASSERT_EQ(
        run_grainfork("branch '" + run.string() + "' --at-strain 1.7e-3 --kind relaxation --out '" +
                          out.string() + "' --set branches.relaxation_samples=10",
                      "", dir / "log"),
        0)
        << slurp(dir / "log");
    EXPECT_EQ(listing(), before);
    const std::string state = (out / "at_gamma_1.7e-03.gfsnap").string();
    ASSERT_TRUE(fs::exists(state));
    const auto spec = nlohmann::json::parse(slurp(out / "relaxation/spec.json"));
    EXPECT_EQ(spec["parent_snapshot"], state);
    EXPECT_EQ(spec["params"]["samples"], 10);
    EXPECT_EQ(nlohmann::json::parse(slurp(out / "relaxation/result.json"))["status"], "ok");
    // the same state, and with the run's own parameters the same result, as inside the run
    ASSERT_EQ(run_grainfork("branch '" + run.string() + "' --at-strain 1.7e-3 --kind relaxation",
                            "", dir / "log2"),
              0)
        << slurp(dir / "log2");
    const fs::path in_run = run / "branches/at_gamma_1.7e-03";
    EXPECT_EQ(state_hash(load_snapshot(state).state),
              state_hash(load_snapshot(in_run / "state.gfsnap").state));
    ASSERT_EQ(
        run_grainfork("branch '" + run.string() + "' --at-strain 1.7e-3 --kind relaxation --out '" +
                          (dir / "out2").string() + "'",
                      "", dir / "log3"),
        0)
        << slurp(dir / "log3");
    EXPECT_EQ(slurp(dir / "out2/relaxation/timeseries.csv"),
              slurp(in_run / "relaxation/timeseries.csv"));
    EXPECT_EQ(slurp(dir / "out2/relaxation/result.json"),
              slurp(in_run / "relaxation/result.json"));  // no paths in it
    // --out without --at-strain is still refused for a run directory (its branches go there)
    EXPECT_EQ(run_grainfork("branch '" + run.string() + "' --out '" + out.string() + "'"), 2);
}
