#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "branches/BranchSpec.hpp"
#include "branches/BranchStages.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {

/// Summary numbers of an oscillatory test (docs/branches.md): the fit of the recorded stress
/// column against the recorded strain column over the last `fit_cycles` periods (so storage,
/// loss and principal-axis slope carry the sign of that pairing, negative for -shear and -bulk),
/// and `modulus`, the positive modulus (G, K or G_s) from the storage modulus.
struct OscillationSummary {
    double storage_modulus = 0.0, loss_modulus = 0.0, principal_axis_slope = 0.0;
    double modulus = 0.0;
    double strain_amplitude = 0.0, stress_amplitude = 0.0;
    std::string fit_status, fit_reason;
    std::size_t fit_samples = 0;
};
OscillationSummary summarize_oscillation(const std::vector<OscillationRow>& rows, BranchKind kind,
                                         const OscillationParams& p);

/// Summary of a relaxation: σ_0 the value at t = 0, σ_c the residual stress as the analysis
/// defines it (analysis::residual_stress: the mean over the second half of the record, t ≥ T_r/2,
/// with its standard error), for P and τ.
struct RelaxationSummary {
    double p0 = 0.0, pc = 0.0, tau0 = 0.0, tauc = 0.0;
    double pc_err = 0.0, tauc_err = 0.0;
    std::size_t tail_rows = 0;  ///< rows averaged
    double tail_start = 0.0;    ///< time of the first of them
};
RelaxationSummary summarize_relaxation(const std::vector<RelaxationRow>& rows);

/// The CSV texts of docs/branches.md (17 significant digits, "\n" line ends).
std::string oscillation_csv(const std::vector<OscillationRow>& rows);
std::string relaxation_csv(const std::vector<RelaxationRow>& rows);

/// What one branch produced, before anything is written.
struct BranchOutput {
    bool ok = true;  ///< false after a numerical blow-up (`message` says where)
    std::string message;
    State final_state;
    std::string timeseries;   ///< timeseries.csv
    std::string result_json;  ///< result.json (status "ok"), empty if !ok
    std::vector<OscillationRow> oscillation_rows;
    std::vector<RelaxationRow> relaxation_rows;
    double setup_seconds = 0.0;  ///< from the call until the first step (start state + forces)
    std::int64_t first_step_monotonic_ns = 0;  ///< CLOCK_MONOTONIC when the first step began
};

/// Runs one branch of `spec` from `parent` in this process (pure computation; the caller
/// writes the files). `parent` must have the hash spec.parent_hash (not re-checked here); pass
/// it by move when it is not needed afterwards (a branch process saves a copy of the state).
BranchOutput run_branch(State parent, const BranchSpec& spec,
                        const SimulationOptions& options = {});

/// The parent snapshot of a job: an absolute spec.parent_snapshot as is, a relative one from
/// the run directory that holds the job directory (the nearest ancestor with manifest.json).
std::filesystem::path resolve_parent(const std::filesystem::path& job_dir, const BranchSpec& spec);

/// `grainfork branch-exec SPEC.json`: the body of one branch process. Reads the spec, loads
/// and checks the parent (its state hash must equal spec.parent_hash), runs the branch and
/// writes, atomically and in this order, timeseries.csv, provenance.json and result.json (the
/// last marks the job done) next to the spec. `attempt` goes to provenance.json. Honours the
/// test hook GRAINFORK_TEST_BRANCH_FAULT (branches/FaultHook.hpp). Returns the exit code: 0, 3
/// for a numerical blow-up (message on stderr); grainfork::Error propagates (exit 2).
int exec_branch_job(const std::filesystem::path& spec_file, int attempt);

/// File names inside a job directory (docs/branches.md).
namespace job_files {
inline constexpr const char* kSpec = "spec.json";
inline constexpr const char* kTimeseries = "timeseries.csv";
inline constexpr const char* kResult = "result.json";
inline constexpr const char* kProvenance = "provenance.json";
inline constexpr const char* kFailure = "failure.json";
inline constexpr const char* kStderr = "stderr.log";
inline constexpr const char* kLock = ".lock";
}  // namespace job_files

/// True if `job_dir` holds a finished, undamaged result of exactly `spec`: result.json parses,
/// has status "ok", the spec's parent_hash and spec_hash, and timeseries.csv has the SHA-256
/// that result.json records.
bool has_valid_result(const std::filesystem::path& job_dir, const BranchSpec& spec);

}  // namespace grainfork
