#pragma once
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace grainfork {

/// One attempt of one job, as an executor sees it: run the executor's command followed by
/// `args` (for a branch job: `grainfork branch-exec SPEC --attempt N`) somewhere, with its
/// stdout and stderr going to `log_file`.
struct ExecJob {
    std::uint64_t id = 0;            ///< the caller's handle, returned in ExecResult
    std::vector<std::string> args;   ///< appended to the executor's command
    std::filesystem::path log_file;  ///< JOB/stderr.log, truncated per attempt
    int attempt = 1;
    double timeout_seconds = 0.0;  ///< wall-time limit of the attempt (0: none)
    /// A descriptor the process inherits as fd 3 (the job lock, so the lock outlives a killed
    /// scheduler while the job still runs); -1: none. Executors that run elsewhere ignore it.
    int inherit_fd = -1;
    /// Queued ahead of every queued attempt that is not (e.g. a rewind that branches wait for).
    bool urgent = false;
};

/// How an attempt ended.
struct ExecResult {
    enum class Kind { Exited, Signaled, TimedOut, SpawnFailed };
    std::uint64_t id = 0;
    Kind kind = Kind::Exited;
    int exit_code = 0;  ///< Exited: the exit status
    int signal = 0;     ///< Signaled: the signal; TimedOut: the signal used to kill it
    double wall_seconds = 0.0;
    std::string message;  ///< SpawnFailed: why
    bool ok() const { return kind == Kind::Exited && exit_code == 0; }
    /// "exit status 3", "killed by signal 6 (Aborted)", "timed out after 5 s (killed)", ...
    std::string describe() const;
};

/// Where branch processes run. The scheduler owns retries, content addressing and result
/// bookkeeping; an executor only starts attempts and reports how they ended. This issue
/// provides LocalPoolExecutor; a cluster-scheduler executor (sbatch/squeue or similar)
/// implements the same four calls.
class Executor {
  public:
    virtual ~Executor() = default;
    /// Accepts an attempt; never waits for it to run (it may be queued behind others).
    virtual void submit(const ExecJob& job) = 0;
    /// Waits at most `timeout` for attempts to end and returns those that have (possibly none).
    /// Local executors also start queued attempts and enforce time limits here, so it must be
    /// called regularly while attempts are active.
    virtual std::vector<ExecResult> poll(std::chrono::milliseconds timeout) = 0;
    /// Attempts submitted and not yet returned by poll().
    virtual std::size_t active() const = 0;
    /// Kills every running attempt (and its process group) and drops queued ones.
    virtual void cancel_all() = 0;
};

}  // namespace grainfork
