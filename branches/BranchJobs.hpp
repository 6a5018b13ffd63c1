#pragma once
#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "branches/BranchSpec.hpp"
#include "run/RunConfig.hpp"
#include "run/RunDirectory.hpp"

namespace grainfork {

/// One branch job: a spec and the directory its files go to (docs/branches.md).
struct BranchJob {
    std::filesystem::path dir;  ///< DIR/branches/<snapshot stem>/<kind>, or an --out directory
    BranchSpec spec;
    std::string label;  ///< "<stem>/<kind>" for messages and --status
};

/// The snapshot file name without its directory and `.gfsnap` ("03_gamma_2.6000e-04").
std::string snapshot_stem(const std::string& snapshot_file);

/// The job of `kind` for the state `parent_file` (relative to `run_dir`) with hash
/// `parent_hash`, parameters from `config`: dir = run_dir/branches/<stem>/<kind>, the stem by
/// default that of the parent file.
BranchJob run_job(const std::filesystem::path& run_dir, const std::string& parent_file,
                  const std::string& parent_hash, const BranchKind& kind, const RunConfig& config,
                  const std::string& stem = "");

/// The job of `kind` for the state file `parent_file` (absolute) with hash `parent_hash`,
/// outside a run directory: dir = out/<kind>, label "<stem>/<kind>".
BranchJob out_job(const std::filesystem::path& out, const std::string& parent_file,
                  const std::string& parent_hash, const BranchKind& kind, const RunConfig& config,
                  const std::string& stem);

/// All jobs of one snapshot of the manifest, in the order of `kinds`.
std::vector<BranchJob> snapshot_jobs(const std::filesystem::path& run_dir, const SnapshotEntry& e,
                                     const std::vector<const BranchKind*>& kinds,
                                     const RunConfig& config);

/// The jobs of one rewound event state: the kinds of `kinds` that `[events] kinds` lists,
/// in DIR/branches/event_<id>_<when>/<kind>.
std::vector<BranchJob> event_jobs(const std::filesystem::path& run_dir, const EventSnapshotEntry& e,
                                  const std::vector<const BranchKind*>& kinds,
                                  const RunConfig& config);

/// All (snapshot × kind) jobs of a run directory's manifest, snapshot by snapshot (the strain
/// snapshots only: a campaign plans exactly these).
std::vector<BranchJob> run_jobs(const std::filesystem::path& run_dir,
                                const std::vector<const BranchKind*>& kinds,
                                const RunConfig& config);

/// The event_jobs of every rewound event state the manifest lists (`branch DIR` runs them after
/// run_jobs).
std::vector<BranchJob> run_event_jobs(const std::filesystem::path& run_dir,
                                      const std::vector<const BranchKind*>& kinds,
                                      const RunConfig& config);

/// `config` with `settings` ("branches.KEY=VALUE", TOML syntax) applied and validated;
/// grainfork::Error "<origin> <setting>: only [branches] keys can be set for a branch" for a
/// key outside [branches]. What `branch SNAP --set` and the Python module's branch() apply.
RunConfig with_branch_settings(const RunConfig& config, const std::vector<std::string>& settings,
                               const std::string& origin);

/// The job lock: DIR/.lock, flock'ed exclusively (io/FileLock.hpp), waiting at most `wait`.
/// Returns the descriptor (close-on-exec; the local executor hands it to the job's process as
/// fd 3, so the lock lasts as long as either holds it), or -1 if another process holds it.
int try_lock_job(const std::filesystem::path& dir,
                 std::chrono::milliseconds wait = std::chrono::milliseconds(0));
/// True if a process holds DIR/.lock (the job is running).
bool job_locked(const std::filesystem::path& dir);

/// Where a job stands, as `grainfork branch DIR --status` reports it.
enum class JobState {
    Done,     ///< a valid result of exactly this spec and parent
    Running,  ///< a process holds the job lock
    Failed,   ///< the last run failed after its retries (failure.json says why)
    Missing,  ///< not run, interrupted, damaged, or a result of another spec/parent
};
std::string to_string(JobState s);

struct JobStatus {
    std::string label;
    JobState state = JobState::Missing;
    std::string detail;  ///< failure reason, or what is damaged
};

/// Status of one job directory against its spec.
JobStatus job_status(const BranchJob& job);

/// Status of every job of run_jobs() plus any other job directory found under branches/ (e.g.
/// the at_gamma_* ones), each read against its own spec.json.
std::vector<JobStatus> run_status(const std::filesystem::path& run_dir,
                                  const std::vector<const BranchKind*>& kinds,
                                  const RunConfig& config);

}  // namespace grainfork
