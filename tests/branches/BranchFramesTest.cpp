// Frames saved inside branches ([branches] frames, frame_kinds; docs/branches.md "Frames"): they
// do not change the branch's numbers, each is the state a plain Simulation stepped from the
// branch start reaches at its step, times beyond a branch's end are skipped and noted, the
// configuration names a bad key, a missing or damaged frame makes the result invalid, and a run
// whose relaxations were made without frames runs them again saying why.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "BranchTestUtil.hpp"
#include "branches/BranchJobs.hpp"
#include "branches/BranchRunner.hpp"
#include "engine/Error.hpp"
#include "engine/Units.hpp"
#include "kinds/KindRegistry.hpp"
#include "snapshot/Snapshot.hpp"
#include "snapshot/StateHash.hpp"

using namespace grainfork;
using namespace grainfork::test;
using ::testing::HasSubstr;

namespace {

const char* kFramesParent = "snapshots/02_gamma_3.0000e-03.gfsnap";  // of make_tiny_run

const BranchKind& frame_test_kind(const std::string& name) {
    return find_kind(name, "test");
}

/// tiny_config() (relaxation_time = 5 τ = 1.33 t_N) with `extra` [branches] keys.
RunConfig frames_config(const std::string& extra) {
    return RunConfig::from_string(tiny_config(extra), "frames.toml");
}

std::string frames_error(const std::string& extra) {
    try {
        frames_config(extra);
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

nlohmann::json parsed(const std::string& text) {
    return nlohmann::json::parse(text);
}

/// The tiny run (prepared and sheared once per test process) and its sheared snapshot.
class Frames : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        dir_ = new TempDir("frames");
        make_tiny_run(dir_->path() / "run");
    }
    static void TearDownTestSuite() {
        delete dir_;
        dir_ = nullptr;
    }
    static fs::path run() { return dir_->path() / "run"; }
    static State parent() { return load_snapshot(run() / kFramesParent).state; }
    static BranchSpec spec(const RunConfig& c, const std::string& k = "relaxation") {
        return make_spec(frame_test_kind(k), c, kFramesParent, state_hash(parent()));
    }
    static TempDir* dir_;
};
TempDir* Frames::dir_ = nullptr;

TEST_F(Frames, DoNotChangeTheBranchAndAreThePlainSimulationsStates) {
    const RunConfig off = frames_config("frames = []\n"),
                    on = frames_config("frames = [0.1, 0.5, 1.0]\n");
    const BranchSpec plain = spec(off), framed = spec(on);
    ASSERT_TRUE(plain.frames.empty());
    // converted to τ where the spec is made, with the project's t_N (engine/Units)
    const double t_n = units::normal_contact_period(2.2);
    EXPECT_EQ(on.t_N(), t_n);
    EXPECT_EQ(framed.frames, (std::vector<double>{0.1 * t_n, 0.5 * t_n, 1.0 * t_n}));
    EXPECT_NE(framed.spec_hash(), plain.spec_hash());
    EXPECT_EQ(BranchSpec::from_json(framed.to_json(), "spec.json"), framed);
    EXPECT_EQ(plain.to_json().find("frames"), std::string::npos);

    const State p = parent();
    const BranchOutput a = run_branch(p, plain), b = run_branch(p, framed);
    ASSERT_TRUE(a.ok && b.ok) << a.message << b.message;
    // bitwise the same branch
    EXPECT_EQ(a.timeseries, b.timeseries);
    EXPECT_EQ(state_hash(a.final_state), state_hash(b.final_state));
    EXPECT_EQ(parsed(a.result_json)["final_state_hash"], parsed(b.result_json)["final_state_hash"]);
    EXPECT_EQ(parsed(a.result_json)["summary"], parsed(b.result_json)["summary"]);
    EXPECT_FALSE(parsed(a.result_json).contains("frames"));
    EXPECT_TRUE(a.frames.empty());

    // each frame: the state of a plain Simulation stepped from the branch start (the stage set
    // up as run_protocol sets it up) at the first step whose time reaches the asked one
    ASSERT_EQ(b.frames.size(), 3u);
    const auto listed = parsed(b.result_json)["frames"];
    ASSERT_EQ(listed.size(), 3u);
    EXPECT_TRUE(parsed(b.result_json)["frames_skipped"].empty());
    Simulation sim(branch_start_state(p, framed));
    const std::unique_ptr<Stage> stage = framed.kind->stage(framed.params);
    ProtocolState& ps = sim.protocol();
    ps.stage = stage->name();
    ps.stage_start_step = sim.step_count();
    ps.stage_start_time = sim.time();
    ps.stage_start_strain = sim.strain();
    stage->begin(sim);
    const double dt = sim.dynamics().dt, t0 = sim.time();
    std::uint64_t at = 0;
    for (std::size_t k = 0; k < b.frames.size(); ++k) {
        const BranchFrame& f = b.frames[k];
        SCOPED_TRACE(k);
        EXPECT_EQ(f.time_asked, framed.frames[k]);
        EXPECT_EQ(f.step, whole_steps(f.time_asked, dt));
        EXPECT_GE(static_cast<double>(f.step) * dt, f.time_asked * (1 - 1e-9));
        EXPECT_LT(static_cast<double>(f.step - 1) * dt, f.time_asked);
        EXPECT_EQ(f.file, "frames/t_" + std::to_string(k) + ".gfsnap");
        ASSERT_TRUE(sim.run(f.step - at));
        at = f.step;
        EXPECT_EQ(state_hash(sim.state()), state_hash(f.state));
        EXPECT_EQ(f.time, sim.time() - t0);
        EXPECT_EQ(listed[k]["state_hash"], state_hash(f.state));
        EXPECT_EQ(listed[k]["step"], f.step);
        EXPECT_EQ(listed[k]["time_asked"], f.time_asked);
        EXPECT_EQ(listed[k]["file"], f.file);
    }
}

TEST_F(Frames, TimesBeyondABranchsEndAreSkippedAndNoted) {
    // the default t_A, t_B, t_C (1e2, 2e2, 4.2e3 t_N) are beyond a 5 τ relaxation: skipped
    const RunConfig d = frames_config("");
    EXPECT_EQ(d.branches.frames, (std::vector<double>{1e2, 2e2, 4.2e3}));
    EXPECT_EQ(d.branches.frame_kinds, std::vector<std::string>{"relaxation"});
    const BranchSpec s = spec(d);
    ASSERT_EQ(s.frames.size(), 3u);
    const BranchOutput out = run_branch(parent(), s);
    ASSERT_TRUE(out.ok);
    EXPECT_TRUE(out.frames.empty());
    const auto j = parsed(out.result_json);
    EXPECT_TRUE(j["frames"].empty());
    ASSERT_EQ(j["frames_skipped"].size(), 3u);
    EXPECT_EQ(j["frames_skipped"][2]["time_asked"], 4.2e3 * d.t_N());
    EXPECT_THAT(j["frames_skipped"][0]["reason"].get<std::string>(),
                HasSubstr("beyond the branch's end (1000 steps of 0.005 tau: 5 tau)"));
    // a kind not in frame_kinds saves none
    EXPECT_TRUE(spec(d, "oscillatory-shear").frames.empty());
    // a configured time within one kind of frame_kinds and beyond another: the shorter skips it
    const RunConfig both =
        frames_config("frames = [0.5]\nframe_kinds = [\"oscillatory-shear\", \"relaxation\"]\n");
    const BranchOutput osc = run_branch(parent(), spec(both, "oscillatory-shear"));
    const BranchOutput rel = run_branch(parent(), spec(both));
    ASSERT_TRUE(osc.ok && rel.ok);
    EXPECT_EQ(parsed(osc.result_json)["frames_skipped"].size(), 1u);
    EXPECT_EQ(rel.frames.size(), 1u);
    // a time equal to the duration (5 τ) is its last step
    BranchSpec at_end = spec(frames_config("frames = []\n"));
    at_end.frames = {5.0};
    const BranchOutput last = run_branch(parent(), at_end);
    ASSERT_TRUE(last.ok);
    ASSERT_EQ(last.frames.size(), 1u);
    EXPECT_EQ(last.frames[0].step, 1000u);
    EXPECT_EQ(parsed(last.result_json)["summary"]["steps"], 1000u);
    // the final state is that one with the stage finished in its protocol record
    State at_last_step = last.frames[0].state;
    EXPECT_NE(at_last_step.protocol, last.final_state.protocol);
    at_last_step.protocol = last.final_state.protocol;
    EXPECT_EQ(state_hash(at_last_step), state_hash(last.final_state));
}

TEST(FramesConfig, BadKeysAreNamedAndTheResolvedFileRoundTrips) {
    EXPECT_THAT(frames_error("frames = [-1.0]\n"),
                HasSubstr("branches.frames[0] = -1: must be in (0, 1e12] t_N"));
    EXPECT_THAT(frames_error("frames = [1.0, 0.5]\n"),
                HasSubstr("branches.frames[1] = 0.5: must be greater than the previous time"));
    EXPECT_THAT(frames_error("frames = [\"t_A\"]\n"),
                HasSubstr("branches.frames must be an array of numbers"));
    EXPECT_THAT(frames_error("frame_kinds = [\"relax\"]\n"),
                HasSubstr("branches.frame_kinds[0] = \"relax\": must be one of"));
    EXPECT_THAT(frames_error("frame_kinds = [\"relaxation\", \"relaxation\"]\n"),
                HasSubstr("branches.frame_kinds[1] = \"relaxation\": listed twice"));
    // a configured time that no kind of frame_kinds reaches (5 τ = 1.33 t_N): an error naming it
    EXPECT_THAT(frames_error("frames = [1.0, 2.0]\n"),
                HasSubstr("branches.frames[1] = 2.0 t_N (7.50833"));
    EXPECT_THAT(frames_error("frames = [1.0, 2.0]\n"),
                HasSubstr("beyond every kind of branches.frame_kinds (the longest, relaxation"));
    // ... but not the default list, and not without frame kinds
    EXPECT_EQ(frames_error(""), "");
    EXPECT_EQ(frames_error("frames = [2.0]\nframe_kinds = []\n"), "");
    EXPECT_THAT(frames_error("frames = [2.0]\nframe_kinds = [\"creep\"]\ncreep_time = 5.5\n"),
                HasSubstr("the longest, creep, lasts 5.5 tau"));
    // [micro] relaxation_strain: one of the snapshot strains
    EXPECT_THAT(frames_error("[micro]\nrelaxation_strain = 0.002\n"),
                HasSubstr("micro.relaxation_strain = 0.002: not one of snapshots.strains"));
    for (const char* extra :
         {"", "frames = []\n", "frames = [0.5, 1.0]\nframe_kinds = [\"relaxation\", \"creep\"]\n",
          "[micro]\nrelaxation_strain = 0.003\n", "[micro]\nfigures = true\n"}) {
        SCOPED_TRACE(extra);
        const RunConfig c = frames_config(extra);
        const RunConfig back = RunConfig::from_string(c.to_toml(), "resolved.toml");
        EXPECT_EQ(back.to_toml(), c.to_toml());
        EXPECT_EQ(back.branches.frames, c.branches.frames);
        EXPECT_EQ(back.branches.frame_kinds, c.branches.frame_kinds);
        EXPECT_EQ(back.micro.relaxation_strain, c.micro.relaxation_strain);
        EXPECT_EQ(back.micro.figures, c.micro.figures);
        EXPECT_TRUE(back.differences(c).empty());
    }
    EXPECT_EQ(frames_config("[micro]\nrelaxation_strain = 0.003\n").micro.relaxation_strain, 0.003);
    // [micro] figures: off unless asked for, a boolean
    EXPECT_FALSE(frames_config("").micro.figures);
    EXPECT_TRUE(frames_config("[micro]\nfigures = true\n").micro.figures);
    EXPECT_THAT(frames_error("[micro]\nfigures = 1\n"),
                HasSubstr("micro.figures must be true or false"));
}

TEST_F(Frames, AResultWithoutItsFramesIsDamaged) {
    const BranchSpec s = spec(frames_config("frames = [0.1, 0.5]\n"));
    const fs::path job = run() / "branches" / "02_gamma_3.0000e-03" / "relaxation";
    fs::create_directories(job);
    write_text_atomic(job / job_files::kSpec, s.to_json());
    ASSERT_EQ(exec_branch_job(job / job_files::kSpec, 1), 0);
    EXPECT_EQ(result_problem(job, s), "");
    const auto j = parsed(slurp(job / job_files::kResult));
    ASSERT_EQ(j["frames"].size(), 2u);
    // each frame is a snapshot like any other: its stored hash is checked when it is read
    for (const auto& f : j["frames"]) {
        const Snapshot snap = load_snapshot(job / f["file"].get<std::string>());
        EXPECT_EQ(state_hash(snap.state), f["state_hash"]);
        EXPECT_EQ(snap.provenance.parent_hash, s.parent_hash);
    }
    const fs::path f1 = job / "frames" / "t_1.gfsnap";
    const std::string good = slurp(f1);
    std::string bad = good;
    bad[bad.size() / 2] ^= 0x20;
    write_text_atomic(f1, bad);
    EXPECT_THAT(result_problem(job, s), HasSubstr("frame damaged"));
    EXPECT_FALSE(has_valid_result(job, s));
    fs::remove(f1);
    EXPECT_EQ(result_problem(job, s), "frame frames/t_1.gfsnap is missing");
    write_text_atomic(f1, good);
    EXPECT_TRUE(has_valid_result(job, s));
    // the same result against the spec without frames: another spec, and the message says so
    const BranchSpec off = spec(frames_config("frames = []\n"));
    EXPECT_THAT(result_problem(job, off),
                HasSubstr("a result of another spec (frames 0.375417, 1.87708 tau -> none)"));
    fs::remove_all(job);
}

TEST_F(Frames, ARunWhoseRelaxationsHadNoFramesRunsThemAgainSayingWhy) {
    GRAINFORK_REQUIRE_BINARY();
    // a run made before frames existed: its relaxation results have no frames
    const fs::path r = dir_->path() / "old";
    fs::copy(run(), r, fs::copy_options::recursive);
    const fs::path cfg = r / "config.toml";
    const std::string text = slurp(cfg);
    const std::string line = "frames = [100.0, 200.0, 4200.0]  # t_N";
    ASSERT_NE(text.find(line), std::string::npos);
    std::string off = text;
    off.replace(off.find(line), line.size(), "frames = []");
    write_text_atomic(cfg, off);
    ASSERT_EQ(run_grainfork("branch '" + r.string() + "' --kinds relaxation", "", r / "a.log"), 0)
        << slurp(r / "a.log");
    // the new default (here frames the 5 τ relaxation reaches) changes the relaxation specs
    std::string on = text;
    on.replace(on.find(line), line.size(), "frames = [0.1, 0.5]");
    write_text_atomic(cfg, on);
    ASSERT_EQ(run_grainfork("branch '" + r.string() + "' --kinds relaxation", "", r / "b.log"), 0)
        << slurp(r / "b.log");
    const std::string log = slurp(r / "b.log");
    EXPECT_THAT(log, HasSubstr("00_gamma_0.0000e+00/relaxation: running it again: a result of "
                               "another spec (frames none -> 0.375417, 1.87708 tau)"));
    const RunConfig c = RunConfig::from_file(cfg);
    for (const JobStatus& s : run_status(r, {&frame_test_kind("relaxation")}, c))
        EXPECT_EQ(s.state, JobState::Done) << s.label << ": " << s.detail;
    EXPECT_TRUE(fs::exists(r / "branches" / "02_gamma_3.0000e-03" / "relaxation" / "frames" /
                           "t_1.gfsnap"));
    // and a third time: nothing to do
    ASSERT_EQ(run_grainfork("branch '" + r.string() + "' --kinds relaxation", "", r / "c.log"), 0);
    EXPECT_THAT(slurp(r / "c.log"), HasSubstr("0 done, 3 already done"));
}

}  // namespace
