#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "analysis/CsvTable.hpp"
#include "analysis/EnsembleAnalysis.hpp"
#include "analysis/MuIFit.hpp"
#include "analysis/RunAnalysis.hpp"
#include "engine/Error.hpp"
#include "io/TextFile.hpp"
#include "tests/analysis/RunFixture.hpp"

namespace grainfork::analysis {
namespace {

namespace fs = std::filesystem;
using test::FixtureSpec;
using test::FixtureTruth;

double cell_number(const CsvTable& t, std::size_t row, const std::string& col) {
    return std::strtod(std::string(t.cell(row, *t.find(col))).c_str(), nullptr);
}
std::string cell(const CsvTable& t, std::size_t row, const std::string& col) {
    return std::string(t.cell(row, *t.find(col)));
}

// Every "ok" entry has finite numbers, every "no_fit" entry has a reason (the issue's
// "explicit no-fit status with a reason, never silent garbage").
void expect_status_consistent(const CsvTable& t, const std::string& prefix,
                              const std::vector<std::string>& numeric) {
    for (std::size_t r = 0; r < t.rows(); ++r) {
        const std::string status = cell(t, r, prefix + "status");
        const std::string reason = cell(t, r, prefix + "reason");
        ASSERT_TRUE(status == "ok" || status == "no_fit") << status;
        for (const auto& c : numeric) {
            const double v = cell_number(t, r, prefix + c);
            if (status == "ok")
                EXPECT_TRUE(std::isfinite(v)) << "row " << r << " " << prefix << c;
            else
                EXPECT_TRUE(std::isnan(v)) << "row " << r << " " << prefix << c << " = " << v;
        }
        if (status == "no_fit") {
            EXPECT_FALSE(reason.empty()) << "row " << r << " " << prefix;
        }
    }
}

TEST(CsvTable, QuotesNanAndTruncatedLines) {
    const CsvTable t = CsvTable::parse("a,b,c\n1,\"x, \"\"y\"\"\",nan\n\n-inf,z,\n", "mem");
    ASSERT_EQ(t.rows(), 2u);
    EXPECT_EQ(t.cell(0, 1), "x, \"y\"");
    EXPECT_TRUE(std::isnan(t.numbers("c")[0]));
    EXPECT_TRUE(std::isnan(t.numbers("c")[1]));  // empty field
    EXPECT_EQ(t.numbers("a")[1], -INFINITY);
    EXPECT_THROW(t.numbers("b"), Error);
    EXPECT_THROW(t.numbers("nope"), Error);
    EXPECT_THROW(CsvTable::parse("a,b\n1,2\n3\n4,5\n", "mem"), Error);  // malformed record
    EXPECT_THROW(CsvTable::parse("a,b\n1,2\n3\n", "mem"), Error);       // complete line, 1 field
    // a last line cut by its writer (no line break): dropped and reported
    const CsvTable cut = CsvTable::parse("a,b\n1,2\n3,4", "mem");
    EXPECT_EQ(cut.rows(), 2u);
    EXPECT_FALSE(cut.truncated_last_line());
    const CsvTable cut2 = CsvTable::parse("a,b\n1,2\n3", "mem");
    EXPECT_EQ(cut2.rows(), 1u);
    EXPECT_TRUE(cut2.truncated_last_line());
    EXPECT_EQ(csv_field("a, b\nc"), "\"a, b; c\"");
    // copies and moves keep the fields valid, short (inline-buffer) texts included
    CsvTable a = CsvTable::parse("x\n1\n", "short");
    const CsvTable b = a;
    { const CsvTable c = std::move(a); }
    EXPECT_EQ(b.numbers("x")[0], 1.0);
    EXPECT_EQ(b.cell(0, 0), "1");
    EXPECT_EQ(csv_number(NAN), "nan");
}

class SyntheticRun : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        dir_ = new fs::path(test::fresh_dir("synthetic_run") / "run");
        FixtureSpec spec;
        spec.noise = 0.0;
        truth_ = new FixtureTruth(test::write_run_fixture(*dir_, spec));
        analysis_ = new RunAnalysis(analyze_run(*dir_));
    }
    static void TearDownTestSuite() {
        fs::remove_all(dir_->parent_path());
        delete dir_, delete truth_, delete analysis_;
    }
    static fs::path* dir_;
    static FixtureTruth* truth_;
    static RunAnalysis* analysis_;
};
fs::path* SyntheticRun::dir_ = nullptr;
FixtureTruth* SyntheticRun::truth_ = nullptr;
RunAnalysis* SyntheticRun::analysis_ = nullptr;

TEST_F(SyntheticRun, WritesEveryTable) {
    for (const char* f : {"moduli.csv", "relaxation.csv", "relaxation_curves.csv", "summary.json"})
        EXPECT_TRUE(fs::exists(*dir_ / "analysis" / f)) << f;
    const CsvTable m = CsvTable::read(*dir_ / "analysis" / "moduli.csv");
    const CsvTable r = CsvTable::read(*dir_ / "analysis" / "relaxation.csv");
    EXPECT_EQ(m.rows(), truth_->target.size());
    EXPECT_EQ(r.rows(), truth_->target.size());
    const std::vector<std::string> mod = {"",      "_err",   "_loss",       "_loss_err",
                                          "_axis", "_phase", "_strain_amp", "_stress_amp"};
    for (const char* q : {"G", "K", "G_s"}) {
        std::vector<std::string> cols;
        for (const auto& c : mod) cols.push_back(c);
        // the numeric columns are q, q_err, ...: prefix "q" with an empty suffix is q itself
        for (std::size_t row = 0; row < m.rows(); ++row) {
            const std::string status = cell(m, row, std::string(q) + "_status");
            for (const auto& c : cols) {
                const double v = cell_number(m, row, q + c);
                EXPECT_EQ(std::isfinite(v), status == "ok") << q << c << " row " << row;
            }
            if (status != "ok") {
                EXPECT_FALSE(cell(m, row, std::string(q) + "_reason").empty());
            }
        }
    }
    expect_status_consistent(r, "P_",
                             {"sigma_c", "beta", "iota", "t_star", "r2", "rms", "sigma_c_err",
                              "beta_err", "iota_err", "t_star_err"});
    expect_status_consistent(r, "tau_", {"sigma_c", "beta", "iota", "t_star", "r2", "rms"});
}

TEST_F(SyntheticRun, ModuliMatchTheTruth) {
    const auto& t = *truth_;
    for (const auto& row : analysis_->moduli) {
        const std::size_t i = row.index;
        if (i == test::kFailedShear || i == test::kTooShort) continue;
        ASSERT_TRUE(row.G.status == Status::ok) << i << " " << row.G.reason;
        // 1% stress noise over ~500 samples: E' to ~1e-3 relative.
        EXPECT_NEAR(row.G.storage(), t.G[i], 3e-3 * t.G[i]) << i;
        EXPECT_NEAR(row.G.loss(), t.G_loss[i], 3e-3 * t.G[i]) << i;
        // principal axis (scale-invariant, std-normalised): |G*| = G sqrt(1 + (G''/G)²).
        EXPECT_NEAR(row.G.axis(), std::hypot(t.G[i], t.G_loss[i]), 5e-3 * t.G[i]) << i;
        if (i == test::kMissingBranches || i == test::kFlat) continue;
        ASSERT_TRUE(row.K.status == Status::ok) << i << " " << row.K.reason;
        EXPECT_NEAR(row.K.storage(), t.K[i], 3e-3 * t.K[i]) << i;
        EXPECT_NEAR(row.K.loss(), t.K_loss[i], 3e-3 * t.K[i]) << i;
        const double d_G = 1 - row.G.storage() / analysis_->G_0;
        EXPECT_DOUBLE_EQ(row.d_G, d_G);
        EXPECT_NEAR(row.d_G, 1 - t.G[i] / t.G[0], 5e-3);
        EXPECT_NEAR(row.d_K, 1 - t.K[i] / t.K[0], 5e-3);
        EXPECT_NEAR(row.nu, (t.K[i] - t.G[i]) / (t.K[i] + t.G[i]), 5e-3);
    }
    EXPECT_NEAR(analysis_->G_0, t.G[0], 3e-3 * t.G[0]);
    EXPECT_NEAR(analysis_->K_0, t.K[0], 3e-3 * t.K[0]);
    EXPECT_DOUBLE_EQ(analysis_->moduli[0].d_G, 0.0);
}

TEST_F(SyntheticRun, DegenerateBranchesAreNoFitWithAReason) {
    const auto& m = analysis_->moduli;
    const auto& r = analysis_->relaxation;
    auto starts = [](const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; };
    // failed branch: the failure.json detail is passed on
    EXPECT_EQ(m[test::kFailedShear].G.status, Status::no_fit);
    EXPECT_TRUE(starts(m[test::kFailedShear].G.reason, "branch failed"))
        << m[test::kFailedShear].G.reason;
    EXPECT_NE(m[test::kFailedShear].G.reason.find("blow-up"), std::string::npos);
    EXPECT_TRUE(std::isnan(m[test::kFailedShear].d_G));
    // missing branches
    EXPECT_EQ(m[test::kMissingBranches].K.reason, "branch missing");
    EXPECT_EQ(r[test::kMissingBranches].P.reason, "branch missing");
    EXPECT_EQ(r[test::kMissingBranches].tau.reason, "branch missing");
    EXPECT_TRUE(std::isnan(m[test::kMissingBranches].nu));
    for (const auto& row : m) EXPECT_EQ(row.G_s.reason, "branch missing");  // never written
    // flat signals
    EXPECT_EQ(m[test::kFlat].K.status, Status::no_fit);
    EXPECT_NE(m[test::kFlat].K.reason.find("flat"), std::string::npos) << m[test::kFlat].K.reason;
    EXPECT_EQ(r[test::kFlat].tau.reason, "flat signal");
    EXPECT_NE(r[test::kFlat].P.reason.find("no relaxation"), std::string::npos)
        << r[test::kFlat].P.reason;
    // too few points, NaN
    EXPECT_NE(m[test::kTooShort].G.reason.find("too few samples"), std::string::npos)
        << m[test::kTooShort].G.reason;
    EXPECT_NE(r[test::kTooShort].P.reason.find("non-finite"), std::string::npos)
        << r[test::kTooShort].P.reason;
    EXPECT_TRUE(r[test::kTooShort].tau.ok()) << r[test::kTooShort].tau.reason;
    // a relaxation still running (no result.json)
    EXPECT_TRUE(starts(r[test::kIncomplete].P.reason, "branch incomplete"));
    // no relaxation of τ from the unsheared state (τ_0 = 0)
    EXPECT_EQ(r[0].tau.status, Status::no_fit);
}

TEST_F(SyntheticRun, RelaxationFitsMatchTheTruth) {
    const auto& t = *truth_;
    int checked = 0;
    for (const auto& row : analysis_->relaxation) {
        const std::size_t i = row.index;
        if (i == test::kMissingBranches || i == test::kFlat || i == test::kIncomplete) continue;
        if (i != test::kTooShort) {
            ASSERT_TRUE(row.P.ok()) << i << " " << row.P.reason;
            EXPECT_NEAR(row.P.beta, t.P_beta[i], 0.02 * t.P_beta[i]) << i;
            EXPECT_NEAR(row.P.iota, t.P_iota[i], 0.01 * t.P_iota[i]) << i;
            EXPECT_NEAR(row.P.sigma_c, t.P_c[i], 1e-3 * t.P_0[i]) << i;
            EXPECT_NEAR(row.P.t_star, relaxation_time(t.P_iota[i], t.P_beta[i]),
                        0.01 * row.P.t_star);
            EXPECT_DOUBLE_EQ(row.P.sigma_0, t.P_0[i]);
            ++checked;
        }
        if (i == 0) continue;
        ASSERT_TRUE(row.tau.ok()) << i << " " << row.tau.reason;
        EXPECT_NEAR(row.tau.beta, t.tau_beta[i], 0.02 * t.tau_beta[i]) << i;
        EXPECT_NEAR(row.tau.iota, t.tau_iota[i], 0.01 * t.tau_iota[i]) << i;
        EXPECT_NEAR(row.tau.sigma_c, t.tau_c[i], 1e-3 * t.tau_0[i] + 1e-12) << i;
    }
    EXPECT_GE(checked, 12);
    // the fitted curves are in relaxation_curves.csv next to the data
    const CsvTable c = CsvTable::read(*dir_ / "analysis" / "relaxation_curves.csv");
    EXPECT_GT(c.rows(), 1000u);
    const auto pfit = c.numbers("P_fit");
    const auto p = c.numbers("P");
    std::size_t finite = 0;
    for (std::size_t k = 0; k < p.size(); ++k)
        if (std::isfinite(pfit[k])) {
            ++finite;
            EXPECT_NEAR(pfit[k], p[k], 1e-3 * 1.014e-4);  // noise: 2e-4 of the amplitude
        }
    EXPECT_GT(finite, 1000u);
}

TEST_F(SyntheticRun, SummaryHoldsShearFeatures) {
    const auto j = nlohmann::json::parse(read_text(*dir_ / "analysis" / "summary.json"));
    const auto& st = j["shear"]["stationary"];
    EXPECT_EQ(st["status"], "ok");
    EXPECT_NEAR(st["mu"].get<double>(), 0.3, 1e-12);
    const double P = truth_->stationary_pressure;
    EXPECT_NEAR(st["P"].get<double>(), P, 1e-12 * P);
    EXPECT_NEAR(st["inertial_number"].get<double>(), 1e-4 / std::sqrt(P), 1e-9);
    EXPECT_NEAR(j["condition"]["inertial_number_nominal"].get<double>(), 1e-4 / std::sqrt(1.014e-4),
                1e-9);
    const double peak = j["shear"]["peak"]["strain"].get<double>();
    EXPECT_GT(peak, 3e-4);
    EXPECT_LT(peak, 1e-2);
    EXPECT_NEAR(j["shear"]["end"]["strain"].get<double>(), 0.3, 1e-12);
    EXPECT_NEAR(j["shear"]["end"]["Z"].get<double>(), 2.7, 1e-3);
    EXPECT_NEAR(j["moduli"]["G_0"].get<double>(), truth_->G[0], 3e-3 * truth_->G[0]);
    EXPECT_EQ(j["run"]["seed"], 1);
    EXPECT_TRUE(j["notes"].empty()) << j["notes"].dump();
}

TEST(RunAnalysis, NotARunDirectoryIsAnError) {
    const fs::path d = test::fresh_dir("not_a_run");
    EXPECT_THROW(compute_run_analysis(d), Error);
    grainfork::write_text_atomic(d / "manifest.json", "{ not json");
    EXPECT_THROW(compute_run_analysis(d), Error);
    fs::remove_all(d);
}

TEST(RunAnalysis, MissingThermoAndConfigAreReportedNotFatal) {
    const fs::path d = test::fresh_dir("no_thermo") / "run";
    FixtureSpec spec;
    spec.write_config = false;
    spec.write_thermo = false;
    test::write_run_fixture(d, spec);
    const RunAnalysis a = analyze_run(d);
    EXPECT_EQ(a.features.status, Status::no_fit);
    EXPECT_EQ(a.features.reason, "thermo.csv missing");
    EXPECT_TRUE(std::isnan(a.inertial_number));
    EXPECT_FALSE(a.notes.empty());
    EXPECT_TRUE(a.moduli[1].G.status == Status::ok);
    const auto j = nlohmann::json::parse(read_text(d / "analysis" / "summary.json"));
    EXPECT_TRUE(j["shear"]["peak"]["tau"].is_null());
    EXPECT_EQ(j["shear"]["stationary"]["status"], "no_fit");
    fs::remove_all(d.parent_path());
}

TEST(RunAnalysis, NoSnapshotAtZeroStrainLeavesDamageUndefined) {
    const fs::path d = test::fresh_dir("no_zero") / "run";
    test::write_run_fixture(d);
    fs::remove_all(d / "branches" / "00_gamma_0.0000e+00");
    const RunAnalysis a = compute_run_analysis(d);
    EXPECT_TRUE(std::isnan(a.G_0));
    EXPECT_EQ(a.G_0_reason, "G at strain 0: branch missing");
    for (const auto& r : a.moduli) EXPECT_TRUE(std::isnan(r.d_G));
    EXPECT_TRUE(std::isfinite(a.moduli[1].nu));
    fs::remove_all(d.parent_path());
}

TEST(RunAnalysis, CrossCheckFlagsAResultJsonThatDisagrees) {
    const fs::path d = test::fresh_dir("cross") / "run";
    test::write_run_fixture(d);
    char stem[64];
    std::snprintf(stem, sizeof stem, "02_gamma_%.4e", test::fixture_strains()[2]);
    const fs::path r = d / "branches" / stem / "oscillatory-bulk" / "result.json";
    ASSERT_TRUE(fs::exists(r));
    grainfork::write_text_atomic(
        r, R"({"kind": "oscillatory-bulk", "status": "ok", "summary": {"modulus": 1.0}})");
    const RunAnalysis a = compute_run_analysis(d);
    ASSERT_EQ(a.notes.size(), 1u);
    EXPECT_NE(a.notes[0].find("K at snapshot 2"), std::string::npos) << a.notes[0];
    fs::remove_all(d.parent_path());
}

// A very stretched relaxation (β = 0.15): ι* = 20 is inside the record, but t* ≈ 5e4 is far
// beyond it, so σ_c would be an extrapolation: no_fit, while the P fit of the same branch stays.
TEST(RunAnalysis, RelaxationNotResolvedWithinTheRecordIsNoFit) {
    const fs::path d = test::fresh_dir("stretched") / "run";
    test::write_run_fixture(d);
    char stem[64];
    std::snprintf(stem, sizeof stem, "08_gamma_%.4e", test::fixture_strains()[8]);
    const fs::path ts = d / "branches" / stem / "relaxation" / "timeseries.csv";
    const CsvTable old = CsvTable::read(ts);
    const auto t = old.numbers("time");
    const auto P = old.numbers("P");
    std::string csv = "step,time,P,tau,sxx,syy,sxy,Z,Z_nr,ke\n";
    for (std::size_t k = 0; k < t.size(); ++k) {
        const double tau = 1e-6 + 3e-5 * std::exp(-std::pow(t[k] / 20.0, 0.15));
        char row[256];
        std::snprintf(row, sizeof row, "%zu,%.17g,%.17g,%.17g,0,0,0,3,3,0\n", k, t[k], P[k], tau);
        csv += row;
    }
    grainfork::write_text_atomic(ts, csv);
    const RunAnalysis a = compute_run_analysis(d);
    const RelaxationRow& r = a.relaxation[8];
    EXPECT_TRUE(r.P.ok()) << r.P.reason;
    EXPECT_EQ(r.tau.status, Status::no_fit);
    EXPECT_NE(r.tau.reason.find("beyond the record duration"), std::string::npos) << r.tau.reason;
    EXPECT_TRUE(std::isnan(r.tau.sigma_c));
    EXPECT_DOUBLE_EQ(r.tau.sigma_0, 1e-6 + 3e-5);
    fs::remove_all(d.parent_path());
}

// μ(I) = μ_1 + (μ_2 − μ_1)/(I_0/I + 1) over 4 conditions × 3 seeds.
TEST(Ensemble, StatisticsPerStrainAndMuOfI) {
    const fs::path root = test::fresh_dir("ensemble");
    const double mu_1 = 0.28, mu_2 = 0.75, i_0 = 0.01, syy = 1e-4;
    std::vector<fs::path> dirs;
    std::vector<std::vector<double>> G_by_run;
    for (double I : {1e-3, 5e-3, 2e-2, 1e-1})
        for (std::uint64_t seed = 1; seed <= 3; ++seed) {
            FixtureSpec s;
            s.seed = seed;
            s.sigma_yy = syy;
            // I is measured with the stationary pressure, which is 1.02 σ_yy in the fixture
            s.shear_rate = I * std::sqrt(1.02 * syy);
            s.mu_stationary = mu_of_i(I, mu_1, mu_2, i_0) * (1 + 1e-3 * (double(seed) - 2));
            s.modulus_scatter = 0.02;
            s.degenerate = seed == 2;
            dirs.push_back(root / ("I" + std::to_string(I) + "_s" + std::to_string(seed)));
            G_by_run.push_back(test::write_run_fixture(dirs.back(), s).G);
        }
    const fs::path out = root / "ensemble";
    const EnsembleAnalysis e = analyze_ensemble(dirs, out);
    for (const char* f : {"ensemble.json", "runs.csv", "conditions.csv", "moduli_stats.csv",
                          "relaxation_stats.csv", "shear_stats.csv"})
        EXPECT_TRUE(fs::exists(out / f)) << f;
    for (const auto& d : dirs) EXPECT_TRUE(fs::exists(d / "analysis" / "moduli.csv"));
    ASSERT_EQ(e.conditions.size(), 4u);
    EXPECT_EQ(e.conditions[0].members.size(), 3u);
    EXPECT_EQ(e.conditions[0].id, "c1");
    EXPECT_LT(e.conditions[0].inertial_number_nominal, e.conditions[3].inertial_number_nominal);

    ASSERT_TRUE(e.mu_of_i.ok()) << e.mu_of_i.reason;
    EXPECT_EQ(e.mu_of_i_points, 12u);
    EXPECT_NEAR(e.mu_of_i.mu_1, mu_1, 3e-3);
    EXPECT_NEAR(e.mu_of_i.mu_2, mu_2, 1e-2);
    EXPECT_NEAR(e.mu_of_i.i_0, i_0, 1e-3);
    EXPECT_GT(e.mu_of_i.mu_1_err, 0.0);

    // G mean and std over the seeds at snapshot 1 of condition c1 (runs 0..2).
    const CsvTable m = CsvTable::read(out / "moduli_stats.csv");
    ASSERT_EQ(m.rows(), 4 * test::fixture_strains().size());
    EXPECT_EQ(cell(m, 1, "condition"), "c1");
    const double g0 = G_by_run[0][1], g1 = G_by_run[1][1], g2 = G_by_run[2][1];
    const double mean = (g0 + g1 + g2) / 3;
    const double sd = std::sqrt(
        ((g0 - mean) * (g0 - mean) + (g1 - mean) * (g1 - mean) + (g2 - mean) * (g2 - mean)) / 2);
    EXPECT_NEAR(cell_number(m, 1, "G_mean"), mean, 3e-3 * mean);
    EXPECT_NEAR(cell_number(m, 1, "G_std"), sd, 3e-3 * mean);
    EXPECT_EQ(cell_number(m, 1, "G_n"), 3);
    // the failed branch of seed 2 at snapshot 3: only two values
    EXPECT_EQ(cell_number(m, test::kFailedShear, "G_n"), 2);

    const CsvTable c = CsvTable::read(out / "conditions.csv");
    ASSERT_EQ(c.rows(), 4u);
    EXPECT_NEAR(cell_number(c, 0, "mu_mean"), mu_of_i(1e-3, mu_1, mu_2, i_0), 1e-6);
    EXPECT_EQ(cell_number(c, 0, "runs"), 3);
    const CsvTable sh = CsvTable::read(out / "shear_stats.csv");
    EXPECT_GT(sh.rows(), 4000u);
    const auto j = nlohmann::json::parse(read_text(out / "ensemble.json"));
    EXPECT_EQ(j["mu_of_I"]["status"], "ok");
    EXPECT_EQ(j["conditions"].size(), 4u);
    fs::remove_all(root);
}

TEST(Ensemble, OneConditionGivesNoMuOfIFit) {
    const fs::path root = test::fresh_dir("ensemble1");
    std::vector<fs::path> dirs;
    for (std::uint64_t seed : {1, 2}) {
        FixtureSpec s;
        s.seed = seed;
        dirs.push_back(root / ("s" + std::to_string(seed)));
        test::write_run_fixture(dirs.back(), s);
    }
    const EnsembleAnalysis e = analyze_ensemble(dirs, root / "out");
    ASSERT_EQ(e.conditions.size(), 1u);
    EXPECT_EQ(e.mu_of_i.status, Status::no_fit);
    EXPECT_NE(e.mu_of_i.reason.find(">= 3 loading conditions"), std::string::npos);
    const auto j = nlohmann::json::parse(read_text(root / "out" / "ensemble.json"));
    EXPECT_EQ(j["mu_of_I"]["status"], "no_fit");
    EXPECT_TRUE(j["mu_of_I"]["mu_1"].is_null());
    fs::remove_all(root);
}

}  // namespace
}  // namespace grainfork::analysis
