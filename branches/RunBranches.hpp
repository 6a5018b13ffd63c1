#pragma once
#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "branches/Scheduler.hpp"
#include "run/EventRewind.hpp"

namespace grainfork {

/// The branches of `grainfork run`: each snapshot the shear writes launches its jobs (the kinds
/// of `[branches]`) on a local process pool while the shear continues; the `[events]` rewinds
/// run in the same pool, ahead of the queued branches (the Rewinder). Construct before the
/// shear, hook add_snapshot() into RunOptions::on_snapshot, add_event_snapshot() into
/// on_event_snapshot and the object itself as RunOptions::rewinder, call finish() after it.
class ShearBranches final : public Rewinder {
  public:
    /// `command` runs one attempt (default: this executable's hidden `branch-exec`).
    ShearBranches(std::filesystem::path run_dir, const RunConfig& config,
                  const std::atomic<bool>* stop, bool quiet, std::vector<std::string> command = {});
    /// Queues the snapshot's jobs; returns at once (called from the shear's snapshot event).
    void add_snapshot(const SnapshotEntry& e);
    /// Queues the jobs of a rewound event state (`[events] kinds`, BranchJobs event_jobs).
    void add_event_snapshot(const EventSnapshotEntry& e);
    /// A rewind job in DIR/events/rewind_<id>/ (`branch-exec` runs exec_rewind_job).
    void queue(const RewindTask& task) override;
    std::vector<RewindResult> results(const std::vector<RewindTask>& tasks) override;
    /// Waits for every queued job.
    SchedulerReport finish();

  private:
    std::filesystem::path run_dir_;
    RunConfig config_;
    std::vector<const BranchKind*> kinds_;
    std::mutex mutex_;
    std::condition_variable ended_;
    /// The rewinds queued, by job directory and spec: how each ended, once it has.
    std::map<std::string, std::optional<JobReport>> rewinds_;  // guarded by mutex_
    std::unique_ptr<Scheduler> scheduler_;  // last: its thread calls back into the above
};

/// {"/proc/self/exe", "branch-exec"}: how the CLI runs an attempt of itself.
std::vector<std::string> self_branch_command();

}  // namespace grainfork
