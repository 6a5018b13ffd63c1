#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "branches/BranchSpec.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {

/// A state a branch saved at one of its spec's frame times (docs/branches.md "Frames").
struct BranchFrame {
    double time_asked = 0.0;  ///< the spec's time, τ from the branch start
    double time = 0.0;        ///< the time reached: the state's time − the start's [τ]
    /// Steps from the branch start: the first whose time reaches time_asked, counted as the
    /// stage counts its own length (whole_steps(time_asked, Δt)).
    std::uint64_t step = 0;
    std::string file;  ///< job_files::frame_file(k), relative to the job directory
    State state;
};

/// What one branch produced, before anything is written.
struct BranchOutput {
    bool ok = true;  ///< false after a numerical blow-up (`message` says where)
    std::string message;
    State final_state;
    Record record;            ///< what the kind's recorder recorded
    std::string timeseries;   ///< timeseries.csv (record.csv())
    Fields summary;           ///< result.json "summary" (the kind's summary of the record)
    std::string result_json;  ///< result.json (status "ok"), empty if !ok
    /// The frames reached, in the order of spec.frames (the times beyond the branch's end are
    /// only listed in result.json, "frames_skipped").
    std::vector<BranchFrame> frames;
    double setup_seconds = 0.0;  ///< from the call until the first step (start state + forces)
    std::int64_t first_step_monotonic_ns = 0;  ///< CLOCK_MONOTONIC when the first step began
};

/// The state a branch starts from, made from its parent: the protocol record is cleared (the
/// branch is a one-stage protocol of its own), the kind adjusts it (BranchKind::start: e.g.
/// velocities zeroed, forces marked stale) and the affine box rate is zeroed (the box stops
/// moving with the parent's shear).
State branch_start_state(State parent, const BranchSpec& spec);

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
/// writes, atomically and in this order, timeseries.csv, the frames (snapshots), provenance.json
/// and result.json (the last marks the job done) next to the spec. `attempt` goes to
/// provenance.json. Honours the test hook GRAINFORK_TEST_BRANCH_FAULT (branches/FaultHook.hpp).
/// Returns the exit code: 0, 3 for a numerical blow-up (message on stderr); grainfork::Error
/// propagates (exit 2).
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
inline constexpr const char* kFrames = "frames";
/// "frames/t_<k>.gfsnap": the frame of spec.frames[k].
std::string frame_file(std::size_t k);
}  // namespace job_files

/// Why `job_dir` holds no finished, undamaged result of exactly `spec`, or "" if it does:
/// result.json parses, has status "ok", the spec's parent_hash and spec_hash, timeseries.csv
/// has the SHA-256 that result.json records, and (with frames) every frame result.json lists
/// is a readable snapshot with the state hash it records. A result of another spec is
/// described by what differs from it (the spec.json next to it, when that one made it).
std::string result_problem(const std::filesystem::path& job_dir, const BranchSpec& spec);

/// result_problem(job_dir, spec).empty().
bool has_valid_result(const std::filesystem::path& job_dir, const BranchSpec& spec);

}  // namespace grainfork
