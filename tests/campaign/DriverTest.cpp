// The campaign driver's steps (campaign/Driver.hpp), one at a time, on a scripted backend: the
// test decides which items end and writes the files that make their verdicts (a shear run's
// manifest.json), as a task process would.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "campaign/Campaign.hpp"
#include "campaign/Driver.hpp"
#include "io/TextFile.hpp"
#include "run/RunDirectory.hpp"

namespace gf = grainfork;
namespace fs = std::filesystem;
using State = gf::CampaignDriver::Item::State;

namespace {

/// Records what the driver asks; poll() returns what the test put in `ending`.
class ScriptedBackend final : public gf::CampaignBackend {
  public:
    bool holds = false;    ///< like Slurm: dependencies on running submissions
    bool outlive = false;  ///< like Slurm: jobs outlive the driver
    struct Call {
        std::string unit;
        std::vector<std::size_t> items;
        std::vector<std::string> after;
        int attempt = 0;
        std::string handle;
    };
    std::vector<Call> submitted, cancelled;
    std::vector<gf::EndedItem> ending;
    bool stopped = false;

    std::string name() const override { return "scripted"; }
    bool holds_dependencies() const override { return holds; }
    bool jobs_outlive_driver() const override { return outlive; }
    std::string submit(const gf::TaskUnit& unit, const std::vector<std::size_t>& items,
                       const std::vector<std::string>& after, int attempt) override {
        const std::string h = "job" + std::to_string(submitted.size());
        submitted.push_back({unit.id, items, after, attempt, h});
        return h;
    }
    std::vector<gf::EndedItem> poll(const std::vector<gf::Submission>&,
                                    std::chrono::milliseconds) override {
        return std::exchange(ending, {});
    }
    void cancel(const gf::Submission& s, const std::vector<std::size_t>& items) override {
        cancelled.push_back({s.unit, items, s.after, s.attempt, s.handle});
    }
    void stop() override { stopped = true; }

    /// The handle of the latest submission of `unit`.
    std::string handle_of(const std::string& unit) const {
        for (auto it = submitted.rbegin(); it != submitted.rend(); ++it)
            if (it->unit == unit) return it->handle;
        return "";
    }
    void end(const std::string& unit, std::size_t item = 0, const std::string& how = "exit 0") {
        ending.push_back({handle_of(unit), item, how});
    }
};

/// A campaign directory: 1 condition × 2 seeds, 2 snapshots × 1 kind per run. Units:
/// shear/c1_s1, branches/c1_s1 (2 items), shear/c1_s2, branches/c1_s2, ensemble/c1, mu-of-i.
class Driver : public ::testing::Test {
  protected:
    fs::path dir = fs::temp_directory_path() /
                   ("gf-driver-" +
                    std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    ScriptedBackend backend;
    std::FILE* log = std::tmpfile();

    void SetUp() override {
        fs::remove_all(dir);
        fs::create_directories(dir);
        std::ofstream(dir / "base.toml") << "[system]\nn = 100\n[shear]\nrate = 1e-4\n"
                                            "gamma_max = 0.2\n[snapshots]\nstrains = [0.0, 0.1]\n";
        std::ofstream(dir / "c.toml")
            << "[campaign]\nname = \"t\"\nbase = \"base.toml\"\nseeds = [1, 2]\n"
               "kinds = [\"relaxation\"]\n[[loading]]\nsigma_yy = 1e-4\nrate = 2e-4\n";
        const gf::CampaignPlan plan =
            gf::CampaignPlan::expand(gf::CampaignSpec::from_file(dir / "c.toml"));
        gf::write_text_atomic(dir / gf::campaign_layout::kPlan, plan.to_json());
    }
    void TearDown() override {
        std::fclose(log);
        fs::remove_all(dir);
    }
    gf::DriverOptions options(unsigned retries = 1) const {
        gf::DriverOptions o;
        o.quiet = true;
        o.retries = retries;
        o.log = log;
        return o;
    }
    /// What a shear task leaves: its run's manifest with `status`.
    void shear_ended(const std::string& run, const std::string& status) {
        const fs::path rd = dir / gf::campaign_layout::kRuns / run;
        fs::create_directories(rd);
        gf::Manifest m;
        m.shear_status = status;
        m.message = status == "failed" ? "blew up at step 7" : "";
        m.write(rd);
    }
    static std::vector<std::string> units_of(const std::vector<ScriptedBackend::Call>& calls) {
        std::vector<std::string> v;
        for (const auto& c : calls) v.push_back(c.unit);
        return v;
    }
};

}  // namespace

TEST_F(Driver, MarksDoneWhatTheFilesHoldAndRerunsWhatDependsOnMissingItems) {
    shear_ended("c1_s1", "complete");
    shear_ended("c1_s2", "running");  // killed: no result
    gf::CampaignDriver d(dir, backend, options());
    d.mark_done_from_files();
    EXPECT_EQ(d.total(), 1u + 2u + 1u + 2u + 1u + 1u);
    EXPECT_EQ(d.done(), 1u);
    EXPECT_EQ(d.item("shear/c1_s1", 0).state, State::Done);
    EXPECT_EQ(d.item("shear/c1_s2", 0).state, State::Pending);
}

TEST_F(Driver, WithoutHeldDependenciesSubmitsOnlyReadyUnitsThenBlocksDependentsOfAFailure) {
    gf::CampaignDriver d(dir, backend, options());
    d.mark_done_from_files();
    d.submit_ready();
    EXPECT_EQ(units_of(backend.submitted),
              (std::vector<std::string>{"shear/c1_s1", "shear/c1_s2"}));
    EXPECT_EQ(d.item("branches/c1_s1", 0).state, State::Pending);

    shear_ended("c1_s1", "complete");
    shear_ended("c1_s2", "failed");
    backend.end("shear/c1_s1");
    backend.end("shear/c1_s2", 0, "exit status 3");
    const auto failed = d.record_ended(backend.poll({}, {}));
    EXPECT_EQ(d.item("shear/c1_s1", 0).state, State::Done);
    EXPECT_EQ(d.item("shear/c1_s2", 0).state, State::Failed);
    EXPECT_EQ(d.item("shear/c1_s2", 0).detail, "blew up at step 7");
    EXPECT_TRUE(failed.count(backend.handle_of("shear/c1_s2")));
    EXPECT_EQ(d.done(), 1u);

    d.block_items_of_failed_dependencies();
    EXPECT_EQ(d.item("branches/c1_s2", 0).state, State::Blocked);
    EXPECT_EQ(d.item("branches/c1_s2", 1).state, State::Blocked);
    EXPECT_EQ(d.item("branches/c1_s1", 0).state, State::Pending);
    EXPECT_EQ(d.item("ensemble/c1", 0).state, State::Pending);  // an analysis runs anyway
    d.submit_ready();
    EXPECT_EQ(backend.submitted.back().unit, "branches/c1_s1");
    EXPECT_EQ(backend.submitted.back().items, (std::vector<std::size_t>{0, 1}));
    EXPECT_TRUE(backend.submitted.back().after.empty());
    ASSERT_EQ(d.alive_submissions().size(), 1u);
    EXPECT_EQ(d.alive_submissions()[0].unit, "branches/c1_s1");
}

TEST_F(Driver, AnItemWithoutAResultIsResubmittedUpToTheRetriesThenFails) {
    gf::CampaignDriver d(dir, backend, options(1));
    d.mark_done_from_files();
    d.submit_ready();
    backend.end("shear/c1_s1", 0, "killed by signal 9");
    d.record_ended(backend.poll({}, {}));
    EXPECT_EQ(d.item("shear/c1_s1", 0).state, State::Pending);
    EXPECT_TRUE(d.any_pending());
    d.submit_ready();
    EXPECT_EQ(backend.submitted.back().unit, "shear/c1_s1");
    EXPECT_EQ(backend.submitted.back().attempt, 2);
    backend.end("shear/c1_s1", 0, "killed by signal 9");
    d.record_ended(backend.poll({}, {}));
    EXPECT_EQ(d.item("shear/c1_s1", 0).state, State::Failed);
    EXPECT_EQ(d.item("shear/c1_s1", 0).detail,
              "ended without a result after 2 attempts (last: killed by signal 9)");
    // an end reported twice, or by a submission that is not the item's current one, is ignored
    backend.end("shear/c1_s1", 0);
    EXPECT_TRUE(d.record_ended(backend.poll({}, {})).empty());
}

TEST_F(Driver, HeldDependenciesSubmitTheWholeGraphAndAFailedAttemptWithdrawsItsDependents) {
    backend.holds = true;
    gf::CampaignDriver d(dir, backend, options());
    d.mark_done_from_files();
    d.submit_ready();
    ASSERT_EQ(units_of(backend.submitted),
              (std::vector<std::string>{"shear/c1_s1", "branches/c1_s1", "shear/c1_s2",
                                        "branches/c1_s2", "ensemble/c1", "mu-of-i"}));
    const std::string shear1 = backend.handle_of("shear/c1_s1");
    EXPECT_EQ(backend.submitted[1].after, std::vector<std::string>{shear1});
    EXPECT_EQ(backend.submitted[4].after,
              (std::vector<std::string>{backend.handle_of("branches/c1_s1"),
                                        backend.handle_of("branches/c1_s2")}));
    EXPECT_EQ(backend.submitted[5].after,
              std::vector<std::string>{backend.handle_of("ensemble/c1")});

    // shear/c1_s1 is cancelled: what waits on it would never start, in cascade
    backend.end("shear/c1_s1", 0, "CANCELLED");
    d.withdraw_dependents(d.record_ended(backend.poll({}, {})));
    EXPECT_EQ(units_of(backend.cancelled),
              (std::vector<std::string>{"branches/c1_s1", "ensemble/c1", "mu-of-i"}));
    EXPECT_EQ(d.item("branches/c1_s1", 1).state, State::Pending);
    EXPECT_EQ(d.item("branches/c1_s1", 1).attempts, 0);  // withdrawn: it never ran
    EXPECT_EQ(d.item("branches/c1_s2", 0).state, State::Alive);
    EXPECT_EQ(d.item("shear/c1_s1", 0).state, State::Pending);  // to be resubmitted

    // the resubmitted branches wait on the new shear attempt; the ensemble waits on single
    // items of the other run's array once one of its items has ended without a result
    const std::string branches2 = backend.handle_of("branches/c1_s2");
    shear_ended("c1_s2", "complete");
    backend.end("shear/c1_s2");
    backend.end("branches/c1_s2", 1, "exit status 1");
    d.withdraw_dependents(d.record_ended(backend.poll({}, {})));
    EXPECT_EQ(backend.cancelled.size(), 3u);  // the ensemble was withdrawn already
    const std::size_t before = backend.submitted.size();
    d.submit_ready();
    const std::vector<std::string> units = units_of(backend.submitted);
    ASSERT_EQ(
        std::vector<std::string>(units.begin() + static_cast<std::ptrdiff_t>(before), units.end()),
        (std::vector<std::string>{"shear/c1_s1", "branches/c1_s1", "branches/c1_s2", "ensemble/c1",
                                  "mu-of-i"}));
    const auto& s = backend.submitted;
    EXPECT_EQ(s[before].attempt, 2);
    EXPECT_EQ(s[before + 1].after, std::vector<std::string>{s[before].handle});
    EXPECT_EQ(s[before + 1].attempt, 1);
    EXPECT_EQ(s[before + 2].items, std::vector<std::size_t>{1});
    EXPECT_EQ(s[before + 3].after, (std::vector<std::string>{branches2 + "_0", s[before + 1].handle,
                                                             s[before + 2].handle}));
}

TEST_F(Driver, RecordsAliveSubmissionsAndALaterDriverAdoptsThoseStillQueued) {
    backend.holds = backend.outlive = true;
    {
        gf::CampaignDriver d(dir, backend, options());
        d.mark_done_from_files();
        d.submit_ready();
        d.write_submissions();
        EXPECT_EQ(d.stop(), 4);
        EXPECT_TRUE(backend.stopped);
    }
    const std::string text = gf::read_text(dir / gf::campaign_layout::kState);
    EXPECT_NE(text.find("\"unit\": \"branches/c1_s2\""), std::string::npos) << text;

    // the second driver: shear/c1_s1 has ended meanwhile (no result), the rest is still queued
    ScriptedBackend later;
    later.holds = later.outlive = true;
    later.submitted = backend.submitted;
    later.end("shear/c1_s1", 0, "CANCELLED");
    gf::CampaignDriver d(dir, later, options());
    d.mark_done_from_files();
    EXPECT_EQ(d.adopt_earlier_submissions(), 1u + 2u + 1u + 2u + 1u + 1u - 1u);
    EXPECT_EQ(d.item("shear/c1_s1", 0).state, State::Pending);
    EXPECT_EQ(d.item("branches/c1_s1", 0).state, State::Alive);
    // adopted arrays are tainted: their dependents wait on single items
    EXPECT_TRUE(d.submissions()[1].tainted);
    // another backend's record is not adopted
    ScriptedBackend other;
    other.outlive = true;
    gf::write_text_atomic(dir / gf::campaign_layout::kState,
                          R"({"backend": "slurm", "submissions": []})");
    gf::CampaignDriver d2(dir, other, options());
    EXPECT_EQ(d2.adopt_earlier_submissions(), 0u);
}
