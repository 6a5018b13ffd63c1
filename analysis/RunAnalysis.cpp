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
#include "analysis/JsonNumber.hpp"
#include "engine/Error.hpp"
#include "engine/Units.hpp"
#include "io/Sha256.hpp"
#include "io/TextFile.hpp"
#include "kinds/KindRegistry.hpp"

namespace grainfork::analysis {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

namespace {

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

// The kind's parameters from spec.json "params" (by their fields), the defaults for what it
// lacks or gives with another type.
ParamValues spec_params(const fs::path& dir, const BranchKind& kind) {
    ParamValues p = params_of(kind, {});
    std::string problem;
    const auto spec = read_json(dir / "spec.json", problem);
    if (!spec || !spec->contains("params") || !(*spec)["params"].is_object()) return p;
    const json& j = (*spec)["params"];
    for (const KindParam& k : kind.params) {
        const auto it = j.find(k.field);
        if (it == j.end()) continue;
        if (std::holds_alternative<double>(k.fallback) && it->is_number())
            p[k.key] = it->get<double>();
        else if (std::holds_alternative<std::uint64_t>(k.fallback) && it->is_number_unsigned())
            p[k.key] = it->get<std::uint64_t>();
        else if (std::holds_alternative<std::string>(k.fallback) && it->is_string())
            p[k.key] = it->get<std::string>();
    }
    return p;
}

/// timeseries.csv as the kinds read it.
class CsvColumns final : public Columns {
  public:
    explicit CsvColumns(const CsvTable& t) : t_(t) {}
    bool has(std::string_view name) const override { return t_.has(name); }
    std::vector<double> numbers(std::string_view name) const override { return t_.numbers(name); }

  private:
    const CsvTable& t_;
};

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
        c.inertial_number_paper = units::kPaperInertialNumberFactor * c.inertial_number_nominal;
        c.t_N = tbl["units"]["t_N"].value_or(kNaN);
        if (!std::isfinite(c.t_N))  // a run written before [units]
            c.t_N = units::normal_contact_period(tbl["material"]["kn"].value_or(kNaN));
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
        if (const auto stage = t.find("stage")) {
            for (std::size_t r = 0; r < t.rows(); ++r) keep[r] = t.cell(r, *stage) == "shear";
            // The state the shear starts from (γ = 0) is the preceding stage's last row: the
            // first shear row is thermo_every steps into the shear.
            const auto first = std::find(keep.begin(), keep.end(), true);
            if (first != keep.begin() && first != keep.end()) {
                const std::size_t r = static_cast<std::size_t>(first - keep.begin());
                const std::vector<double> strain = t.numbers("strain");
                if (strain[r - 1] == 0.0 && strain[r] > 0.0) keep[r - 1] = true;
            }
        }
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
    // I = γ̇ d̄ sqrt(ρ/P) with the stationary mean pressure (d̄ = ρ = 1)
    a.inertial_number =
        inertial_number(a.conditions.shear_rate, 1.0, 1.0, a.features.stationary_pressure);
}

}  // namespace

KindCells analyze_branch(const fs::path& dir, const BranchKind& kind, const RunContext& run) {
    json result;
    if (const auto problem = branch_problem(dir, result)) return kind.no_result(*problem);
    const ParamValues p = spec_params(dir, kind);
    if (const std::string problem = param_problem(kind.params, p, "spec.json params: ");
        !problem.empty())
        return kind.no_result(problem);
    try {
        const CsvTable t = CsvTable::read(dir / "timeseries.csv");
        return kind.analyze(CsvColumns(t), p, run);
    } catch (const std::exception& e) {
        return kind.no_result("timeseries.csv unreadable: " + one_line(e.what(), 160));
    }
}

const TableResult& RunAnalysis::table(const std::string& name) const {
    for (const RunTable& t : tables)
        if (t.table->name == name) return t.result;
    throw Error("run analysis: no table '" + name + "'");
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

    for (const auto& s : manifest.value("snapshots", json::array())) {
        SnapshotRow r;
        try {
            r.index = s.at("index").get<std::size_t>();
            r.target_strain = s.at("target_strain").get<double>();
            r.strain = s.value("strain", kNaN);
            r.stem = fs::path(s.at("file").get<std::string>()).stem().string();
        } catch (const json::exception& e) {
            throw Error(manifest_file.string() + ": malformed snapshot entry: " + e.what());
        }
        a.snapshots.push_back(std::move(r));
    }
    std::stable_sort(a.snapshots.begin(), a.snapshots.end(),
                     [](const SnapshotRow& x, const SnapshotRow& y) { return x.index < y.index; });

    RunContext run;
    run.sigma_yy = a.conditions.sigma_yy;
    run.t_N = a.conditions.t_N;
    for (const AnalysisTable* table : analysis_tables()) {
        RunTable rt{table, {}};
        TableResult& t = rt.result;
        const auto kinds = kinds_of(*table);
        for (const BranchKind* k : kinds) {
            for (const Column& c : k->columns()) t.header.push_back(c.name);
            for (const std::string& q : k->stats()) t.stat_names.push_back(q);
        }
        for (const SnapshotRow& snap : a.snapshots) {
            t.target_strain.push_back(snap.target_strain);
            auto& row = t.rows.emplace_back();
            auto& stats = t.stats.emplace_back();
            for (const BranchKind* k : kinds) {
                KindCells c = analyze_branch(dir / "branches" / snap.stem / k->name, *k, run);
                row.insert(row.end(), c.cells.begin(), c.cells.end());
                stats.insert(stats.end(), c.stats.begin(), c.stats.end());
                for (auto& v : c.curve) {
                    v.insert(v.begin(), {static_cast<double>(snap.index), snap.target_strain});
                    t.curves.push_back(std::move(v));
                }
            }
        }
        table->finish(t);
        // "<q>_ok": how many snapshots have an ok "<q>_status"
        for (std::size_t c = 0; c < t.header.size(); ++c) {
            const std::string& h = t.header[c];
            if (h.size() < 7 || h.compare(h.size() - 7, 7, "_status") != 0) continue;
            std::uint64_t ok = 0;
            for (std::size_t r = 0; r < t.rows.size(); ++r) ok += t.text(r, h) == "ok";
            t.summary.push_back({h.substr(0, h.size() - 7) + "_ok", ok});
        }
        a.tables.push_back(std::move(rt));
    }
    return a;
}

// ---------------------------------------------------------------------------------------------
// Writers

namespace {

std::string cell_text(const Cell& c) {
    if (const double* d = std::get_if<double>(&c)) return csv_number(*d);
    if (const std::uint64_t* k = std::get_if<std::uint64_t>(&c)) return std::to_string(*k);
    return csv_field(std::get<std::string>(c));
}

json cell_json(const Cell& c) {
    if (const double* d = std::get_if<double>(&c)) return json_number(*d);
    if (const std::uint64_t* k = std::get_if<std::uint64_t>(&c)) return *k;
    return std::get<std::string>(c);
}

// <table>.csv: index,target_strain,strain, then the table's columns.
std::string table_csv(const RunAnalysis& a, const TableResult& t) {
    std::string s = "index,target_strain,strain";
    for (const auto& h : t.header) s += "," + h;
    s += "\n";
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
        const SnapshotRow& snap = a.snapshots[r];
        s += std::to_string(snap.index) + "," + csv_number(snap.target_strain) + "," +
             csv_number(snap.strain);
        for (const Cell& c : t.rows[r]) s += "," + cell_text(c);
        s += "\n";
    }
    return s;
}

// <curves>.csv: index,target_strain, then the table's curve columns.
std::string curves_csv(const AnalysisTable& table, const TableResult& t) {
    std::string s = "index,target_strain";
    for (const Column& c : table.curve_columns) s += "," + c.name;
    s += "\n";
    for (const auto& row : t.curves) {
        s += std::to_string(static_cast<std::size_t>(row[0]));
        for (std::size_t k = 1; k < row.size(); ++k) s += "," + csv_number(row[k]);
        s += "\n";
    }
    return s;
}

std::vector<std::string> table_files(const AnalysisTable& t) {
    std::vector<std::string> f{t.name + ".csv"};
    if (!t.curves.empty()) f.push_back(t.curves + ".csv");
    return f;
}

json texts_json(const Texts& texts, json j = json::object()) {
    for (const auto& [k, v] : texts) j[k] = v;
    return j;
}

// A state of the shear curve: {strain, tau, P, Z, phi}.
json state(double strain, double tau, double p, double z, double phi) {
    return {{"strain", json_number(strain)},
            {"tau", json_number(tau)},
            {"P", json_number(p)},
            {"Z", json_number(z)},
            {"phi", json_number(phi)}};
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
                {"snapshots", a.snapshots.size()}};
    j["condition"] = {{"key", c.condition_key},
                      {"shear_rate", json_number(c.shear_rate)},
                      {"sigma_yy", json_number(c.sigma_yy)},
                      {"inertial_number_nominal", json_number(c.inertial_number_nominal)},
                      {"inertial_number_sigma_yy", json_number(c.inertial_number_nominal)},
                      {"inertial_number_paper", json_number(c.inertial_number_paper)},
                      {"t_N", json_number(c.t_N)}};
    j["shear"] = {
        {"status", to_string(f.status)},
        {"reason", f.reason},
        {"samples", a.shear.strain.size()},
        {"peak",
         {{"tau", json_number(f.peak_tau)},
          {"strain", json_number(f.peak_strain)},
          {"P", json_number(f.peak_pressure)},
          {"Z", json_number(f.peak_z)},
          {"phi", json_number(f.peak_phi)}}},
        {"end", state(f.end_strain, f.end_tau, f.end_pressure, f.end_z, f.end_phi)},
        {"start", state(f.start_strain, f.start_tau, f.start_pressure, f.start_z, f.start_phi)},
        {"stationary",
         {{"status", to_string(f.stationary_status)},
          {"reason", f.stationary_reason},
          {"strain_begin", a.shear_options.stationary_begin},
          {"strain_end", a.shear_options.stationary_end},
          {"samples", f.stationary_count},
          {"mu", json_number(f.stationary_mu)},
          {"mu_std", json_number(f.stationary_mu_std)},
          {"P", json_number(f.stationary_pressure)},
          {"Z", json_number(f.stationary_z)},
          {"phi", json_number(f.stationary_phi)},
          {"inertial_number", json_number(a.inertial_number)},
          {"inertial_number_P", json_number(a.inertial_number)}}}};
    for (const RunTable& t : a.tables) {
        json section = json::object();
        for (const auto& [name, c] : t.result.summary) section[name] = cell_json(c);
        j[t.table->name] = section;
    }
    j["notes"] = a.notes;
    json files = json::array();
    for (const RunTable& t : a.tables)
        for (const std::string& f : table_files(*t.table)) files.push_back(f);
    files.push_back("summary.json");
    j["files"] = files;
    const json kinds = kinds_description(&a);
    for (const auto& [k, v] : kinds.items()) j[k] = v;
    return j;
}

}  // namespace

void write_run_analysis(const RunAnalysis& a, const fs::path& out) {
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw Error(out.string() + ": cannot create directory: " + ec.message());
    for (const RunTable& t : a.tables) {
        write_text_atomic(out / (t.table->name + ".csv"), table_csv(a, t.result));
        if (!t.table->curves.empty())
            write_text_atomic(out / (t.table->curves + ".csv"), curves_csv(*t.table, t.result));
    }
    write_text_atomic(out / "summary.json", summary_json(a).dump(2) + "\n");
}

json kinds_description(const RunAnalysis* a) {
    json kinds = json::array();
    for (const BranchKind* k : branch_kinds()) {
        json params = json::array();
        for (const KindParam& p : k->params) {
            json d;
            d["key"] = p.key;
            d["field"] = p.field;
            std::visit([&](const auto& v) { d["default"] = v; }, p.fallback);
            d["unit"] = p.unit;
            params.push_back(d);
        }
        json columns = json::array();
        for (const Column& c : k->columns()) columns.push_back(c.name);
        json figures = json::array();
        for (const FigureRole& f : k->figures) {
            json r = texts_json(f.text, {{"figure", f.figure},
                                         {"renderer", f.renderer},
                                         {"ensemble", f.ensemble},
                                         {"order", f.order}});
            json panels = json::array();
            for (const Texts& p : f.panels) panels.push_back(texts_json(p));
            r["panels"] = panels;
            figures.push_back(r);
        }
        kinds.push_back({{"name", k->name},
                         {"imposed", k->imposed},
                         {"table", k->table().name},
                         {"default", k->by_default},
                         {"params", params},
                         {"columns", columns},
                         {"figures", figures}});
    }
    json tables = json::array();
    const auto all = analysis_tables();
    for (std::size_t i = 0; i < all.size(); ++i) {
        const AnalysisTable& t = *all[i];
        json d{{"name", t.name}, {"files", table_files(t)}, {"stats", t.name + "_stats.csv"}};
        if (a && i < a->tables.size()) {
            json header = {"index", "target_strain", "strain"};
            for (const auto& h : a->tables[i].result.header) header.push_back(h);
            d["columns"] = header;
            json stats = {"strain"};
            for (const auto& q : a->tables[i].result.stat_names) stats.push_back(q);
            d["stat_columns"] = stats;
        }
        tables.push_back(d);
    }
    return {{"kinds", kinds}, {"tables", tables}};
}

RunAnalysis analyze_run(const fs::path& dir) {
    RunAnalysis a = compute_run_analysis(dir);
    write_run_analysis(a, dir / "analysis");
    return a;
}

}  // namespace grainfork::analysis
