// Run configuration: validation messages name the key, defaults resolve, to_toml round-trips.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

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
}  // namespace

TEST(Config, DefaultsAreThePapers) {
    const RunConfig c = RunConfig::from_string("", "empty.toml");
    EXPECT_EQ(c.material.params.kn, 2.2);
    EXPECT_EQ(c.material.params.mu, 0.7);
    EXPECT_EQ(c.shear.dt, 1.4e-3);
    EXPECT_EQ(c.preparation.dt, 1.4e-2);
    ASSERT_EQ(c.snapshot_strains.size(), 19u);
    EXPECT_EQ(c.snapshot_strains.front(), 0.0);
    EXPECT_DOUBLE_EQ(c.snapshot_strains[1], 1e-4);
    EXPECT_EQ(c.snapshot_strains.back(), 0.3);
    for (std::size_t k = 2; k < c.snapshot_strains.size(); ++k)  // log-spaced: constant ratio
        EXPECT_NEAR(c.snapshot_strains[k] / c.snapshot_strains[k - 1],
                    c.snapshot_strains[2] / c.snapshot_strains[1], 1e-12);
    EXPECT_EQ(c.preparation_law().params.mu, 0.0);
    EXPECT_EQ(c.preparation_law().params.kt, 0.0);
}

TEST(Config, InertialNumberGivesTheRate) {
    const RunConfig c =
        RunConfig::from_string("[shear]\ninertial_number = 1e-3\nsigma_yy = 1e-4\n", "c.toml");
    EXPECT_DOUBLE_EQ(c.shear.rate, 1e-3 * std::sqrt(1e-4));  // γ̇ = I sqrt(P/ρ)/d̄
}

TEST(Config, ResolvedTomlRoundTrips) {
    const RunConfig c = RunConfig::from_string(
        "[system]\nn = 300\nseed = 9\n[shear]\ninertial_number = 2e-3\n[snapshots]\nstrains = [0, "
        "0.01, 0.2]\n",
        "c.toml");
    const RunConfig d = RunConfig::from_string(c.to_toml(), "resolved.toml");
    // the resolved file re-resolves to itself (the first resolution only adds a comment about
    // where the rate came from)
    EXPECT_EQ(RunConfig::from_string(d.to_toml(), "again.toml").to_toml(), d.to_toml());
    EXPECT_EQ(d.system.n, 300u);
    EXPECT_EQ(d.system.seed, 9u);
    EXPECT_EQ(d.shear.rate, c.shear.rate);
    EXPECT_EQ(d.snapshot_strains, c.snapshot_strains);
}

TEST(Config, DifferencesNameTheKeysWhoseResolvedValuesDiffer) {
    const RunConfig a = RunConfig::from_string("[system]\nseed = 3\n[shear]\nrate = 1e-4\n", "a");
    EXPECT_TRUE(a.differences(a).empty());
    // the same resolved values written otherwise: no difference (a rate given through I gives a
    // comment in the resolved file, not another value)
    const RunConfig same = RunConfig::from_string(
        "[shear]\nrate = 0.0001\n[system]\nseed = 3\nn = 1000\n[output]\ncheckpoint_minutes = 10\n",
        "same");
    EXPECT_TRUE(a.differences(same).empty());
    const RunConfig i = RunConfig::from_string("[shear]\ninertial_number = 2e-3\n", "i");
    RunConfig r = RunConfig::from_string("", "r");
    r.shear.rate = i.shear.rate;
    EXPECT_TRUE(i.differences(r).empty());

    const RunConfig b = RunConfig::from_string(
        "[system]\nseed = 4\n[shear]\nrate = 2e-4\n[branches]\nkinds = []\n", "b");
    const auto d = a.differences(b);
    ASSERT_EQ(d.size(), 3u);
    EXPECT_EQ(d[0].key, "system.seed");
    EXPECT_EQ(d[0].mine, "3");
    EXPECT_EQ(d[0].theirs, "4");
    EXPECT_EQ(d[1].key, "shear.rate");
    EXPECT_EQ(d[1].theirs, "0.00020000000000000001");
    EXPECT_EQ(d[2].key, "branches.kinds");
    EXPECT_EQ(d[2].theirs, "[]");
}

TEST(Config, CheckpointMinutes) {
    EXPECT_EQ(RunConfig::from_string("", "c").output.checkpoint_minutes, 10.0);
    EXPECT_EQ(
        RunConfig::from_string("[output]\ncheckpoint_minutes = 0\n", "c").output.checkpoint_minutes,
        0.0);
    EXPECT_THAT(error_of("[output]\ncheckpoint_minutes = -1\n"),
                HasSubstr("output.checkpoint_minutes = -1: must be in [0, 1e6] (0: none)"));
}

TEST(Config, EachBadKeyHasItsOwnMessage) {
    EXPECT_THAT(error_of("[shear]\nrat = 1e-5\n"), HasSubstr("unknown key 'shear.rat'"));
    EXPECT_THAT(error_of("[sheer]\n"), HasSubstr("unknown section or key 'sheer'"));
    EXPECT_THAT(error_of("[material]\nkn = -1\n"), HasSubstr("material.kn = -1: must be > 0"));
    EXPECT_THAT(error_of("[material]\nmu = -0.1\n"),
                HasSubstr("material.mu = -0.10000000000000001: must be >= 0"));
    EXPECT_THAT(error_of("[material]\nlaw = \"lj\"\n"), HasSubstr("material.law = \"lj\""));
    EXPECT_THAT(error_of("[material]\nkinematics = \"x\"\n"), HasSubstr("material.kinematics"));
    EXPECT_THAT(error_of("[shear]\ndt = 0\n"), HasSubstr("shear.dt = 0: must be > 0"));
    EXPECT_THAT(error_of("[preparation]\ndt = -1\n"), HasSubstr("preparation.dt = -1"));
    EXPECT_THAT(error_of("[shear]\nrate = 1e-5\ninertial_number = 1e-3\n"),
                HasSubstr("either shear.rate or shear.inertial_number"));
    EXPECT_THAT(error_of("[system]\nn = 2\n"), HasSubstr("system.n = 2"));
    EXPECT_THAT(error_of("[system]\nn = \"many\"\n"), HasSubstr("system.n must be an integer"));
    EXPECT_THAT(error_of("[snapshots]\nstrains = [0.1, 0.01]\n"),
                HasSubstr("snapshots.strains[1] = 0.01: must be greater than the previous strain"));
    EXPECT_THAT(error_of("[snapshots]\nstrains = [0.5]\n"),
                HasSubstr("snapshots.strains[0] = 0.5"));
    EXPECT_THAT(error_of("[system\nn = 3\n"), HasSubstr("cfg.toml: line 1: TOML syntax error"));
    EXPECT_THAT(error_of("[preparation]\nphi_compact = 0.1\n"),
                HasSubstr("preparation.phi_compact"));
    EXPECT_THAT(error_of("[output]\nthermo_every = 0\n"), HasSubstr("output.thermo_every = 0"));
}
