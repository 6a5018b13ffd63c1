// Run configuration: validation messages name the key, defaults resolve, to_toml round-trips.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <set>

#include "engine/Error.hpp"
#include "io/TextFile.hpp"
#include "run/RunConfig.hpp"
#include "tests/TypedLaws.hpp"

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
    EXPECT_EQ(c.material.law, ContactLawSpec(HertzHistory::Params{2.2, 1.81, 99.8, 94.2, 0.7}));
    EXPECT_EQ(c.shear.dt, 1.4e-3);
    EXPECT_EQ(c.preparation.dt, 1.4e-2);
    ASSERT_EQ(c.snapshot_strains.size(), 19u);
    EXPECT_EQ(c.snapshot_strains.front(), 0.0);
    EXPECT_DOUBLE_EQ(c.snapshot_strains[1], 1e-4);
    EXPECT_EQ(c.snapshot_strains.back(), 0.3);
    for (std::size_t k = 2; k < c.snapshot_strains.size(); ++k)  // log-spaced: constant ratio
        EXPECT_NEAR(c.snapshot_strains[k] / c.snapshot_strains[k - 1],
                    c.snapshot_strains[2] / c.snapshot_strains[1], 1e-12);
    EXPECT_EQ(c.preparation_law(), ContactLawSpec(HertzHistory::Params{2.2, 0.0, 99.8, 94.2, 0.0}));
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

// [material] for every registered law: its keys, and only its keys, are read and written back.
template <class L>
class ConfigLaw : public ::testing::Test {};
TYPED_TEST_SUITE(ConfigLaw, test::AllLaws, test::LawName);

TYPED_TEST(ConfigLaw, EveryParameterIsReadAndWrittenBack) {
    using L = TypeParam;
    typename L::Params expected{};
    std::string text = "[material]\nlaw = \"" + std::string(L::name) + "\"\n";
    for (const auto& e : L::params) {  // a distinct value inside the allowed range
        double& v = expected.*e.field;
        v = std::min(e.info.max, 0.7 * v + 0.013 * static_cast<double>(&e - L::params.data() + 1));
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.17g", v);
        text += std::string(e.info.key) + " = " + buf + "\n";
    }
    const RunConfig c = RunConfig::from_string(text, "law.toml");
    EXPECT_EQ(c.material.law, ContactLawSpec(expected));
    const std::string toml = c.to_toml();
    EXPECT_THAT(toml, HasSubstr("law = \"" + std::string(L::name) + "\""));
    EXPECT_EQ(RunConfig::from_string(toml, "resolved.toml").material.law, c.material.law);
    // the preparation's law is the same law without friction
    typename L::Params prep = expected;
    prep.kt = 0.0;
    prep.mu = 0.0;
    EXPECT_EQ(c.preparation_law(), ContactLawSpec(prep));
}

TYPED_TEST(ConfigLaw, KeysOfOtherLawsAndValuesOutOfRangeAreNamed) {
    using L = TypeParam;
    const std::string head = "[material]\nlaw = \"" + std::string(L::name) + "\"\n";
    std::set<std::string> own;
    for (const auto& e : L::params) own.insert(e.info.key);
    Laws::for_each([&](auto other) {
        for (const auto& e : decltype(other)::type::params) {
            if (own.count(e.info.key)) continue;
            EXPECT_THAT(error_of(head + e.info.key + " = 0.5\n"),
                        HasSubstr(std::string("material.") + e.info.key +
                                  " is not a parameter of law \"" + L::name + "\""));
        }
    });
    for (const auto& e : L::params)
        EXPECT_THAT(error_of(head + e.info.key + " = -1\n"),
                    HasSubstr(std::string("material.") + e.info.key + " = -1: must be " +
                              range_text(e.info)));
}

TEST(Config, DocsListEveryLawAndItsKeys) {
    // docs/config.md holds the table `grainfork laws --markdown` prints, between its markers
    const std::string doc = read_text(std::string(GRAINFORK_SOURCE_DIR) + "/docs/config.md");
    const std::string begin = "<!-- contact-laws: begin -->\n", end = "<!-- contact-laws: end -->";
    const auto a = doc.find(begin), b = doc.find(end);
    ASSERT_NE(a, std::string::npos);
    ASSERT_NE(b, std::string::npos);
    EXPECT_EQ(doc.substr(a + begin.size(), b - a - begin.size()), contact_laws_markdown() + "\n")
        << "regenerate the table with: grainfork laws --markdown";
    for (const std::string& name : law_names())
        EXPECT_THAT(contact_laws_markdown(), HasSubstr("`law = \"" + name + "\"`"));
}
