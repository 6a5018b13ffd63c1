// [branches] of the run configuration, branch specs, content hashes and the fault test hook.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "branches/BranchJobs.hpp"
#include "branches/BranchSpec.hpp"
#include "branches/FaultHook.hpp"
#include "engine/Error.hpp"
#include "kinds/KindRegistry.hpp"
#include "kinds/Oscillation.hpp"
#include "kinds/Relaxation.hpp"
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
const BranchKind& kind(const std::string& name) {
    return find_kind(name, "test");
}
double real(const RunConfig& c, const std::string& key) {
    return real_param(c.branches.params, key);
}
std::uint64_t count(const RunConfig& c, const std::string& key) {
    return count_param(c.branches.params, key);
}
}  // namespace

TEST(BranchConfig, DefaultsAreThePapers) {
    const RunConfig c = RunConfig::from_string("", "empty.toml");
    const auto& b = c.branches;
    EXPECT_EQ(b.kinds, (std::vector<std::string>{"oscillatory-shear", "oscillatory-bulk",
                                                 "oscillatory-simple-shear", "relaxation"}));
    EXPECT_EQ(real(c, "amplitude"), 2e-7);
    EXPECT_EQ(real(c, "period"), 7.1e-4);
    EXPECT_EQ(count(c, "cycles"), 40u);
    EXPECT_EQ(count(c, "fit_cycles"), 10u);
    EXPECT_EQ(real(c, "dt_oscillation"), 1.4e-5);
    EXPECT_EQ(real(c, "relaxation_time"), 5.7e3);
    EXPECT_EQ(count(c, "relaxation_samples"), 200u);
    EXPECT_EQ(b.jobs, 0u);
    EXPECT_EQ(b.retries, 1u);
    EXPECT_EQ(b.timeout_seconds, 0.0);
    // 40 cycles of 7.1e-4 at 1.4e-5: 2028.57… → 2029 whole steps
    EXPECT_EQ(OscillationParams::from(c.branches.params).steps(), 2029u);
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
    EXPECT_EQ(real(d, "amplitude"), 1e-6);
    EXPECT_EQ(count(d, "cycles"), 20u);
    EXPECT_EQ(count(d, "fit_cycles"), 5u);
    EXPECT_EQ(real(d, "relaxation_time"), 200.0);
    EXPECT_EQ(count(d, "relaxation_samples"), 50u);
    EXPECT_EQ(d.branches.jobs, 3u);
    EXPECT_EQ(d.branches.retries, 2u);
    EXPECT_EQ(d.branches.timeout_seconds, 600.0);
    // an empty list is allowed: no branches
    EXPECT_TRUE(
        RunConfig::from_string("[branches]\nkinds = []\n", "c.toml").branches.kinds.empty());
}

TEST(BranchConfig, EachBadKeyHasItsOwnMessage) {
    EXPECT_THAT(error_of("[branches]\nperiodd = 1\n"), HasSubstr("unknown key 'branches.periodd'"));
    EXPECT_THAT(error_of("[branches]\nkinds = [\"squeeze\"]\n"),
                HasSubstr("branches.kinds[0] = \"squeeze\": must be one of oscillatory-shear"));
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

TEST(BranchSpec, HashAddressesContentOnly) {
    const RunConfig c = RunConfig::from_string("", "empty.toml");
    const BranchSpec a = make_spec(kind("oscillatory-shear"), c, "p", kHash);
    BranchSpec b = a;
    b.params["amplitude"] = 2 * real_param(a.params, "amplitude");
    EXPECT_NE(a.spec_hash(), b.spec_hash());
    b = a;
    b.kind = &kind("oscillatory-bulk");
    EXPECT_NE(a.spec_hash(), b.spec_hash());
    // a relaxation does not depend on the oscillation parameters, and vice versa
    RunConfig other = c;
    other.branches.params["amplitude"] = 1e-3;
    const BranchSpec r = make_spec(kind("relaxation"), c, "p", kHash);
    EXPECT_EQ(make_spec(kind("relaxation"), other, "p", kHash).spec_hash(), r.spec_hash());
    BranchSpec r2 = r;
    r2.params["relaxation_time"] = 1.0;
    EXPECT_NE(r.spec_hash(), r2.spec_hash());
    // the hash of a default spec is pinned: changing the canonical form invalidates every
    // stored result, so it must be a deliberate change (bump the tag in BranchSpec.cpp)
    EXPECT_EQ(a.spec_hash().size(), 64u);
    const std::pair<const char*, const char*> pinned[] = {
        {"oscillatory-shear", "1e810f610e4c96105a5545cd5e8ff70574f6866244e9047fccf2ca630cc98ad8"},
        {"oscillatory-bulk", "431066f41b412646e2946aa0b8f3e8267b83f5de09d039a81402a91fe8cfea05"},
        {"oscillatory-simple-shear",
         "bff7dd96d81c511bd7284295637eb1f8592198f2bfff334e8078de5cf435184b"},
        {"relaxation", "cbcc4a38ad2044fec86ae8f580c7ccc71c3d62386b3e529733ebafd3df0c0b21"},
    };
    // (the relaxation and oscillatory-shear values were also computed independently: SHA-256 of
    // the tag + {"kind":"relaxation","params":{"duration":5700.0,"samples":200}} etc.)
    // With frames off every kind keeps the address it had before frames existed ...
    const RunConfig off = RunConfig::from_string("[branches]\nframes = []\n", "off.toml");
    for (const auto& [k, h] : pinned)
        EXPECT_EQ(make_spec(kind(k), off, "p", kHash).spec_hash(), h) << k;
    // ... and so does every kind but the relaxation by default, which saves the paper's t_A,
    // t_B, t_C (a deliberate change: {"frames":[375.4165969614158,750.8331939228316,
    // 15767.497072379463],"kind":"relaxation",...}, 1e2, 2e2, 4.2e3 × t_N = 3.754165969614158)
    for (const auto& [k, h] : pinned) {
        if (std::string(k) != "relaxation") {
            EXPECT_EQ(make_spec(kind(k), c, "p", kHash).spec_hash(), h) << k;
        }
    }
    EXPECT_EQ(make_spec(kind("relaxation"), c, "p", kHash).spec_hash(),
              "097e6ae45a4165df8d15293e4073904d2b973e576463b92bde3e64a63c9ae6cb");
}

TEST(BranchSpec, RelaxationStartVelocityIsPartOfTheSpecOnlyWhenNotTheDefault) {
    const RunConfig c = RunConfig::from_string("", "empty.toml");
    EXPECT_EQ(name_param(c.branches.params, "relaxation_start_velocity"), "non-affine");
    const BranchSpec plain = make_spec(kind("relaxation"), c, "p", kHash);
    EXPECT_EQ(RelaxationParams::from(plain.params).start, "non-affine");
    EXPECT_EQ(plain.to_json().find("start_velocity"), std::string::npos);
    const RunConfig s = RunConfig::from_string(
        "[branches]\nrelaxation_start_velocity = \"streaming\"\n", "streaming.toml");
    const BranchSpec streaming = make_spec(kind("relaxation"), s, "p", kHash);
    EXPECT_EQ(RelaxationParams::from(streaming.params).start, "streaming");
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
        std::vector<std::string> k;
        for (const BranchJob& j : snapshot_jobs("run", e, branch_kinds(), cfg))
            k.push_back(j.spec.kind->name);
        return k;
    };
    EXPECT_EQ(kinds_of(c), (std::vector<std::string>{"oscillatory-shear", "oscillatory-bulk",
                                                     "oscillatory-simple-shear", "creep"}));
    e.target_strain = 0.3;
    std::vector<std::string> every;
    for (const BranchKind* k : branch_kinds()) every.push_back(k->name);
    EXPECT_EQ(kinds_of(c), every);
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
    EXPECT_EQ(real(d, "relaxation_time"), 5700.0);
    EXPECT_EQ(name_param(d.branches.params, "relaxation_start_velocity"), "streaming");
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
    std::string j = make_spec(kind("relaxation"), c, "p", kHash).to_json();
    const auto at = j.find("\"samples\": 200");
    ASSERT_NE(at, std::string::npos);
    std::string edited = j;
    edited.replace(at, 14, "\"samples\": 201");
    EXPECT_THROW(BranchSpec::from_json(edited, "spec.json"), Error);  // spec_hash mismatch
    EXPECT_THROW(BranchSpec::from_json(j.substr(0, j.size() / 2), "spec.json"), Error);
    EXPECT_THROW(BranchSpec::from_json("{\"kind\": \"squeeze\"}", "spec.json"), Error);
}

TEST(BranchSpec, KindListsParse) {
    EXPECT_EQ(parse_kinds({"relaxation,oscillatory-bulk", "relaxation"}, "--kinds"),
              (std::vector<const BranchKind*>{&kind("relaxation"), &kind("oscillatory-bulk")}));
    EXPECT_THROW(parse_kinds({"relax"}, "--kinds"), Error);
}

TEST(BranchStages, WholeStepsAndLogSpacedRelaxationSamples) {
    EXPECT_EQ(whole_steps(5.7e3, 1.4e-3), 4071429u);  // 4071428.57… → rounded up
    EXPECT_EQ(whole_steps(1.0, 0.1), 10u);
    EXPECT_EQ(whole_steps(0.3, 0.1), 3u);  // 2.9999999999999996 is 3
    const auto s = relaxation_sample_steps({5.7e3, 200, "non-affine"}, 1.4e-3);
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
    const auto few = relaxation_sample_steps({5.0, 200, "non-affine"}, 1.0);
    EXPECT_EQ(few, (std::vector<std::uint64_t>{0, 1, 2, 3, 4, 5}));
}

TEST(FaultHook, RulesSelectKindStemAndAttempts) {
    EXPECT_EQ(fault_for("", kind("relaxation"), "00_gamma", 1), Fault::None);
    EXPECT_EQ(fault_for("crash:relaxation", kind("relaxation"), "00_gamma", 5), Fault::Crash);
    EXPECT_EQ(fault_for("crash:relaxation", kind("oscillatory-bulk"), "00_gamma", 1), Fault::None);
    EXPECT_EQ(fault_for("crash:relaxation:1", kind("relaxation"), "00", 1), Fault::Crash);
    EXPECT_EQ(fault_for("crash:relaxation:1", kind("relaxation"), "00", 2), Fault::None);
    EXPECT_EQ(fault_for("hang:*@01_gamma", kind("oscillatory-shear"), "01_gamma_1e-3", 1),
              Fault::Hang);
    EXPECT_EQ(fault_for("hang:*@01_gamma", kind("oscillatory-shear"), "02_gamma_1e-3", 1),
              Fault::None);
    EXPECT_EQ(fault_for("fail:oscillatory-bulk,crash:*", kind("oscillatory-bulk"), "x", 1),
              Fault::Fail);
    EXPECT_THROW(fault_for("explode:relaxation", kind("relaxation"), "x", 1), Error);
    EXPECT_THROW(fault_for("crash", kind("relaxation"), "x", 1), Error);
    EXPECT_THROW(fault_for("crash:relaxation:0", kind("relaxation"), "x", 1), Error);
}
