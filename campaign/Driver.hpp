#pragma once
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "campaign/Campaign.hpp"

namespace grainfork {

/// Some items of one unit handed to a backend together: one process each on the local pool,
/// one (array) job on Slurm.
struct Submission {
    std::string unit;
    std::vector<std::size_t> items;
    std::string handle;  ///< the backend's id (a Slurm job id)
    int attempt = 1;
    /// What it waits for (Slurm --dependency=afterok): submissions' handles, or single items
    /// of an array as "<handle>_<item>" once another item of that array has failed (an
    /// afterok on the whole array could then never be satisfied).
    std::vector<std::string> after;
    bool array = false;    ///< an array job (TaskUnit::is_array)
    bool tainted = false;  ///< driver-side: an item of it ended without a result
};

/// An item of a submission that is no longer queued or running.
struct EndedItem {
    std::string handle;
    std::size_t item = 0;
    std::string how;  ///< "exit status 1", "CANCELLED (exit 0:15)", ...
};

/// Where campaign tasks run. The driver owns the task graph, retries and the verdicts (read
/// from the files); a backend only starts `grainfork campaign-task DIR UNIT --index I`
/// processes and says when they have ended.
class CampaignBackend {
  public:
    virtual ~CampaignBackend() = default;
    virtual std::string name() const = 0;
    /// True if submit() accepts dependencies on submissions still running (the backend holds
    /// the items until those succeed); otherwise the driver submits only ready items.
    virtual bool holds_dependencies() const = 0;
    /// True if submissions outlive the driver (Slurm jobs), so a later driver adopts the ones
    /// recorded in submissions.json; local processes end with their driver.
    virtual bool jobs_outlive_driver() const = 0;
    /// Starts or queues the items; returns the submission's handle.
    virtual std::string submit(const TaskUnit& unit, const std::vector<std::size_t>& items,
                               const std::vector<std::string>& after, int attempt) = 0;
    /// Waits up to `wait`, then returns the items of `alive` that have ended.
    virtual std::vector<EndedItem> poll(const std::vector<Submission>& alive,
                                        std::chrono::milliseconds wait) = 0;
    /// Withdraws queued items (their dependency failed, so they would never start).
    virtual void cancel(const Submission& s, const std::vector<std::size_t>& items) = 0;
    /// The driver is stopping (SIGINT/SIGTERM): the local pool kills its processes; Slurm
    /// jobs stay queued and a later run of the driver picks them up.
    virtual void stop() = 0;
};

struct DriverOptions {
    bool wait = true;  ///< false: submit what can be submitted and return (Slurm)
    bool quiet = false;
    unsigned retries = 1;  ///< re-submissions of an item that ended without a result
    const std::atomic<bool>* stop = nullptr;
    std::chrono::milliseconds poll_interval{1000};
    std::FILE* log = stderr;
};

/// Runs the campaign in `dir` (plan.json written) to its end on `backend`: items with a valid
/// result are skipped (so a rerun resumes), the rest submitted in dependency order; an item
/// that ends without a result (killed, cancelled, preempted, node failure) is resubmitted up
/// to `retries` times, one with a recorded failure is final. Writes results.json at the end.
/// Returns 0 if every item is done, 1 if some failed, 4 if stopped. The CampaignDriver steps
/// below, in a loop.
int drive_campaign(const std::filesystem::path& dir, CampaignBackend& backend,
                   const DriverOptions& options);

/// The driver's state and its steps, each one call of drive_campaign (public so that each step
/// can be tested alone with a scripted backend).
class CampaignDriver {
  public:
    /// The driver's view of one item.
    struct Item {
        enum class State { Pending, Alive, Done, Failed, Blocked } state = State::Pending;
        int attempts = 0;  ///< submissions in this run of the driver
        int sub = -1;      ///< its current submission (index into submissions()) while Alive
        std::string detail;
        bool ended() const {
            return state == State::Done || state == State::Failed || state == State::Blocked;
        }
    };

    CampaignDriver(std::filesystem::path dir, CampaignBackend& backend, DriverOptions options);

    /// Marks Done what the files already hold. A unit waiting on items that run again (failed
    /// or missing ones) runs again too: an analysis must be made from its inputs' final results.
    void mark_done_from_files();
    /// Follows the submissions of an earlier driver that are still queued or running (only a
    /// backend whose jobs outlive their driver); returns how many items it adopted.
    std::size_t adopt_earlier_submissions();
    /// Items whose dependencies failed (the branches of a failed shear) become Blocked.
    void block_items_of_failed_dependencies();
    /// Submits every unit's pending items whose dependencies have ended (or, on a backend that
    /// holds dependencies, are alive), dependencies first.
    void submit_ready();
    /// The submissions with items still alive, each with only those items.
    std::vector<Submission> alive_submissions() const;
    bool any_pending() const;
    /// Reads the verdicts of the items that ended: Done, Failed (a recorded failure, or no
    /// result after the retries), or Pending again for a retry. Returns the handles ("<job>",
    /// "<job>_<item>") whose dependents can no longer start.
    std::set<std::string> record_ended(const std::vector<EndedItem>& gone);
    /// Withdraws queued items waiting on `failed` handles, and in turn whatever waits on them;
    /// they become Pending to be submitted again.
    void withdraw_dependents(std::set<std::string> failed);
    /// Records the submissions that still have items alive in submissions.json (a later driver
    /// adopts them, --status shows them); rewritten only when that changes.
    void write_submissions();
    /// SIGINT/SIGTERM: stops the backend, keeps the record; returns 4.
    int stop();
    /// results.json and the summary lines; returns 0 if every item is done, else 1.
    int finish();

    const CampaignPlan& plan() const { return plan_; }
    const std::vector<TaskUnit>& units() const { return units_; }
    const Item& item(const std::string& unit, std::size_t i) const {
        return items_[index_.at(unit)][i];
    }
    const std::vector<Submission>& submissions() const { return subs_; }
    std::size_t done() const { return done_; }
    std::size_t total() const { return total_; }

  private:
    void say(const std::string& label, const std::string& what) const;
    bool any_dependency(const TaskUnit& unit, bool (*pred)(const Item&)) const;
    std::vector<std::size_t> alive_items(std::size_t sub) const;

    std::filesystem::path dir_;
    CampaignBackend& backend_;
    DriverOptions options_;
    CampaignPlan plan_;
    std::vector<TaskUnit> units_;
    std::map<std::string, std::size_t> index_;  ///< unit id → position
    std::vector<std::vector<Item>> items_;      ///< per unit
    std::vector<Submission> subs_;
    std::string written_;  ///< the submissions.json last written
    std::size_t total_ = 0, done_ = 0;
};

/// `grainfork campaign --status`: per unit, how many items are done, running or queued (from
/// the driver's last record), failed or missing, and the failures; 0 if all are done.
int print_campaign_status(const std::filesystem::path& dir, std::FILE* out);

/// The digests of every done item and of the whole campaign (over all items, in plan order),
/// written to DIR/results.json; returns the campaign digest ("" unless every item is done).
std::string write_campaign_results(const std::filesystem::path& dir);

}  // namespace grainfork
