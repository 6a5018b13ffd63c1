#include "analysis/RunAnalysis.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "analysis/CsvTable.hpp"
#include "engine/Error.hpp"
#include "io/Sha256.hpp"
#include "io/TextFile.hpp"

namespace grainfork::analysis {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

namespace {

constexpr double kNaN = kMissing;
constexpr const char* kOscShear = "oscillatory-shear";
constexpr const char* kOscBulk = "oscillatory-bulk";
constexpr const char* kOscSimpleShear = "oscillatory-simple-shear";
constexpr const char* kRelaxation = "relaxation";
constexpr double kDefaultPeriod = 7.1e-4;  // T_p, docs/branches.md

// A one-line, bounded message for a CSV cell.
std::string one_line(std::string s, std::size_t max = 240) {
    for (char& c : s)
        if (c == '\n' || c == '\r' || c == '\t') c = ' ';
    if (s.size() > max) s = s.substr(0, max - 3) + "...";
    return s;
}

std::optional<json> read_json(const fs::path& file, std::string& problem) {
    try {
        return json::parse(read_text(file));
    } catch (const std::exception& e) {
        problem = file.filename().string() + " unreadable: " + one_line(e.what(), 160);
        return std::nullopt;
    }
}

std::string string_field(const json& j, std::initializer_list<const char*> keys) {
    if (!j.is_object()) return "";
    for (const char* k : keys) {
        auto it = j.find(k);
        if (it == j.end()) continue;
        if (it->is_string() && !it->get<std::string>().empty()) return it->get<std::string>();
        if (it->is_number()) return it->dump();
    }
    return "";
}

// The last non-empty line of a (stderr tail) text.
std::string last_line(const std::string& text) {
    std::istringstream in(text);
    std::string line, last;
    while (std::getline(in, line))
        if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
    return last;
}

// What failure.json / result.json say about a failed job, as one line.
std::string failure_detail(const json& j) {
    std::string d = string_field(j, {"message", "reason", "error", "what"});
    const std::string code = string_field(j, {"exit_status", "exit_code", "signal"});
    if (!code.empty()) d += d.empty() ? "exit status " + code : " (exit status " + code + ")";
    std::string tail;
    for (const char* k : {"stderr_tail", "stderr", "tail"}) {
        auto it = j.find(k);
        if (it == j.end()) continue;
        if (it->is_string())
            tail = last_line(it->get<std::string>());
        else if (it->is_array() && !it->empty() && it->back().is_string())
            tail = it->back().get<std::string>();
        if (!tail.empty()) break;
    }
    if (!tail.empty()) d += (d.empty() ? "" : ": ") + tail;
    return one_line(d, 200);
}

// Why the branch in `dir` cannot be used, or nullopt if result.json says ok and the
// timeseries is there. Fills `result` with result.json when it was read.
std::optional<std::string> branch_problem(const fs::path& dir, json& result) {
    if (!fs::is_directory(dir)) return "branch missing";
    if (fs::exists(dir / "failure.json")) {
        std::string problem;
        const auto f = read_json(dir / "failure.json", problem);
        const std::string d = f ? failure_detail(*f) : problem;
        return "branch failed" + (d.empty() ? std::string() : ": " + d);
    }
    if (!fs::exists(dir / "result.json")) return "branch incomplete: no result.json";
    std::string problem;
    const auto r = read_json(dir / "result.json", problem);
    if (!r) return problem;
    result = *r;
    const std::string status = r->value("status", "");
    if (status != "ok") {
        const std::string d = failure_detail(*r);
        return "branch failed: status '" + status + "'" + (d.empty() ? "" : ": " + d);
    }
    if (!fs::exists(dir / "timeseries.csv")) return "timeseries.csv missing";
    return std::nullopt;
}

double json_number(const json& j, std::initializer_list<const char*> keys, double fallback) {
    if (!j.is_object()) return fallback;
    for (const char* k : keys) {
        auto it = j.find(k);
        if (it != j.end() && it->is_number()) return it->get<double>();
    }
    return fallback;
}

// T_p and the number of cycles to fit of an oscillatory branch, from spec.json params
// (docs/branches.md: "period", "fit_cycles"; T_p also accepted as "T_p"), else the defaults.
void branch_params(const fs::path& dir, double& period, double& cycles) {
    period = kDefaultPeriod;
    std::string problem;
    const auto spec = read_json(dir / "spec.json", problem);
    if (!spec || !spec->contains("params")) return;
    const json& p = (*spec)["params"];
    const double t = json_number(p, {"period", "T_p", "t_p"}, kDefaultPeriod);
    if (t > 0.0 && std::isfinite(t)) period = t;
    const double c = json_number(p, {"fit_cycles"}, cycles);
    if (c > 0.0 && std::isfinite(c)) cycles = c;
}

OscillationFit nan_oscillation() {
    OscillationFit f;
    for (double* v :
         {&f.strain_amplitude, &f.stress_amplitude, &f.strain_phase, &f.stress_phase, &f.phase_lag,
          &f.storage_modulus, &f.loss_modulus, &f.storage_modulus_stderr, &f.loss_modulus_stderr,
          &f.strain_residual_rms, &f.stress_residual_rms, &f.principal_axis_slope, &f.cycles})
        *v = kNaN;
    return f;
}

RelaxationFit nan_relaxation(const std::string& reason) {
    RelaxationFit f;
    f.status = Status::no_fit;
    f.reason = reason;
    for (double* v : {&f.sigma_0, &f.sigma_c, &f.beta, &f.iota, &f.t_star, &f.sigma_c_err,
                      &f.beta_err, &f.iota_err, &f.t_star_err, &f.r_squared, &f.rms})
        *v = kNaN;
    f.covariance.setConstant(kNaN);
    return f;
}

BranchModulus modulus_no_fit(std::string reason) {
    BranchModulus m;
    m.fit = nan_oscillation();
    m.status = Status::no_fit;
    m.reason = std::move(reason);
    return m;
}

void analyze_relaxation_branch(const fs::path& dir, RelaxationRow& row) {
    json result;
    if (const auto problem = branch_problem(dir, result)) {
        row.P = nan_relaxation(*problem);
        row.tau = nan_relaxation(*problem);
        return;
    }
    try {
        const CsvTable t = CsvTable::read(dir / "timeseries.csv");
        std::vector<double> time = t.numbers("time");
        row.P_series = t.numbers("P");
        row.tau_series = t.numbers("tau");
        if (t.has("Z")) row.Z_series = t.numbers("Z");
        // t from the first sample (the record starts at the snapshot state, docs/branches.md).
        if (!time.empty()) {
            const double t0 = time.front();
            for (double& x : time) x -= t0;
        }
        row.t = time;
    } catch (const std::exception& e) {
        const std::string reason = "timeseries.csv unreadable: " + one_line(e.what(), 160);
        row.P = nan_relaxation(reason);
        row.tau = nan_relaxation(reason);
        row.t.clear(), row.P_series.clear(), row.tau_series.clear(), row.Z_series.clear();
        return;
    }
    const double record = row.t.empty() ? kNaN : row.t.back();
    auto fit = [&](const std::vector<double>& s) {
        RelaxationFit f = fit_relaxation(row.t, s);
        // σ_0 is the first sample whatever the fit's outcome (the library leaves it unset when
        // it rejects the data before reading it).
        const double sigma_0 = s.empty() ? kNaN : s.front();
        // ι* inside the record is not enough for a very stretched fit (β ≪ 1): t*, the mean
        // relaxation time, can still lie far beyond the record, and σ_c is then an
        // extrapolation (the paper requires t* ≪ T_r).
        if (f.ok() && !(f.t_star <= record)) {
            char buf[200];
            std::snprintf(buf, sizeof buf,
                          "t* = %.4g beyond the record duration %.4g (beta = %.3g, iota* = %.4g): "
                          "the relaxation is not resolved",
                          f.t_star, record, f.beta, f.iota);
            f = nan_relaxation(buf);
            f.samples = s.size();
        }
        f.sigma_0 = sigma_0;
        return f;
    };
    row.P = fit(row.P_series);
    row.tau = fit(row.tau_series);
    if (!row.Z_series.empty()) {
        row.Z_0 = row.Z_series.front();
        row.Z_end = row.Z_series.back();
    }
}

RunConditions read_conditions(const fs::path& dir, std::vector<std::string>& notes) {
    RunConditions c;
    const fs::path file = dir / "config.toml";
    if (!fs::exists(file)) {
        notes.push_back("no config.toml: shear rate, sigma_yy and the loading condition unknown");
        return c;
    }
    try {
        toml::table tbl = toml::parse(read_text(file), file.string());
        c.has_config = true;
        c.n = tbl["system"]["n"].value_or(std::int64_t{0});
        c.seed = tbl["system"]["seed"].value_or(std::int64_t{0});
        c.shear_rate = tbl["shear"]["rate"].value_or(kNaN);
        c.sigma_yy = tbl["shear"]["sigma_yy"].value_or(kNaN);
        c.inertial_number_nominal = inertial_number(c.shear_rate, 1.0, 1.0, c.sigma_yy);
        if (auto* sys = tbl["system"].as_table()) sys->erase("seed");
        std::ostringstream os;
        os << tbl;
        c.condition_key = sha256_hex(os.str());
    } catch (const std::exception& e) {
        notes.push_back("config.toml unreadable: " + one_line(e.what(), 200));
        c.has_config = false;
    }
    return c;
}

void read_shear(const fs::path& dir, RunAnalysis& a) {
    const fs::path file = dir / "thermo.csv";
    if (!fs::exists(file)) {
        a.thermo_problem = "thermo.csv missing";
        return;
    }
    try {
        const CsvTable t = CsvTable::read(file);
        if (t.truncated_last_line())
            a.notes.push_back(
                "thermo.csv: an incomplete last line (still being written?) was ignored");
        std::vector<bool> keep(t.rows(), true);
        if (const auto stage = t.find("stage"))
            for (std::size_t r = 0; r < t.rows(); ++r) keep[r] = t.cell(r, *stage) == "shear";
        a.shear.strain = t.numbers("strain", keep);
        a.shear.tau = t.numbers("tau", keep);
        a.shear.P = t.numbers("P", keep);
        a.shear.syy = t.numbers("syy", keep);
        if (t.has("Z")) a.shear.Z = t.numbers("Z", keep);
        if (t.has("phi")) a.shear.phi = t.numbers("phi", keep);
        if (a.shear.strain.empty()) a.thermo_problem = "no shear rows in thermo.csv";
    } catch (const std::exception& e) {
        a.shear = {};
        a.thermo_problem = "thermo.csv unreadable: " + one_line(e.what(), 200);
    }
}

void shear_features(RunAnalysis& a) {
    const ShearSeries& s = a.shear;
    a.features =
        shear_curve_features(ShearCurve{s.strain, s.tau, s.P, s.syy, s.Z, s.phi}, a.shear_options);
    if (!a.thermo_problem.empty()) {
        a.features.reason = a.thermo_problem;
        a.features.stationary_reason = a.thermo_problem;
    }
    // Stationary mean pressure and the inertial number I = γ̇ d̄ sqrt(ρ/P) (d̄ = ρ = 1).
    double sum = 0.0;
    std::size_t n = 0;
    const double tol = 1e-9 * std::max(1.0, std::abs(a.shear_options.stationary_end));
    for (std::size_t k = 0; k < s.strain.size(); ++k)
        if (s.strain[k] >= a.shear_options.stationary_begin - tol &&
            s.strain[k] <= a.shear_options.stationary_end + tol && std::isfinite(s.P[k])) {
            sum += s.P[k];
            ++n;
        }
    if (n > 0) a.stationary_pressure = sum / static_cast<double>(n);
    a.inertial_number = inertial_number(a.conditions.shear_rate, 1.0, 1.0, a.stationary_pressure);
}

void damage(RunAnalysis& a) {
    const ModuliRow* ref = nullptr;
    for (const auto& r : a.moduli)
        if (r.target_strain == 0.0) {
            ref = &r;
            break;
        }
    if (!ref) {
        a.G_0_reason = a.K_0_reason = "no snapshot at target strain 0";
    } else {
        if (ref->G.status == Status::ok && ref->G.fit.storage_modulus > 0.0)
            a.G_0 = ref->G.fit.storage_modulus;
        else
            a.G_0_reason =
                "G at strain 0: " +
                (ref->G.status == Status::ok ? std::string("not positive") : ref->G.reason);
        if (ref->K.status == Status::ok && ref->K.fit.storage_modulus > 0.0)
            a.K_0 = ref->K.fit.storage_modulus;
        else
            a.K_0_reason =
                "K at strain 0: " +
                (ref->K.status == Status::ok ? std::string("not positive") : ref->K.reason);
    }
    for (auto& r : a.moduli) {
        const double g = r.G.storage(), k = r.K.storage();
        r.d_G = 1.0 - g / a.G_0;  // NaN propagates from a missing G or G_0
        r.d_K = 1.0 - k / a.K_0;
        r.nu = (k - g) / (k + g);  // 2D Poisson ratio
    }
}

void cross_check(RunAnalysis& a) {
    auto check = [&](const ModuliRow& r, const BranchModulus& m, const char* name) {
        if (m.status != Status::ok || !std::isfinite(m.reported_modulus)) return;
        // The branch engine may fit differently (trend order, window); only a difference well
        // beyond the statistical error of the refit is worth a note.
        const double ours = m.fit.storage_modulus;
        const double tol = 5.0 * m.fit.storage_modulus_stderr + 1e-9 * std::abs(ours);
        if (std::abs(ours - m.reported_modulus) > tol)
            a.notes.push_back(std::string(name) + " at snapshot " + std::to_string(r.index) +
                              ": refit " + csv_number(ours) + " differs from result.json " +
                              csv_number(m.reported_modulus) + " by more than 5 standard errors");
    };
    for (const auto& r : a.moduli) {
        check(r, r.G, "G");
        check(r, r.K, "K");
        check(r, r.G_s, "G_s");
    }
}

}  // namespace

BranchModulus analyze_oscillatory_branch(const fs::path& dir, const std::string& kind,
                                         double cycles) {
    json result;
    if (const auto problem = branch_problem(dir, result)) return modulus_no_fit(*problem);
    BranchModulus m = modulus_no_fit("");
    branch_params(dir, m.period, cycles);
    m.cycles = cycles;
    if (result.contains("summary"))
        m.reported_modulus = json_number(result["summary"], {"modulus"}, kNaN);
    std::vector<double> t, strain, stress;
    try {
        const CsvTable ts = CsvTable::read(dir / "timeseries.csv");
        t = ts.numbers("time");
        strain = ts.numbers("strain");
        stress = ts.numbers("stress");
    } catch (const std::exception& e) {
        m.reason = "timeseries.csv unreadable: " + one_line(e.what(), 160);
        return m;
    }
    // Sign conventions of docs/branches.md: G = −slope (pure shear), K = −slope (bulk),
    // G_s = +slope (simple shear). The fit gets the stress signed so its modulus is positive.
    const double sign = kind == kOscSimpleShear ? 1.0 : -1.0;
    for (double& s : stress) s *= sign;
    if (t.empty()) {
        m.reason = "timeseries.csv has no rows";
        return m;
    }
    for (double x : t)
        if (!std::isfinite(x)) {
            m.reason = "non-finite time in timeseries.csv";
            return m;
        }
    const SampleWindow w = select_last_cycles(t, m.period, cycles);
    const auto ws = w.slice(stress);
    if (w.size() >= 2 && std::all_of(ws.begin(), ws.end(), [&](double v) { return v == ws[0]; })) {
        m.reason = "flat stress signal in the analysis window (no stress response)";
        return m;
    }
    m.fit = fit_oscillation(w.slice(t), w.slice(strain), ws, m.period);
    m.status = m.fit.status;
    m.reason = m.fit.reason;
    if (m.status == Status::ok && m.fit.cycles < cycles - 0.5)
        m.reason = "record shorter than " + csv_number(cycles) + " cycles: fitted on " +
                   csv_number(m.fit.cycles);
    return m;
}

RunAnalysis compute_run_analysis(const fs::path& dir) {
    RunAnalysis a;
    a.dir = dir;
    const fs::path manifest_file = dir / "manifest.json";
    if (!fs::exists(manifest_file))
        throw Error(dir.string() + ": not a grainfork run directory (no manifest.json)");
    json manifest;
    try {
        manifest = json::parse(read_text(manifest_file));
    } catch (const json::exception& e) {
        throw Error(manifest_file.string() + ": malformed manifest: " + e.what());
    }
    a.shear_status = manifest.value("shear_status", "");
    a.conditions = read_conditions(dir, a.notes);
    read_shear(dir, a);
    shear_features(a);

    const json snaps = manifest.value("snapshots", json::array());
    for (const auto& s : snaps) {
        ModuliRow m;
        RelaxationRow r;
        try {
            m.index = s.at("index").get<std::size_t>();
            m.target_strain = s.at("target_strain").get<double>();
            m.strain = s.value("strain", kNaN);
            m.stem = fs::path(s.at("file").get<std::string>()).stem().string();
        } catch (const json::exception& e) {
            throw Error(manifest_file.string() + ": malformed snapshot entry: " + e.what());
        }
        const fs::path b = dir / "branches" / m.stem;
        m.G = analyze_oscillatory_branch(b / kOscShear, kOscShear, a.cycles_analyzed);
        m.K = analyze_oscillatory_branch(b / kOscBulk, kOscBulk, a.cycles_analyzed);
        m.G_s = analyze_oscillatory_branch(b / kOscSimpleShear, kOscSimpleShear, a.cycles_analyzed);
        r.index = m.index;
        r.target_strain = m.target_strain;
        r.strain = m.strain;
        r.stem = m.stem;
        analyze_relaxation_branch(b / kRelaxation, r);
        a.moduli.push_back(std::move(m));
        a.relaxation.push_back(std::move(r));
    }
    std::stable_sort(a.moduli.begin(), a.moduli.end(),
                     [](const ModuliRow& x, const ModuliRow& y) { return x.index < y.index; });
    std::stable_sort(
        a.relaxation.begin(), a.relaxation.end(),
        [](const RelaxationRow& x, const RelaxationRow& y) { return x.index < y.index; });
    damage(a);
    cross_check(a);
    return a;
}

// ---------------------------------------------------------------------------------------------
// Writers

namespace {

std::string n(double v) {
    return csv_number(v);
}

json jnum(double v) {
    return std::isfinite(v) ? json(v) : json(nullptr);  // JSON has no NaN: null
}

std::string moduli_csv(const RunAnalysis& a) {
    std::string s =
        "index,target_strain,strain,"
        "G,G_err,G_loss,G_loss_err,G_axis,G_phase,G_strain_amp,G_stress_amp,G_samples,G_status,"
        "G_reason,"
        "K,K_err,K_loss,K_loss_err,K_axis,K_phase,K_strain_amp,K_stress_amp,K_samples,K_status,"
        "K_reason,"
        "G_s,G_s_err,G_s_loss,G_s_loss_err,G_s_axis,G_s_phase,G_s_strain_amp,G_s_stress_amp,"
        "G_s_samples,G_s_status,G_s_reason,"
        "d_G,d_K,nu\n";
    auto mod = [](const BranchModulus& m) {
        const bool ok = m.status == Status::ok;
        const OscillationFit& f = m.fit;
        auto v = [&](double x) { return n(ok ? x : kNaN); };
        return v(f.storage_modulus) + "," + v(f.storage_modulus_stderr) + "," + v(f.loss_modulus) +
               "," + v(f.loss_modulus_stderr) + "," + v(f.principal_axis_slope) + "," +
               v(f.phase_lag) + "," + v(f.strain_amplitude) + "," + v(f.stress_amplitude) + "," +
               std::to_string(ok ? f.samples : 0) + "," + to_string(m.status) + "," +
               csv_field(m.reason) + ",";
    };
    for (const auto& r : a.moduli)
        s += std::to_string(r.index) + "," + n(r.target_strain) + "," + n(r.strain) + "," +
             mod(r.G) + mod(r.K) + mod(r.G_s) + n(r.d_G) + "," + n(r.d_K) + "," + n(r.nu) + "\n";
    return s;
}

std::string relaxation_csv(const RunAnalysis& a) {
    std::string s = "index,target_strain,strain";
    for (const char* q : {"P", "tau"})
        for (const char* c :
             {"sigma_0", "sigma_c", "sigma_c_err", "beta", "beta_err", "iota", "iota_err", "t_star",
              "t_star_err", "r2", "rms", "samples", "status", "reason"})
            s += std::string(",") + q + "_" + c;
    s += ",Z_0,Z_end\n";
    auto fit = [](const RelaxationFit& f) {
        return n(f.sigma_0) + "," + n(f.sigma_c) + "," + n(f.sigma_c_err) + "," + n(f.beta) + "," +
               n(f.beta_err) + "," + n(f.iota) + "," + n(f.iota_err) + "," + n(f.t_star) + "," +
               n(f.t_star_err) + "," + n(f.r_squared) + "," + n(f.rms) + "," +
               std::to_string(f.samples) + "," + to_string(f.status) + "," + csv_field(f.reason);
    };
    for (const auto& r : a.relaxation)
        s += std::to_string(r.index) + "," + n(r.target_strain) + "," + n(r.strain) + "," +
             fit(r.P) + "," + fit(r.tau) + "," + n(r.Z_0) + "," + n(r.Z_end) + "\n";
    return s;
}

std::string relaxation_curves_csv(const RunAnalysis& a) {
    std::string s = "index,target_strain,t,P,tau,Z,P_fit,tau_fit\n";
    auto model = [](const RelaxationFit& f, double t) {
        return f.ok() ? relaxation_model(t, f.sigma_0, f.sigma_c, f.beta, f.iota) : kNaN;
    };
    for (const auto& r : a.relaxation)
        for (std::size_t k = 0; k < r.t.size(); ++k)
            s += std::to_string(r.index) + "," + n(r.target_strain) + "," + n(r.t[k]) + "," +
                 n(r.P_series[k]) + "," + n(r.tau_series[k]) + "," +
                 n(k < r.Z_series.size() ? r.Z_series[k] : kNaN) + "," + n(model(r.P, r.t[k])) +
                 "," + n(model(r.tau, r.t[k])) + "\n";
    return s;
}

json summary_json(const RunAnalysis& a) {
    const ShearCurveFeatures& f = a.features;
    const RunConditions& c = a.conditions;
    json j;
    j["format"] = "grainfork-analysis";
    j["format_version"] = 1;
    j["run"] = {{"dir", fs::absolute(a.dir).lexically_normal().string()},
                {"n", c.n},
                {"seed", c.seed},
                {"shear_status", a.shear_status},
                {"snapshots", a.moduli.size()}};
    j["condition"] = {{"key", c.condition_key},
                      {"shear_rate", jnum(c.shear_rate)},
                      {"sigma_yy", jnum(c.sigma_yy)},
                      {"inertial_number_nominal", jnum(c.inertial_number_nominal)}};
    j["shear"] = {{"status", to_string(f.status)},
                  {"reason", f.reason},
                  {"samples", a.shear.strain.size()},
                  {"peak",
                   {{"tau", jnum(f.peak_tau)},
                    {"strain", jnum(f.peak_strain)},
                    {"P", jnum(f.peak_pressure)},
                    {"Z", jnum(f.peak_z)},
                    {"phi", jnum(f.peak_phi)}}},
                  {"end",
                   {{"strain", jnum(f.end_strain)},
                    {"tau", jnum(f.end_tau)},
                    {"P", jnum(f.end_pressure)},
                    {"Z", jnum(f.end_z)},
                    {"phi", jnum(f.end_phi)}}},
                  {"stationary",
                   {{"status", to_string(f.stationary_status)},
                    {"reason", f.stationary_reason},
                    {"strain_begin", a.shear_options.stationary_begin},
                    {"strain_end", a.shear_options.stationary_end},
                    {"samples", f.stationary_count},
                    {"mu", jnum(f.stationary_mu)},
                    {"mu_std", jnum(f.stationary_mu_std)},
                    {"P", jnum(a.stationary_pressure)},
                    {"inertial_number", jnum(a.inertial_number)}}}};
    auto count = [&](auto get) {
        std::size_t ok = 0;
        for (const auto& r : a.moduli) ok += get(r) ? 1 : 0;
        return ok;
    };
    std::size_t p_ok = 0, tau_ok = 0;
    for (const auto& r : a.relaxation) p_ok += r.P.ok(), tau_ok += r.tau.ok();
    j["moduli"] = {
        {"cycles_analyzed", a.cycles_analyzed},
        {"G_0", jnum(a.G_0)},
        {"G_0_reason", a.G_0_reason},
        {"K_0", jnum(a.K_0)},
        {"K_0_reason", a.K_0_reason},
        {"G_ok", count([](const ModuliRow& r) { return r.G.status == Status::ok; })},
        {"K_ok", count([](const ModuliRow& r) { return r.K.status == Status::ok; })},
        {"G_s_ok", count([](const ModuliRow& r) { return r.G_s.status == Status::ok; })}};
    j["relaxation"] = {{"P_ok", p_ok}, {"tau_ok", tau_ok}};
    j["notes"] = a.notes;
    j["files"] = {"moduli.csv", "relaxation.csv", "relaxation_curves.csv", "summary.json"};
    return j;
}

}  // namespace

void write_run_analysis(const RunAnalysis& a, const fs::path& out) {
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw Error(out.string() + ": cannot create directory: " + ec.message());
    write_text_atomic(out / "moduli.csv", moduli_csv(a));
    write_text_atomic(out / "relaxation.csv", relaxation_csv(a));
    write_text_atomic(out / "relaxation_curves.csv", relaxation_curves_csv(a));
    write_text_atomic(out / "summary.json", summary_json(a).dump(2) + "\n");
}

RunAnalysis analyze_run(const fs::path& dir) {
    RunAnalysis a = compute_run_analysis(dir);
    write_run_analysis(a, dir / "analysis");
    return a;
}

}  // namespace grainfork::analysis
