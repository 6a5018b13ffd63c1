#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>

#include "analysis/CsvTable.hpp"
#include "analysis/EnsembleAnalysis.hpp"
#include "analysis/MuIFit.hpp"
#include "analysis/RelaxationFit.hpp"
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

// One row of a table of a run's analysis, read by column name ("G", "G_status", "P_beta").
struct Row {
    const TableResult& t;
    std::size_t r;
    double operator[](const std::string& c) const { return t.number(r, c); }
    std::string text(const std::string& c) const { return t.text(r, c); }
    bool ok(const std::string& q) const { return text(q + "_status") == "ok"; }
    std::string reason(const std::string& q) const { return text(q + "_reason"); }
};
Row moduli(const RunAnalysis& a, std::size_t i) {
    return {a.table("moduli"), i};
}
Row relaxation(const RunAnalysis& a, std::size_t i) {
    return {a.table("relaxation"), i};
}
// A summary.json field of a table, as a number or a text.
double summary_number(const RunAnalysis& a, const std::string& table, const std::string& name) {
    for (const auto& [k, v] : a.table(table).summary)
        if (k == name) return std::get<double>(v);
    return -1.0;
}
std::string summary_text(const RunAnalysis& a, const std::string& table, const std::string& name) {
    for (const auto& [k, v] : a.table(table).summary)
        if (k == name) return std::get<std::string>(v);
    return "(none)";
}

// The relaxation columns of quantity q (P or tau) of every row: σ_c finite for every readable
// record whatever the fit (the paper's definition), β/ι*/t* finite exactly when the status is
// ok, a reason otherwise, finished only for an ok fit, the times also over t_N.
void expect_relaxation_consistent(const CsvTable& t, const std::string& q, double t_n) {
    for (std::size_t r = 0; r < t.rows(); ++r) {
        const std::string status = cell(t, r, q + "_status");
        const std::string reason = cell(t, r, q + "_reason");
        ASSERT_TRUE(status == "ok" || status == "no_decay" || status == "no_fit") << status;
        const bool readable = reason.rfind("branch ", 0) != 0 && reason.rfind("timeseries", 0) != 0;
        EXPECT_EQ(std::isfinite(cell_number(t, r, q + "_sigma_c")), readable) << "row " << r;
        EXPECT_EQ(std::isfinite(cell_number(t, r, q + "_sigma_0")), readable) << "row " << r;
        if (readable) {
            EXPECT_GE(cell_number(t, r, q + "_sigma_c_err"), 0.0) << "row " << r;
            EXPECT_GE(cell_number(t, r, q + "_sigma_c_samples"), 3.0) << "row " << r;
        }
        for (const char* c : {"beta", "beta_err", "iota", "iota_err", "t_star", "t_star_err", "r2",
                              "rms", "t_star_over_tN", "iota_over_tN"}) {
            const double v = cell_number(t, r, q + "_" + c);
            EXPECT_EQ(std::isfinite(v), status == "ok") << "row " << r << " " << q << "_" << c;
        }
        if (status != "ok") {
            EXPECT_FALSE(reason.empty()) << "row " << r << " " << q;
        }
        const double finished = cell_number(t, r, q + "_finished");
        EXPECT_TRUE(finished == 0.0 || (finished == 1.0 && status == "ok")) << "row " << r;
        if (status == "ok") {
            EXPECT_EQ(finished == 1.0,
                      cell_number(t, r, q + "_t_star") <= 0.1 * cell_number(t, r, "T_r"));
            // the CSV holds 12 significant digits
            const double ts = cell_number(t, r, q + "_t_star") / t_n;
            const double io = cell_number(t, r, q + "_iota") / t_n;
            EXPECT_NEAR(cell_number(t, r, q + "_t_star_over_tN"), ts, 1e-10 * ts);
            EXPECT_NEAR(cell_number(t, r, q + "_iota_over_tN"), io, 1e-10 * io);
        }
        const std::string free = cell(t, r, q + "_free_status");
        ASSERT_TRUE(free == "ok" || free == "no_fit") << free;
        EXPECT_EQ(std::isfinite(cell_number(t, r, q + "_free_beta")), free == "ok") << "row " << r;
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
    // t_N from [material] kn = 2.2 of the fixture's config.toml (no [units] section there)
    const double t_n = 2.0 * std::numbers::pi * std::sqrt((std::numbers::pi / 4.0) / 2.2);
    EXPECT_NEAR(t_n, 3.754, 5e-4);
    expect_relaxation_consistent(r, "P", t_n);
    expect_relaxation_consistent(r, "tau", t_n);
}

TEST_F(SyntheticRun, ModuliMatchTheTruth) {
    const auto& t = *truth_;
    const double G_0 = summary_number(*analysis_, "moduli", "G_0");
    for (std::size_t i = 0; i < analysis_->snapshots.size(); ++i) {
        const Row row = moduli(*analysis_, i);
        if (i == test::kFailedShear || i == test::kTooShort) continue;
        ASSERT_TRUE(row.ok("G")) << i << " " << row.reason("G");
        // 1% stress noise over ~500 samples: E' to ~1e-3 relative.
        EXPECT_NEAR(row["G"], t.G[i], 3e-3 * t.G[i]) << i;
        EXPECT_NEAR(row["G_loss"], t.G_loss[i], 3e-3 * t.G[i]) << i;
        // principal axis (scale-invariant, std-normalised): |G*| = G sqrt(1 + (G''/G)²).
        EXPECT_NEAR(row["G_axis"], std::hypot(t.G[i], t.G_loss[i]), 5e-3 * t.G[i]) << i;
        if (i == test::kMissingBranches || i == test::kFlat) continue;
        ASSERT_TRUE(row.ok("K")) << i << " " << row.reason("K");
        EXPECT_NEAR(row["K"], t.K[i], 3e-3 * t.K[i]) << i;
        EXPECT_NEAR(row["K_loss"], t.K_loss[i], 3e-3 * t.K[i]) << i;
        const double d_G = 1 - row["G"] / G_0;
        EXPECT_DOUBLE_EQ(row["d_G"], d_G);
        EXPECT_NEAR(row["d_G"], 1 - t.G[i] / t.G[0], 5e-3);
        EXPECT_NEAR(row["d_K"], 1 - t.K[i] / t.K[0], 5e-3);
        EXPECT_NEAR(row["nu"], (t.K[i] - t.G[i]) / (t.K[i] + t.G[i]), 5e-3);
    }
    EXPECT_NEAR(G_0, t.G[0], 3e-3 * t.G[0]);
    EXPECT_NEAR(summary_number(*analysis_, "moduli", "K_0"), t.K[0], 3e-3 * t.K[0]);
    EXPECT_DOUBLE_EQ(moduli(*analysis_, 0)["d_G"], 0.0);
}

TEST_F(SyntheticRun, DegenerateBranchesAreNoFitWithAReason) {
    const RunAnalysis& a = *analysis_;
    auto starts = [](const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; };
    // failed branch: the failure.json detail is passed on
    const Row failed = moduli(a, test::kFailedShear);
    EXPECT_FALSE(failed.ok("G"));
    EXPECT_TRUE(starts(failed.reason("G"), "branch failed")) << failed.reason("G");
    EXPECT_NE(failed.reason("G").find("blow-up"), std::string::npos);
    EXPECT_TRUE(std::isnan(failed["d_G"]));
    // missing branches
    EXPECT_EQ(moduli(a, test::kMissingBranches).reason("K"), "branch missing");
    EXPECT_EQ(relaxation(a, test::kMissingBranches).reason("P"), "branch missing");
    EXPECT_EQ(relaxation(a, test::kMissingBranches).reason("tau"), "branch missing");
    EXPECT_TRUE(std::isnan(moduli(a, test::kMissingBranches)["nu"]));
    for (std::size_t i = 0; i < a.snapshots.size(); ++i)
        EXPECT_EQ(moduli(a, i).reason("G_s"), "branch missing");  // never written
    // flat signals
    const Row flat = moduli(a, test::kFlat);
    EXPECT_FALSE(flat.ok("K"));
    EXPECT_NE(flat.reason("K").find("flat"), std::string::npos) << flat.reason("K");
    // a flat record does not decay: no_decay, its σ_c reported (τ = 0, P = P_0 up to 1e-9 noise)
    const Row rflat = relaxation(a, test::kFlat);
    for (const char* q : {"P", "tau"}) {
        EXPECT_EQ(rflat.text(std::string(q) + "_status"), "no_decay") << q;
        EXPECT_NE(rflat.reason(q).find("no significant decay"), std::string::npos)
            << rflat.reason(q);
        EXPECT_TRUE(std::isnan(rflat[std::string(q) + "_beta"]));
    }
    EXPECT_EQ(rflat["tau_sigma_c"], 0.0);
    EXPECT_NEAR(rflat["P_sigma_c"], rflat["P_sigma_0"], 1e-8);
    EXPECT_EQ(rflat.reason("tau_free"), "flat signal");  // the free fit says why it has none
    // too few points, NaN
    EXPECT_NE(moduli(a, test::kTooShort).reason("G").find("too few samples"), std::string::npos)
        << moduli(a, test::kTooShort).reason("G");
    EXPECT_NE(relaxation(a, test::kTooShort).reason("P").find("non-finite"), std::string::npos)
        << relaxation(a, test::kTooShort).reason("P");
    // a NaN sample before the final window: no fit, but σ_c is still the window's mean
    EXPECT_EQ(relaxation(a, test::kTooShort).text("P_status"), "no_fit");
    EXPECT_TRUE(std::isfinite(relaxation(a, test::kTooShort)["P_sigma_c"]));
    EXPECT_TRUE(relaxation(a, test::kTooShort).ok("tau"))
        << relaxation(a, test::kTooShort).reason("tau");
    // a relaxation still running (no result.json)
    EXPECT_TRUE(starts(relaxation(a, test::kIncomplete).reason("P"), "branch incomplete"));
    // no relaxation of τ from the unsheared state (τ_0 = 0)
    EXPECT_FALSE(relaxation(a, 0).ok("tau"));
}

TEST_F(SyntheticRun, RelaxationFitsMatchTheTruth) {
    const auto& t = *truth_;
    int checked = 0;
    for (std::size_t i = 0; i < analysis_->snapshots.size(); ++i) {
        const Row row = relaxation(*analysis_, i);
        if (i == test::kMissingBranches || i == test::kFlat || i == test::kIncomplete) continue;
        if (i != test::kTooShort) {
            ASSERT_TRUE(row.ok("P")) << i << " " << row.reason("P");
            EXPECT_NEAR(row["P_beta"], t.P_beta[i], 0.02 * t.P_beta[i]) << i;
            EXPECT_NEAR(row["P_iota"], t.P_iota[i], 0.01 * t.P_iota[i]) << i;
            EXPECT_NEAR(row["P_sigma_c"], t.P_c[i], 1e-3 * t.P_0[i]) << i;
            EXPECT_NEAR(row["P_t_star"], relaxation_time(t.P_iota[i], t.P_beta[i]),
                        0.01 * row["P_t_star"]);
            EXPECT_DOUBLE_EQ(row["P_sigma_0"], t.P_0[i]);
            // the fixture's decays end long before T_r/10 = 570 (t* <= 600·Γ(1 + 1/1.3))
            EXPECT_EQ(row["P_finished"], row["P_t_star"] <= 570.0 ? 1.0 : 0.0) << i;
            // the free fit (σ_c a third parameter) finds the same decay
            ASSERT_EQ(row.text("P_free_status"), "ok") << i << " " << row.reason("P_free");
            EXPECT_NEAR(row["P_free_beta"], t.P_beta[i], 0.02 * t.P_beta[i]) << i;
            EXPECT_NEAR(row["P_free_sigma_c"], t.P_c[i], 1e-3 * t.P_0[i]) << i;
            ++checked;
        }
        if (i == 0) continue;
        ASSERT_TRUE(row.ok("tau")) << i << " " << row.reason("tau");
        EXPECT_NEAR(row["tau_beta"], t.tau_beta[i], 0.02 * t.tau_beta[i]) << i;
        EXPECT_NEAR(row["tau_iota"], t.tau_iota[i], 0.01 * t.tau_iota[i]) << i;
        EXPECT_NEAR(row["tau_sigma_c"], t.tau_c[i], 1e-3 * t.tau_0[i] + 1e-12) << i;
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
    const double nominal = 1e-4 / std::sqrt(1.014e-4);
    EXPECT_NEAR(j["condition"]["inertial_number_nominal"].get<double>(), nominal, 1e-9);
    // I from the imposed σ_yy and from the measured P, both labelled, and the paper's label
    EXPECT_EQ(j["condition"]["inertial_number_sigma_yy"],
              j["condition"]["inertial_number_nominal"]);
    EXPECT_EQ(st["inertial_number_P"], st["inertial_number"]);
    EXPECT_NEAR(j["condition"]["inertial_number_paper"].get<double>(), 1.917 * nominal, 1e-9);
    EXPECT_NEAR(j["condition"]["t_N"].get<double>(), 3.754, 5e-4);
    // the shear curve's first state (γ = 0) and the stationary means of Z, φ
    EXPECT_EQ(j["shear"]["start"]["strain"].get<double>(), 0.0);
    EXPECT_NEAR(j["shear"]["start"]["Z"].get<double>(), 4.0, 0.2);
    EXPECT_NEAR(st["Z"].get<double>(), 2.7, 0.05);
    EXPECT_TRUE(st["phi"].is_number());
    // the relaxation counts: every snapshot with a readable record has a σ_c
    const auto& rel = j["relaxation"];
    EXPECT_EQ(rel["P_sigma_c"].get<int>() + 2, static_cast<int>(truth_->target.size()));
    EXPECT_EQ(rel["P_ok"].get<int>() + rel["P_no_decay"].get<int>() + rel["P_no_fit"].get<int>(),
              static_cast<int>(truth_->target.size()));
    EXPECT_GE(rel["P_finished"].get<int>(), 12);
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
    EXPECT_TRUE(moduli(a, 1).ok("G"));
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
    EXPECT_TRUE(std::isnan(summary_number(a, "moduli", "G_0")));
    EXPECT_EQ(summary_text(a, "moduli", "G_0_reason"), "G at strain 0: branch missing");
    for (std::size_t i = 0; i < a.snapshots.size(); ++i)
        EXPECT_TRUE(std::isnan(moduli(a, i)["d_G"]));
    EXPECT_TRUE(std::isfinite(moduli(a, 1)["nu"]));
    fs::remove_all(d.parent_path());
}

// A very stretched relaxation (β = 0.15): ι* = 20 is inside the record, but t* ≈ 5e4 is far
// beyond it. σ_c is still the final-window mean (the library's residual_stress of the same
// record: one definition); the free fit, whose σ_c would be an extrapolation, is no_fit; a fit
// with σ_c fixed, if any, is flagged unfinished. The P analysis of the same branch stays.
TEST(RunAnalysis, RelaxationNotResolvedWithinTheRecordIsFlagged) {
    const fs::path d = test::fresh_dir("stretched") / "run";
    test::write_run_fixture(d);
    char stem[64];
    std::snprintf(stem, sizeof stem, "08_gamma_%.4e", test::fixture_strains()[8]);
    const fs::path ts = d / "branches" / stem / "relaxation" / "timeseries.csv";
    const CsvTable old = CsvTable::read(ts);
    const auto t = old.numbers("time");
    const auto P = old.numbers("P");
    std::string csv = "step,time,P,tau,sxx,syy,sxy,Z,Z_nr,ke\n";
    std::vector<double> taus;
    for (std::size_t k = 0; k < t.size(); ++k) {
        const double tau = 1e-6 + 3e-5 * std::exp(-std::pow(t[k] / 20.0, 0.15));
        taus.push_back(tau);
        char row[256];
        std::snprintf(row, sizeof row, "%zu,%.17g,%.17g,%.17g,0,0,0,3,3,0\n", k, t[k], P[k], tau);
        csv += row;
    }
    grainfork::write_text_atomic(ts, csv);
    const RunAnalysis a = compute_run_analysis(d);
    const Row r = relaxation(a, 8);
    EXPECT_TRUE(r.ok("P")) << r.reason("P");
    EXPECT_EQ(r.text("tau_free_status"), "no_fit");
    EXPECT_NE(r.reason("tau_free").find("beyond the record duration"), std::string::npos)
        << r.reason("tau_free");
    // timeseries.csv holds 17 digits: the same numbers as taus
    const ResidualStress rs = residual_stress(t, taus);
    EXPECT_EQ(r["tau_sigma_c"], rs.value);
    EXPECT_EQ(r["tau_sigma_c_err"], rs.err);
    EXPECT_GT(r["tau_sigma_c"], 1e-6 + 3e-5 * 0.1);  // far above the asymptote: not finished
    if (r.ok("tau")) {
        EXPECT_EQ(r["tau_finished"], 0.0);
        EXPECT_GT(r["tau_t_star"], 0.1 * r["T_r"]);
    }
    EXPECT_DOUBLE_EQ(r["tau_sigma_0"], 1e-6 + 3e-5);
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
    // I from σ_yy (exact per condition) and from P (1.02 σ_yy in the fixture), the paper's label
    EXPECT_NEAR(cell_number(c, 0, "inertial_number_P_mean"), 1e-3, 1e-9);
    EXPECT_NEAR(cell_number(c, 0, "inertial_number_sigma_yy_mean"), 1e-3 * std::sqrt(1.02), 1e-9);
    EXPECT_EQ(cell_number(c, 0, "inertial_number_sigma_yy_std"), 0.0);
    EXPECT_NEAR(cell_number(c, 0, "inertial_number_paper_mean"), 1.917e-3 * std::sqrt(1.02), 1e-9);
    EXPECT_EQ(cell_number(c, 0, "n"), 600);
    const CsvTable runs = CsvTable::read(out / "runs.csv");
    EXPECT_EQ(cell_number(runs, 0, "inertial_number_P"), cell_number(runs, 0, "I"));
    EXPECT_EQ(cell_number(runs, 0, "start_tau"), 0.0);
    EXPECT_TRUE(std::isfinite(cell_number(runs, 0, "Z_stationary")));
    const auto j = nlohmann::json::parse(read_text(out / "ensemble.json"));
    EXPECT_EQ(j["mu_of_I"]["status"], "ok");
    // the data straddle I_0 = 0.01 (1e-3 … 0.1): μ_1 and I_0 constrained, μ_2 needs I >= 0.03
    EXPECT_EQ(j["mu_of_I"]["mu_1_constrained"], e.mu_of_i.mu_1_constrained);
    EXPECT_EQ(j["mu_of_I"]["I_0_constrained"], e.mu_of_i.i_0_constrained);
    EXPECT_TRUE(j["mu_of_I"]["I_0_constrained"].get<bool>());
    EXPECT_NEAR(j["mu_of_I"]["I_max"].get<double>(), 0.1, 1e-9);
    // the same fit over the paper's labels, 1.917 sqrt(P/σ_yy) = 1.917 sqrt(1.02) times I(P) here:
    // the same μ_1, μ_2 and I_0 scaled by that factor (the model depends on I/I_0 only)
    const double label = 1.917 * std::sqrt(1.02);
    ASSERT_EQ(j["mu_of_I_paper"]["status"], "ok") << j["mu_of_I_paper"]["reason"];
    EXPECT_NEAR(j["mu_of_I_paper"]["mu_1"].get<double>(), e.mu_of_i.mu_1, 1e-6);
    EXPECT_NEAR(j["mu_of_I_paper"]["mu_2"].get<double>(), e.mu_of_i.mu_2, 1e-6);
    EXPECT_NEAR(j["mu_of_I_paper"]["I_0"].get<double>(), label * e.mu_of_i.i_0,
                1e-6 * label * e.mu_of_i.i_0);
    EXPECT_NEAR(j["mu_of_I_paper"]["I_max"].get<double>(), label * 0.1, 1e-9);
    EXPECT_THAT(j["mu_of_I_paper"]["I"].get<std::string>(), ::testing::HasSubstr("paper"));
    EXPECT_EQ(j["conditions"].size(), 4u);
    EXPECT_NEAR(j["conditions"][0]["t_N"].get<double>(), 3.754, 5e-4);
    EXPECT_EQ(j["conditions"][0]["n"], 600);
    // the relaxation statistics per strain: σ_c for every readable record, the new columns
    const CsvTable rs = CsvTable::read(out / "relaxation_stats.csv");
    const std::size_t row = 10;  // condition c1, snapshot 10 (no degenerate branch there)
    EXPECT_EQ(cell_number(rs, row, "P_sigma_c_n"), 3);
    EXPECT_EQ(cell_number(rs, row, "P_t_star_over_tN_n"), 3);
    EXPECT_NEAR(cell_number(rs, row, "P_t_star_over_tN_mean"),
                cell_number(rs, row, "P_t_star_mean") / j["conditions"][0]["t_N"].get<double>(),
                1e-9 * cell_number(rs, row, "P_t_star_over_tN_mean"));
    EXPECT_EQ(cell_number(rs, row, "P_finished_mean"), 1.0);
    EXPECT_EQ(cell_number(rs, row, "P_no_decay_mean"), 0.0);
    EXPECT_TRUE(std::isfinite(cell_number(rs, row, "tau_free_beta_mean")));
    fs::remove_all(root);
}

// Conditions that differ only in N are separate ensembles, ordered by N at equal I (a size study).
TEST(Ensemble, ConditionsThatDifferInNAreSeparate) {
    const fs::path root = test::fresh_dir("ensemble_n");
    std::vector<fs::path> dirs;
    for (std::uint64_t n : {2000, 500})
        for (std::uint64_t seed : {1, 2}) {
            FixtureSpec s;
            s.seed = seed;
            s.n = n;
            dirs.push_back(root / ("n" + std::to_string(n) + "_s" + std::to_string(seed)));
            test::write_run_fixture(dirs.back(), s);
        }
    const EnsembleAnalysis e = analyze_ensemble(dirs, root / "out");
    ASSERT_EQ(e.conditions.size(), 2u);
    EXPECT_EQ(e.conditions[0].n, 500u);
    EXPECT_EQ(e.conditions[1].n, 2000u);
    EXPECT_EQ(e.conditions[0].members.size(), 2u);
    const CsvTable c = CsvTable::read(root / "out" / "conditions.csv");
    EXPECT_EQ(cell(c, 0, "condition"), "c1");
    EXPECT_EQ(cell_number(c, 0, "n"), 500);
    EXPECT_EQ(cell_number(c, 1, "n"), 2000);
    EXPECT_EQ(cell_number(c, 0, "peak_tau_n"), 2);  // the variability figure's inputs
    EXPECT_TRUE(std::isfinite(cell_number(c, 0, "end_Z_std")));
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
    EXPECT_EQ(j["mu_of_I_paper"]["status"], "no_fit");
    fs::remove_all(root);
}

}  // namespace
}  // namespace grainfork::analysis
