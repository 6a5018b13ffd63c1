#include "branches/RunBranches.hpp"

#include "branches/LocalPoolExecutor.hpp"

namespace grainfork {

std::vector<std::string> self_branch_command() {
    // resolved by the kernel in the spawned child, before its exec: this very binary
    return {"/proc/self/exe", "branch-exec"};
}

ShearBranches::ShearBranches(std::filesystem::path run_dir, const RunConfig& config,
                             const std::atomic<bool>* stop, bool quiet,
                             std::vector<std::string> command)
    : run_dir_(std::move(run_dir)),
      config_(config),
      kinds_(parse_kinds(config.branches.kinds, "branches.kinds")) {
    if (kinds_.empty() && config.events.kinds.empty()) return;
    SchedulerOptions o;
    o.retries = static_cast<unsigned>(config.branches.retries);
    o.timeout_seconds = config.branches.timeout_seconds;
    o.quiet = quiet;
    o.stop = stop;
    // nice 10: the shear runs alongside and its OpenMP threads wait for each other every step
    scheduler_ = make_local_scheduler(command.empty() ? self_branch_command() : command,
                                      static_cast<unsigned>(config.branches.jobs), o, 10);
}

void ShearBranches::add_snapshot(const SnapshotEntry& e) {
    if (scheduler_) scheduler_->add(snapshot_jobs(run_dir_, e, kinds_, config_));
}

void ShearBranches::add_event_snapshot(const EventSnapshotEntry& e) {
    if (!scheduler_) return;
    scheduler_->add(
        event_jobs(run_dir_, e, parse_kinds(config_.events.kinds, "events.kinds"), config_));
}

SchedulerReport ShearBranches::finish() {
    return scheduler_ ? scheduler_->finish() : SchedulerReport{};
}

}  // namespace grainfork
