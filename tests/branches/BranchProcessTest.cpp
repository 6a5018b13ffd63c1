// Branches as real processes of the grainfork binary: isolation of crashing and hanging jobs,
// retries, failure reports, reruns that complete only what is missing, bitwise reproducibility
// (twice, and --jobs 1 vs --jobs 2), and `grainfork run` with its branches.
#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>

#include "BranchTestUtil.hpp"
#include "branches/BranchJobs.hpp"
#include "branches/BranchRunner.hpp"

using namespace grainfork;
using namespace grainfork::test;

namespace {

std::map<std::string, JobState> states(const fs::path& run) {
    const RunConfig c = RunConfig::from_file(run / "config.toml");
    std::map<std::string, JobState> out;
    for (const auto& s : run_status(run, parse_kinds(c.branches.kinds, "kinds"), c))
        out[s.label] = s.state;
    return out;
}

nlohmann::json json_of(const fs::path& f) {
    return nlohmann::json::parse(slurp(f));
}

const char* kSnaps[] = {"00_gamma_0.0000e+00", "01_gamma_1.0000e-03", "02_gamma_3.0000e-03"};

}  // namespace

TEST(BranchProcess, CrashesAndHangsAreIsolatedRetriedReportedAndRerun) {
    GRAINFORK_REQUIRE_BINARY();
    TempDir dir("proc-iso");
    const fs::path run = dir / "run";
    make_tiny_run(run);
    // every oscillatory-bulk job crashes; the relaxation of snapshot 01 hangs until the timeout;
    // oscillatory-shear crashes on its first attempt only (the retry succeeds)
    const std::string faults =
        "GRAINFORK_TEST_BRANCH_FAULT='crash:oscillatory-bulk,hang:relaxation@01_gamma,"
        "crash:oscillatory-shear:1'";
    const int rc = run_grainfork("branch '" + run.string() + "' --jobs 2 --retries 1 --timeout 3",
                                 faults, dir / "first.log");
    EXPECT_EQ(rc, 1) << slurp(dir / "first.log");
    auto st = states(run);
    ASSERT_EQ(st.size(), 12u);
    for (const char* snap : kSnaps) {
        const std::string s = snap;
        EXPECT_EQ(st[s + "/oscillatory-bulk"], JobState::Failed) << s;
        EXPECT_EQ(st[s + "/oscillatory-shear"], JobState::Done) << s;
        EXPECT_EQ(st[s + "/oscillatory-simple-shear"], JobState::Done) << s;
        EXPECT_EQ(st[s + "/relaxation"], s.rfind("01", 0) == 0 ? JobState::Failed : JobState::Done)
            << s;
        const fs::path bulk = run / "branches" / s / "oscillatory-bulk";
        const auto f = json_of(bulk / "failure.json");
        EXPECT_EQ(f["signal"], 6);  // SIGABRT
        EXPECT_EQ(f["attempts"], 2);
        EXPECT_NE(f["stderr_tail"].get<std::string>().find("test hook: crashing"),
                  std::string::npos);
        EXPECT_EQ(json_of(bulk / "result.json")["status"], "failed");
        EXPECT_EQ(json_of(run / "branches" / s / "oscillatory-shear/provenance.json")["attempt"],
                  2);
    }
    const auto hang = json_of(run / "branches" / kSnaps[1] / "relaxation/failure.json");
    EXPECT_EQ(hang["timed_out"], true);
    EXPECT_EQ(hang["attempts"], 2);
    // --status reports it and exits 1 while something is not done
    EXPECT_EQ(run_grainfork("branch '" + run.string() + "' --status", "", dir / "status.log"), 1);
    const std::string status = slurp(dir / "status.log");
    EXPECT_NE(status.find("12 jobs: 8 done, 0 running, 4 failed, 0 missing"), std::string::npos)
        << status;

    // the finished results as they are now: a rerun must not touch them
    std::map<std::string, std::string> before;
    for (const auto& [label, s] : st)
        if (s == JobState::Done)
            before[label] = slurp(run / "branches" / label / "provenance.json");
    // damage one (truncate its series) and delete another
    write_text_atomic(run / "branches" / kSnaps[2] / "oscillatory-shear/timeseries.csv", "step\n");
    fs::remove_all(run / "branches" / kSnaps[0] / "relaxation");
    EXPECT_EQ(run_grainfork("branch '" + run.string() + "' --jobs 2", "", dir / "second.log"), 0)
        << slurp(dir / "second.log");
    st = states(run);
    for (const auto& [label, s] : st) EXPECT_EQ(s, JobState::Done) << label;
    for (const auto& [label, prov] : before) {
        const bool redone = label == std::string(kSnaps[2]) + "/oscillatory-shear" ||
                            label == std::string(kSnaps[0]) + "/relaxation";
        if (!redone) {
            EXPECT_EQ(slurp(run / "branches" / label / "provenance.json"), prov) << label;
        }
    }
    EXPECT_NE(slurp(dir / "second.log").find("6 done, 6 already done, 0 failed"), std::string::npos)
        << slurp(dir / "second.log");
    EXPECT_EQ(run_grainfork("branch '" + run.string() + "' --status", "", dir / "status2.log"), 0);
}

TEST(BranchProcess, ResultsAreBitwiseReproducibleAcrossRunsAndJobCounts) {
    GRAINFORK_REQUIRE_BINARY();
    TempDir dir("proc-repro");
    const fs::path run = dir / "run";
    make_tiny_run(run);
    ASSERT_EQ(run_grainfork("branch '" + run.string() + "' --jobs 1", "", dir / "j1.log"), 0)
        << slurp(dir / "j1.log");
    fs::rename(run / "branches", dir / "branches-j1");
    ASSERT_EQ(run_grainfork("branch '" + run.string() + "' --jobs 2", "", dir / "j2.log"), 0)
        << slurp(dir / "j2.log");
    int compared = 0;
    for (const char* snap : kSnaps)
        for (const std::string& k : default_kinds())
            for (const std::string& f : data_files()) {
                const std::string rel = std::string(snap) + "/" + k + "/" + f;
                EXPECT_EQ(slurp(dir / "branches-j1" / rel), slurp(run / "branches" / rel)) << rel;
                ++compared;
            }
    EXPECT_EQ(compared, 36);
    // provenance (times, pid, host) lives apart and does differ
    const std::string p = std::string(kSnaps[1]) + "/relaxation/provenance.json";
    EXPECT_NE(slurp(dir / "branches-j1" / p), slurp(run / "branches" / p));

    // one snapshot, one kind, twice, into --out directories
    const std::string snap = (run / "snapshots" / (std::string(kSnaps[2]) + ".gfsnap")).string();
    for (const char* out : {"a", "b"})
        ASSERT_EQ(run_grainfork("branch '" + snap + "' --kind relaxation --out '" +
                                (dir / out).string() + "'"),
                  0);
    for (const std::string& f : data_files())
        EXPECT_EQ(slurp(dir / "a/relaxation" / f), slurp(dir / "b/relaxation" / f)) << f;
    // and the same numbers as the run directory's job of that snapshot
    EXPECT_EQ(slurp(dir / "a/relaxation/result.json"),
              slurp(run / "branches" / kSnaps[2] / "relaxation/result.json"));
    EXPECT_EQ(slurp(dir / "a/relaxation/timeseries.csv"),
              slurp(run / "branches" / kSnaps[2] / "relaxation/timeseries.csv"));
}

TEST(BranchProcess, RunIncludesTheBranchesAndItsExitStatusReflectsFailures) {
    GRAINFORK_REQUIRE_BINARY();
    TempDir dir("proc-run");
    write_text_atomic(dir / "tiny.toml",
                      tiny_config("kinds = [\"oscillatory-shear\", \"relaxation\"]\n"));
    // relaxation of snapshot 02 fails (exit 1, retried once, fails again)
    EXPECT_EQ(
        run_grainfork("run '" + (dir / "tiny.toml").string() + "' --out '" +
                          (dir / "run").string() + "' --quiet",
                      "GRAINFORK_TEST_BRANCH_FAULT=fail:relaxation@02_gamma", dir / "run.log"),
        1)
        << slurp(dir / "run.log");
    const auto st = states(dir / "run");
    ASSERT_EQ(st.size(), 6u);
    for (const auto& [label, s] : st)
        EXPECT_EQ(
            s, label == std::string(kSnaps[2]) + "/relaxation" ? JobState::Failed : JobState::Done)
            << label;
    const auto f = json_of(dir / "run/branches" / kSnaps[2] / "relaxation/failure.json");
    EXPECT_EQ(f["exit_status"], 1);
    EXPECT_EQ(f["attempts"], 2);
    EXPECT_EQ(json_of(dir / "run/manifest.json")["shear_status"], "complete");
}
