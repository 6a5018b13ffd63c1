#pragma once
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace grainfork {

/// Layout of a run directory (docs/run-directory.md):
///   config.toml        resolved configuration (every default filled in)
///   manifest.json      what the run holds: prepared state, snapshots (strain, step, hash, size),
///                      shear status and the latest checkpoint
///   thermo.csv         thermo table of every stage (column `stage`)
///   prepared.gfsnap    state at the end of the preparation
///   checkpoint.gfsnap  latest resume point written between snapshots, or of the preparation
///                      (may be absent)
///   checkpoint.next.gfsnap  a checkpoint being written (Recorder: this file, then the
///                      manifest, then the rename to checkpoint.gfsnap); settled on resume
///   .lock              flock'ed by the process that prepares or shears the run (RunLock)
///   snapshots/         NN_gamma_<strain>.gfsnap at each snapshot strain, NN = event index
///   events.csv         the catalog of detected plastic events ([events], run/EventDetectors)
///   events/            event_<id>_before|after.gfsnap (rewound states), keyframes/ (their
///                      replay bases)
///   branches/          tests forked from snapshots
///   analysis/          tables and figures
namespace layout {
inline constexpr const char* kConfig = "config.toml";
inline constexpr const char* kManifest = "manifest.json";
inline constexpr const char* kThermo = "thermo.csv";
inline constexpr const char* kPrepared = "prepared.gfsnap";
inline constexpr const char* kCheckpoint = "checkpoint.gfsnap";
inline constexpr const char* kCheckpointNext = "checkpoint.next.gfsnap";
inline constexpr const char* kSnapshots = "snapshots";
inline constexpr const char* kBranches = "branches";
inline constexpr const char* kAnalysis = "analysis";
inline constexpr const char* kLock = ".lock";
inline constexpr const char* kEventsCsv = "events.csv";
inline constexpr const char* kEvents = "events";
/// Relative path of the rewound state of event `id`, `when` = "before" | "after".
std::string event_snapshot_file(std::uint64_t id, const std::string& when);
/// Relative path of the job directory of the rewind of event `id` (docs/events.md).
std::string rewind_job_dir(std::uint64_t id);
/// Relative path of the keyframe (a kept rewind base) at `step`.
std::string keyframe_file(std::uint64_t step);
/// Relative path of snapshot `index` taken at target strain `target`.
std::string snapshot_file(std::size_t index, double target);
}  // namespace layout

/// The run directory holding a snapshot file (…/RUN/snapshots/x.gfsnap or …/RUN/x.gfsnap: the
/// nearest of the two with config.toml and manifest.json), absolute and normalised.
std::optional<std::filesystem::path> run_dir_of(const std::filesystem::path& snapshot_file);

struct SnapshotEntry {
    std::size_t index = 0;
    double target_strain = 0.0;
    double strain = 0.0;
    std::uint64_t step = 0;
    double time = 0.0;
    std::string file;  ///< relative to the run directory
    std::string state_hash;
    std::uint64_t bytes = 0;
    /// thermo.csv rows (after the header) written before this snapshot: a resume from it keeps
    /// exactly these (several rows can share its step). Absent in manifests of older versions.
    std::optional<std::uint64_t> thermo_rows;
    /// The event detectors' state after this step (EventDetectors::state_json; "" without
    /// detectors): a resume from here continues the catalog exactly.
    std::string events_state;
};

/// A kept rewind base of the shear (`events.keyframe_every`): a state the rewinds replay from.
struct KeyframeEntry {
    std::uint64_t step = 0;
    double strain = 0.0;
    std::string file;  ///< relative to the run directory
    std::string state_hash;
};

/// A state rewound to just before (or after) a catalogued event, replayed from `base`.
struct EventSnapshotEntry {
    std::uint64_t event = 0;  ///< id in events.csv
    std::string when;         ///< before | after
    std::string rule;         ///< the rules that selected the event: peak, largest, above
    std::uint64_t step = 0;
    double strain = 0.0;
    double time = 0.0;
    std::string file;  ///< relative to the run directory
    std::string state_hash;
    std::uint64_t bytes = 0;
    std::string base;  ///< the file it was replayed from (prepared, a snapshot or a keyframe)
};

/// The run directory's lock (DIR/.lock), held while a process prepares or shears the run, so
/// that two never work on it at once. Waits a few seconds for a process that is being killed
/// to finish exiting, then throws grainfork::Error naming the directory.
class RunLock {
  public:
    explicit RunLock(const std::filesystem::path& dir);
    ~RunLock();
    RunLock(const RunLock&) = delete;
    RunLock& operator=(const RunLock&) = delete;

  private:
    int fd_ = -1;
};

/// manifest.json, rewritten atomically after every change.
struct Manifest {
    int format_version = 1;
    std::string config_hash;
    std::string prepared_hash;
    std::uint64_t prepared_step = 0;
    std::optional<std::uint64_t> prepared_thermo_rows;  ///< thermo rows of the preparation
    std::vector<SnapshotEntry> snapshots;
    std::string shear_status =
        "not started";            ///< not started | running | interrupted | complete | failed
    std::string checkpoint_hash;  ///< of the preparation while prepared_hash is empty
    std::uint64_t checkpoint_step = 0;
    std::optional<std::uint64_t> checkpoint_thermo_rows;
    std::string final_hash;               ///< state hash at the end of the shear
    std::string message;                  ///< failure message, if any
    std::string checkpoint_events_state;  ///< the detectors' state at the checkpoint
    std::vector<KeyframeEntry> keyframes;
    std::vector<EventSnapshotEntry> event_snapshots;
    std::vector<std::string> event_warnings;  ///< e.g. a rewind rule that selected no event

    static Manifest read(const std::filesystem::path& dir);
    void write(const std::filesystem::path& dir) const;
    /// Inserts or replaces the entry with the same index, keeping entries sorted by index.
    void put(const SnapshotEntry& e);
};

}  // namespace grainfork
