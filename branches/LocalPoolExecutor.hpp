#pragma once
#include <sys/types.h>

#include <chrono>
#include <deque>
#include <string>
#include <vector>

#include "branches/Executor.hpp"

namespace grainfork {

/// First thing in a grainfork process started by a LocalPoolExecutor (GRAINFORK_PARENT_PID
/// set; main() calls it): the kernel is asked to SIGKILL this process when its parent dies, and
/// it exits at once if the parent has died already. So no branch job or campaign task outlives
/// a killed `grainfork run|branch|campaign`, and a rerun finds no process of the old one
/// holding its job locks. A no-op in any other process.
void die_with_spawning_parent();

struct LocalPoolOptions {
    /// The command that runs one attempt, before the job's arguments (`SPEC --attempt N`): e.g.
    /// {"/proc/self/exe", "branch-exec"} (the kernel resolves /proc/self/exe in the spawned
    /// child before its exec, so it is this very binary even if the file was rebuilt since).
    std::vector<std::string> command;
    unsigned max_parallel = 1;     ///< processes at a time (>= 1)
    unsigned threads_per_job = 1;  ///< OMP_NUM_THREADS of each process
    /// Scheduling niceness added to each process (0: as ours). `grainfork run` uses 10 so the
    /// shear, whose OpenMP threads wait for each other at every step, keeps its cores while
    /// the branches fill what is left.
    int nice = 0;
};

/// Runs attempts as child processes on this machine, at most `max_parallel` at a time. Each
/// child is started with posix_spawn in its own process group (so a terminal's Ctrl-C reaches
/// only the scheduler, which then kills the groups), stdin from /dev/null, stdout and stderr to
/// the job's log file, the job's inherit_fd as fd 3 and no other descriptor of ours,
/// OMP_NUM_THREADS = threads_per_job, GRAINFORK_BRANCH_SPAWN_NS (the CLOCK_MONOTONIC time of
/// the spawn, for the launch-overhead measurement) and GRAINFORK_PARENT_PID (our pid: a
/// grainfork child calls die_with_spawning_parent()). A timed-out child's process group gets
/// SIGKILL. Not thread-safe: one thread drives it; the children are tied to that thread's life
/// (the kernel's parent-death signal follows the spawning thread), so it must outlive them —
/// it does: it reaps them, or kills them in cancel_all().
class LocalPoolExecutor final : public Executor {
  public:
    explicit LocalPoolExecutor(LocalPoolOptions options);
    ~LocalPoolExecutor() override;  ///< kills what still runs
    LocalPoolExecutor(const LocalPoolExecutor&) = delete;
    LocalPoolExecutor& operator=(const LocalPoolExecutor&) = delete;

    void submit(const ExecJob& job) override;
    std::vector<ExecResult> poll(std::chrono::milliseconds timeout) override;
    std::size_t active() const override { return queue_.size() + running_.size(); }
    void cancel_all() override;

  private:
    struct Running {
        ExecJob job;
        pid_t pid;
        std::chrono::steady_clock::time_point start;
        bool killed_for_timeout = false;
    };
    void start_queued(std::vector<ExecResult>& done);
    void reap(std::vector<ExecResult>& done);
    void enforce_timeouts();

    LocalPoolOptions options_;
    std::deque<ExecJob> queue_;
    std::vector<Running> running_;
};

}  // namespace grainfork
