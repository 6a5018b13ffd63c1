#include "analysis/EnsembleAnalysis.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <set>

#include "analysis/CsvTable.hpp"
#include "analysis/Ensemble.hpp"
#include "analysis/JsonNumber.hpp"
#include "engine/Error.hpp"
#include "io/TextFile.hpp"

namespace grainfork::analysis {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

namespace {

constexpr std::size_t kMaxCurvePoints = 2000;

struct Scalar {
    std::string name;
    std::function<double(const RunAnalysis&)> get;
};

const std::vector<Scalar>& run_scalars() {
    using A = RunAnalysis;
    static const std::vector<Scalar> q = {
        {"I", [](const A& a) { return a.inertial_number; }},
        {"mu", [](const A& a) { return a.features.stationary_mu; }},
        {"mu_std", [](const A& a) { return a.features.stationary_mu_std; }},
        {"P_stationary", [](const A& a) { return a.features.stationary_pressure; }},
        {"peak_tau", [](const A& a) { return a.features.peak_tau; }},
        {"peak_strain", [](const A& a) { return a.features.peak_strain; }},
        {"peak_P", [](const A& a) { return a.features.peak_pressure; }},
        {"peak_Z", [](const A& a) { return a.features.peak_z; }},
        {"peak_phi", [](const A& a) { return a.features.peak_phi; }},
        {"end_strain", [](const A& a) { return a.features.end_strain; }},
        {"end_tau", [](const A& a) { return a.features.end_tau; }},
        {"end_P", [](const A& a) { return a.features.end_pressure; }},
        {"end_Z", [](const A& a) { return a.features.end_z; }},
        {"end_phi", [](const A& a) { return a.features.end_phi; }},
        {"start_tau", [](const A& a) { return a.features.start_tau; }},
        {"start_P", [](const A& a) { return a.features.start_pressure; }},
        {"start_Z", [](const A& a) { return a.features.start_z; }},
        {"start_phi", [](const A& a) { return a.features.start_phi; }},
        {"Z_stationary", [](const A& a) { return a.features.stationary_z; }},
        {"phi_stationary", [](const A& a) { return a.features.stationary_phi; }},
        // the inertial number from the imposed σ_yy and from the measured P, and the paper's label
        {"inertial_number_sigma_yy",
         [](const A& a) { return a.conditions.inertial_number_nominal; }},
        {"inertial_number_P", [](const A& a) { return a.inertial_number; }},
        {"inertial_number_paper", [](const A& a) { return a.conditions.inertial_number_paper; }},
    };
    return q;
}

// The fixed run scalars, then the tables' run values (G_0, K_0), named as in the first run.
std::vector<Scalar> all_run_scalars(const EnsembleAnalysis& e) {
    std::vector<Scalar> q = run_scalars();
    if (e.runs.empty()) return q;
    for (std::size_t t = 0; t < e.runs[0].tables.size(); ++t) {
        const auto& values = e.runs[0].tables[t].result.run_values;
        for (std::size_t v = 0; v < values.size(); ++v)
            q.push_back({values[v].first, [t, v](const RunAnalysis& a) {
                             return a.tables[t].result.run_values[v].second;
                         }});
    }
    return q;
}

// Linear interpolation of (x, y) at g, x ascending; NaN outside [x.front(), x.back()].
double interpolate(const std::vector<double>& x, const std::vector<double>& y, double g) {
    if (x.empty() || !(g >= x.front()) || !(g <= x.back())) return kNaN;
    const auto it = std::lower_bound(x.begin(), x.end(), g);
    const std::size_t k = static_cast<std::size_t>(it - x.begin());
    if (x[k] == g) return y[k];
    const double w = (g - x[k - 1]) / (x[k] - x[k - 1]);
    return y[k - 1] + w * (y[k] - y[k - 1]);
}

// A run's shear curve as (strain ascending, strictly) → values; repeated strains keep the
// last sample.
struct SortedCurve {
    std::vector<double> x;
    std::vector<std::vector<double>> y;  // tau, P, Z, phi, mu
};

SortedCurve sorted_curve(const ShearSeries& s) {
    std::vector<std::size_t> order(s.strain.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return s.strain[a] < s.strain[b]; });
    SortedCurve c;
    c.y.resize(5);
    auto at = [](const std::vector<double>& v, std::size_t k) {
        return k < v.size() ? v[k] : kNaN;
    };
    for (std::size_t k : order) {
        if (!std::isfinite(s.strain[k])) continue;
        const double vals[5] = {s.tau[k], s.P[k], at(s.Z, k), at(s.phi, k), s.tau[k] / s.syy[k]};
        if (!c.x.empty() && c.x.back() == s.strain[k]) {
            for (int q = 0; q < 5; ++q) c.y[q].back() = vals[q];
            continue;
        }
        c.x.push_back(s.strain[k]);
        for (int q = 0; q < 5; ++q) c.y[q].push_back(vals[q]);
    }
    return c;
}

std::string stats_cells(const EnsembleStats& s) {
    return csv_number(s.mean) + "," + csv_number(s.stddev) + "," + std::to_string(s.count);
}

// <table>_stats.csv: condition,target_strain,runs, then mean, std, n of the snapshot strain and
// of every ensemble quantity of the table, per condition and target strain.
std::string per_strain_stats(const EnsembleAnalysis& e, std::size_t table) {
    std::vector<std::string> names{"strain"};
    if (!e.runs.empty())
        for (const auto& q : e.runs[0].tables[table].result.stat_names) names.push_back(q);
    std::string s = "condition,target_strain,runs";
    for (const auto& q : names) s += "," + q + "_mean," + q + "_std," + q + "_n";
    s += "\n";
    for (const auto& c : e.conditions) {
        std::vector<double> keys;
        std::vector<std::vector<double>> values(names.size());
        for (std::size_t m : c.members) {
            const RunAnalysis& a = e.runs[m];
            const TableResult& t = a.tables[table].result;
            for (std::size_t r = 0; r < a.snapshots.size(); ++r) {
                keys.push_back(a.snapshots[r].target_strain);
                values[0].push_back(a.snapshots[r].strain);
                for (std::size_t q = 1; q < names.size(); ++q)
                    values[q].push_back(t.stats[r][q - 1]);
            }
        }
        std::vector<double> ones(keys.size(), 1.0);
        const auto runs = summarize_by_key(keys, ones);
        std::vector<std::vector<KeyedStats>> stats;
        for (const auto& v : values) stats.push_back(summarize_by_key(keys, v));
        for (std::size_t k = 0; k < runs.size(); ++k) {
            s += c.id + "," + csv_number(runs[k].key) + "," + std::to_string(runs[k].stats.count);
            for (const auto& st : stats) s += "," + stats_cells(st[k].stats);
            s += "\n";
        }
    }
    return s;
}

std::vector<std::string> stats_files(const EnsembleAnalysis& e) {
    std::vector<std::string> f;
    if (!e.runs.empty())
        for (const auto& t : e.runs[0].tables) f.push_back(t.table->name + "_stats.csv");
    return f;
}

std::string shear_stats_csv(const EnsembleAnalysis& e) {
    static const char* names[5] = {"tau", "P", "Z", "phi", "mu"};
    std::string s = "condition,strain,runs";
    for (const char* q : names) s += std::string(",") + q + "_mean," + q + "_std," + q + "_n";
    s += "\n";
    for (const auto& c : e.conditions) {
        std::vector<SortedCurve> curves;
        std::size_t longest = 0;
        for (std::size_t m : c.members) {
            curves.push_back(sorted_curve(e.runs[m].shear));
            if (curves.back().x.size() > curves[longest].x.size()) longest = curves.size() - 1;
        }
        if (curves.empty() || curves[longest].x.empty()) continue;
        const std::vector<double>& x = curves[longest].x;
        const std::size_t stride = (x.size() + kMaxCurvePoints - 1) / kMaxCurvePoints;
        for (std::size_t k = 0; k < x.size(); k += stride) {
            const double g = x[k];
            std::size_t runs = 0;
            std::string cells;
            for (int q = 0; q < 5; ++q) {
                std::vector<double> v;
                for (const auto& cv : curves) v.push_back(interpolate(cv.x, cv.y[q], g));
                const EnsembleStats st = summarize(v);
                if (q == 0) runs = st.count;
                cells += "," + stats_cells(st);
            }
            s += c.id + "," + csv_number(g) + "," + std::to_string(runs) + cells + "\n";
        }
    }
    return s;
}

std::string runs_csv(const EnsembleAnalysis& e) {
    std::string s = "dir,condition,seed,n,shear_rate,sigma_yy,I_nominal,shear_status,mu_status";
    const std::vector<Scalar> scalars = all_run_scalars(e);
    for (const auto& q : scalars) s += "," + q.name;
    s += "\n";
    for (const auto& c : e.conditions)
        for (std::size_t m : c.members) {
            const RunAnalysis& a = e.runs[m];
            s += csv_field(fs::absolute(a.dir).lexically_normal().string()) + "," + c.id + "," +
                 std::to_string(a.conditions.seed) + "," + std::to_string(a.conditions.n) + "," +
                 csv_number(a.conditions.shear_rate) + "," + csv_number(a.conditions.sigma_yy) +
                 "," + csv_number(a.conditions.inertial_number_nominal) + "," +
                 csv_field(a.shear_status) + "," + to_string(a.features.stationary_status);
            for (const auto& q : scalars) s += "," + csv_number(q.get(a));
            s += "\n";
        }
    return s;
}

std::string conditions_csv(const EnsembleAnalysis& e) {
    std::string s = "condition,key,shear_rate,sigma_yy,I_nominal,runs,n";
    const std::vector<Scalar> scalars = all_run_scalars(e);
    for (const auto& q : scalars) s += "," + q.name + "_mean," + q.name + "_std," + q.name + "_n";
    s += "\n";
    for (const auto& c : e.conditions) {
        s += c.id + "," + c.key + "," + csv_number(c.shear_rate) + "," + csv_number(c.sigma_yy) +
             "," + csv_number(c.inertial_number_nominal) + "," + std::to_string(c.members.size()) +
             "," + std::to_string(c.n);
        for (const auto& q : scalars) {
            std::vector<double> v;
            for (std::size_t m : c.members) v.push_back(q.get(e.runs[m]));
            s += "," + stats_cells(summarize(v));
        }
        s += "\n";
    }
    return s;
}

json ensemble_json(const EnsembleAnalysis& e) {
    json j;
    j["format"] = "grainfork-ensemble";
    j["format_version"] = 1;
    j["conditions"] = json::array();
    for (const auto& c : e.conditions) {
        json m = json::array();
        for (std::size_t k : c.members)
            m.push_back(fs::absolute(e.runs[k].dir).lexically_normal().string());
        j["conditions"].push_back(
            {{"id", c.id},
             {"key", c.key},
             {"shear_rate", json_number(c.shear_rate)},
             {"sigma_yy", json_number(c.sigma_yy)},
             {"inertial_number_nominal", json_number(c.inertial_number_nominal)},
             {"inertial_number_sigma_yy", json_number(c.inertial_number_nominal)},
             {"inertial_number_paper", json_number(c.inertial_number_paper)},
             {"n", c.n},
             {"t_N", json_number(c.t_N)},
             {"runs", m}});
    }
    const auto mu_of_i = [&](const MuIFit& f, const char* axis) {
        return json{{"model", "mu = mu_1 + (mu_2 - mu_1)/(I_0/I + 1)"},
                    {"I", axis},
                    {"status", to_string(f.status)},
                    {"reason", f.reason},
                    {"points", e.mu_of_i_points},
                    {"conditions", e.mu_of_i_distinct_i},
                    {"mu_1", json_number(f.ok() ? f.mu_1 : kNaN)},
                    {"mu_1_err", json_number(f.ok() ? f.mu_1_err : kNaN)},
                    {"mu_2", json_number(f.ok() ? f.mu_2 : kNaN)},
                    {"mu_2_err", json_number(f.ok() ? f.mu_2_err : kNaN)},
                    {"I_0", json_number(f.ok() ? f.i_0 : kNaN)},
                    {"I_0_err", json_number(f.ok() ? f.i_0_err : kNaN)},
                    {"mu_1_constrained", f.ok() && f.mu_1_constrained},
                    {"mu_2_constrained", f.ok() && f.mu_2_constrained},
                    {"I_0_constrained", f.ok() && f.i_0_constrained},
                    {"I_min", json_number(f.ok() ? f.i_min : kNaN)},
                    {"I_max", json_number(f.ok() ? f.i_max : kNaN)},
                    {"r2", json_number(f.ok() ? f.r_squared : kNaN)},
                    {"rms", json_number(f.ok() ? f.rms : kNaN)}};
    };
    j["mu_of_I"] = mu_of_i(e.mu_of_i, "gamma_dot d sqrt(rho/P), P the run's stationary mean");
    j["mu_of_I_paper"] =
        mu_of_i(e.mu_of_i_paper, "the paper's label 1.917 gamma_dot d sqrt(rho/sigma_yy)");
    j["notes"] = e.notes;
    json files = {"ensemble.json", "runs.csv", "conditions.csv"};
    for (const std::string& f : stats_files(e)) files.push_back(f);
    files.push_back("shear_stats.csv");
    j["files"] = files;
    const json kinds = kinds_description(e.runs.empty() ? nullptr : &e.runs[0]);
    for (const auto& [k, v] : kinds.items()) j[k] = v;
    return j;
}

}  // namespace

EnsembleAnalysis combine_runs(std::vector<RunAnalysis> runs) {
    EnsembleAnalysis e;
    e.runs = std::move(runs);
    // Group by condition key (runs without config.toml share the empty key).
    std::map<std::string, std::vector<std::size_t>> groups;
    for (std::size_t k = 0; k < e.runs.size(); ++k)
        groups[e.runs[k].conditions.condition_key].push_back(k);
    for (auto& [key, members] : groups) {
        ConditionGroup c;
        c.key = key;
        c.members = members;
        const RunConditions& rc = e.runs[members.front()].conditions;
        c.shear_rate = rc.shear_rate;
        c.sigma_yy = rc.sigma_yy;
        c.inertial_number_nominal = rc.inertial_number_nominal;
        c.inertial_number_paper = rc.inertial_number_paper;
        c.t_N = rc.t_N;
        c.n = rc.n;
        std::set<std::uint64_t> seeds;
        for (std::size_t m : members)
            if (e.runs[m].conditions.has_config && !seeds.insert(e.runs[m].conditions.seed).second)
                e.notes.push_back("seed " + std::to_string(e.runs[m].conditions.seed) +
                                  " appears twice in one condition (" + e.runs[m].dir.string() +
                                  "): the runs are not independent");
        e.conditions.push_back(std::move(c));
    }
    std::stable_sort(e.conditions.begin(), e.conditions.end(),
                     [](const ConditionGroup& a, const ConditionGroup& b) {
                         // NaN (unknown I) last; equal I (a size study) by N
                         const double x = a.inertial_number_nominal, y = b.inertial_number_nominal;
                         if (std::isnan(x) != std::isnan(y)) return std::isnan(y);
                         if (x != y) return x < y;
                         return a.n < b.n;
                     });
    for (std::size_t k = 0; k < e.conditions.size(); ++k)
        e.conditions[k].id = "c" + std::to_string(k + 1);

    // μ(I): one point per run, unweighted; the fit's covariance is scaled by the residual
    // variance, so the seed-to-seed scatter within a condition enters the uncertainties.
    std::vector<double> is, labels, mus;
    std::set<std::string> distinct;
    for (const auto& c : e.conditions)
        for (std::size_t m : c.members) {
            const RunAnalysis& a = e.runs[m];
            if (std::isfinite(a.inertial_number) && a.features.stationary_status == Status::ok &&
                std::isfinite(a.features.stationary_mu)) {
                is.push_back(a.inertial_number);
                labels.push_back(a.conditions.inertial_number_paper);
                mus.push_back(a.features.stationary_mu);
                distinct.insert(c.id);
            }
        }
    e.mu_of_i_points = is.size();
    e.mu_of_i_distinct_i = distinct.size();
    if (distinct.size() < 3) {
        e.mu_of_i.status = Status::no_fit;
        e.mu_of_i.reason = "mu(I) needs runs at >= 3 loading conditions (different I); got " +
                           std::to_string(distinct.size()) + " with a stationary mu and an I";
        e.mu_of_i_paper = e.mu_of_i;
    } else {
        e.mu_of_i = fit_mu_of_i(is, mus);
        if (std::all_of(labels.begin(), labels.end(), [](double l) { return std::isfinite(l); })) {
            e.mu_of_i_paper = fit_mu_of_i(labels, mus);
        } else {
            e.mu_of_i_paper.status = Status::no_fit;
            e.mu_of_i_paper.reason = "a run has no paper I label (its config gives no sigma_yy)";
        }
    }
    return e;
}

void write_ensemble_analysis(const EnsembleAnalysis& e, const fs::path& out) {
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw Error(out.string() + ": cannot create directory: " + ec.message());
    write_text_atomic(out / "runs.csv", runs_csv(e));
    write_text_atomic(out / "conditions.csv", conditions_csv(e));
    const std::vector<std::string> files = stats_files(e);
    for (std::size_t t = 0; t < files.size(); ++t)
        write_text_atomic(out / files[t], per_strain_stats(e, t));
    write_text_atomic(out / "shear_stats.csv", shear_stats_csv(e));
    write_text_atomic(out / "ensemble.json", ensemble_json(e).dump(2) + "\n");
}

EnsembleAnalysis analyze_ensemble(const std::vector<fs::path>& dirs, const fs::path& out) {
    if (dirs.empty()) throw Error("analyze: no run directory given");
    std::vector<RunAnalysis> runs;
    for (const auto& d : dirs) runs.push_back(analyze_run(d));
    EnsembleAnalysis e = combine_runs(std::move(runs));
    write_ensemble_analysis(e, out);
    return e;
}

}  // namespace grainfork::analysis
