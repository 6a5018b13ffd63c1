// The campaign file, its expansion (runs, resolved configs, the task graph) and the Slurm
// helpers; the end-to-end campaigns are campaign_local.sh and campaign_slurm.sh.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include "campaign/Backends.hpp"
#include "campaign/Campaign.hpp"
#include "engine/Error.hpp"
#include "run/RunConfig.hpp"

namespace gf = grainfork;
namespace fs = std::filesystem;
using ::testing::HasSubstr;

namespace {

/// A scratch directory with a base config and a campaign file made of `text`.
class CampaignFile : public ::testing::Test {
  protected:
    fs::path dir = fs::temp_directory_path() /
                   ("gf-campaign-" +
                    std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    void SetUp() override {
        fs::remove_all(dir);
        fs::create_directories(dir);
        std::ofstream(dir / "base.toml") << "[system]\nn = 100\nseed = 9\n[shear]\nrate = 1e-4\n"
                                            "gamma_max = 0.2\n[snapshots]\nstrains = [0.0, 0.1]\n";
    }
    void TearDown() override { fs::remove_all(dir); }
    fs::path write(const std::string& text) {
        std::ofstream(dir / "c.toml") << text;
        return dir / "c.toml";
    }
    std::string error_of(const std::string& text) {
        try {
            gf::CampaignPlan::expand(gf::CampaignSpec::from_file(write(text)));
        } catch (const gf::Error& e) {
            return e.what();
        }
        return "(no error)";
    }
};

constexpr const char* kMinimal =
    "[campaign]\nname = \"t\"\nbase = \"base.toml\"\nseeds = [1, 2]\n"
    "[[loading]]\nsigma_yy = 1e-4\nrate = 2e-4\n"
    "[[loading]]\nid = \"hi\"\nsigma_yy = 2e-4\ninertial_number = 0.05\n";

}  // namespace

TEST_F(CampaignFile, ExpandsConditionsTimesSeedsIntoResolvedConfigs) {
    const gf::CampaignPlan p =
        gf::CampaignPlan::expand(gf::CampaignSpec::from_file(write(kMinimal)));
    ASSERT_EQ(p.runs.size(), 4u);
    EXPECT_EQ(p.runs[0].id, "c1_s1");
    EXPECT_EQ(p.runs[3].id, "hi_s2");
    const gf::RunConfig c0 = gf::RunConfig::from_string(p.runs[0].config_toml, "run0");
    EXPECT_EQ(c0.system.seed, 1u);
    EXPECT_EQ(c0.system.n, 100u);  // from the base
    EXPECT_EQ(c0.shear.rate, 2e-4);
    EXPECT_EQ(c0.shear.sigma_yy, 1e-4);
    EXPECT_EQ(c0.preparation.pressure, 1e-4);  // prepared at P = σ_yy unless `pressure` is given
    const gf::RunConfig c3 = gf::RunConfig::from_string(p.runs[3].config_toml, "run3");
    EXPECT_EQ(c3.system.seed, 2u);
    EXPECT_EQ(c3.shear.sigma_yy, 2e-4);
    // the base's rate is replaced by the one resolved from I (not a conflict of both keys)
    EXPECT_EQ(c3.shear.rate, 0.05 * std::sqrt(2e-4));
    EXPECT_EQ(p.snapshots_per_run, 2u);
    EXPECT_EQ(p.kinds.size(), 4u);  // the base's (default) kinds
}

TEST_F(CampaignFile, OverridesMergeKeyByKeyAndKindsReplaceTheBase) {
    const gf::CampaignPlan p = gf::CampaignPlan::expand(gf::CampaignSpec::from_file(
        write(std::string(kMinimal) +
              "[overrides]\nsystem = { n = 64 }\n[overrides.branches]\ncycles = 20\n")));
    const gf::RunConfig c = gf::RunConfig::from_string(p.runs[1].config_toml, "run");
    EXPECT_EQ(c.system.n, 64u);
    EXPECT_EQ(c.system.size_ratio, 1.4);  // untouched keys of an overridden section stay
    EXPECT_EQ(gf::count_param(c.branches.params, "cycles"), 20u);
    EXPECT_EQ(c.shear.gamma_max, 0.2);

    std::string text = kMinimal;
    text.replace(text.find("seeds"), 0, "kinds = [\"relaxation\"]\n");
    const gf::CampaignPlan q = gf::CampaignPlan::expand(gf::CampaignSpec::from_file(write(text)));
    EXPECT_EQ(q.kinds, std::vector<std::string>{"relaxation"});
}

TEST_F(CampaignFile, ConditionsMaySetNAndThePapersInertialNumber) {
    const gf::CampaignPlan p = gf::CampaignPlan::expand(gf::CampaignSpec::from_file(
        write("[campaign]\nname = \"size\"\nbase = \"base.toml\"\nseeds = [1]\n"
              "[[loading]]\nid = \"n500\"\nsigma_yy = 1.014e-4\npaper_inertial_number = 5e-3\n"
              "n = 500\n"
              "[[loading]]\nid = \"base\"\nsigma_yy = 1.014e-4\nrate = 1e-4\n")));
    ASSERT_EQ(p.runs.size(), 2u);
    const gf::RunConfig a = gf::RunConfig::from_string(p.runs[0].config_toml, "a");
    EXPECT_EQ(a.system.n, 500u);
    EXPECT_NEAR(a.shear.rate / 2.625e-5, 1.0, 5e-3);  // the paper's rate for its label 5e-3
    const gf::RunConfig b = gf::RunConfig::from_string(p.runs[1].config_toml, "b");
    EXPECT_EQ(b.system.n, 100u);  // the base's
    // the plan records them, and reads them back; a condition without them writes neither key
    // (the plans of existing campaigns are unchanged)
    const gf::CampaignPlan back = gf::CampaignPlan::from_json(p.to_json(), "plan");
    EXPECT_EQ(back.conditions[0].n, 500u);
    EXPECT_EQ(back.conditions[0].paper_inertial_number, 5e-3);
    EXPECT_EQ(back.to_json(), p.to_json());
    const gf::CampaignPlan old =
        gf::CampaignPlan::expand(gf::CampaignSpec::from_file(write(kMinimal)));
    EXPECT_EQ(old.to_json().find("\"n\""), std::string::npos);
    EXPECT_EQ(old.to_json().find("paper_inertial_number"), std::string::npos);
}

// The driver's check that a directory holds this campaign (a rerun resumes it): the same file
// is the same campaign, whatever the resolved text's comments (a paper_inertial_number condition
// writes "rate = ...  # from paper_inertial_number" that a re-read drops) and however an earlier
// version wrote the configs; another rate, seed list or condition is named.
TEST_F(CampaignFile, APlanReadBackIsTheSameCampaignAndAnotherIsNamed) {
    const std::string text =
        "[campaign]\nname = \"t\"\nbase = \"base.toml\"\nseeds = [1, 2]\n"
        "[[loading]]\nid = \"I1e-2\"\nsigma_yy = 1.014e-4\npaper_inertial_number = 1e-2\n";
    const gf::CampaignPlan p = gf::CampaignPlan::expand(gf::CampaignSpec::from_file(write(text)));
    ASSERT_NE(p.runs[0].config_toml.find("# from paper_inertial_number"), std::string::npos);
    const gf::CampaignPlan stored = gf::CampaignPlan::from_json(p.to_json(), "plan.json");
    EXPECT_EQ(stored.difference(p), "");
    // a plan whose configs were resolved once more (as an earlier version's, without comments)
    gf::CampaignPlan reread = stored;
    for (auto& r : reread.runs)
        r.config_toml = gf::RunConfig::from_string(r.config_toml, r.id).to_toml();
    ASSERT_NE(reread.to_json(), p.to_json());
    EXPECT_EQ(reread.difference(p), "");
    // another campaign
    std::string faster = text;
    faster.replace(faster.find("1e-2\n"), 5, "2e-2\n");
    EXPECT_THAT(
        stored.difference(gf::CampaignPlan::expand(gf::CampaignSpec::from_file(write(faster)))),
        HasSubstr("run I1e-2_s1: shear.rate = "));
    std::string one_seed = text;
    one_seed.replace(one_seed.find("[1, 2]"), 6, "[1]");
    EXPECT_EQ(
        stored.difference(gf::CampaignPlan::expand(gf::CampaignSpec::from_file(write(one_seed)))),
        "2 runs in the directory, 1 from the file");
    std::string renamed = text;
    renamed.replace(renamed.find("name = \"t\""), 10, "name = \"u\"");
    EXPECT_THAT(
        stored.difference(gf::CampaignPlan::expand(gf::CampaignSpec::from_file(write(renamed)))),
        HasSubstr("plan.json"));
}

// Every campaign file of examples/ expands into valid run configs; the μ(I) campaigns reach past
// the paper's I_0 = 0.19 and the size campaigns vary N at one loading.
TEST(ExampleCampaigns, ExpandIntoValidRuns) {
    const fs::path ex = fs::path(GRAINFORK_SOURCE_DIR) / "examples";
    auto plan = [&](const char* f) {
        return gf::CampaignPlan::expand(gf::CampaignSpec::from_file(ex / f));
    };
    auto configs = [](const gf::CampaignPlan& p) {
        std::vector<gf::RunConfig> v;
        for (const auto& r : p.runs) v.push_back(gf::RunConfig::from_string(r.config_toml, r.id));
        return v;
    };
    for (const char* f : {"quickstart/campaign.toml", "paper/campaign.toml"})
        EXPECT_FALSE(plan(f).runs.empty()) << f;
    for (const char* f : {"paper/mu_of_i.toml", "reduced/mu_of_i.toml"}) {
        const auto p = plan(f);
        double i_max = 0.0;
        for (const auto& c : configs(p)) {
            EXPECT_TRUE(c.branches.kinds.empty()) << f;
            i_max = std::max(i_max, 1.917 * c.shear.rate / std::sqrt(c.shear.sigma_yy));
        }
        EXPECT_NEAR(i_max, 1.0, 1e-9) << f;  // the paper's label I = 1
        EXPECT_TRUE(p.units().back().kind == gf::TaskKind::MuOfI) << f;
    }
    for (const char* f : {"paper/size.toml", "reduced/size.toml"}) {
        std::set<std::uint64_t> n;
        std::set<double> rates;
        for (const auto& c : configs(plan(f))) n.insert(c.system.n), rates.insert(c.shear.rate);
        EXPECT_EQ(n.size(), 4u) << f;
        EXPECT_EQ(rates.size(), 1u) << f;
    }
    std::set<std::uint64_t> paper_n;
    for (const auto& c : configs(plan("paper/size.toml"))) paper_n.insert(c.system.n);
    EXPECT_EQ(paper_n, (std::set<std::uint64_t>{1000, 5000, 10000, 20000}));
}

TEST_F(CampaignFile, BranchesAtRestrictsAKindToSomeSnapshots) {
    const gf::CampaignPlan all =
        gf::CampaignPlan::expand(gf::CampaignSpec::from_file(write(kMinimal)));
    EXPECT_EQ(all.branch_jobs_per_run, 2u * 4u);  // 2 snapshots × the 4 default kinds
    const gf::CampaignPlan p = gf::CampaignPlan::expand(gf::CampaignSpec::from_file(
        write(std::string(kMinimal) + "[overrides.branches.at]\nrelaxation = [0.1]\n")));
    EXPECT_EQ(p.branch_jobs_per_run, 2u * 3u + 1u);  // relaxation only from γ = 0.1
    for (const auto& u : p.units())
        if (u.kind == gf::TaskKind::Branch) {
            EXPECT_EQ(u.items, 7u) << u.id;
        }
    EXPECT_EQ(gf::CampaignPlan::from_json(p.to_json(), "plan").branch_jobs_per_run, 7u);
}

TEST_F(CampaignFile, SeedRangeAndPlanJsonRoundTrip) {
    std::string text = kMinimal;
    text.replace(text.find("[1, 2]"), 6, "{ first = 5, count = 30 }");
    const gf::CampaignPlan p = gf::CampaignPlan::expand(gf::CampaignSpec::from_file(write(text)));
    ASSERT_EQ(p.runs.size(), 60u);
    EXPECT_EQ(p.runs[29].seed, 34u);
    const gf::CampaignPlan back = gf::CampaignPlan::from_json(p.to_json(), "plan");
    EXPECT_EQ(back.to_json(), p.to_json());
    EXPECT_THROW(gf::CampaignPlan::from_json(p.to_json().substr(0, 100), "plan"), gf::Error);
}

TEST_F(CampaignFile, TaskGraphHasShearThenBranchArraysThenAnalysis) {
    const gf::CampaignPlan p =
        gf::CampaignPlan::expand(gf::CampaignSpec::from_file(write(kMinimal)));
    const auto units = p.units();
    // 4 shear + 4 branch arrays + 2 ensembles + mu(I)
    ASSERT_EQ(units.size(), 11u);
    std::set<std::string> seen;
    for (const auto& u : units) {
        for (const auto& d : u.deps)
            EXPECT_TRUE(seen.count(d)) << u.id << " before its dependency " << d;
        seen.insert(u.id);
    }
    EXPECT_EQ(units[0].id, "shear/c1_s1");
    EXPECT_EQ(units[1].id, "branches/c1_s1");
    EXPECT_EQ(units[1].items, 2u * 4u);  // snapshots × kinds
    EXPECT_TRUE(units[1].needs_deps_ok);
    EXPECT_EQ(units[8].id, "ensemble/c1");
    EXPECT_EQ(units[8].deps, (std::vector<std::string>{"branches/c1_s1", "branches/c1_s2"}));
    EXPECT_FALSE(units[8].needs_deps_ok);  // an ensemble is analysed with whatever ended
    EXPECT_EQ(units[10].id, "mu-of-i");
    EXPECT_EQ(units[10].deps, (std::vector<std::string>{"ensemble/c1", "ensemble/hi"}));

    // no branches, no ensembles: mu(I) waits for the shear runs themselves
    std::string text = kMinimal;
    text.replace(text.find("seeds"), 0, "kinds = []\n");
    text += "[analysis]\nensembles = false\n";
    const auto bare = gf::CampaignPlan::expand(gf::CampaignSpec::from_file(write(text))).units();
    ASSERT_EQ(bare.size(), 5u);
    EXPECT_EQ(bare[4].deps, (std::vector<std::string>{"shear/c1_s1", "shear/c1_s2", "shear/hi_s1",
                                                      "shear/hi_s2"}));
}

TEST_F(CampaignFile, BadInputIsNamed) {
    EXPECT_THAT(error_of("[campaign]\nname = \"t\"\n"), HasSubstr("campaign.base: missing"));
    EXPECT_THAT(error_of("[campaign]\nname = \"t\"\nbase = \"nope.toml\"\nseeds = [1]\n"),
                HasSubstr("campaign.base = \"nope.toml\": no such file"));
    EXPECT_THAT(error_of("[campaign]\nname = \"t\"\nbase = \"base.toml\"\nseeds = [1]\n"),
                HasSubstr("missing [[loading]]"));
    EXPECT_THAT(error_of("[campaign]\nname = \"t\"\nbase = \"base.toml\"\nseeds = [1, 1]\n"),
                HasSubstr("campaign.seeds: 1 listed twice"));
    EXPECT_THAT(error_of("[campaign]\nname = \"a b\"\nbase = \"base.toml\"\nseeds = [1]\n"),
                HasSubstr("campaign.name = \"a b\""));
    const std::string head = "[campaign]\nname = \"t\"\nbase = \"base.toml\"\nseeds = [1]\n";
    EXPECT_THAT(error_of(head + "[[loading]]\nsigma_yy = 1e-4\n"),
                HasSubstr("loading[0]: give exactly one of rate, inertial_number and "
                          "paper_inertial_number"));
    EXPECT_THAT(error_of(head + "[[loading]]\nsigma_yy = 1e-4\nrate = 1e-4\n"
                                "paper_inertial_number = 1e-3\n"),
                HasSubstr("loading[0]: give exactly one of"));
    EXPECT_THAT(error_of(head + "[[loading]]\nsigma_yy = 1e-4\npaper_inertial_number = 0\n"),
                HasSubstr("loading[0].paper_inertial_number = 0: must be > 0"));
    EXPECT_THAT(error_of(head + "[[loading]]\nsigma_yy = 1e-4\nrate = 1e-4\nn = 2\n"),
                HasSubstr("loading[0].n = 2: must be in [4, 1e8]"));
    EXPECT_THAT(error_of(head + "[[loading]]\nsigma_yy = 1e-4\nrate = 1e-4\nn = 1.5\n"),
                HasSubstr("loading[0].n must be an integer"));
    EXPECT_THAT(error_of(head + "[[loading]]\nsigma_yy = -1e-4\nrate = 1e-4\n"),
                HasSubstr("loading[0].sigma_yy = -0.0001: must be > 0"));
    EXPECT_THAT(error_of(head + "[[loading]]\nsigma_yy = 1e-4\nrate = 1e-4\npressure = 0\n"),
                HasSubstr("loading[0].pressure = 0: must be > 0"));
    EXPECT_THAT(error_of(head + "[[loading]]\nsigma_yy = 1e-4\nrat = 1e-4\n"),
                HasSubstr("unknown key 'loading[0].rat'"));
    EXPECT_THAT(error_of(head + "[[loading]]\nid = \"x\"\nsigma_yy = 1e-4\nrate = 1\n"
                                "[[loading]]\nid = \"x\"\nsigma_yy = 1e-4\nrate = 2\n"),
                HasSubstr("loading[1].id = \"x\": used twice"));
    EXPECT_THAT(error_of(head + "[[loading]]\nsigma_yy = 1e-4\nrate = 1e-4\n[slurm]\ncpus = 2\n"),
                HasSubstr("unknown key 'slurm.cpus'"));
    EXPECT_THAT(error_of(head + "[[loading]]\nsigma_yy = 1e-4\nrate = 1e-4\n[extra]\n"),
                HasSubstr("unknown key 'extra'"));
    // a bad override is caught by the run config's own validation, naming the campaign's run
    EXPECT_THAT(
        error_of(head +
                 "[[loading]]\nsigma_yy = 1e-4\nrate = 1e-4\n[overrides]\nsystem = { n = 2 }\n"),
        HasSubstr("system.n = 2: must be in [4, 1e8]"));
    EXPECT_THAT(
        error_of(head +
                 "[[loading]]\nsigma_yy = 1e-4\nrate = 1e-4\n[overrides]\nshear = { rat = 1 }\n"),
        HasSubstr("unknown key 'shear.rat'"));
}

TEST(SlurmHelpers, ArrayListsCompressRuns) {
    EXPECT_EQ(gf::slurm_array_list({0}), "0");
    EXPECT_EQ(gf::slurm_array_list({0, 1, 2, 3}), "0-3");
    EXPECT_EQ(gf::slurm_array_list({0, 2, 3, 4, 7, 9, 10}), "0,2-4,7,9-10");
}

TEST(SlurmHelpers, BatchScriptForwardsSignalsAndRequeuesOnlyAfterTheWarning) {
    const std::string s = gf::SlurmBackend::batch_script("/opt/gf/grainfork", "/data/camp");
    EXPECT_THAT(s, HasSubstr("'/opt/gf/grainfork' campaign-task '/data/camp' \"$1\" --index "
                             "\"${SLURM_ARRAY_TASK_ID:-0}\""));
    EXPECT_THAT(s, HasSubstr("trap 'warned=1;"));
    EXPECT_THAT(
        s, HasSubstr("[ \"$warned\" -eq 1 ] && { [ \"$rc\" -eq 4 ] || [ \"$rc\" -eq 143 ]; }"));
    EXPECT_THAT(s, HasSubstr("scontrol requeue \"$SLURM_JOB_ID\""));
    EXPECT_THAT(s, HasSubstr("OMP_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\""));
}
