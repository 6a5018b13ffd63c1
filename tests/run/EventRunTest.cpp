// Events end to end on a small run (run/Pipeline + run/EventRewind): the detectors only
// observe (the shear's bits are those of a run without them); each rewound state is the state a
// fresh replay from the prepared state reaches at its step; τ at the onset minus τ at the end,
// both replayed, is the catalogued size; an interrupted and resumed run writes the same catalog
// and the same rewound states; replay --verify covers keyframes and rewound states.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <map>

#include "io/TextFile.hpp"
#include "run/EventRewind.hpp"
#include "run/Pipeline.hpp"
#include "run/Replay.hpp"
#include "snapshot/Snapshot.hpp"
#include "tests/run/RunTestSupport.hpp"

using namespace grainfork;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

/// N = 64, a short preparation and a shear to γ = 0.04 (16000 steps) with 4 snapshots: its
/// transient has a peak and several drops of more than 2%.
const std::string kBase =
    "[system]\nn = 64\nseed = 11\n"
    "[preparation]\ncompaction_rate = 4e-3\nrelax_time = 20.0\ncheck_every = 100\n"
    "ke_per_grain = 1e-8\ntolerance = 0.02\n"
    "[shear]\ndt = 5e-3\nrate = 5e-4\ngamma_max = 0.04\n"
    "[snapshots]\nstrains = [0.0, 0.01, 0.02, 0.04]\n"
    "[branches]\nkinds = []\n[output]\nthermo_every = 50\ncheckpoint_minutes = 0\n";
const std::string kEvents =
    "[events]\nevery = 10\ndrop_relative = 0.02\npeak_fraction = 0.05\nke_factor = 5\n"
    "ke_window = 21\nz_levels = [3.0]\nrewind_peak = true\nrewind_largest = 3\n"
    "rewind_before_steps = 120\nrewind_after = true\nrewind_after_steps = 30\n"
    "keyframe_every = 1500\n";

using test::quiet;
using test::scratch;

fs::path run(const std::string& name, const std::string& config, RunOptions o = quiet()) {
    const fs::path dir = scratch(name);
    const RunConfig c = RunConfig::from_string(config, name);
    EXPECT_EQ(prepare_run(c, dir, o), RunStatus::Ok);
    EXPECT_EQ(shear_run(dir, false, o), RunStatus::Ok);
    return dir;
}

State replay_to(const fs::path& dir, std::uint64_t step) {
    ReplayTarget t;
    t.step = step;
    return replay(load_snapshot(dir / layout::kPrepared).state, t, &dir);
}

/// The reference run with detectors, made once per test process; its directory is named after
/// the test, since ctest runs tests side by side.
const fs::path& reference() {
    static const fs::path dir = run(
        std::string("reference-") + ::testing::UnitTest::GetInstance()->current_test_info()->name(),
        kBase + kEvents);
    return dir;
}

}  // namespace

// One reference run for the checks below (each TEST is its own process under ctest).
TEST(EventRun, EndToEnd) {
    {
        SCOPED_TRACE("the detectors only observe the shear");
        const fs::path with = reference();
        const fs::path without = run("without", kBase);
        const Manifest a = Manifest::read(with), b = Manifest::read(without);
        EXPECT_EQ(a.final_hash, b.final_hash);
        ASSERT_EQ(a.snapshots.size(), b.snapshots.size());
        for (std::size_t k = 0; k < a.snapshots.size(); ++k)
            EXPECT_EQ(a.snapshots[k].state_hash, b.snapshots[k].state_hash) << k;
        EXPECT_EQ(read_text(with / layout::kThermo), read_text(without / layout::kThermo));
        EXPECT_FALSE(fs::exists(without / layout::kEventsCsv));
        EXPECT_TRUE(b.event_snapshots.empty());
    }
    {
        SCOPED_TRACE(
            "each rewound state is the one a fresh replay from the prepared state reaches");
        const fs::path dir = reference();
        const Manifest m = Manifest::read(dir);
        const auto catalog = read_catalog(dir);
        std::size_t drops = 0, peaks = 0;
        for (const auto& e : catalog) {
            drops += e.kind == "drop";
            peaks += e.kind == "peak";
        }
        ASSERT_GE(drops, 3u) << "the test run should catalogue several drops";
        ASSERT_EQ(peaks, 1u);
        EXPECT_FALSE(m.keyframes.empty());
        // the peak and the 3 largest drops (the peak can be one of them: at least 3 events),
        // each with a state before and after
        ASSERT_GE(m.event_snapshots.size(), 6u);
        for (const EventSnapshotEntry& e : m.event_snapshots) {
            const auto it = std::find_if(catalog.begin(), catalog.end(),
                                         [&](const CatalogEvent& c) { return c.id == e.event; });
            ASSERT_NE(it, catalog.end());
            if (e.when == "before")
                EXPECT_EQ(e.step, it->onset.step >= m.prepared_step + 120 ? it->onset.step - 120
                                                                          : m.prepared_step);
            else
                EXPECT_EQ(e.step, it->end.step + 30);
            EXPECT_EQ(state_hash(load_snapshot(dir / e.file).state), e.state_hash) << e.file;
            EXPECT_EQ(state_hash(replay_to(dir, e.step)), e.state_hash) << e.file;
        }
        EXPECT_TRUE(m.event_warnings.empty());
    }
    {
        SCOPED_TRACE("tau replayed at the onset minus tau at the end is the catalogued size");
        const fs::path dir = reference();
        // one replay from the prepared state, τ measured where the run's observers measured it
        std::map<std::uint64_t, double> tau;
        ReplayDriver driver(load_snapshot(dir / layout::kPrepared).state, &dir);
        ReplayTarget end;
        end.step = Manifest::read(dir).snapshots.back().step;
        driver.advance(end, 10,
                       [&](Simulation& sim) { tau[sim.step_count()] = sim.observe().tau; });
        std::size_t checked = 0;
        for (const CatalogEvent& e : read_catalog(dir)) {
            if (e.kind != "drop") continue;
            EXPECT_EQ(tau.at(e.onset.step), e.onset.tau);
            EXPECT_EQ(tau.at(e.end.step), e.end.tau);
            EXPECT_EQ(tau.at(e.onset.step) - tau.at(e.end.step), e.size);
            EXPECT_GT(e.size, 0.02 * e.onset.tau);
            ++checked;
        }
        EXPECT_GE(checked, 3u);
    }
    {
        SCOPED_TRACE("replay --verify covers keyframes and rewound states");
        const fs::path dir = reference();
        const Manifest m = Manifest::read(dir);
        const auto results = verify_run(dir);
        EXPECT_EQ(results.size(),
                  m.snapshots.size() + m.keyframes.size() + m.event_snapshots.size());
        for (const auto& r : results) EXPECT_TRUE(r.match()) << r.snapshot << ": " << r.actual;
    }
}

TEST(EventRun, AnInterruptedRunResumesToTheSameCatalogAndRewoundStates) {
    const fs::path ref = reference();
    // stopped at snapshot 1 and resumed from its checkpoint; stopped at snapshot 2 and resumed
    // from the snapshot itself (the checkpoint removed, as after a SIGKILL)
    for (const std::size_t at_snapshot : {1u, 2u}) {
        const fs::path dir = scratch("resumed" + std::to_string(at_snapshot));
        const RunConfig c = RunConfig::from_string(kBase + kEvents, "c");
        std::atomic<bool> stop{false};
        RunOptions o = quiet();
        o.stop = &stop;
        ASSERT_EQ(prepare_run(c, dir, o), RunStatus::Ok);
        o.on_snapshot = [&](const SnapshotEntry& e) {
            if (e.index == at_snapshot) stop = true;
        };
        ASSERT_EQ(shear_run(dir, false, o), RunStatus::Interrupted);
        if (at_snapshot == 2) fs::remove(dir / layout::kCheckpoint);
        const std::string partial = read_text(dir / layout::kEventsCsv);
        EXPECT_NE(partial, read_text(ref / layout::kEventsCsv));
        // a killed process may have appended events after its checkpoint: they go
        write_text_atomic(dir / layout::kEventsCsv,
                          partial + partial.substr(partial.find('\n') + 1));
        stop = false;
        o.on_snapshot = {};
        ASSERT_EQ(shear_run(dir, true, o), RunStatus::Ok);
        EXPECT_EQ(read_text(dir / layout::kEventsCsv), read_text(ref / layout::kEventsCsv));
        const Manifest a = Manifest::read(dir), b = Manifest::read(ref);
        EXPECT_EQ(a.final_hash, b.final_hash);
        ASSERT_EQ(a.event_snapshots.size(), b.event_snapshots.size());
        for (std::size_t k = 0; k < a.event_snapshots.size(); ++k) {
            EXPECT_EQ(a.event_snapshots[k].state_hash, b.event_snapshots[k].state_hash);
            EXPECT_EQ(a.event_snapshots[k].file, b.event_snapshots[k].file);
        }
        ASSERT_EQ(a.keyframes.size(), b.keyframes.size());
        for (std::size_t k = 0; k < a.keyframes.size(); ++k)
            EXPECT_EQ(a.keyframes[k].state_hash, b.keyframes[k].state_hash);
    }
}

// A rule that selects nothing is a warning in the manifest; --at-event makes what is missing.
TEST(EventRun, ANoEventRuleWarnsAndAtEventRewindsOnDemand) {
    const fs::path dir = run("at-event", kBase +
                                             "[events]\nevery = 10\ndrop_relative = 0.02\n"
                                             "rewind_above = 5\n");
    const Manifest m = Manifest::read(dir);
    EXPECT_EQ(m.shear_status, "complete");
    ASSERT_EQ(m.event_warnings.size(), 1u);
    EXPECT_THAT(m.event_warnings[0], HasSubstr("events.rewind_above = 5 selects no event"));
    EXPECT_TRUE(m.event_snapshots.empty());
    const RunConfig c = RunConfig::from_file(dir / layout::kConfig);
    const auto states = event_states(dir, c, "largest:2", 0.3, true);
    ASSERT_EQ(states.size(), 2u);
    for (const auto& s : states) {
        EXPECT_EQ(s.rule, "at-event");
        EXPECT_EQ(state_hash(replay_to(dir, s.step)), s.state_hash);
    }
    EXPECT_EQ(Manifest::read(dir).event_snapshots.size(), 2u);
    // asked again: found, not made again
    EXPECT_EQ(event_states(dir, c, "largest:2", 0.3, true).size(), 2u);
    EXPECT_THROW(event_states(dir, c, "peak2", 0.3, true), Error);
}

namespace {

/// A rewinder that logs what it is handed, among the shear's snapshots, and makes the rewinds
/// in this process when their results are asked for.
struct LoggingRewinder final : Rewinder {
    fs::path dir;
    std::vector<std::string> log;
    std::vector<std::string> queued;      // spec hash + base hash of each queue() call
    std::vector<RewindTask> final_tasks;  // what results() was asked for
    void queue(const RewindTask& t) override {
        log.push_back("queue " + std::to_string(t.event) + " " + t.rule);
        queued.push_back(t.spec_hash() + t.base_hash);
    }
    std::vector<RewindResult> results(const std::vector<RewindTask>& tasks) override {
        log.push_back("results");
        final_tasks = tasks;
        std::vector<RewindResult> out;
        for (const RewindTask& t : tasks) out.push_back(make_rewind(dir, t, 0.3, true));
        return out;
    }
};

}  // namespace

// With a rewinder (the branch pool of `grainfork run`), the peak and the drops above
// rewind_above are handed over as soon as they are confirmed, while the shear goes on, as the
// very tasks the final selection asks for (so the pool makes each once); the rest (the largest
// drops) once the shear is complete; the states are those of the in-process rewinds.
TEST(EventRun, ARewinderGetsThePeakAndTheDropsAboveWhileTheShearGoesOn) {
    const fs::path ref = reference();
    std::vector<double> sizes;
    for (const auto& e : read_catalog(ref))
        if (e.kind == "drop") sizes.push_back(e.size);
    ASSERT_GE(sizes.size(), 3u);
    std::sort(sizes.rbegin(), sizes.rend());
    ASSERT_GT(sizes[1], sizes[2]);
    char above[64];  // a threshold that exactly the two largest drops exceed
    std::snprintf(above, sizeof above, "rewind_above = %.17g\n", 0.5 * (sizes[1] + sizes[2]));

    const fs::path dir = scratch("rewinder");
    const RunConfig c = RunConfig::from_string(kBase + kEvents + above, "c");
    LoggingRewinder rewinder;
    rewinder.dir = dir;
    RunOptions o = quiet();
    o.rewinder = &rewinder;
    o.on_snapshot = [&](const SnapshotEntry& e) {
        rewinder.log.push_back("snapshot " + std::to_string(e.index));
    };
    ASSERT_EQ(prepare_run(c, dir, o), RunStatus::Ok);
    ASSERT_EQ(shear_run(dir, false, o), RunStatus::Ok);

    const auto& log = rewinder.log;
    SCOPED_TRACE(::testing::PrintToString(log));
    const auto last = std::find(log.begin(), log.end(), "snapshot 3");
    ASSERT_NE(last, log.end());
    EXPECT_EQ(std::count_if(log.begin(), last,
                            [](const std::string& l) { return l.rfind("queue ", 0) == 0; }),
              3);  // the peak and the two drops above, all before the end of the shear
    EXPECT_EQ(std::count_if(log.begin(), log.end(),
                            [](const std::string& l) { return l.rfind("queue ", 0) == 0; }),
              3);
    EXPECT_EQ(log.back(), "results");
    // every early task is one the final selection asks for again (same spec, same base)
    std::vector<std::string> final_keys;
    for (const RewindTask& t : rewinder.final_tasks)
        final_keys.push_back(t.spec_hash() + t.base_hash);
    EXPECT_GE(final_keys.size(), 4u);  // + the third largest drop
    for (const std::string& k : rewinder.queued)
        EXPECT_NE(std::find(final_keys.begin(), final_keys.end(), k), final_keys.end());
    // the results are valid jobs, and the states those of the reference run's rewinds
    for (const RewindTask& t : rewinder.final_tasks) EXPECT_EQ(rewind_problem(dir, t), "");
    const Manifest a = Manifest::read(dir), b = Manifest::read(ref);
    EXPECT_EQ(a.final_hash, b.final_hash);
    std::map<std::string, std::string> ref_states;
    for (const auto& e : b.event_snapshots) ref_states[e.file] = e.state_hash;
    for (const auto& e : b.event_snapshots) {
        const auto it = std::find_if(a.event_snapshots.begin(), a.event_snapshots.end(),
                                     [&](const EventSnapshotEntry& x) { return x.file == e.file; });
        ASSERT_NE(it, a.event_snapshots.end()) << e.file;
        EXPECT_EQ(it->state_hash, e.state_hash) << e.file;
    }
}
