#pragma once
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>

#include "run/RunConfig.hpp"
#include "run/RunDirectory.hpp"

namespace grainfork {

struct RunOptions {
    bool quiet = false;                       ///< no progress display on stderr
    const std::atomic<bool>* stop = nullptr;  ///< set by SIGINT/SIGTERM: checkpoint and return
    double skin = 0.3;
    /// Called after each snapshot is written and listed in the manifest (the branch engine
    /// hooks in here to launch that snapshot's tests while the shear continues).
    std::function<void(const SnapshotEntry&)> on_snapshot;
};

/// Exit status of a pipeline stage (the CLI's exit code).
enum class RunStatus { Ok = 0, Failed = 1, Interrupted = 4, BlowUp = 3 };

/// `grainfork prepare`: writes the resolved config, generates the gas from the seed and runs
/// compaction → relaxation → pressure (MODEL.md §7.1–7.4); ends with prepared.gfsnap.
RunStatus prepare_run(const RunConfig& config, const std::filesystem::path& dir,
                      const RunOptions& options);

/// `grainfork shear`: simple shear from prepared.gfsnap (or, with `resume`, from the latest
/// checkpoint or snapshot), writing a snapshot at each snapshot strain and listing it in the
/// manifest. A resumed run produces bitwise the files of an uninterrupted one.
RunStatus shear_run(const std::filesystem::path& dir, bool resume, const RunOptions& options);

/// Keeps the header and the rows of thermo.csv whose step is <= `step` (used on resume, so
/// rows written after the resume point by the killed process are not duplicated).
void truncate_thermo(const std::filesystem::path& file, std::uint64_t step);

}  // namespace grainfork
