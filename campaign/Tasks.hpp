#pragma once
#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include "campaign/Campaign.hpp"

namespace grainfork {

/// What the campaign directory says of one task item: the files are the truth, whichever
/// executor ran it (or whether it ran at all).
struct TaskVerdict {
    enum class State {
        None,    ///< no result yet (never run, running, killed, cancelled, preempted)
        Done,    ///< a valid result
        Failed,  ///< a recorded, final failure (a blown-up shear, a branch failed after retries)
    };
    State state = State::None;
    std::string detail;  ///< why it failed / what is missing
    std::string digest;  ///< Done (and Failed): SHA-256 of the item's results (results.json)
};

/// Reads the verdicts of every item of `unit` from the files under `dir`. Analysis units are
/// content-addressed: done only if they were made from the current digests of their inputs.
std::vector<TaskVerdict> task_verdicts(const std::filesystem::path& dir, const CampaignPlan& plan,
                                       const TaskUnit& unit);

/// `grainfork campaign-task DIR UNIT [--index I]`: runs one task item in this process and
/// returns its exit status (0: done; 1: failed; 2: bad input; 3: the shear blew up; 4:
/// interrupted by SIGTERM/SIGINT with a checkpoint written, so a requeued task resumes).
///  - shear/RUN: prepares the run (again, if a preparation was cut short: it is not
///    resumable) and shears it, resuming from the latest checkpoint or snapshot;
///  - branches/RUN item i: the i-th branch job of the run (snapshot by snapshot, kind by kind),
///    through the branch scheduler (content addressing, job lock, retries of crashes);
///  - ensemble/C: the ensemble analysis and figures of condition C's runs (each run's own
///    tables too; its figures on demand with `grainfork plot RUN`);
///  - mu-of-i: the analysis over all runs, with the μ(I) fit and figure.
int run_task(const std::filesystem::path& dir, const std::string& unit_id, std::size_t item,
             const std::atomic<bool>* stop);

/// Where a campaign puts a run, an ensemble, the μ(I) analysis.
std::filesystem::path run_dir(const std::filesystem::path& dir, const std::string& run_id);
std::filesystem::path analysis_dir(const std::filesystem::path& dir, const TaskUnit& unit);

/// "branches/c1_s1[3]" for arrays, the unit id otherwise.
std::string item_label(const TaskUnit& unit, std::size_t item);

}  // namespace grainfork
