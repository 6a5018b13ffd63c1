// Run configuration: validation messages name the key, defaults resolve, to_toml round-trips.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>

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
    // MODEL.md §7.5's 19 strains (0 and 18 log-spaced from 1e-4 to 0.3) and the paper's named
    // 7.5e-5, 1.5e-3 and 0.15
    ASSERT_EQ(c.snapshot_strains.size(), 22u);
    EXPECT_EQ(c.snapshot_strains.front(), 0.0);
    EXPECT_EQ(c.snapshot_strains[1], 7.5e-5);
    EXPECT_EQ(c.snapshot_strains.back(), 0.3);
    EXPECT_TRUE(std::is_sorted(c.snapshot_strains.begin(), c.snapshot_strains.end()));
    std::vector<double> log_spaced;
    for (double g : c.snapshot_strains)
        if (g != 0.0 && g != 7.5e-5 && g != 1.5e-3 && g != 0.15) log_spaced.push_back(g);
    ASSERT_EQ(log_spaced.size(), 18u);
    EXPECT_DOUBLE_EQ(log_spaced.front(), 1e-4);
    for (std::size_t k = 1; k < log_spaced.size(); ++k)  // log-spaced: constant ratio
        EXPECT_NEAR(log_spaced[k] / log_spaced[k - 1], log_spaced[1] / log_spaced[0], 1e-12);
    for (double g : {1.5e-3, 0.15})
        EXPECT_EQ(std::count(c.snapshot_strains.begin(), c.snapshot_strains.end(), g), 1) << g;
    EXPECT_EQ(c.preparation_law(), ContactLawSpec(HertzHistory::Params{2.2, 0.0, 99.8, 94.2, 0.0}));
}

TEST(Config, InertialNumberGivesTheRate) {
    const RunConfig c =
        RunConfig::from_string("[shear]\ninertial_number = 1e-3\nsigma_yy = 1e-4\n", "c.toml");
    EXPECT_DOUBLE_EQ(c.shear.rate, 1e-3 * std::sqrt(1e-4));  // γ̇ = I sqrt(P/ρ)/d̄
}

// The paper's I labels (its Table 2, the three 10x typos of the σ_yy = 1e-4 column corrected
// from its text and captions) give its listed rates, within 0.5% (the tolerance; the
// factor 1.917 meets both columns within 0.06%).
TEST(Config, PaperInertialNumberGivesThePapersRates) {
    const double labels[5] = {5e-3, 1e-3, 5e-4, 1e-4, 5e-5};
    const double rates_1e4[5] = {2.625e-5, 5.25e-6, 2.625e-6, 5.25e-7, 2.625e-7};
    const double rates_18e4[5] = {3.5e-5, 7e-6, 3.5e-6, 7e-7, 3.5e-7};
    for (int k = 0; k < 5; ++k) {
        for (auto [syy, rate] : {std::pair{1.014e-4, rates_1e4[k]}, {1.8e-4, rates_18e4[k]}}) {
            char text[128];
            std::snprintf(text, sizeof text,
                          "[shear]\npaper_inertial_number = %.17g\nsigma_yy = %.17g\n", labels[k],
                          syy);
            const RunConfig c = RunConfig::from_string(text, "c.toml");
            EXPECT_NEAR(c.shear.rate / rate, 1.0, 5e-3) << labels[k] << " at " << syy;
            EXPECT_NEAR(c.shear.rate / rate, 1.0, 6e-4) << labels[k] << " at " << syy;
            EXPECT_EQ(c.shear.paper_inertial_number, labels[k]);
            EXPECT_EQ(c.shear.inertial_number, 0.0);
            // the formula's I of that rate is the label / 1.917
            EXPECT_NEAR(c.shear.rate / std::sqrt(syy), labels[k] / 1.917, 1e-15);
        }
    }
    // the resolved file gives the rate and says where it came from
    const RunConfig c = RunConfig::from_string("[shear]\npaper_inertial_number = 5e-3\n", "c");
    EXPECT_THAT(c.to_toml(), HasSubstr("# from paper_inertial_number = 0.005"));
    EXPECT_EQ(RunConfig::from_string(c.to_toml(), "r").shear.rate, c.shear.rate);
    EXPECT_THAT(error_of("[shear]\npaper_inertial_number = 5e-3\nrate = 1e-5\n"),
                HasSubstr("give one of shear.rate, shear.inertial_number and "
                          "shear.paper_inertial_number"));
    EXPECT_THAT(error_of("[shear]\npaper_inertial_number = 5e-3\ninertial_number = 1e-3\n"),
                HasSubstr("not several"));
    EXPECT_THAT(error_of("[shear]\npaper_inertial_number = -1\n"),
                HasSubstr("shear.paper_inertial_number = -1: must be > 0"));
}

TEST(Config, ResolvedConfigStatesTheTimeUnits) {
    const RunConfig c = RunConfig::from_string("", "c.toml");
    const std::string t = c.to_toml();
    EXPECT_THAT(t, HasSubstr("[units]"));
    EXPECT_THAT(t, HasSubstr("time_unit = \"tau\""));
    // t_N = 2π sqrt((π/4)/2.2) = 3.7542 τ
    const auto tn = t.find("t_N = ");
    ASSERT_NE(tn, std::string::npos);
    EXPECT_NEAR(std::stod(t.substr(tn + 6)), 3.7542, 1e-4);
    EXPECT_THAT(t, HasSubstr("t_N_mass = 0.78539816339744"));
    EXPECT_THAT(t, HasSubstr("mixture_mean_mass = 0.8072"));
    // derived: read back, and ignored (a stale value after a change of K_N does no harm)
    const RunConfig d = RunConfig::from_string(t + "\n", "resolved.toml");
    EXPECT_EQ(d.to_toml(), t);
    const RunConfig e = d.with_settings({"material.kn=8.8"}, "--set");
    EXPECT_THAT(e.to_toml(), HasSubstr("t_N = 1.87"));  // half of 3.754: sqrt(1/4)
    EXPECT_THAT(error_of("[units]\ntime = \"s\"\n"), HasSubstr("unknown key 'units.time'"));
    EXPECT_THAT(error_of("[units]\nt_N = \"x\"\n"), HasSubstr("units.t_N"));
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
                HasSubstr("give one of shear.rate, shear.inertial_number"));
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

// Every run config shipped in examples/ (a file with a [system] section: the campaign files are
// checked by CampaignTest) is valid, and the reproduction runs spell out MODEL.md's 19 strains.
TEST(Config, ExampleRunConfigsAreValid) {
    namespace fs = std::filesystem;
    std::size_t checked = 0;
    for (const auto& e :
         fs::recursive_directory_iterator(fs::path(GRAINFORK_SOURCE_DIR) / "examples")) {
        if (e.path().extension() != ".toml") continue;
        if (read_text(e.path()).find("[system]") == std::string::npos) continue;
        EXPECT_NO_THROW(RunConfig::from_file(e.path())) << e.path();
        ++checked;
    }
    EXPECT_GE(checked,
              14u);  // quickstart, 10 paper conditions, reduced/base and the reproduction runs
    for (const char* f : {"reduced/n2000.toml", "reduced/n2000_tN.toml"}) {
        const RunConfig c = RunConfig::from_file(fs::path(GRAINFORK_SOURCE_DIR) / "examples" / f);
        EXPECT_EQ(c.snapshot_strains.size(), 19u) << f;
        EXPECT_EQ(c.system.n, 2000u) << f;
    }
}

TEST(Config, EventsAreOffByDefaultAndRoundTrip) {
    const RunConfig d = RunConfig::from_string("", "c");
    EXPECT_FALSE(d.events.enabled());
    EXPECT_FALSE(d.events.rewinds());
    const RunConfig c = RunConfig::from_string(
        "[events]\nevery = 50\ndrop_absolute = 1e-6\ndrop_relative = 0.02\npeak_fraction = 0.1\n"
        "ke_factor = 8\nke_window = 11\nz_levels = [3.0, 3.5]\nrewind_peak = true\n"
        "rewind_largest = 5\nrewind_above = 2e-6\nrewind_before_steps = 300\n"
        "rewind_after = true\nrewind_after_steps = 40\nkeyframe_every = 5000\n"
        "kinds = [\"oscillatory-shear\"]\n",
        "c");
    EXPECT_EQ(c.events.detect.every, 50u);
    EXPECT_EQ(c.events.detect.z_levels, (std::vector<double>{3.0, 3.5}));
    EXPECT_TRUE(c.events.rewind_peak);
    EXPECT_TRUE(c.events.rewind_after);
    const RunConfig back = RunConfig::from_string(c.to_toml(), "resolved");
    EXPECT_EQ(back.events.detect, c.events.detect);
    EXPECT_EQ(back.to_toml(), c.to_toml());
    EXPECT_EQ(back.events.keyframe_every, 5000u);
    EXPECT_EQ(back.events.rewind_after_steps, 40u);
    EXPECT_EQ(back.events.rewind_above, 2e-6);
    EXPECT_EQ(back.events.kinds, std::vector<std::string>{"oscillatory-shear"});
}

TEST(Config, EventKeysOutOfRangeAndUnknownAreNamed) {
    const std::string on = "[events]\nevery = 10\n";
    EXPECT_THAT(error_of("[events]\nevry = 10\n"), HasSubstr("unknown key 'events.evry'"));
    EXPECT_THAT(error_of(on + "drop_relative = 1.5\n"),
                HasSubstr("events.drop_relative = 1.5: must be in [0, 1) (0: off)"));
    EXPECT_THAT(error_of(on + "drop_absolute = -1\n"),
                HasSubstr("events.drop_absolute = -1: must be >= 0 (0: off)"));
    EXPECT_THAT(error_of(on + "drop_relative = 0\n"),
                HasSubstr("events.drop_absolute = 0 and events.drop_relative = 0"));
    EXPECT_THAT(error_of(on + "peak_fraction = 1\n"),
                HasSubstr("events.peak_fraction = 1: must be in (0, 1)"));
    EXPECT_THAT(error_of(on + "ke_factor = 0.5\n"),
                HasSubstr("events.ke_factor = 0.5: must be 0 (off) or in (1, 1e12]"));
    EXPECT_THAT(error_of(on + "ke_window = 2\n"),
                HasSubstr("events.ke_window = 2: must be in [3, 100001] samples"));
    EXPECT_THAT(error_of(on + "z_levels = [3.0, 2.0]\n"),
                HasSubstr("events.z_levels[1] = 2: must be greater than the previous level"));
    EXPECT_THAT(error_of(on + "z_levels = [13]\n"),
                HasSubstr("events.z_levels[0] = 13: must be in (0, 12]"));
    EXPECT_THAT(error_of(on + "rewind_above = -2\n"), HasSubstr("events.rewind_above = -2"));
    EXPECT_THAT(error_of(on + "rewind_before_strain = 0.5\n"),
                HasSubstr("events.rewind_before_strain = 0.5: must be in [0, shear.gamma_max)"));
    EXPECT_THAT(error_of(on + "rewind_peak = 1\n"),
                HasSubstr("events.rewind_peak must be true or false"));
    EXPECT_THAT(error_of("[events]\nrewind_largest = 5\n"),
                HasSubstr("switches the detectors off: set events.every >= 1"));
    EXPECT_THAT(error_of(on + "kinds = [\"nope\"]\n"), HasSubstr("events.kinds[0]"));
    EXPECT_THAT(error_of(on + "rewind_largest = 1000000\n"),
                HasSubstr("events.rewind_largest = 1000000: must be in [0, 100000]"));
}

TEST(Config, DocsDescribeEveryEventKey) {
    const std::string doc = read_text(std::string(GRAINFORK_SOURCE_DIR) + "/docs/config.md");
    const auto section = doc.find("## [events]");
    ASSERT_NE(section, std::string::npos);
    const std::string toml = RunConfig::from_string("", "c").to_toml();
    const auto a = toml.find("[events]\n"), b = toml.find("\n\n", a);
    std::istringstream keys(toml.substr(a + 9, b - a - 9));
    std::string line;
    std::size_t n = 0;
    while (std::getline(keys, line)) {
        const std::string key = line.substr(0, line.find(" = "));
        EXPECT_NE(doc.find("| `" + key + "` |", section), std::string::npos) << key;
        ++n;
    }
    EXPECT_EQ(n, 16u);
}
