// The run pipeline's continuation (run/Pipeline.hpp): a run directory of the same config is
// continued bitwise, another config is refused before anything is written, thermo.csv keeps
// exactly the rows written before a resume point, wall-clock checkpoints.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <thread>

#include "engine/Error.hpp"
#include "engine/Packing.hpp"
#include "io/TextFile.hpp"
#include "run/Observers.hpp"
#include "run/Pipeline.hpp"
#include "snapshot/Snapshot.hpp"
#include "tests/run/RunTestSupport.hpp"

using namespace grainfork;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

/// N = 40, a short preparation and a shear to γ = 2e-3 with a snapshot at γ_max.
const char* kConfig =
    "[system]\nn = 40\nseed = 11\n"
    "[preparation]\ncompaction_rate = 4e-3\nrelax_time = 20.0\ncheck_every = 100\n"
    "ke_per_grain = 1e-8\ntolerance = 0.02\n"
    "[shear]\ndt = 5e-3\nrate = 1e-3\ngamma_max = 0.002\n"
    "[snapshots]\nstrains = [0.0, 0.001, 0.002]\n"
    "[branches]\nkinds = []\n[output]\nthermo_every = 50\n";

using test::quiet;
using test::scratch;

/// Every file under `dir` with its content.
std::map<std::string, std::string> tree(const fs::path& dir) {
    std::map<std::string, std::string> t;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.is_regular_file()) t[fs::relative(e.path(), dir).string()] = read_text(e.path());
    return t;
}

}  // namespace

TEST(Pipeline, AnotherConfigIsRefusedNamingTheKeysAndNothingIsWritten) {
    const fs::path dir = scratch("refused");
    const RunConfig c = RunConfig::from_string(kConfig, "c.toml");
    EXPECT_FALSE(holds_run_of(c, dir));
    ASSERT_EQ(prepare_run(c, dir, quiet()), RunStatus::Ok);
    EXPECT_TRUE(holds_run_of(c, dir));
    const auto before = tree(dir);
    const auto mtime = fs::last_write_time(dir / "manifest.json");
    RunConfig other = c;
    other.system.seed = 12;
    other.shear.gamma_max = 0.003;
    try {
        prepare_run(other, dir, quiet());
        FAIL() << "another config was accepted";
    } catch (const Error& e) {
        EXPECT_THAT(e.what(), HasSubstr("holds a run of another configuration (2 keys differ)"));
        EXPECT_THAT(e.what(), HasSubstr("system.seed = 11 in the run, 12 in the config"));
        EXPECT_THAT(e.what(),
                    HasSubstr("shear.gamma_max = 0.002 in the run, 0.0030000000000000001"));
    }
    EXPECT_EQ(tree(dir), before);
    EXPECT_EQ(fs::last_write_time(dir / "manifest.json"), mtime);
    // the same config again: already prepared, nothing rewritten
    ASSERT_EQ(prepare_run(c, dir, quiet()), RunStatus::Ok);
    EXPECT_EQ(tree(dir), before);
}

TEST(Pipeline, AnInterruptedPreparationContinuesFromItsCheckpointBitwise) {
    const RunConfig c = RunConfig::from_string(kConfig, "c.toml");
    const fs::path ref = scratch("prep-ref");
    ASSERT_EQ(prepare_run(c, ref, quiet()), RunStatus::Ok);

    RunConfig every =
        RunConfig::from_string(std::string(kConfig) + "checkpoint_every = 500\n", "e");
    const fs::path dir = scratch("prep-cut");
    std::atomic<bool> stop{false};
    std::thread stopper([&] {  // as SIGTERM would, once a checkpoint of the preparation exists
        for (int i = 0; i < 20000 && !fs::exists(dir / "checkpoint.gfsnap"); ++i)
            std::this_thread::sleep_for(std::chrono::microseconds(200));
        stop = true;
    });
    RunOptions o = quiet();
    o.stop = &stop;
    const RunStatus s = prepare_run(every, dir, o);
    stopper.join();
    ASSERT_EQ(s, RunStatus::Interrupted) << "the preparation ended before it was stopped";
    const Manifest cut = Manifest::read(dir);
    EXPECT_TRUE(cut.prepared_hash.empty());
    EXPECT_FALSE(cut.checkpoint_hash.empty());
    ASSERT_TRUE(cut.checkpoint_thermo_rows.has_value());
    ASSERT_EQ(prepare_run(every, dir, quiet()), RunStatus::Ok);
    const Manifest a = Manifest::read(ref), b = Manifest::read(dir);
    EXPECT_EQ(b.prepared_hash, a.prepared_hash);
    EXPECT_EQ(b.prepared_step, a.prepared_step);
    EXPECT_EQ(b.prepared_thermo_rows, a.prepared_thermo_rows);
    EXPECT_EQ(read_text(dir / "thermo.csv"), read_text(ref / "thermo.csv"));
    EXPECT_FALSE(fs::exists(dir / "checkpoint.gfsnap"));  // the preparation's is gone
    EXPECT_TRUE(b.checkpoint_hash.empty());
}

TEST(Pipeline, AResumeKeepsExactlyTheThermoRowsWrittenBeforeItsResumePoint) {
    const RunConfig c =
        RunConfig::from_string(std::string(kConfig) + "checkpoint_every = 150\n", "c.toml");
    const fs::path dir = scratch("rows");
    ASSERT_EQ(prepare_run(c, dir, quiet()), RunStatus::Ok);
    ASSERT_EQ(shear_run(dir, false, quiet()), RunStatus::Ok);
    const std::string thermo = read_text(dir / "thermo.csv");
    const Manifest done = Manifest::read(dir);
    const auto lines = [](const std::string& t) { return std::count(t.begin(), t.end(), '\n'); };
    // killed as the process left it: after a checkpoint, with rows (and a partial one) after it
    const auto killed = [&](Manifest m) {
        m.shear_status = "running";
        m.final_hash.clear();
        m.write(dir);
        write_text_atomic(dir / "thermo.csv", thermo + "123,4.5,partial ro");
    };
    Manifest m = done;
    ASSERT_GT(m.checkpoint_step, m.prepared_step);
    std::erase_if(m.snapshots, [&](const SnapshotEntry& e) { return e.step > m.checkpoint_step; });
    ASSERT_LT(m.snapshots.size(), done.snapshots.size());
    killed(m);
    ASSERT_EQ(shear_run(dir, true, quiet()), RunStatus::Ok);
    EXPECT_EQ(read_text(dir / "thermo.csv"), thermo);
    EXPECT_EQ(Manifest::read(dir).final_hash, done.final_hash);

    // a manifest without row counts (an older version's): the rows up to the resume point's
    // step are kept, as before
    m = done;
    m.snapshots.pop_back();
    for (auto& e : m.snapshots) e.thermo_rows.reset();
    m.prepared_thermo_rows.reset();
    m.checkpoint_hash.clear();
    killed(m);
    ASSERT_EQ(shear_run(dir, true, quiet()), RunStatus::Ok);
    EXPECT_EQ(read_text(dir / "thermo.csv"), thermo);

    // from the snapshot at the shear's last step, whose stage-end row shares its step: the row
    // the killed process wrote after the snapshot is kept (it was measured at the step's force
    // evaluation, which the resumed run cannot measure again) and not written twice
    m = done;
    m.checkpoint_hash.clear();
    const std::string last = thermo.substr(thermo.rfind('\n', thermo.size() - 2) + 1);
    ASSERT_EQ(std::stoull(last.substr(0, last.find(','))), m.snapshots.back().step) << last;
    killed(m);
    ASSERT_EQ(shear_run(dir, true, quiet()), RunStatus::Ok);
    EXPECT_EQ(read_text(dir / "thermo.csv"), thermo);
    EXPECT_EQ(Manifest::read(dir).final_hash, done.final_hash);
    // killed in the instant between that snapshot and its row: the row is written once, from
    // the reloaded state (the final state is the same)
    killed(m);
    write_text_atomic(dir / "thermo.csv", thermo.substr(0, thermo.size() - last.size()));
    ASSERT_EQ(shear_run(dir, true, quiet()), RunStatus::Ok);
    const std::string again = read_text(dir / "thermo.csv");
    EXPECT_EQ(lines(again), lines(thermo));
    EXPECT_EQ(again.substr(0, thermo.size() - last.size()),
              thermo.substr(0, thermo.size() - last.size()));
    EXPECT_EQ(Manifest::read(dir).final_hash, done.final_hash);
}

TEST(Pipeline, ACheckpointKilledWhileBeingWrittenIsSettledOnResume) {
    // Recorder::checkpoint writes checkpoint.next.gfsnap, then the manifest, then renames it:
    // a kill between two of these leaves one of the two directories built here
    const RunConfig c =
        RunConfig::from_string(std::string(kConfig) + "checkpoint_every = 150\n", "c.toml");
    const fs::path dir = scratch("settle");
    ASSERT_EQ(prepare_run(c, dir, quiet()), RunStatus::Ok);
    ASSERT_EQ(shear_run(dir, false, quiet()), RunStatus::Ok);
    const std::string thermo = read_text(dir / "thermo.csv");
    const Manifest done = Manifest::read(dir);
    ASSERT_FALSE(done.checkpoint_hash.empty());
    ASSERT_FALSE(fs::exists(dir / "checkpoint.next.gfsnap"));
    Manifest m = done;  // killed after that checkpoint, before the next snapshot
    m.shear_status = "running";
    m.final_hash.clear();
    std::erase_if(m.snapshots, [&](const SnapshotEntry& e) { return e.step > m.checkpoint_step; });
    m.write(dir);
    const std::string listed = read_text(dir / "checkpoint.gfsnap");
    const std::string other = read_text(dir / "prepared.gfsnap");  // any other state

    // killed before the manifest listed the new one: it is removed, the listed one used
    write_text_atomic(dir / "checkpoint.next.gfsnap", other);
    ASSERT_EQ(shear_run(dir, true, quiet()), RunStatus::Ok);
    EXPECT_FALSE(fs::exists(dir / "checkpoint.next.gfsnap"));
    EXPECT_EQ(Manifest::read(dir).final_hash, done.final_hash);
    EXPECT_EQ(read_text(dir / "thermo.csv"), thermo);

    // killed after the manifest listed it, before the rename: it replaces the old one
    m.write(dir);
    write_text_atomic(dir / "checkpoint.next.gfsnap", listed);
    write_text_atomic(dir / "checkpoint.gfsnap", other);
    ASSERT_EQ(shear_run(dir, true, quiet()), RunStatus::Ok);
    EXPECT_FALSE(fs::exists(dir / "checkpoint.next.gfsnap"));
    EXPECT_EQ(Manifest::read(dir).final_hash, done.final_hash);
    EXPECT_EQ(read_text(dir / "thermo.csv"), thermo);

    // a checkpoint.gfsnap the manifest does not list (edited by hand) is refused
    m.write(dir);
    write_text_atomic(dir / "checkpoint.gfsnap", other);
    try {
        shear_run(dir, true, quiet());
        FAIL() << "a checkpoint of another state was used";
    } catch (const Error& e) {
        EXPECT_THAT(e.what(), HasSubstr("checkpoint.gfsnap: state hash does not match"));
    }
}

TEST(Pipeline, WallClockObserverFiresAfterItsIntervalOnly) {
    int calls = 0;
    bool act = true;
    const auto count = [&](const Event&, Simulation&) {
        calls += act;
        return act;
    };
    WallClockObserver never(0.0, count);
    EXPECT_FALSE(never.enabled());
    EXPECT_EQ(never.every(), 0u);
    Simulation sim(random_gas(10, 0.3, 1));
    WallClockObserver soon(0.05, count);
    EXPECT_EQ(soon.every(), WallClockObserver::kEvery);
    soon.on_event({Event::Kind::Every, "s"}, sim);
    EXPECT_EQ(calls, 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    soon.on_event({Event::Kind::StageFinished, "s"}, sim);  // only Every events count
    EXPECT_EQ(calls, 0);
    act = false;  // declined (the stage has just ended): asked again at its next look
    soon.on_event({Event::Kind::Every, "s"}, sim);
    EXPECT_EQ(calls, 0);
    act = true;
    soon.on_event({Event::Kind::Every, "s"}, sim);
    EXPECT_EQ(calls, 1);
    soon.on_event({Event::Kind::Every, "s"}, sim);  // the interval starts again when it acts
    EXPECT_EQ(calls, 1);
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    soon.restart();  // a resume point written otherwise (a snapshot)
    soon.on_event({Event::Kind::Every, "s"}, sim);
    EXPECT_EQ(calls, 1);
}
