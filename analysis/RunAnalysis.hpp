#pragma once
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "analysis/Oscillation.hpp"
#include "analysis/RelaxationFit.hpp"
#include "analysis/ShearCurve.hpp"
#include "analysis/Status.hpp"

namespace grainfork::analysis {

/// The analysis of one run directory (docs/analysis.md): it reads manifest.json, config.toml,
/// thermo.csv and branches/<stem>/<kind>/ (docs/branches.md), fits with the pure functions of
/// this directory and writes analysis/moduli.csv, analysis/relaxation.csv,
/// analysis/relaxation_curves.csv and analysis/summary.json. Every snapshot of the manifest gets a
/// row; a branch that is missing, failed, incomplete or unreadable gives a no_fit entry with the
/// reason, never an exception. Exceptions (grainfork::Error) only for a directory that is not a
/// run (no manifest.json, malformed manifest) or an output that cannot be written.
///
/// Units are those of the run (reduced: d̄ = 1, ρ = 1, E = 1; stress E·d̄, time d̄·sqrt(ρ/E)).
/// Stress is compressive-positive (MODEL.md §6).

/// "Not available": the value of every numeric field without a measurement.
inline constexpr double kMissing = std::numeric_limits<double>::quiet_NaN();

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
    /// SHA-256 of config.toml with [system] seed removed: runs with the same key differ only by
    /// their seed and form one ensemble. Empty without config.toml.
    std::string condition_key;
};

/// Moduli from one oscillatory branch (docs/branches.md), on the last `cycles_analyzed` cycles.
struct BranchModulus {
    Status status = Status::no_fit;
    std::string reason;
    /// The library fit, with strain and stress signed so that the modulus is positive
    /// (oscillatory-shear, oscillatory-bulk: stress negated; oscillatory-simple-shear: as is).
    OscillationFit fit;
    double period = kMissing;  ///< T_p used (spec.json params.period, default 7.1e-4)
    double cycles = kMissing;  ///< last cycles fitted (spec.json params.fit_cycles, default 10)
    double reported_modulus = kMissing;  ///< result.json summary.modulus, for a cross-check
    double storage() const { return status == Status::ok ? fit.storage_modulus : kMissing; }
    double loss() const { return status == Status::ok ? fit.loss_modulus : kMissing; }
    double axis() const { return status == Status::ok ? fit.principal_axis_slope : kMissing; }
};

/// One snapshot's moduli: G from oscillatory-shear, K from oscillatory-bulk, G_s from
/// oscillatory-simple-shear; damage against the snapshot at target strain 0.
struct ModuliRow {
    std::size_t index = 0;
    double target_strain = kMissing, strain = kMissing;
    std::string stem;  ///< snapshot file name without .gfsnap
    BranchModulus G, K, G_s;
    double d_G = kMissing, d_K = kMissing, nu = kMissing;
};

/// One snapshot's relaxation test: fits of P(t) and τ(t).
struct RelaxationRow {
    std::size_t index = 0;
    double target_strain = kMissing, strain = kMissing;
    std::string stem;
    RelaxationFit P, tau;  ///< status no_fit with the reason when the branch is unusable
    double Z_0 = kMissing, Z_end = kMissing;  ///< coordination number at t = 0 and at the end
    /// The record (t from the first sample), empty if the branch is unusable.
    std::vector<double> t, P_series, tau_series, Z_series;
};

/// The shear rows of thermo.csv (stage == "shear").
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
    ShearCurveFeatures features;
    double stationary_pressure = kMissing;  ///< mean P over the stationary strain window
    /// I = γ̇·d̄·sqrt(ρ/P) with P the stationary mean pressure (MODEL.md §1); NaN without it.
    double inertial_number = kMissing;
    double cycles_analyzed = 10.0;  ///< default; a branch's spec.json fit_cycles wins

    double G_0 = kMissing, K_0 = kMissing;  ///< storage moduli at target strain 0
    std::string G_0_reason, K_0_reason;     ///< why G_0 / K_0 is not available ("" if it is)
    std::vector<ModuliRow> moduli;
    std::vector<RelaxationRow> relaxation;
    std::vector<std::string> notes;  ///< warnings, e.g. a cross-check mismatch
};

/// Reads and fits everything, writes nothing.
RunAnalysis compute_run_analysis(const std::filesystem::path& dir);

/// Writes the tables and summary.json of `a` into `out` (created if needed), atomically.
void write_run_analysis(const RunAnalysis& a, const std::filesystem::path& out);

/// compute_run_analysis(dir), written to dir/analysis/. The last stage of `grainfork run`.
RunAnalysis analyze_run(const std::filesystem::path& dir);

/// The moduli of one oscillatory branch directory `branch` of kind `kind` (docs/branches.md),
/// fitted on its last spec.json params.fit_cycles cycles (`cycles` if the spec does not say).
/// Never throws for bad data: no_fit with the reason.
BranchModulus analyze_oscillatory_branch(const std::filesystem::path& branch,
                                         const std::string& kind, double cycles = 10.0);

}  // namespace grainfork::analysis
