#pragma once
#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "branches/Scheduler.hpp"

namespace grainfork {

/// The branches of `grainfork run`: each snapshot the shear writes launches its jobs (the kinds
/// of `[branches]`) on a local process pool while the shear continues. Construct before the
/// shear, hook add_snapshot() into RunOptions::on_snapshot, call finish() after it.
class ShearBranches {
  public:
    /// `command` runs one attempt (default: this executable's hidden `branch-exec`).
    ShearBranches(std::filesystem::path run_dir, const RunConfig& config,
                  const std::atomic<bool>* stop, bool quiet, std::vector<std::string> command = {});
    /// Queues the snapshot's jobs; returns at once (called from the shear's snapshot event).
    void add_snapshot(const SnapshotEntry& e);
    /// Queues the jobs of a rewound event state (`[events] kinds`, BranchJobs event_jobs).
    void add_event_snapshot(const EventSnapshotEntry& e);
    /// Waits for every queued job.
    SchedulerReport finish();

  private:
    std::filesystem::path run_dir_;
    RunConfig config_;
    std::vector<const BranchKind*> kinds_;
    std::unique_ptr<Scheduler> scheduler_;
};

/// {"/proc/self/exe", "branch-exec"}: how the CLI runs an attempt of itself.
std::vector<std::string> self_branch_command();

}  // namespace grainfork
