#pragma once
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "analysis/ShearCurve.hpp"
#include "analysis/Status.hpp"
#include "kinds/BranchKind.hpp"

namespace grainfork::analysis {

/// The analysis of one run directory (docs/analysis.md): it reads manifest.json, config.toml,
/// thermo.csv and branches/<stem>/<kind>/ (docs/branches.md), has every kind of the registry
/// (kinds/KindRegistry.hpp) analyse its branches and writes one table per analysis table
/// (analysis/moduli.csv, relaxation.csv, ...; curve files such as relaxation_curves.csv) and
/// analysis/summary.json. Every snapshot of the manifest gets a row in every table; a branch
/// that is missing, failed, incomplete or unreadable gives a no_fit entry with the reason,
/// never an exception. Exceptions (grainfork::Error) only for a directory that is not a
/// run (no manifest.json, malformed manifest) or an output that cannot be written.
///
/// Units are those of the run (reduced: d̄ = 1, ρ = 1, E = 1; stress E·d̄, time d̄·sqrt(ρ/E)).
/// Stress is compressive-positive (MODEL.md §6).

/// "Not available": the value of every numeric field without a measurement.
inline constexpr double kMissing = kNaN;

/// The loading of a run, from its resolved config.toml ([system] n, seed; [shear] rate,
/// sigma_yy). NaN / 0 where the file is missing or lacks the key.
struct RunConditions {
    bool has_config = false;
    std::uint64_t n = 0;
    std::uint64_t seed = 0;
    double shear_rate = kMissing;  ///< γ̇, 1/time
    double sigma_yy = kMissing;    ///< controlled normal stress
    /// γ̇·d̄·sqrt(ρ/σ_yy): the nominal inertial number of the loading condition (identical for
    /// all seeds of a condition, so it labels the condition; MODEL.md §1).
    double inertial_number_nominal = kMissing;
    /// The paper's label for that loading, 1.917 × inertial_number_nominal (engine/Units.hpp).
    double inertial_number_paper = kMissing;
    /// The paper's time unit t_N = 2π·sqrt(m̄/(d̄·K_N)) in τ: [units] t_N, else from [material] kn.
    double t_N = kMissing;
    /// SHA-256 of config.toml with [system] seed removed: runs with the same key differ only by
    /// their seed and form one ensemble. Empty without config.toml.
    std::string condition_key;
};

/// A snapshot of manifest.json: one row of every table.
struct SnapshotRow {
    std::size_t index = 0;
    double target_strain = kMissing, strain = kMissing;
    std::string stem;  ///< snapshot file name without .gfsnap
};

/// One table of the run's analysis: which table (kinds/BranchKind.hpp) and what it holds, its
/// rows aligned with RunAnalysis::snapshots.
struct RunTable {
    const AnalysisTable* table = nullptr;
    TableResult result;
};

/// The shear rows of thermo.csv (stage == "shear"), after the preceding stage's last row (the
/// state the shear starts from, γ = 0) when the first shear row is past γ = 0.
struct ShearSeries {
    std::vector<double> strain, tau, P, syy, Z, phi;
};

struct RunAnalysis {
    std::filesystem::path dir;
    RunConditions conditions;
    std::string shear_status;    ///< manifest.json shear_status
    std::string thermo_problem;  ///< why there is no shear curve, if there is none
    ShearSeries shear;
    ShearCurveOptions shear_options;
    ShearCurveFeatures features;  ///< features.stationary_pressure: mean P over the window
    /// I = γ̇·d̄·sqrt(ρ/P) with P the stationary mean pressure (MODEL.md §1); NaN without it.
    double inertial_number = kMissing;

    std::vector<SnapshotRow> snapshots;  ///< in index order
    /// One per analysis table of the kind registry (moduli, relaxation, ...), in its order.
    std::vector<RunTable> tables;
    std::vector<std::string> notes;  ///< warnings (no config.toml, an incomplete thermo.csv)

    /// The table named `name` (grainfork::Error if there is none).
    const TableResult& table(const std::string& name) const;
};

/// Reads and fits everything, writes nothing.
RunAnalysis compute_run_analysis(const std::filesystem::path& dir);

/// Writes the tables and summary.json of `a` into `out` (created if needed), atomically.
void write_run_analysis(const RunAnalysis& a, const std::filesystem::path& out);

/// compute_run_analysis(dir), written to dir/analysis/. The last stage of `grainfork run`.
RunAnalysis analyze_run(const std::filesystem::path& dir);

/// The cells of one branch directory `dir` of `kind` (docs/branches.md): its timeseries.csv
/// analysed by the kind with the parameters of its spec.json (defaults for what it lacks).
/// Never throws for bad data: the kind's no_result with the reason.
KindCells analyze_branch(const std::filesystem::path& dir, const BranchKind& kind,
                         const RunContext& run);

/// The kinds and the tables of `a` (or, without one, of the registry) as summary.json and
/// ensemble.json describe them for scripts/plot.py: {"kinds": [...], "tables": [...]}.
nlohmann::ordered_json kinds_description(const RunAnalysis* a);

}  // namespace grainfork::analysis
