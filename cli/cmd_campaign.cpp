// grainfork campaign: a loading table × seeds, run on the local pool or through Slurm
// (docs/campaigns.md); campaign-task (hidden) is the body of one task process.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <thread>

#include "campaign/Backends.hpp"
#include "campaign/Campaign.hpp"
#include "campaign/Driver.hpp"
#include "campaign/Tasks.hpp"
#include "cli/Command.hpp"
#include "cli/Signals.hpp"
#include "engine/Error.hpp"
#include "io/TextFile.hpp"
#include "run/RunConfig.hpp"

namespace grainfork::cli {

namespace fs = std::filesystem;

namespace {

struct CampaignOpts {
    std::string file, out, executor = "local";
    bool status = false, no_wait = false, quiet = false;
    unsigned jobs = 0;
    int retries = -1;
    std::string partition, account, time_limit;
    unsigned cpus_per_task = 0;
    std::vector<std::string> sbatch_options;
};

/// Creates DIR with the expanded plan, or checks that DIR holds this very campaign.
void create_or_check(const CampaignPlan& plan, const fs::path& file, const fs::path& dir) {
    const fs::path p = dir / campaign_layout::kPlan;
    if (fs::exists(p)) {
        const std::string diff = CampaignPlan::from_json(read_text(p), p.string()).difference(plan);
        if (!diff.empty())
            throw Error(dir.string() + ": holds another campaign: " + file.string() +
                        " expands to another plan (" + diff + "); choose another --out");
        return;
    }
    fs::create_directories(dir);
    write_text_atomic(dir / "campaign.toml", read_text(file));
    write_text_atomic(p, plan.to_json());
}

void run_campaign(const CampaignOpts& o, CLI::App* cmd) {
    const fs::path dir = fs::absolute(o.out);
    if (o.status) {
        if (!fs::exists(dir / campaign_layout::kPlan))
            throw Error(o.out + ": not a campaign directory (no plan.json)");
        set_exit(print_campaign_status(dir, stdout));
        return;
    }
    if (o.file.empty()) throw Error("campaign: FILE is required (except with --status)");
    if (o.executor != "local" && o.executor != "slurm")
        throw Error("--executor " + o.executor + ": must be local or slurm");
    if (o.no_wait && o.executor == "local")
        throw Error("campaign --no-wait: only with --executor slurm");
    CampaignSpec spec = CampaignSpec::from_file(o.file);
    const CampaignPlan plan = CampaignPlan::expand(spec);
    create_or_check(plan, o.file, dir);
    if (o.retries >= 0) spec.retries = static_cast<std::uint64_t>(o.retries);
    DriverOptions d;
    d.wait = !o.no_wait;
    d.quiet = o.quiet;
    d.retries = static_cast<unsigned>(spec.retries);
    d.stop = install_stop_handlers();
    std::unique_ptr<CampaignBackend> backend;
    const std::string exe = self_executable();
    if (o.executor == "local") {
        unsigned jobs = cmd->count("--jobs") ? o.jobs : static_cast<unsigned>(spec.local.jobs);
        if (jobs == 0) jobs = std::max(1u, std::thread::hardware_concurrency());
        backend = std::make_unique<LocalBackend>(
            dir, std::vector<std::string>{exe, "campaign-task", dir.string()}, jobs);
        d.poll_interval = std::chrono::milliseconds(200);
    } else {
        auto& s = spec.slurm;
        if (!o.partition.empty()) s.partition = o.partition;
        if (!o.account.empty()) s.account = o.account;
        if (!o.time_limit.empty()) s.time_limit = o.time_limit;
        if (o.cpus_per_task > 0) s.cpus_per_task = o.cpus_per_task;
        s.extra.insert(s.extra.end(), o.sbatch_options.begin(), o.sbatch_options.end());
        backend = std::make_unique<SlurmBackend>(dir, exe, s, plan.name);
        d.poll_interval = std::chrono::milliseconds(1000);
    }
    set_exit(drive_campaign(dir, *backend, d));
}

}  // namespace

void register_campaign(CLI::App& app) {
    {
        auto o = std::make_shared<CampaignOpts>();
        CLI::App* cmd = app.add_subcommand("campaign",
                                           "a study: loading conditions × seeds, each a prepare + "
                                           "shear run with its branch tests, "
                                           "then ensemble analyses and mu(I), run on this machine "
                                           "or through Slurm; rerun to resume");
        cmd->add_option("FILE", o->file, "campaign file (TOML, docs/campaigns.md)")
            ->check(CLI::ExistingFile);
        cmd->add_option("--out", o->out, "campaign directory (created, or resumed)")->required();
        cmd->add_option("--executor", o->executor, "local (default) or slurm");
        cmd->add_flag("--status", o->status,
                      "print per task how many items are done, failed, queued, missing (exit 0 "
                      "only if all done)");
        cmd->add_option("--jobs", o->jobs,
                        "local: processes at a time (default: [local] jobs; 0: cores)");
        cmd->add_option(
            "--retries", o->retries,
            "resubmissions of a task that ended without a result (default: [campaign] retries)");
        cmd->add_flag("--no-wait", o->no_wait,
                      "slurm: submit and return (rerun the command to follow)");
        cmd->add_option("--partition", o->partition,
                        "slurm: partition (default: [slurm] partition)");
        cmd->add_option("--account", o->account, "slurm: account (default: [slurm] account)");
        cmd->add_option("--time-limit", o->time_limit,
                        "slurm: per-task time limit (default: [slurm] time_limit)");
        cmd->add_option("--cpus-per-task", o->cpus_per_task,
                        "slurm: CPUs (OpenMP threads) per task");
        cmd->add_option("--sbatch-option", o->sbatch_options,
                        "slurm: one more sbatch option (repeatable)")
            ->allow_extra_args(false);
        cmd->add_flag("--quiet", o->quiet, "only failures and the summary on stderr");
        cmd->callback([o, cmd] { run_campaign(*o, cmd); });
    }
    {
        struct TaskOpts {
            std::string dir, unit;
            std::size_t index = 0;
        };
        auto o = std::make_shared<TaskOpts>();
        CLI::App* cmd = app.add_subcommand("campaign-task", "run one campaign task (internal)");
        cmd->group("");  // hidden: what the local pool and the Slurm batch script run
        cmd->add_option("DIR", o->dir, "campaign directory")->required();
        cmd->add_option("UNIT", o->unit, "shear/RUN, branches/RUN, ensemble/CONDITION or mu-of-i")
            ->required();
        cmd->add_option("--index", o->index, "item of an array unit (a run's branch job)");
        cmd->callback(
            [o] { set_exit(run_task(o->dir, o->unit, o->index, install_stop_handlers())); });
    }
}

}  // namespace grainfork::cli
