#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "analysis/MuIFit.hpp"
#include "analysis/RunAnalysis.hpp"

namespace grainfork::analysis {

/// Runs that differ only by their seed: one loading condition (shear rate, σ_yy, N, material,
/// protocol), identified by RunConditions::condition_key.
struct ConditionGroup {
    std::string id;   ///< "c1", "c2", ... in order of increasing nominal I, then N
    std::string key;  ///< the common condition_key ("" for runs without config.toml)
    double shear_rate = kMissing, sigma_yy = kMissing, inertial_number_nominal = kMissing;
    double inertial_number_paper = kMissing;  ///< the paper's label, 1.917 × nominal
    double t_N = kMissing;                    ///< the paper's time unit, in τ
    std::uint64_t n = 0;                      ///< grains ([system] n)
    std::vector<std::size_t> members;         ///< indices into EnsembleAnalysis::runs
};

struct EnsembleAnalysis {
    std::vector<RunAnalysis> runs;
    std::vector<ConditionGroup> conditions;
    /// μ(I) over all runs: one point (I, stationary μ) per run with both finite.
    MuIFit mu_of_i;  ///< over I = γ̇ d̄ sqrt(ρ/P) from each run's measured stationary P
    /// The same fit over the paper's I labels (1.917 γ̇ d̄ sqrt(ρ/σ_yy), docs/analysis.md), the
    /// axis of its μ(I) figure and of its μ_1, μ_2, I_0.
    MuIFit mu_of_i_paper;
    std::size_t mu_of_i_points = 0;
    std::size_t mu_of_i_distinct_i = 0;
    std::vector<std::string> notes;
};

/// Analyses every run (writing each DIR/analysis/ as analyze_run does), groups them into
/// conditions, and writes the ensemble tables into `out` (docs/analysis.md): ensemble.json,
/// runs.csv, conditions.csv, moduli_stats.csv, relaxation_stats.csv, shear_stats.csv.
/// grainfork::Error if a directory is not a run or `out` cannot be written.
EnsembleAnalysis analyze_ensemble(const std::vector<std::filesystem::path>& dirs,
                                  const std::filesystem::path& out);

/// Groups already computed run analyses (no I/O) and fits μ(I).
EnsembleAnalysis combine_runs(std::vector<RunAnalysis> runs);

/// Writes the ensemble tables of `e` into `out` (created if needed), atomically.
void write_ensemble_analysis(const EnsembleAnalysis& e, const std::filesystem::path& out);

}  // namespace grainfork::analysis
