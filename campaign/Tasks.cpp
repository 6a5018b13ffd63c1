#include "campaign/Tasks.hpp"

#include <cstdio>
#include <nlohmann/json.hpp>

#include "analysis/EnsembleAnalysis.hpp"
#include "analysis/Plot.hpp"
#include "branches/BranchJobs.hpp"
#include "branches/BranchRunner.hpp"
#include "branches/RunBranches.hpp"
#include "branches/Scheduler.hpp"
#include "engine/Error.hpp"
#include "io/Sha256.hpp"
#include "io/TextFile.hpp"
#include "run/Pipeline.hpp"

namespace grainfork {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

namespace {

/// DIR/<analysis>/inputs.json: the digest of the inputs the analysis was made from.
constexpr const char* kInputs = "inputs.json";

/// The tables of an ensemble directory that carry results (runs.csv and ensemble.json also
/// name the run directories, which differ from one campaign directory to another).
constexpr const char* kEnsembleTables[] = {"conditions.csv", "moduli_stats.csv",
                                           "relaxation_stats.csv", "shear_stats.csv"};

const TaskUnit& unit_of(const CampaignPlan& plan, const std::string& id,
                        std::vector<TaskUnit>& storage) {
    storage = plan.units();
    for (const auto& u : storage)
        if (u.id == id) return u;
    throw Error("campaign " + plan.name + ": no task '" + id +
                "' (tasks are shear/RUN, "
                "branches/RUN, ensemble/CONDITION, mu-of-i)");
}

std::vector<BranchJob> branch_jobs(const fs::path& dir, const CampaignPlan& plan,
                                   const std::string& run) {
    const fs::path rd = run_dir(dir, run);
    const RunConfig config = RunConfig::from_file(rd / layout::kConfig);
    return run_jobs(rd, parse_kinds(plan.kinds, "kinds"), config);
}

/// SHA-256 over the verdicts of every item of the unit's dependencies, in plan order.
std::string inputs_digest(const fs::path& dir, const CampaignPlan& plan, const TaskUnit& unit) {
    std::string text;
    for (const auto& u : plan.units())
        for (const auto& d : unit.deps)
            if (u.id == d) {
                const std::vector<TaskVerdict> vs = task_verdicts(dir, plan, u);
                for (std::size_t i = 0; i < vs.size(); ++i)
                    text += item_label(u, i) + " " + std::to_string(static_cast<int>(vs[i].state)) +
                            " " + vs[i].digest + "\n";
            }
    return sha256_hex(text);
}

std::string ensemble_digest(const fs::path& out) {
    std::string text;
    for (const char* f : kEnsembleTables)
        text += std::string(f) + " " + sha256_hex(read_text(out / f)) + "\n";
    const json e = json::parse(read_text(out / "ensemble.json"));
    text += "mu_of_I " + sha256_hex(e.at("mu_of_I").dump()) + "\n";
    return sha256_hex(text);
}

int run_shear(const fs::path& dir, const CampaignPlan& plan, const std::string& run_id,
              const std::atomic<bool>* stop) {
    const CampaignRun& run = plan.run(run_id);
    const fs::path rd = run_dir(dir, run_id);
    const RunConfig config =
        RunConfig::from_string(run.config_toml, (dir / campaign_layout::kPlan).string());
    const bool resume = holds_run_of(config, rd);  // another configuration is refused
    fs::create_directories(rd);
    const RunLock lock(rd);
    RunOptions o;
    o.quiet = true;
    o.stop = stop;
    std::fprintf(stderr, "grainfork: %s: preparing%s\n", run_id.c_str(),
                 resume ? " (continued)" : "");
    RunStatus s = prepare_run(config, rd, o);
    if (s != RunStatus::Ok) return static_cast<int>(s);
    std::fprintf(stderr, "grainfork: %s: shearing%s\n", run_id.c_str(), resume ? " (resumed)" : "");
    s = shear_run(rd, true, o);
    return static_cast<int>(s);
}

int run_branch(const fs::path& dir, const CampaignPlan& plan, const TaskUnit& unit,
               std::size_t item, const std::atomic<bool>* stop) {
    const std::vector<BranchJob> jobs = branch_jobs(dir, plan, unit.subject);
    if (item >= jobs.size() || jobs.size() != unit.items)
        throw Error(item_label(unit, item) + ": the run lists " + std::to_string(jobs.size()) +
                    " branch jobs, the plan " + std::to_string(unit.items) +
                    " (is its shear complete?)");
    const RunConfig config = RunConfig::from_file(run_dir(dir, unit.subject) / layout::kConfig);
    SchedulerOptions so;
    so.retries = static_cast<unsigned>(config.branches.retries);
    so.timeout_seconds = config.branches.timeout_seconds;
    so.stop = stop;
    auto scheduler = make_local_scheduler(self_branch_command(), 1, so);
    scheduler->add(jobs[item]);
    return scheduler->finish().exit_code();
}

int run_analysis(const fs::path& dir, const CampaignPlan& plan, const TaskUnit& unit) {
    std::vector<fs::path> runs;
    if (unit.kind == TaskKind::Ensemble)
        for (const CampaignRun* r : plan.runs_of(unit.subject)) runs.push_back(run_dir(dir, r->id));
    else
        for (const auto& r : plan.runs) runs.push_back(run_dir(dir, r.id));
    std::vector<fs::path> present;
    for (const auto& r : runs)
        if (fs::exists(r / layout::kManifest))
            present.push_back(r);
        else
            std::fprintf(stderr, "grainfork: %s: %s has no run (its shear failed?); left out\n",
                         unit.id.c_str(), r.c_str());
    if (present.empty()) throw Error(unit.id + ": none of its runs exists");
    const std::string inputs = inputs_digest(dir, plan, unit);
    const fs::path out = analysis_dir(dir, unit);
    const analysis::EnsembleAnalysis e = analysis::analyze_ensemble(present, out);
    std::fprintf(stderr, "grainfork: %s: %zu runs; mu(I) %s%s\n", unit.id.c_str(), e.runs.size(),
                 analysis::to_string(e.mu_of_i.status),
                 e.mu_of_i.ok() ? "" : (" (" + e.mu_of_i.reason + ")").c_str());
    // the ensemble's figures; a run's own figures are drawn on demand (`grainfork plot RUN`):
    // at a few seconds of matplotlib each, they would cost more than a small run itself
    analysis::plot(out, true);
    write_text_atomic(out / kInputs, json{{"inputs", inputs}}.dump(2) + "\n");
    return 0;
}

}  // namespace

fs::path run_dir(const fs::path& dir, const std::string& run_id) {
    return dir / campaign_layout::kRuns / run_id;
}

fs::path analysis_dir(const fs::path& dir, const TaskUnit& unit) {
    if (unit.kind == TaskKind::Ensemble) return dir / campaign_layout::kEnsembles / unit.subject;
    return dir / campaign_layout::kMuOfI;
}

std::string item_label(const TaskUnit& unit, std::size_t item) {
    return unit.is_array() ? unit.id + "[" + std::to_string(item) + "]" : unit.id;
}

std::vector<TaskVerdict> task_verdicts(const fs::path& dir, const CampaignPlan& plan,
                                       const TaskUnit& unit) {
    std::vector<TaskVerdict> out(unit.items);
    try {
        switch (unit.kind) {
            case TaskKind::Shear: {
                TaskVerdict& v = out[0];
                const fs::path rd = run_dir(dir, unit.subject);
                if (!fs::exists(rd / layout::kManifest)) break;
                const Manifest m = Manifest::read(rd);
                if (m.shear_status == "failed") {
                    v.state = TaskVerdict::State::Failed;
                    v.detail = m.message;
                } else if (m.shear_status == "complete") {
                    v.state = TaskVerdict::State::Done;
                } else {
                    v.detail = "shear " + m.shear_status;
                    break;
                }
                std::string text = "prepared " + m.prepared_hash + "\n";
                for (const auto& s : m.snapshots)
                    text += "snapshot " + std::to_string(s.index) + " " + s.state_hash + "\n";
                text += "final " + m.final_hash + "\n" + m.message;
                v.digest = sha256_hex(text);
                break;
            }
            case TaskKind::Branch: {
                const fs::path rd = run_dir(dir, unit.subject);
                if (!fs::exists(rd / layout::kManifest) ||
                    Manifest::read(rd).shear_status != "complete") {
                    for (auto& v : out) v.detail = "its shear is not complete";
                    break;
                }
                const std::vector<BranchJob> jobs = branch_jobs(dir, plan, unit.subject);
                for (std::size_t i = 0; i < out.size(); ++i) {
                    TaskVerdict& v = out[i];
                    if (i >= jobs.size()) {
                        v.detail = "no such branch job in the run";
                        continue;
                    }
                    const JobStatus s = job_status(jobs[i]);
                    v.detail = jobs[i].label + (s.detail.empty() ? "" : ": " + s.detail);
                    if (s.state == JobState::Done)
                        v.state = TaskVerdict::State::Done;
                    else if (s.state == JobState::Failed)
                        v.state = TaskVerdict::State::Failed;
                    else
                        continue;
                    v.digest = sha256_hex(read_text(jobs[i].dir / job_files::kResult));
                }
                break;
            }
            case TaskKind::Ensemble:
            case TaskKind::MuOfI: {
                TaskVerdict& v = out[0];
                const fs::path out_dir = analysis_dir(dir, unit);
                if (!fs::exists(out_dir / kInputs)) break;
                const json j = json::parse(read_text(out_dir / kInputs));
                if (j.value("inputs", "") != inputs_digest(dir, plan, unit)) {
                    v.detail = "made from other inputs (stale)";
                    break;
                }
                v.state = TaskVerdict::State::Done;
                v.digest = ensemble_digest(out_dir);
                break;
            }
        }
    } catch (const std::exception& e) {
        for (auto& v : out)
            v = TaskVerdict{TaskVerdict::State::None, std::string("unreadable: ") + e.what(), ""};
    }
    return out;
}

int run_task(const fs::path& dir, const std::string& unit_id, std::size_t item,
             const std::atomic<bool>* stop) {
    const CampaignPlan plan = CampaignPlan::read(dir);
    std::vector<TaskUnit> units;
    const TaskUnit& unit = unit_of(plan, unit_id, units);
    if (item >= unit.items)
        throw Error(unit_id + ": --index " + std::to_string(item) + " out of range (the unit has " +
                    std::to_string(unit.items) + " items)");
    switch (unit.kind) {
        case TaskKind::Shear:
            return run_shear(dir, plan, unit.subject, stop);
        case TaskKind::Branch:
            return run_branch(dir, plan, unit, item, stop);
        case TaskKind::Ensemble:
        case TaskKind::MuOfI:
            return run_analysis(dir, plan, unit);
    }
    return 1;
}

}  // namespace grainfork
