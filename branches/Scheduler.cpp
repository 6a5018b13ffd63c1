#include "branches/Scheduler.hpp"

#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "branches/BranchRunner.hpp"
#include "branches/LocalPoolExecutor.hpp"
#include "engine/Error.hpp"
#include "io/TextFile.hpp"

namespace grainfork {

namespace fs = std::filesystem;

namespace {

/// `SPEC --attempt N`: the arguments of `grainfork branch-exec`.
std::vector<std::string> exec_args(const PoolJob& job, int attempt) {
    return {(job.dir / job_files::kSpec).string(), "--attempt", std::to_string(attempt)};
}

/// The last `max_lines` lines (at most `max_bytes`) of a log file.
std::string tail_of(const fs::path& file, std::size_t max_bytes = 4000,
                    std::size_t max_lines = 40) {
    std::ifstream in(file, std::ios::binary);
    if (!in) return "";
    in.seekg(0, std::ios::end);
    const std::streamoff size = in.tellg();
    const std::streamoff from = size > static_cast<std::streamoff>(max_bytes)
                                    ? size - static_cast<std::streamoff>(max_bytes)
                                    : 0;
    in.seekg(from);
    std::string text(static_cast<std::size_t>(size - from), '\0');
    in.read(text.data(), static_cast<std::streamsize>(text.size()));
    std::size_t lines = 0, pos = text.size();
    if (pos > 0 && text[pos - 1] == '\n') --pos;
    while (pos > 0) {
        const std::size_t nl = text.rfind('\n', pos - 1);
        if (nl == std::string::npos) break;
        if (++lines >= max_lines) return text.substr(nl + 1);
        pos = nl;
    }
    return text;
}

bool retryable(const ExecResult& r) {
    switch (r.kind) {
        case ExecResult::Kind::Signaled:
        case ExecResult::Kind::TimedOut:
            return true;
        case ExecResult::Kind::SpawnFailed:
            return false;
        case ExecResult::Kind::Exited:
            break;
    }
    return r.exit_code != 2 && r.exit_code != 3;  // bad input and blow-ups are deterministic
}

}  // namespace

PoolJob pool_job(const BranchJob& job) {
    PoolJob p;
    p.dir = job.dir;
    p.label = job.label;
    p.kind = job.spec.kind->name;
    p.parent_hash = job.spec.parent_hash;
    p.spec_hash = job.spec.spec_hash();
    p.spec_json = job.spec.to_json();
    p.problem = [dir = job.dir, spec = job.spec] { return result_problem(dir, spec); };
    p.stale = {job_files::kFrames};
    return p;
}

std::size_t SchedulerReport::count(JobReport::Outcome o) const {
    std::size_t n = 0;
    for (const auto& j : jobs) n += j.outcome == o;
    return n;
}

int SchedulerReport::exit_code() const {
    if (interrupted) return 4;
    for (const auto& j : jobs)
        if (j.outcome != JobReport::Outcome::Done && j.outcome != JobReport::Outcome::Skipped)
            return 1;
    return 0;
}

Scheduler::Scheduler(std::unique_ptr<Executor> executor, SchedulerOptions options)
    : executor_(std::move(executor)), options_(options) {
    worker_ = std::thread([this] { loop(); });
}

Scheduler::~Scheduler() {
    {
        std::lock_guard<std::mutex> g(mutex_);
        closed_ = true;
        if (worker_.joinable()) interrupted_ = true;  // not finished: stop what runs
    }
    wake_.notify_all();
    if (worker_.joinable()) worker_.join();
    for (Entry& e : entries_)
        if (e.lock_fd >= 0) ::close(e.lock_fd);
}

void Scheduler::add(PoolJob job) {
    {
        std::lock_guard<std::mutex> g(mutex_);
        if (closed_) throw Error("Scheduler::add after finish()");
        if (!stopped_) {
            incoming_.push_back(std::move(job));
            wake_.notify_all();
            return;
        }
    }
    // the worker has stopped (interrupted): the job ends at once
    JobReport r;
    r.label = job.label;
    r.dir = job.dir;
    r.outcome = JobReport::Outcome::Cancelled;
    r.detail = "interrupted";
    if (job.on_end) job.on_end(r);
}

void Scheduler::add(const std::vector<BranchJob>& jobs) {
    for (const BranchJob& j : jobs) add(j);
}

SchedulerReport Scheduler::finish() {
    {
        std::lock_guard<std::mutex> g(mutex_);
        closed_ = true;
    }
    wake_.notify_all();
    if (worker_.joinable()) worker_.join();
    SchedulerReport r;
    r.interrupted = interrupted_.load();
    for (const Entry& e : entries_) r.jobs.push_back(e.report);
    return r;
}

void Scheduler::log_line(const char* noun, const char* fmt, const std::string& a,
                         const std::string& b) {
    if (!options_.log) return;
    std::fprintf(options_.log, "grainfork: %s ", noun);
    std::fprintf(options_.log, fmt, a.c_str(), b.c_str());
    std::fflush(options_.log);
}

void Scheduler::end(Entry& e, JobReport::Outcome o, const std::string& detail) {
    e.report.outcome = o;
    e.report.detail = detail;
    e.finished = true;
    if (e.lock_fd >= 0) {
        ::close(e.lock_fd);
        e.lock_fd = -1;
    }
    if (e.job.on_end) e.job.on_end(e.report);
}

void Scheduler::start(std::size_t index) {
    Entry& e = entries_[index];
    const PoolJob& job = e.job;
    const char* noun = job.noun.c_str();
    try {
        fs::create_directories(job.dir);
        const std::string problem = job.problem();
        if (problem.empty()) {
            end(e, JobReport::Outcome::Skipped, "valid result present");
            if (!options_.quiet) log_line(noun, "%s: already done%s\n", job.label, "");
            return;
        }
        // a result that is there but not this job's (damaged, or of another spec: e.g. one
        // made before its kind saved frames) is replaced: say why
        if (!options_.quiet && fs::exists(job.dir / job_files::kResult))
            log_line(noun, "%s: running it again: %s\n", job.label, problem);
        // a job process of a parent just killed releases the lock once it has finished dying
        e.lock_fd = try_lock_job(job.dir, std::chrono::seconds(3));
        if (e.lock_fd < 0) {
            end(e, JobReport::Outcome::Busy, "another process is running this job");
            log_line(noun, "%s: %s\n", job.label, e.report.detail);
            return;
        }
        // whatever is left of an earlier, unfinished or failed run goes; the new attempt's
        // files replace it atomically
        for (const char* f : {job_files::kResult, job_files::kFailure}) fs::remove(job.dir / f);
        for (const std::string& f : job.stale) fs::remove_all(job.dir / f);
        write_text_atomic(job.dir / job_files::kSpec, job.spec_json);
    } catch (const std::exception& ex) {
        end(e, JobReport::Outcome::Failed, ex.what());
        log_line(noun, "%s: failed: %s\n", job.label, ex.what());
        return;
    }
    e.report.attempts = 1;
    ExecJob x;
    x.id = index;
    x.attempt = 1;
    x.args = exec_args(job, x.attempt);
    x.log_file = job.dir / job_files::kStderr;
    x.timeout_seconds = options_.timeout_seconds;
    x.inherit_fd = e.lock_fd;
    x.urgent = job.urgent;
    executor_->submit(x);
}

void Scheduler::handle(const ExecResult& r) {
    Entry& e = entries_.at(r.id);
    const PoolJob& job = e.job;
    const char* noun = job.noun.c_str();
    ExecResult res = r;
    if (res.ok() && !job.problem().empty()) {
        res.kind = ExecResult::Kind::Exited;
        res.exit_code = 1;
        res.message = "exited with status 0 but left no valid result";
    }
    if (res.ok()) {
        end(e, JobReport::Outcome::Done, "");
        if (!options_.quiet) {
            char buf[64];
            std::snprintf(buf, sizeof buf, " (%.1f s)", res.wall_seconds);
            log_line(noun, "%s: done%s\n", job.label, buf);
        }
        return;
    }
    const std::string why = res.message.empty() ? res.describe() : res.message;
    if (retryable(res) && e.report.attempts <= static_cast<int>(options_.retries)) {
        log_line(noun, "%s: %s; retrying\n", job.label, why);
        ExecJob x;
        x.id = r.id;
        x.attempt = ++e.report.attempts;
        x.args = exec_args(job, x.attempt);
        x.log_file = job.dir / job_files::kStderr;
        x.timeout_seconds = options_.timeout_seconds;
        x.inherit_fd = e.lock_fd;
        x.urgent = job.urgent;
        executor_->submit(x);
        return;
    }
    nlohmann::ordered_json f;
    f["kind"] = job.kind;
    f["parent_hash"] = job.parent_hash;
    f["spec_hash"] = job.spec_hash;
    f["attempts"] = e.report.attempts;
    f["reason"] = why;
    f["exit_status"] = res.kind == ExecResult::Kind::Exited ? nlohmann::ordered_json(res.exit_code)
                                                            : nlohmann::ordered_json(nullptr);
    f["signal"] = res.signal ? nlohmann::ordered_json(res.signal) : nlohmann::ordered_json(nullptr);
    f["timed_out"] = res.kind == ExecResult::Kind::TimedOut;
    f["stderr_tail"] = tail_of(job.dir / job_files::kStderr);
    nlohmann::ordered_json result;
    result["kind"] = job.kind;
    result["status"] = "failed";
    result["parent_hash"] = job.parent_hash;
    result["spec_hash"] = job.spec_hash;
    result["reason"] = why;
    try {
        write_text_atomic(job.dir / job_files::kFailure, f.dump(2) + "\n");
        write_text_atomic(job.dir / job_files::kResult, result.dump(2) + "\n");
    } catch (const std::exception& ex) {
        log_line(noun, "%s: cannot record the failure: %s\n", job.label, ex.what());
    }
    end(e, JobReport::Outcome::Failed, why);
    char buf[64];
    std::snprintf(buf, sizeof buf, " after %d attempt%s", e.report.attempts,
                  e.report.attempts == 1 ? "" : "s");
    log_line(noun, "%s: FAILED: %s\n", job.label, why + buf);
}

void Scheduler::loop() {
    for (;;) {
        std::deque<PoolJob> fresh;
        bool closed = false;
        {
            std::unique_lock<std::mutex> lk(mutex_);
            if (incoming_.empty() && executor_->active() == 0 && !closed_ && !interrupted_)
                wake_.wait_for(lk, std::chrono::milliseconds(50));
            fresh.swap(incoming_);
            closed = closed_;
            if (options_.stop && options_.stop->load()) interrupted_ = true;
        }
        if (interrupted_) {
            executor_->cancel_all();
            std::lock_guard<std::mutex> g(mutex_);  // what add() queues from now on ends there
            stopped_ = true;
            for (PoolJob& j : incoming_) fresh.push_back(std::move(j));
            incoming_.clear();
            for (Entry& e : entries_)
                if (!e.finished) end(e, JobReport::Outcome::Cancelled, "interrupted");
            for (PoolJob& j : fresh) {
                entries_.push_back({std::move(j), {}, -1, false});
                entries_.back().report.label = entries_.back().job.label;
                entries_.back().report.dir = entries_.back().job.dir;
                end(entries_.back(), JobReport::Outcome::Cancelled, "interrupted");
            }
            return;
        }
        for (PoolJob& j : fresh) {
            entries_.push_back({std::move(j), {}, -1, false});
            Entry& e = entries_.back();
            e.report.label = e.job.label;
            e.report.dir = e.job.dir;
            start(entries_.size() - 1);
        }
        if (executor_->active() > 0) {
            for (const ExecResult& r : executor_->poll(std::chrono::milliseconds(20))) handle(r);
        } else if (closed) {
            std::lock_guard<std::mutex> g(mutex_);
            if (incoming_.empty()) return;
        }
    }
}

std::unique_ptr<Scheduler> make_local_scheduler(const std::vector<std::string>& command,
                                                unsigned jobs, const SchedulerOptions& options,
                                                int nice) {
    LocalPoolOptions lp;
    lp.nice = nice;
    lp.command = command;
    lp.max_parallel = jobs > 0 ? jobs : std::max(1u, std::thread::hardware_concurrency());
    lp.threads_per_job = 1;
    return std::make_unique<Scheduler>(std::make_unique<LocalPoolExecutor>(lp), options);
}

}  // namespace grainfork
