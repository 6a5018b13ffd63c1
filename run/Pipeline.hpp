#pragma once
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>

#include "engine/Constants.hpp"
#include "run/RunConfig.hpp"
#include "run/RunDirectory.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

class Rewinder;

struct RunOptions {
    bool quiet = false;                       ///< no progress display on stderr
    const std::atomic<bool>* stop = nullptr;  ///< set by SIGINT/SIGTERM: checkpoint and return
    double skin = kDefaultSkin;
    /// Called for each snapshot the manifest already lists when a resumed shear starts (or
    /// finds itself complete), then after each snapshot is written and listed (the branch
    /// engine hooks in here to launch that snapshot's tests while the shear continues).
    std::function<void(const SnapshotEntry&)> on_snapshot;
    /// Called for each rewound event state (`[events]` rewinds) once the shear is complete,
    /// those the manifest already lists included (their branch jobs are queued here too).
    std::function<void(const EventSnapshotEntry&)> on_event_snapshot;
    /// Where the `[events]` rewinds are made (`grainfork run`: the branch pool, which starts
    /// those of the peak and of the drops above rewind_above as soon as they are confirmed,
    /// while the shear goes on); null: in this process once the shear is complete.
    Rewinder* rewinder = nullptr;
};

/// The provenance of a state the run writes: this build, the run's config hash and `parent`.
Provenance run_provenance(const std::filesystem::path& dir, const std::string& parent_hash);

/// Exit status of a pipeline stage (the CLI's exit code).
enum class RunStatus { Ok = 0, Failed = 1, Interrupted = 4, BlowUp = 3 };

/// For `grainfork run|prepare CONFIG --out DIR`: true if DIR holds a run of the same resolved
/// configuration (it is continued), false if it holds none; grainfork::Error listing every key
/// whose value differs otherwise (before anything is written).
bool holds_run_of(const RunConfig& config, const std::filesystem::path& dir);

/// `grainfork prepare`: writes the resolved config, generates the gas from the seed and runs
/// compaction → relaxation → pressure (MODEL.md §7.1–7.4); ends with prepared.gfsnap. On a
/// directory that holds this run (holds_run_of) it continues: nothing to do if prepared, else
/// from the preparation's checkpoint (written on SIGINT/SIGTERM and at the output.checkpoint_*
/// intervals), bitwise as if never stopped.
RunStatus prepare_run(const RunConfig& config, const std::filesystem::path& dir,
                      const RunOptions& options);

/// `grainfork shear`: simple shear from prepared.gfsnap (or, with `resume`, from the latest
/// checkpoint or snapshot), writing a snapshot at each snapshot strain and listing it in the
/// manifest. A resumed run produces bitwise the files of an uninterrupted one.
RunStatus shear_run(const std::filesystem::path& dir, bool resume, const RunOptions& options);

/// Keeps the header and the first `rows` rows of thermo.csv, those written before the resume
/// point at `step` (so rows written after it by a killed process are not duplicated), and the
/// rows right after them that have its step: the end rows of stages that ended at that step,
/// measured by the killed process at its last force evaluation, which a resumed run could not
/// measure again. Returns how many of those it kept (the resumed run skips writing them).
/// Without a count (manifests of older versions): the rows whose step is <= `step`, and 0.
std::uint64_t truncate_thermo(const std::filesystem::path& file, std::uint64_t step,
                              std::optional<std::uint64_t> rows = std::nullopt);

}  // namespace grainfork
