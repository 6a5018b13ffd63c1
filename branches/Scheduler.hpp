#pragma once
#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "branches/BranchJobs.hpp"
#include "branches/Executor.hpp"

namespace grainfork {

struct SchedulerOptions {
    unsigned retries = 1;          ///< re-runs of a crashed, killed or timed-out attempt
    double timeout_seconds = 0.0;  ///< per attempt (0: none)
    bool quiet = false;            ///< only failures are logged
    std::FILE* log = stderr;       ///< one line per finished job
    /// Set by SIGINT/SIGTERM: running attempts are killed, the rest left missing.
    const std::atomic<bool>* stop = nullptr;
};

/// How one job of a scheduler ended.
struct JobReport {
    enum class Outcome {
        Done,       ///< ran and left a valid result
        Skipped,    ///< a valid result of this spec and parent was already there
        Failed,     ///< failed after its retries (failure.json and result.json "failed" written)
        Busy,       ///< another process holds the job's lock (it is running elsewhere)
        Cancelled,  ///< stopped by the stop flag before it finished
    };
    std::string label;
    std::filesystem::path dir;
    Outcome outcome = Outcome::Done;
    int attempts = 0;
    std::string detail;
};

struct SchedulerReport {
    std::vector<JobReport> jobs;  ///< in the order the jobs were added
    bool interrupted = false;
    std::size_t count(JobReport::Outcome o) const;
    /// 0 if every job is Done or Skipped, 4 if interrupted, 1 otherwise (a failure or a job
    /// busy elsewhere): the exit status of `grainfork branch`.
    int exit_code() const;
};

/// What the scheduler needs of a job: its directory and label, the spec.json an attempt runs
/// (`grainfork branch-exec DIR/spec.json`, which dispatches on the spec's "kind"), how to tell
/// a valid result, and what to clear before a new attempt. Branch jobs (pool_job(BranchJob))
/// and the rewinds of events (branches/RunBranches.cpp) are both made into these.
struct PoolJob {
    std::filesystem::path dir;
    std::string label;                         ///< for messages and the report
    std::string noun = "branch";               ///< how log lines name it: "branch", "rewind"
    std::string kind, parent_hash, spec_hash;  ///< for failure.json and a failed result.json
    std::string spec_json;                     ///< written to DIR/spec.json before an attempt
    /// "" if DIR holds this job's valid result, else what is missing or wrong.
    std::function<std::string()> problem;
    std::vector<std::string> stale;  ///< removed (files or directories, relative to DIR) first
    bool urgent = false;             ///< started before every queued job that is not
    /// Called in the scheduler's thread when the job has ended (whatever the outcome).
    std::function<void(const JobReport&)> on_end;
};

/// The pool job of a branch job (its problem is result_problem; frames/ is stale).
PoolJob pool_job(const BranchJob& job);

/// Runs branch jobs on an executor, pipelined with whatever adds them: add() only queues (it
/// never waits for a job, so the shear loop can call it from its snapshot event), a worker
/// thread does the rest. Per job, in that thread:
///  - content addressing: a job whose directory holds a valid result of the same parent hash
///    and spec hash is skipped; a missing, damaged or stale one is (re)run;
///  - the job directory's lock (flock on `.lock`, inherited by the process) keeps two
///    schedulers from running the same job; --status reads it;
///  - an attempt that crashes (a signal), times out, or exits with a status other than 2 (bad
///    input) or 3 (numerical blow-up) — both deterministic — is retried up to `retries` times;
///    then failure.json (exit status, signal, the tail of stderr) and a result.json with
///    status "failed" are written. Other jobs' results are never touched.
class Scheduler {
  public:
    Scheduler(std::unique_ptr<Executor> executor, SchedulerOptions options);
    ~Scheduler();  ///< stops the worker and kills running attempts
    Scheduler(const Scheduler&) = delete;
    Scheduler& operator=(const Scheduler&) = delete;

    /// Queues a job; thread-safe and non-blocking (also from an on_end callback).
    void add(PoolJob job);
    void add(const BranchJob& job) { add(pool_job(job)); }
    void add(const std::vector<BranchJob>& jobs);
    /// No more jobs: waits until every job has ended and returns the report.
    SchedulerReport finish();

  private:
    struct Entry {
        PoolJob job;
        JobReport report;
        int lock_fd = -1;
        bool finished = false;
    };
    void loop();
    void start(std::size_t index);
    void handle(const ExecResult& r);
    void end(Entry& e, JobReport::Outcome o, const std::string& detail);
    /// "grainfork: <noun> " + fmt with a and b.
    void log_line(const char* noun, const char* fmt, const std::string& a, const std::string& b);

    std::unique_ptr<Executor> executor_;
    SchedulerOptions options_;
    std::mutex mutex_;
    std::condition_variable wake_;
    std::deque<PoolJob> incoming_;  // guarded by mutex_
    bool closed_ = false;           // guarded by mutex_
    bool stopped_ = false;          // the worker has stopped on the stop flag; guarded by mutex_
    std::atomic<bool> interrupted_{false};
    std::vector<Entry> entries_;  // worker thread only (until finish() joins)
    std::thread worker_;
};

/// A Scheduler on a LocalPoolExecutor that runs `command` (e.g. {"/proc/self/exe",
/// "branch-exec"}): `jobs` processes at a time (0: the core count), each with niceness `nice`.
std::unique_ptr<Scheduler> make_local_scheduler(const std::vector<std::string>& command,
                                                unsigned jobs, const SchedulerOptions& options,
                                                int nice = 0);

}  // namespace grainfork
