// The scheduler against a scripted in-process executor (the Executor interface as a cluster
// executor would implement it): non-blocking submission, retries, failure records, content
// addressing on rerun, job locks and interruption. No processes are started here.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>

#include "BranchTestUtil.hpp"
#include "branches/BranchRunner.hpp"
#include "branches/Scheduler.hpp"
#include "io/Sha256.hpp"

using namespace grainfork;
using namespace grainfork::test;
using Clock = std::chrono::steady_clock;

namespace {

/// What an attempt of a job does: its label's kind directory name and the attempt number in,
/// an outcome out. `Ok` writes a valid result the way branch-exec would.
enum class Act { Ok, Crash, BlowUp, Hang };
using Script = std::function<Act(const std::string& label, int attempt)>;

class FakeExecutor final : public Executor {
  public:
    FakeExecutor(Script script, unsigned parallel, std::chrono::milliseconds duration)
        : script_(std::move(script)), parallel_(parallel), duration_(duration) {}
    void submit(const ExecJob& job) override {
        queue_.push_back(job);
        ++submitted;
    }
    std::vector<ExecResult> poll(std::chrono::milliseconds timeout) override {
        const auto deadline = Clock::now() + timeout;
        std::vector<ExecResult> out;
        for (;;) {
            while (!queue_.empty() && running_.size() < parallel_) {
                running_.push_back({queue_.front(), Clock::now() + duration_});
                queue_.erase(queue_.begin());
            }
            for (std::size_t k = 0; k < running_.size();) {
                if (Clock::now() < running_[k].second) {
                    ++k;
                    continue;
                }
                out.push_back(finish(running_[k].first));
                running_.erase(running_.begin() + static_cast<std::ptrdiff_t>(k));
            }
            if (!out.empty() || active() == 0 || Clock::now() >= deadline) return out;
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
    }
    std::size_t active() const override { return queue_.size() + running_.size(); }
    void cancel_all() override {
        cancelled += running_.size();
        queue_.clear();
        running_.clear();
    }
    std::atomic<int> submitted{0};
    std::size_t cancelled = 0;

  private:
    ExecResult finish(const ExecJob& job) {
        const fs::path spec_file = job.args.at(0);
        const fs::path dir = spec_file.parent_path();
        const std::string label =
            dir.parent_path().filename().string() + "/" + dir.filename().string();
        std::ofstream(job.log_file) << "line 1\nattempt " << job.attempt << " of " << label << "\n";
        ExecResult r;
        r.id = job.id;
        switch (script_(label, job.attempt)) {
            case Act::Ok: {
                const BranchSpec s = BranchSpec::from_json(slurp(spec_file), "spec");
                const std::string csv = "step,time\n0,0\n";
                nlohmann::json j{{"kind", s.kind->name},
                                 {"status", "ok"},
                                 {"parent_hash", s.parent_hash},
                                 {"spec_hash", s.spec_hash()},
                                 {"timeseries_sha256", sha256_hex(csv)}};
                if (!s.frames.empty()) {  // (a relaxation's default frames) all beyond its end
                    j["frames"] = nlohmann::json::array();
                    for (double t : s.frames)
                        j["frames_skipped"].push_back({{"time_asked", t}, {"reason", "short"}});
                }
                write_text_atomic(dir / "timeseries.csv", csv);
                write_text_atomic(dir / "result.json", j.dump());
                break;
            }
            case Act::Crash:
                r.kind = ExecResult::Kind::Signaled;
                r.signal = SIGABRT;
                break;
            case Act::BlowUp:
                r.kind = ExecResult::Kind::Exited;
                r.exit_code = 3;
                break;
            case Act::Hang:
                r.kind = ExecResult::Kind::TimedOut;
                r.signal = SIGKILL;
                break;
        }
        return r;
    }
    Script script_;
    unsigned parallel_;
    std::chrono::milliseconds duration_;
    std::vector<ExecJob> queue_;
    std::vector<std::pair<ExecJob, Clock::time_point>> running_;
};

/// Jobs of three fake snapshots × the given kinds (only their directories and specs matter).
std::vector<BranchJob> fake_jobs(const fs::path& root, const std::vector<std::string>& kinds) {
    const RunConfig c = RunConfig::from_string("", "defaults");
    std::vector<BranchJob> out;
    for (int snap = 0; snap < 3; ++snap)
        for (const std::string& k : kinds) {
            const std::string stem = "0" + std::to_string(snap) + "_gamma";
            out.push_back(run_job(root, "snapshots/" + stem + ".gfsnap",
                                  std::string(63, 'a') + std::to_string(snap), find_kind(k, "test"),
                                  c));
        }
    return out;
}

SchedulerOptions quiet(unsigned retries = 1) {
    SchedulerOptions o;
    o.retries = retries;
    o.quiet = true;
    o.log = nullptr;
    return o;
}

JobReport find(const SchedulerReport& r, const std::string& label) {
    for (const auto& j : r.jobs)
        if (j.label == label) return j;
    ADD_FAILURE() << "no job " << label;
    return {};
}

}  // namespace

TEST(Scheduler, AddNeverWaitsForRunningJobs) {
    TempDir dir("sched-add");
    auto exec = std::make_unique<FakeExecutor>([](const std::string&, int) { return Act::Ok; }, 1,
                                               std::chrono::milliseconds(60));
    Scheduler s(std::move(exec), quiet());
    const auto jobs = fake_jobs(dir.path(), {"relaxation", "oscillatory-bulk"});
    const auto t0 = Clock::now();
    for (const auto& j : jobs) s.add(j);  // six jobs of 60 ms on one slot: ~0.36 s to run
    const double add_s = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_LT(add_s, 0.05);
    const SchedulerReport r = s.finish();
    EXPECT_GE(std::chrono::duration<double>(Clock::now() - t0).count(), 0.3);
    EXPECT_EQ(r.count(JobReport::Outcome::Done), 6u);
    EXPECT_EQ(r.exit_code(), 0);
    for (const auto& j : jobs) EXPECT_TRUE(has_valid_result(j.dir, j.spec)) << j.label;
}

TEST(Scheduler, RetriesCrashesRecordsFailuresAndRerunsOnlyWhatIsMissing) {
    TempDir dir("sched-retry");
    const auto jobs =
        fake_jobs(dir.path(), {"oscillatory-shear", "oscillatory-bulk", "relaxation"});
    // 00/oscillatory-shear crashes once; 01/oscillatory-bulk always crashes; 02/relaxation
    // blows up (deterministic: not retried); 01/relaxation hangs (timed out) every time.
    auto script = [](const std::string& l, int attempt) {
        if (l == "00_gamma/oscillatory-shear" && attempt == 1) return Act::Crash;
        if (l == "01_gamma/oscillatory-bulk") return Act::Crash;
        if (l == "02_gamma/relaxation") return Act::BlowUp;
        if (l == "01_gamma/relaxation") return Act::Hang;
        return Act::Ok;
    };
    {
        auto exec = std::make_unique<FakeExecutor>(script, 2, std::chrono::milliseconds(2));
        Scheduler s(std::move(exec), quiet(1));
        s.add(jobs);
        const SchedulerReport r = s.finish();
        EXPECT_EQ(r.exit_code(), 1);
        EXPECT_EQ(r.count(JobReport::Outcome::Done), 6u);
        EXPECT_EQ(r.count(JobReport::Outcome::Failed), 3u);
        EXPECT_EQ(find(r, "00_gamma/oscillatory-shear").outcome, JobReport::Outcome::Done);
        EXPECT_EQ(find(r, "00_gamma/oscillatory-shear").attempts, 2);
        EXPECT_EQ(find(r, "01_gamma/oscillatory-bulk").attempts, 2);
        EXPECT_EQ(find(r, "02_gamma/relaxation").attempts, 1);
        EXPECT_EQ(find(r, "01_gamma/relaxation").attempts, 2);
    }
    const fs::path crashed = dir / "branches/01_gamma/oscillatory-bulk";
    const auto f = nlohmann::json::parse(slurp(crashed / "failure.json"));
    EXPECT_EQ(f["signal"], SIGABRT);
    EXPECT_TRUE(f["exit_status"].is_null());
    EXPECT_EQ(f["attempts"], 2);
    EXPECT_NE(f["stderr_tail"].get<std::string>().find("attempt 2 of 01_gamma/oscillatory-bulk"),
              std::string::npos);
    EXPECT_EQ(nlohmann::json::parse(slurp(crashed / "result.json"))["status"], "failed");
    const auto hung =
        nlohmann::json::parse(slurp(dir / "branches/01_gamma/relaxation/failure.json"));
    EXPECT_EQ(hung["timed_out"], true);
    const auto blown =
        nlohmann::json::parse(slurp(dir / "branches/02_gamma/relaxation/failure.json"));
    EXPECT_EQ(blown["exit_status"], 3);

    // status: done / failed as recorded
    std::map<std::string, JobState> st;
    for (const auto& j : jobs) st[j.label] = job_status(j).state;
    EXPECT_EQ(st["00_gamma/oscillatory-shear"], JobState::Done);
    EXPECT_EQ(st["01_gamma/oscillatory-bulk"], JobState::Failed);

    // damage one finished result, delete another: a rerun runs exactly those and the failures
    write_text_atomic(dir / "branches/00_gamma/relaxation/timeseries.csv", "step,time\n0,1\n");
    fs::remove_all(dir / "branches/02_gamma/oscillatory-shear");
    std::vector<std::string> ran;
    auto record = [&ran](const std::string& l, int) {
        ran.push_back(l);
        return Act::Ok;
    };
    auto exec = std::make_unique<FakeExecutor>(record, 2, std::chrono::milliseconds(1));
    Scheduler s(std::move(exec), quiet(1));
    s.add(jobs);
    const SchedulerReport r = s.finish();
    EXPECT_EQ(r.exit_code(), 0);
    std::sort(ran.begin(), ran.end());
    EXPECT_EQ(ran, (std::vector<std::string>{"00_gamma/relaxation", "01_gamma/oscillatory-bulk",
                                             "01_gamma/relaxation", "02_gamma/oscillatory-shear",
                                             "02_gamma/relaxation"}));
    EXPECT_EQ(r.count(JobReport::Outcome::Skipped), 4u);
    EXPECT_FALSE(fs::exists(crashed / "failure.json"));
}

TEST(Scheduler, LockedJobsAreLeftToTheirHolder) {
    TempDir dir("sched-lock");
    const auto jobs = fake_jobs(dir.path(), {"relaxation"});
    fs::create_directories(jobs[1].dir);
    const int fd = try_lock_job(jobs[1].dir);  // "another process" runs 01
    ASSERT_GE(fd, 0);
    EXPECT_EQ(job_status(jobs[1]).state, JobState::Running);
    Scheduler s(std::make_unique<FakeExecutor>([](const std::string&, int) { return Act::Ok; }, 2,
                                               std::chrono::milliseconds(1)),
                quiet());
    s.add(jobs);
    const SchedulerReport r = s.finish();
    ::close(fd);
    EXPECT_EQ(find(r, jobs[1].label).outcome, JobReport::Outcome::Busy);
    EXPECT_EQ(r.count(JobReport::Outcome::Done), 2u);
    EXPECT_EQ(r.exit_code(), 1);
    EXPECT_EQ(job_status(jobs[1]).state, JobState::Missing);
}

TEST(Scheduler, StopFlagCancelsRunningJobs) {
    TempDir dir("sched-stop");
    std::atomic<bool> stop{false};
    auto exec = std::make_unique<FakeExecutor>([](const std::string&, int) { return Act::Ok; }, 1,
                                               std::chrono::milliseconds(10000));
    FakeExecutor* raw = exec.get();
    SchedulerOptions o = quiet();
    o.stop = &stop;
    Scheduler s(std::move(exec), o);
    s.add(fake_jobs(dir.path(), {"relaxation"}));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    stop = true;
    const auto t0 = Clock::now();
    const SchedulerReport r = s.finish();
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 1.0);
    EXPECT_TRUE(r.interrupted);
    EXPECT_EQ(r.exit_code(), 4);
    EXPECT_EQ(r.count(JobReport::Outcome::Cancelled), 3u);
    EXPECT_EQ(raw->cancelled, 1u);
}
