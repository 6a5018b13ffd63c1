// [branches] of the run configuration, branch specs, content hashes and the fault test hook.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "branches/BranchJobs.hpp"
#include "branches/BranchSpec.hpp"
#include "branches/BranchStages.hpp"
#include "branches/FaultHook.hpp"
#include "engine/Error.hpp"
#include "run/RunConfig.hpp"

using namespace grainfork;
using ::testing::HasSubstr;

namespace {
std::string error_of(const std::string& text) {
    try {
        RunConfig::from_string(text, "cfg.toml");
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}
const std::string kHash(64, 'a');
}  // namespace

TEST(BranchConfig, DefaultsAreThePapers) {
    const RunConfig c = RunConfig::from_string("", "empty.toml");
    const auto& b = c.branches;
    EXPECT_EQ(b.kinds, (std::vector<std::string>{"oscillatory-shear", "oscillatory-bulk",
                                                 "oscillatory-simple-shear", "relaxation"}));
    EXPECT_EQ(b.amplitude, 2e-7);
    EXPECT_EQ(b.period, 7.1e-4);
    EXPECT_EQ(b.cycles, 40u);
    EXPECT_EQ(b.fit_cycles, 10u);
    EXPECT_EQ(b.dt_oscillation, 1.4e-5);
    EXPECT_EQ(b.relaxation_time, 5.7e3);
    EXPECT_EQ(b.relaxation_samples, 200u);
    EXPECT_EQ(b.jobs, 0u);
    EXPECT_EQ(b.retries, 1u);
    EXPECT_EQ(b.timeout_seconds, 0.0);
    // 40 cycles of 7.1e-4 at 1.4e-5: 2028.57… → 2029 whole steps
    EXPECT_EQ(oscillation_params(c).steps(), 2029u);
}

TEST(BranchConfig, ResolvedTomlRoundTrips) {
    const RunConfig c = RunConfig::from_string(
        "[branches]\nkinds = [\"relaxation\", \"oscillatory-bulk\"]\namplitude = 1e-6\ncycles = "
        "20\n"
        "fit_cycles = 5\nrelaxation_time = 200\nrelaxation_samples = 50\njobs = 3\nretries = 2\n"
        "timeout_seconds = 600\n",
        "c.toml");
    const RunConfig d = RunConfig::from_string(c.to_toml(), "resolved.toml");
    EXPECT_EQ(d.to_toml(), c.to_toml());
    EXPECT_EQ(d.branches.kinds, (std::vector<std::string>{"relaxation", "oscillatory-bulk"}));
    EXPECT_EQ(d.branches.amplitude, 1e-6);
    EXPECT_EQ(d.branches.cycles, 20u);
    EXPECT_EQ(d.branches.fit_cycles, 5u);
    EXPECT_EQ(d.branches.relaxation_time, 200.0);
    EXPECT_EQ(d.branches.relaxation_samples, 50u);
    EXPECT_EQ(d.branches.jobs, 3u);
    EXPECT_EQ(d.branches.retries, 2u);
    EXPECT_EQ(d.branches.timeout_seconds, 600.0);
    // an empty list is allowed: no branches
    EXPECT_TRUE(
        RunConfig::from_string("[branches]\nkinds = []\n", "c.toml").branches.kinds.empty());
}

TEST(BranchConfig, EachBadKeyHasItsOwnMessage) {
    EXPECT_THAT(error_of("[branches]\nperiodd = 1\n"), HasSubstr("unknown key 'branches.periodd'"));
    EXPECT_THAT(error_of("[branches]\nkinds = [\"creep\"]\n"),
                HasSubstr("branches.kinds[0] = \"creep\": must be one of oscillatory-shear"));
    EXPECT_THAT(error_of("[branches]\nkinds = [\"relaxation\", \"relaxation\"]\n"),
                HasSubstr("branches.kinds[1] = \"relaxation\": listed twice"));
    EXPECT_THAT(error_of("[branches]\nkinds = \"relaxation\"\n"),
                HasSubstr("branches.kinds must be an array of strings"));
    EXPECT_THAT(error_of("[branches]\namplitude = 0\n"),
                HasSubstr("branches.amplitude = 0: must be in (0, 0.1]"));
    EXPECT_THAT(error_of("[branches]\nperiod = -1\n"),
                HasSubstr("branches.period = -1: must be > 0"));
    EXPECT_THAT(error_of("[branches]\ncycles = 0\n"), HasSubstr("branches.cycles = 0"));
    EXPECT_THAT(error_of("[branches]\nfit_cycles = 41\n"),
                HasSubstr("branches.fit_cycles = 41: must be in [1, branches.cycles]"));
    EXPECT_THAT(error_of("[branches]\ndt_oscillation = 1e-3\n"),
                HasSubstr("branches.dt_oscillation = 0.001: must be > 0 and <= period/4"));
    EXPECT_THAT(error_of("[branches]\nrelaxation_time = 0\n"),
                HasSubstr("branches.relaxation_time = 0"));
    EXPECT_THAT(error_of("[branches]\nrelaxation_samples = 1\n"),
                HasSubstr("branches.relaxation_samples = 1: must be in [2, 1e6]"));
    EXPECT_THAT(error_of("[branches]\nretries = -1\n"),
                HasSubstr("branches.retries = -1: must be >= 0"));
    EXPECT_THAT(error_of("[branches]\ntimeout_seconds = -5\n"),
                HasSubstr("branches.timeout_seconds = -5"));
    EXPECT_THAT(error_of("[branch]\n"), HasSubstr("unknown section or key 'branch'"));
}

TEST(BranchSpec, JsonRoundTripsAndHashAddressesContentOnly) {
    const RunConfig c = RunConfig::from_string("", "empty.toml");
    for (BranchKind k : all_branch_kinds()) {
        const BranchSpec s = make_spec(k, c, "snapshots/01_gamma_1.0000e-04.gfsnap", kHash);
        const BranchSpec t = BranchSpec::from_json(s.to_json(), "spec.json");
        EXPECT_EQ(t.kind, k);
        EXPECT_EQ(t.parent_snapshot, s.parent_snapshot);
        EXPECT_EQ(t.parent_hash, kHash);
        EXPECT_EQ(t.spec_hash(), s.spec_hash());
        EXPECT_EQ(t.to_json(), s.to_json());
        // where the parent lies does not change what the job computes
        BranchSpec moved = s;
        moved.parent_snapshot = "/elsewhere/x.gfsnap";
        EXPECT_EQ(moved.spec_hash(), s.spec_hash());
    }
    const BranchSpec a = make_spec(BranchKind::OscillatoryShear, c, "p", kHash);
    BranchSpec b = a;
    b.oscillation.amplitude *= 2;
    EXPECT_NE(a.spec_hash(), b.spec_hash());
    b = a;
    b.kind = BranchKind::OscillatoryBulk;
    EXPECT_NE(a.spec_hash(), b.spec_hash());
    // a relaxation does not depend on the oscillation parameters, and vice versa
    BranchSpec r = make_spec(BranchKind::Relaxation, c, "p", kHash), r2 = r;
    r2.oscillation.amplitude = 1e-3;
    EXPECT_EQ(r.spec_hash(), r2.spec_hash());
    r2.relaxation.duration = 1.0;
    EXPECT_NE(r.spec_hash(), r2.spec_hash());
    // the hash of a default spec is pinned: changing the canonical form invalidates every
    // stored result, so it must be a deliberate change (bump the tag in BranchSpec.cpp)
    EXPECT_EQ(a.spec_hash().size(), 64u);
    const std::pair<BranchKind, const char*> pinned[] = {
        {BranchKind::OscillatoryShear,
         "1e810f610e4c96105a5545cd5e8ff70574f6866244e9047fccf2ca630cc98ad8"},
        {BranchKind::OscillatoryBulk,
         "431066f41b412646e2946aa0b8f3e8267b83f5de09d039a81402a91fe8cfea05"},
        {BranchKind::OscillatorySimpleShear,
         "bff7dd96d81c511bd7284295637eb1f8592198f2bfff334e8078de5cf435184b"},
        {BranchKind::Relaxation,
         "cbcc4a38ad2044fec86ae8f580c7ccc71c3d62386b3e529733ebafd3df0c0b21"},
    };
    // (the relaxation and oscillatory-shear values were also computed independently: SHA-256 of
    // the tag + {"kind":"relaxation","params":{"duration":5700.0,"samples":200}} etc.)
    for (const auto& [k, h] : pinned)
        EXPECT_EQ(make_spec(k, c, "p", kHash).spec_hash(), h) << to_string(k);
}

TEST(BranchSpec, RelaxationStartVelocityIsPartOfTheSpecOnlyWhenNotTheDefault) {
    const RunConfig c = RunConfig::from_string("", "empty.toml");
    EXPECT_EQ(c.branches.relaxation_start_velocity, "non-affine");
    const BranchSpec plain = make_spec(BranchKind::Relaxation, c, "p", kHash);
    EXPECT_EQ(plain.relaxation.start, RelaxationStart::NonAffine);
    EXPECT_EQ(plain.to_json().find("start_velocity"), std::string::npos);
    const RunConfig s = RunConfig::from_string(
        "[branches]\nrelaxation_start_velocity = \"streaming\"\n", "streaming.toml");
    const BranchSpec streaming = make_spec(BranchKind::Relaxation, s, "p", kHash);
    EXPECT_EQ(streaming.relaxation.start, RelaxationStart::Streaming);
    EXPECT_NE(streaming.spec_hash(), plain.spec_hash());
    const BranchSpec back = BranchSpec::from_json(streaming.to_json(), "spec.json");
    EXPECT_EQ(back, streaming);
    EXPECT_EQ(RunConfig::from_string(s.to_toml(), "resolved.toml").to_toml(), s.to_toml());
    EXPECT_THAT(error_of("[branches]\nrelaxation_start_velocity = \"lab\"\n"),
                HasSubstr("branches.relaxation_start_velocity = \"lab\": must be"));
}

TEST(BranchConfig, AtRestrictsAKindToListedSnapshotStrains) {
    const RunConfig c = RunConfig::from_string(
        "[snapshots]\nstrains = [0.0, 0.01, 0.3]\n[branches.at]\nrelaxation = [0.0, 0.3]\n",
        "at.toml");
    EXPECT_TRUE(c.branches.runs_at("relaxation", 0.0));
    EXPECT_FALSE(c.branches.runs_at("relaxation", 0.01));
    EXPECT_TRUE(c.branches.runs_at("relaxation", 0.3));
    EXPECT_TRUE(c.branches.runs_at("oscillatory-shear", 0.01));  // not listed: every snapshot
    EXPECT_EQ(RunConfig::from_string(c.to_toml(), "resolved.toml").to_toml(), c.to_toml());
    EXPECT_EQ(RunConfig::from_string(c.to_toml(), "resolved.toml").branches.at, c.branches.at);
    EXPECT_TRUE(RunConfig::from_string("", "e.toml").branches.at.empty());
    // the jobs of a snapshot follow it
    SnapshotEntry e;
    e.file = "snapshots/01_gamma_1.0000e-02.gfsnap";
    e.state_hash = kHash;
    e.target_strain = 0.01;
    auto kinds_of = [&](const RunConfig& cfg) {
        std::vector<BranchKind> k;
        for (const BranchJob& j : snapshot_jobs("run", e, all_branch_kinds(), cfg))
            k.push_back(j.spec.kind);
        return k;
    };
    EXPECT_EQ(kinds_of(c),
              (std::vector<BranchKind>{BranchKind::OscillatoryShear, BranchKind::OscillatoryBulk,
                                       BranchKind::OscillatorySimpleShear}));
    e.target_strain = 0.3;
    EXPECT_EQ(kinds_of(c), all_branch_kinds());
    EXPECT_THAT(error_of("[branches.at]\nrelaxation = [0.5]\n"),
                HasSubstr("branches.at.relaxation[0] = 0.5: not one of snapshots.strains"));
    EXPECT_THAT(error_of("[branches.at]\ncreeep = [0.0]\n"),
                HasSubstr("unknown key 'branches.at.creeep'"));
    EXPECT_THAT(error_of("[branches]\nat = 3\n"), HasSubstr("[branches.at] must be a table"));
    EXPECT_THAT(error_of("[branches.at]\nrelaxation = \"all\"\n"),
                HasSubstr("branches.at.relaxation must be an array of numbers"));
}

TEST(BranchConfig, SettingsOverrideKeysAndAreValidated) {
    const RunConfig c = RunConfig::from_string("[system]\nn = 123\n", "c.toml");
    const RunConfig d = c.with_settings(
        {"branches.relaxation_time=5700", "branches.relaxation_start_velocity=\"streaming\""},
        "--set");
    EXPECT_EQ(d.branches.relaxation_time, 5700.0);
    EXPECT_EQ(d.branches.relaxation_start_velocity, "streaming");
    EXPECT_EQ(d.system.n, 123u);  // everything else kept
    auto error = [&](const std::string& s) {
        try {
            (void)c.with_settings({s}, "--set");
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    EXPECT_THAT(error("relaxation_time=1"), HasSubstr("expected section.key=value"));
    EXPECT_THAT(error("branches.relaxation_time"), HasSubstr("expected section.key=value"));
    EXPECT_THAT(error("branches.relaxation_time=-1"), HasSubstr("branches.relaxation_time = -1"));
    EXPECT_THAT(error("branches.nope=1"), HasSubstr("unknown key 'branches.nope'"));
}

TEST(BranchSpec, DamagedSpecsAreRejected) {
    const RunConfig c = RunConfig::from_string("", "empty.toml");
    std::string j = make_spec(BranchKind::Relaxation, c, "p", kHash).to_json();
    const auto at = j.find("\"samples\": 200");
    ASSERT_NE(at, std::string::npos);
    std::string edited = j;
    edited.replace(at, 14, "\"samples\": 201");
    EXPECT_THROW(BranchSpec::from_json(edited, "spec.json"), Error);  // spec_hash mismatch
    EXPECT_THROW(BranchSpec::from_json(j.substr(0, j.size() / 2), "spec.json"), Error);
    EXPECT_THROW(BranchSpec::from_json("{\"kind\": \"creep\"}", "spec.json"), Error);
}

TEST(BranchSpec, KindListsParse) {
    EXPECT_EQ(parse_kinds({"relaxation,oscillatory-bulk", "relaxation"}, "--kinds"),
              (std::vector<BranchKind>{BranchKind::Relaxation, BranchKind::OscillatoryBulk}));
    EXPECT_THROW(parse_kinds({"relax"}, "--kinds"), Error);
}

TEST(BranchStages, WholeStepsAndLogSpacedRelaxationSamples) {
    EXPECT_EQ(whole_steps(5.7e3, 1.4e-3), 4071429u);  // 4071428.57… → rounded up
    EXPECT_EQ(whole_steps(1.0, 0.1), 10u);
    EXPECT_EQ(whole_steps(0.3, 0.1), 3u);  // 2.9999999999999996 is 3
    const auto s = relaxation_sample_steps({5.7e3, 200}, 1.4e-3);
    ASSERT_GE(s.size(), 150u);
    EXPECT_LE(s.size(), 201u);
    EXPECT_EQ(s.front(), 0u);
    EXPECT_EQ(s[1], 1u);
    EXPECT_EQ(s.back(), 4071429u);
    for (std::size_t k = 1; k < s.size(); ++k) EXPECT_LT(s[k - 1], s[k]);
    // log-spaced: past the integer-rounding region the ratio is constant, n^(1/199)
    const double ratio = std::pow(4071429.0, 1.0 / 199.0);
    EXPECT_NEAR(static_cast<double>(s[s.size() - 2]) / static_cast<double>(s[s.size() - 3]), ratio,
                1e-3);
    // fewer steps than samples: every step once
    const auto few = relaxation_sample_steps({5.0, 200}, 1.0);
    EXPECT_EQ(few, (std::vector<std::uint64_t>{0, 1, 2, 3, 4, 5}));
}

TEST(FaultHook, RulesSelectKindStemAndAttempts) {
    EXPECT_EQ(fault_for("", BranchKind::Relaxation, "00_gamma", 1), Fault::None);
    EXPECT_EQ(fault_for("crash:relaxation", BranchKind::Relaxation, "00_gamma", 5), Fault::Crash);
    EXPECT_EQ(fault_for("crash:relaxation", BranchKind::OscillatoryBulk, "00_gamma", 1),
              Fault::None);
    EXPECT_EQ(fault_for("crash:relaxation:1", BranchKind::Relaxation, "00", 1), Fault::Crash);
    EXPECT_EQ(fault_for("crash:relaxation:1", BranchKind::Relaxation, "00", 2), Fault::None);
    EXPECT_EQ(fault_for("hang:*@01_gamma", BranchKind::OscillatoryShear, "01_gamma_1e-3", 1),
              Fault::Hang);
    EXPECT_EQ(fault_for("hang:*@01_gamma", BranchKind::OscillatoryShear, "02_gamma_1e-3", 1),
              Fault::None);
    EXPECT_EQ(fault_for("fail:oscillatory-bulk,crash:*", BranchKind::OscillatoryBulk, "x", 1),
              Fault::Fail);
    EXPECT_THROW(fault_for("explode:relaxation", BranchKind::Relaxation, "x", 1), Error);
    EXPECT_THROW(fault_for("crash", BranchKind::Relaxation, "x", 1), Error);
    EXPECT_THROW(fault_for("crash:relaxation:0", BranchKind::Relaxation, "x", 1), Error);
}
