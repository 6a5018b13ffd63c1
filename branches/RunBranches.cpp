#include "branches/RunBranches.hpp"

#include "branches/LocalPoolExecutor.hpp"
#include "engine/Error.hpp"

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
    if (kinds_.empty() && config.events.kinds.empty() && !config.events.rewinds()) return;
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

namespace {

std::string rewind_key(const RewindTask& t) {
    return layout::rewind_job_dir(t.event) + " " + t.base_hash + " " + t.spec_hash();
}

}  // namespace

void ShearBranches::queue(const RewindTask& task) {
    if (!scheduler_) throw Error("ShearBranches: no pool for the rewinds");
    const std::string key = rewind_key(task);
    {
        std::lock_guard<std::mutex> g(mutex_);
        if (!rewinds_.emplace(key, std::nullopt).second) return;  // queued already
    }
    PoolJob job;
    job.dir = run_dir_ / layout::rewind_job_dir(task.event);
    job.label = "of event " + std::to_string(task.event);
    job.noun = "rewind";
    job.kind = "rewind";
    job.parent_hash = task.base_hash;
    job.spec_hash = task.spec_hash();
    job.spec_json = task.to_json();
    job.problem = [dir = run_dir_, task] { return rewind_problem(dir, task); };
    job.urgent = true;  // the event's branches, and the end of `run`, wait for it
    job.on_end = [this, key](const JobReport& r) {
        {
            std::lock_guard<std::mutex> g(mutex_);
            rewinds_[key] = r;
        }
        ended_.notify_all();
    };
    scheduler_->add(std::move(job));
}

std::vector<RewindResult> ShearBranches::results(const std::vector<RewindTask>& tasks) {
    for (const RewindTask& t : tasks) queue(t);
    std::vector<RewindResult> out;
    for (const RewindTask& t : tasks) {
        JobReport r;
        {
            std::unique_lock<std::mutex> lk(mutex_);
            ended_.wait(lk, [&] { return rewinds_.at(rewind_key(t)).has_value(); });
            r = *rewinds_.at(rewind_key(t));
        }
        if (r.outcome != JobReport::Outcome::Done && r.outcome != JobReport::Outcome::Skipped)
            throw Error("the rewind of event " + std::to_string(t.event) + " did not finish: " +
                        r.detail + " (" + (r.dir / "stderr.log").string() + ")");
        out.push_back(read_rewind_result(run_dir_, t));
    }
    return out;
}

SchedulerReport ShearBranches::finish() {
    return scheduler_ ? scheduler_->finish() : SchedulerReport{};
}

}  // namespace grainfork
