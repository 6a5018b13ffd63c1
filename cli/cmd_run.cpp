// grainfork prepare | shear | run: the shear-run pipeline (MODEL.md §7.1–7.5); run adds the
// branch tests of every snapshot (§7.6–7.7).
#include <omp.h>

#include <cstdio>
#include <filesystem>
#include <memory>

#include "analysis/Plot.hpp"
#include "branches/RunBranches.hpp"
#include "cli/Command.hpp"
#include "cli/MaterialFlags.hpp"
#include "cli/Signals.hpp"
#include "engine/Constants.hpp"
#include "run/Pipeline.hpp"

namespace grainfork::cli {

namespace {

struct Common {
    int threads = 0;
    bool quiet = false;
    double skin = kDefaultSkin;
    void add_to(CLI::App* cmd) {
        add_threads_flag(cmd, threads);
        cmd->add_flag("--quiet", quiet, "no progress display on stderr");
        cmd->add_option("--skin", skin, "neighbor-list skin [d̄] (performance only)")
            ->capture_default_str();
    }
    RunOptions options() const {
        apply_threads(threads);
        RunOptions o;
        o.quiet = quiet;
        o.skin = skin;
        o.stop = install_stop_handlers();
        return o;
    }
};

int code(RunStatus s) {
    return static_cast<int>(s);
}

/// [micro] figures: as `plot --micro`, a failure reported (the run's results stand).
void draw_micro_figures(const std::filesystem::path& dir, bool quiet) {
    try {
        plot_micro(dir, quiet);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "grainfork: micro-mechanical figures of %s not drawn: %s\n",
                     dir.c_str(), e.what());
    }
}

}  // namespace

void register_run(CLI::App& app) {
    {
        struct Opt {
            std::string config, out;
            Common common;
        };
        auto o = std::make_shared<Opt>();
        CLI::App* cmd = app.add_subcommand(
            "prepare",
            "generate the gas from the seed and prepare a dense packing at pressure P "
            "(compaction, relaxation, isotropic stress control)");
        cmd->add_option("CONFIG", o->config, "run configuration (TOML)")
            ->required()
            ->check(CLI::ExistingFile);
        cmd->add_option("--out", o->out, "run directory to create")->required();
        o->common.add_to(cmd);
        cmd->callback([o] {
            const RunConfig c = RunConfig::from_file(o->config);
            const RunOptions opts = o->common.options();
            holds_run_of(c, o->out);  // another configuration is refused before anything is written
            std::filesystem::create_directories(o->out);
            const RunLock lock(o->out);
            set_exit(code(prepare_run(c, o->out, opts)));
        });
    }
    {
        struct Opt {
            std::string dir;
            bool resume = false;
            Common common;
        };
        auto o = std::make_shared<Opt>();
        CLI::App* cmd = app.add_subcommand(
            "shear",
            "simple shear at constant σ_yy from the prepared state of a run directory, "
            "writing snapshots at the snapshot strains");
        cmd->add_option("DIR", o->dir, "run directory (made by prepare)")
            ->required()
            ->check(CLI::ExistingDirectory);
        cmd->add_flag(
            "--resume", o->resume,
            "continue from the latest checkpoint or snapshot (after a kill or preemption)");
        o->common.add_to(cmd);
        cmd->callback([o] {
            const RunOptions opts = o->common.options();
            const RunLock lock(o->dir);
            set_exit(code(shear_run(o->dir, o->resume, opts)));
        });
    }
    {
        struct Opt {
            std::string config, out;
            Common common;
        };
        auto o = std::make_shared<Opt>();
        CLI::App* cmd = app.add_subcommand(
            "run",
            "the whole pipeline: prepare, then shear, with each snapshot's branch tests "
            "([branches]) run in parallel processes while the shear continues, then the "
            "analysis and figures; on a directory holding a run of the same configuration, "
            "continues it (after a kill, bitwise as if never stopped)");
        cmd->add_option("CONFIG", o->config, "run configuration (TOML)")
            ->required()
            ->check(CLI::ExistingFile);
        cmd->add_option("--out", o->out, "run directory to create (or to continue)")->required();
        o->common.add_to(cmd);
        cmd->callback([o] {
            const RunConfig c = RunConfig::from_file(o->config);
            RunOptions opts = o->common.options();
            const bool existing = holds_run_of(c, o->out);  // refused before anything is written
            std::filesystem::create_directories(o->out);
            const RunLock lock(o->out);
            if (existing && !opts.quiet)
                std::fprintf(stderr, "grainfork: %s holds this run; continuing it\n",
                             o->out.c_str());
            RunStatus s = prepare_run(c, o->out, opts);
            if (s != RunStatus::Ok) return set_exit(code(s));
            // the branch pool runs beside the shear: the shear takes the cores it leaves
            const bool pool =
                !c.branches.kinds.empty() || !c.events.kinds.empty() || c.events.rewinds();
            if (o->common.threads == 0 && pool)
                omp_set_num_threads(shear_threads_beside_pool(c.branches.jobs));
            ShearBranches branches(o->out, c, opts.stop, opts.quiet);
            opts.on_snapshot = [&](const SnapshotEntry& e) { branches.add_snapshot(e); };
            opts.on_event_snapshot = [&](const EventSnapshotEntry& e) {
                branches.add_event_snapshot(e);
            };
            if (c.events.rewinds()) opts.rewinder = &branches;
            s = shear_run(o->out, true, opts);
            const SchedulerReport r = branches.finish();  // the snapshots' jobs run to the end
            // tables and figures; a failure here is reported and does not change the exit code
            if (s == RunStatus::Ok) {
                analysis::analyze_and_plot(o->out, opts.quiet);
                if (c.micro.figures) draw_micro_figures(o->out, opts.quiet);
            }
            // stopped during the analysis or figures: some may be missing, a rerun redraws them
            if (s == RunStatus::Ok && opts.stop->load()) s = RunStatus::Interrupted;
            set_exit(s == RunStatus::Ok ? r.exit_code() : code(s));
        });
    }
}

}  // namespace grainfork::cli
