#include "branches/LocalPoolExecutor.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "engine/Error.hpp"

extern char** environ;

namespace grainfork {

namespace {

using Clock = std::chrono::steady_clock;

std::string monotonic_ns_text() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return std::to_string(static_cast<long long>(ts.tv_sec) * 1000000000LL + ts.tv_nsec);
}

constexpr const char* kParentPid = "GRAINFORK_PARENT_PID";

/// The child's environment: ours, with OMP_NUM_THREADS, GRAINFORK_BRANCH_SPAWN_NS and
/// GRAINFORK_PARENT_PID replaced.
std::vector<std::string> child_environment(unsigned threads) {
    std::vector<std::string> env;
    for (char** e = environ; e && *e; ++e) {
        const std::string v = *e;
        if (v.rfind("OMP_NUM_THREADS=", 0) == 0 || v.rfind("GRAINFORK_BRANCH_SPAWN_NS=", 0) == 0 ||
            v.rfind(std::string(kParentPid) + "=", 0) == 0)
            continue;
        env.push_back(v);
    }
    env.push_back("OMP_NUM_THREADS=" + std::to_string(threads));
    env.push_back(std::string(kParentPid) + "=" + std::to_string(::getpid()));
    return env;
}

std::vector<char*> pointers(std::vector<std::string>& v) {
    std::vector<char*> p;
    for (auto& s : v) p.push_back(s.data());
    p.push_back(nullptr);
    return p;
}

}  // namespace

std::string ExecResult::describe() const {
    char buf[256];
    switch (kind) {
        case Kind::Exited:
            std::snprintf(buf, sizeof buf, "exit status %d", exit_code);
            break;
        case Kind::Signaled:
            std::snprintf(buf, sizeof buf, "killed by signal %d (%s)", signal, strsignal(signal));
            break;
        case Kind::TimedOut:
            std::snprintf(buf, sizeof buf, "timed out after %.3g s (killed with signal %d)",
                          wall_seconds, signal);
            break;
        case Kind::SpawnFailed:
            return "could not be started: " + message;
    }
    return buf;
}

void die_with_spawning_parent() {
    const char* v = std::getenv(kParentPid);
    if (!v) return;
    const long parent = std::atol(v);
    ::unsetenv(kParentPid);  // our own children are told our pid
    // posix_spawn cannot set the parent-death signal, so the child asks for it itself; the
    // parent may have died before this line, hence the check after it
    if (::prctl(PR_SET_PDEATHSIG, SIGKILL) != 0) return;
    if (::getppid() != static_cast<pid_t>(parent)) ::_exit(128 + SIGKILL);
}

LocalPoolExecutor::LocalPoolExecutor(LocalPoolOptions options) : options_(std::move(options)) {
    if (options_.command.empty()) throw Error("LocalPoolExecutor: empty command");
    if (options_.max_parallel < 1) options_.max_parallel = 1;
    if (options_.threads_per_job < 1) options_.threads_per_job = 1;
}

LocalPoolExecutor::~LocalPoolExecutor() {
    cancel_all();
}

void LocalPoolExecutor::submit(const ExecJob& job) {
    if (!job.urgent) return queue_.push_back(job);
    // after the urgent ones already queued, before the rest (each in its order of submission)
    const auto first_plain =
        std::find_if(queue_.begin(), queue_.end(), [](const ExecJob& q) { return !q.urgent; });
    queue_.insert(first_plain, job);
}

void LocalPoolExecutor::start_queued(std::vector<ExecResult>& done) {
    while (!queue_.empty() && running_.size() < options_.max_parallel) {
        ExecJob job = queue_.front();
        queue_.pop_front();
        std::vector<std::string> args = options_.command;
        args.insert(args.end(), job.args.begin(), job.args.end());
        std::vector<std::string> env = child_environment(options_.threads_per_job);
        env.push_back("GRAINFORK_BRANCH_SPAWN_NS=" + monotonic_ns_text());
        auto argv = pointers(args);
        auto envp = pointers(env);

        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
        posix_spawn_file_actions_addopen(&fa, 1, job.log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                         0644);
        posix_spawn_file_actions_adddup2(&fa, 1, 2);
        int moved = -1;
        if (job.inherit_fd >= 0) {
            int fd = job.inherit_fd;
            if (fd <= 3) fd = moved = ::fcntl(job.inherit_fd, F_DUPFD_CLOEXEC, 10);
            if (fd >= 0) posix_spawn_file_actions_adddup2(&fa, fd, 3);
        }
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 34))
        // nothing else of the scheduler's (thermo.csv, other jobs' locks) leaks into the child
        posix_spawn_file_actions_addclosefrom_np(&fa, job.inherit_fd >= 0 ? 4 : 3);
#endif
        posix_spawnattr_t at;
        posix_spawnattr_init(&at);
        sigset_t none, defaults;
        sigemptyset(&none);
        sigemptyset(&defaults);
        for (int s : {SIGINT, SIGTERM, SIGPIPE, SIGHUP, SIGQUIT}) sigaddset(&defaults, s);
        posix_spawnattr_setsigmask(&at, &none);
        posix_spawnattr_setsigdefault(&at, &defaults);
        posix_spawnattr_setpgroup(&at, 0);
        posix_spawnattr_setflags(
            &at, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
        pid_t pid = -1;
        const auto start = Clock::now();
        const int rc = posix_spawn(&pid, argv[0], &fa, &at, argv.data(), envp.data());
        posix_spawnattr_destroy(&at);
        posix_spawn_file_actions_destroy(&fa);
        if (moved >= 0) ::close(moved);
        if (rc != 0) {
            ExecResult r;
            r.id = job.id;
            r.kind = ExecResult::Kind::SpawnFailed;
            r.message = args[0] + ": " + std::strerror(rc);
            done.push_back(r);
            continue;
        }
        if (options_.nice > 0) ::setpriority(PRIO_PROCESS, static_cast<id_t>(pid), options_.nice);
        running_.push_back({job, pid, start, false});
    }
}

void LocalPoolExecutor::reap(std::vector<ExecResult>& done) {
    for (std::size_t k = 0; k < running_.size();) {
        Running& r = running_[k];
        int st = 0;
        const pid_t w = ::waitpid(r.pid, &st, WNOHANG);
        if (w == 0 || (w < 0 && errno == EINTR)) {
            ++k;
            continue;
        }
        ExecResult res;
        res.id = r.job.id;
        res.wall_seconds = std::chrono::duration<double>(Clock::now() - r.start).count();
        if (w < 0) {
            res.kind = ExecResult::Kind::SpawnFailed;
            res.message = std::string("waitpid: ") + std::strerror(errno);
        } else if (WIFEXITED(st)) {
            res.kind = ExecResult::Kind::Exited;
            res.exit_code = WEXITSTATUS(st);
        } else {
            res.kind =
                r.killed_for_timeout ? ExecResult::Kind::TimedOut : ExecResult::Kind::Signaled;
            res.signal = WIFSIGNALED(st) ? WTERMSIG(st) : 0;
        }
        if (r.killed_for_timeout && res.kind == ExecResult::Kind::Exited) {
            res.kind = ExecResult::Kind::TimedOut;  // exited on its own while being killed
            res.signal = SIGKILL;
        }
        done.push_back(res);
        running_.erase(running_.begin() + static_cast<std::ptrdiff_t>(k));
    }
}

void LocalPoolExecutor::enforce_timeouts() {
    const auto now = Clock::now();
    for (Running& r : running_) {
        if (r.killed_for_timeout || r.job.timeout_seconds <= 0.0) continue;
        if (std::chrono::duration<double>(now - r.start).count() >= r.job.timeout_seconds) {
            ::kill(-r.pid, SIGKILL);  // the whole process group
            r.killed_for_timeout = true;
        }
    }
}

std::vector<ExecResult> LocalPoolExecutor::poll(std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    std::vector<ExecResult> done;
    auto nap = std::chrono::microseconds(500);
    for (;;) {
        start_queued(done);
        reap(done);
        enforce_timeouts();
        if (!done.empty() || active() == 0) return done;
        const auto now = Clock::now();
        if (now >= deadline) return done;
        std::this_thread::sleep_for(std::min<Clock::duration>(nap, deadline - now));
        nap = std::min(nap * 2, std::chrono::microseconds(10000));
    }
}

void LocalPoolExecutor::cancel_all() {
    queue_.clear();
    for (Running& r : running_) ::kill(-r.pid, SIGKILL);
    for (Running& r : running_) {
        int st = 0;
        while (::waitpid(r.pid, &st, 0) < 0 && errno == EINTR) {
        }
    }
    running_.clear();
}

}  // namespace grainfork
