// grainfork branch: oscillatory and relaxation tests forked from snapshots, each in its own
// process (docs/branches.md); branch-exec (hidden) is the body of one such process.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include "branches/AtStrain.hpp"
#include "branches/BranchRunner.hpp"
#include "branches/RunBranches.hpp"
#include "cli/Command.hpp"
#include "cli/Signals.hpp"
#include "engine/Constants.hpp"
#include "engine/Error.hpp"
#include "kinds/KindRegistry.hpp"
#include "run/EventRewind.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork::cli {

namespace fs = std::filesystem;

namespace {

struct BranchOpts {
    std::string input;
    std::vector<std::string> kinds;
    std::vector<std::string> settings;  ///< --set section.key=value
    unsigned jobs = 0;
    std::string out;
    double at_strain = 0.0;
    std::string at_event;  ///< --at-event ID|peak|largest:N
    bool status = false;
    int retries = -1;
    double timeout = -1.0;
    bool quiet = false;
    double skin = kDefaultSkin;
};

bool is_run_dir(const fs::path& p) {
    return fs::is_directory(p) && fs::exists(p / layout::kManifest);
}

int print_status(const fs::path& dir, const std::vector<const BranchKind*>& kinds,
                 const RunConfig& c) {
    const auto rows = run_status(dir, kinds, c);
    std::size_t width = 3;
    for (const auto& r : rows) width = std::max(width, r.label.size());
    std::size_t n[4] = {0, 0, 0, 0};
    for (const auto& r : rows) {
        ++n[static_cast<int>(r.state)];
        std::printf("%-*s  %-7s%s%s\n", static_cast<int>(width), r.label.c_str(),
                    to_string(r.state).c_str(), r.detail.empty() ? "" : "  ", r.detail.c_str());
    }
    std::printf("%zu jobs: %zu done, %zu running, %zu failed, %zu missing\n", rows.size(), n[0],
                n[1], n[2], n[3]);
    return n[0] == rows.size() ? kOk : kFailure;
}

void run_branch_command(const BranchOpts& o, CLI::App* cmd) {
    const fs::path input(o.input);
    const bool at = cmd->count("--at-strain") > 0;
    const bool dir_mode = is_run_dir(input);
    if (!dir_mode && !fs::is_regular_file(input))
        throw Error(o.input + ": neither a run directory (with manifest.json) nor a snapshot file");
    std::optional<fs::path> run_dir = dir_mode ? std::optional<fs::path>(input) : run_dir_of(input);
    RunConfig config = run_dir ? RunConfig::from_file(*run_dir / layout::kConfig)
                               : RunConfig::from_string("", "(defaults)");
    if (!o.settings.empty()) {
        // A run directory's branches/ holds the tests of its own config: a job there with other
        // parameters would replace them.
        if (o.out.empty())
            throw Error(
                "branch --set: use it with --out OUTDIR (SNAP --out, or DIR --at-strain G --out): "
                "a run directory's branches/ keeps the tests its config.toml describes");
        config = with_branch_settings(config, o.settings, "--set");
    }
    if (o.retries >= 0) config.branches.retries = static_cast<std::uint64_t>(o.retries);
    if (o.timeout >= 0) config.branches.timeout_seconds = o.timeout;
    const std::vector<const BranchKind*> kinds =
        o.kinds.empty() ? parse_kinds(config.branches.kinds, "branches.kinds")
                        : parse_kinds(o.kinds, "--kinds");
    if (kinds.empty()) throw Error("branch: no kinds selected (--kinds or [branches] kinds)");
    if (o.status) {
        if (!dir_mode) throw Error("branch --status: INPUT must be a run directory");
        set_exit(print_status(input, kinds, config));
        return;
    }
    std::vector<BranchJob> jobs;
    if (!o.at_event.empty()) {
        if (!dir_mode) throw Error("branch --at-event: INPUT must be a run directory");
        if (at) throw Error("branch: give --at-strain or --at-event, not both");
        if (!o.out.empty())
            throw Error(
                "branch --at-event: --out is not supported; the branches go to "
                "DIR/branches/event_<id>_before/<kind>/");
        for (const EventSnapshotEntry& e :
             event_states(input, config, o.at_event, o.skin, o.quiet)) {
            if (!o.quiet)
                std::fprintf(stderr, "grainfork: event %llu: %s (step %llu, state_hash %s)\n",
                             static_cast<unsigned long long>(e.event), e.file.c_str(),
                             static_cast<unsigned long long>(e.step), e.state_hash.c_str());
            for (const BranchKind* k : kinds)
                jobs.push_back(run_job(input, e.file, e.state_hash, *k, config));
        }
    } else if (dir_mode) {
        if (!o.out.empty() && !at)
            throw Error(
                "branch DIR --out: only with --at-strain G; a run directory's branches go to "
                "DIR/branches/");
        if (at) {
            // with --out, the replayed state and the jobs go there and the run is only read (it
            // may be a colleague's unpacked archive that is not writable)
            const AtStrainState s = state_at_strain(input, o.at_strain, o.skin, o.out);
            if (!o.quiet)
                std::fprintf(stderr,
                             "grainfork: %s: step %llu, strain %.17g, state_hash %s (%s %s)\n",
                             s.file.c_str(), static_cast<unsigned long long>(s.step), s.strain,
                             s.state_hash.c_str(), s.reused ? "reused, made from" : "replayed from",
                             s.source.c_str());
            for (const BranchKind* k : kinds)
                jobs.push_back(o.out.empty()
                                   ? run_job(input, s.file, s.state_hash, *k, config, s.stem)
                                   : out_job(o.out, s.file, s.state_hash, *k, config, s.stem));
        } else {
            jobs = run_jobs(input, kinds, config);
            if (jobs.empty()) throw Error(o.input + ": manifest.json lists no snapshots yet");
            for (BranchJob& j : run_event_jobs(input, kinds, config)) jobs.push_back(std::move(j));
        }
    } else {
        if (at) throw Error("branch --at-strain: INPUT must be a run directory");
        if (o.out.empty()) throw Error("branch SNAP: --out OUTDIR is required");
        const std::string hash = state_hash(load_snapshot(input).state);
        const std::string parent = fs::absolute(input).lexically_normal().string();
        for (const BranchKind* k : kinds)
            jobs.push_back(out_job(o.out, parent, hash, *k, config, snapshot_stem(o.input)));
    }
    SchedulerOptions so;
    so.retries = static_cast<unsigned>(config.branches.retries);
    so.timeout_seconds = config.branches.timeout_seconds;
    so.quiet = o.quiet;
    so.stop = install_stop_handlers();
    const unsigned n = cmd->count("--jobs") ? o.jobs : static_cast<unsigned>(config.branches.jobs);
    auto scheduler = make_local_scheduler(self_branch_command(), n, so);
    scheduler->add(jobs);
    const SchedulerReport r = scheduler->finish();
    std::fprintf(stderr, "grainfork: branches: %zu done, %zu already done, %zu failed%s\n",
                 r.count(JobReport::Outcome::Done), r.count(JobReport::Outcome::Skipped),
                 r.count(JobReport::Outcome::Failed) + r.count(JobReport::Outcome::Busy),
                 r.interrupted ? ", interrupted" : "");
    set_exit(r.exit_code());
}

}  // namespace

void register_branch(CLI::App& app) {
    {
        auto o = std::make_shared<BranchOpts>();
        CLI::App* cmd = app.add_subcommand(
            "branch",
            "oscillatory and relaxation tests forked from snapshots, each in its own process: all "
            "snapshots of a run directory, one snapshot (--out), or any strain (--at-strain, "
            "optionally --out)");
        cmd->add_option("INPUT", o->input, "run directory, or one snapshot file (with --out)")
            ->required();
        cmd->add_option("--kinds,--kind", o->kinds,
                        "comma-separated kinds: " + kind_names() + " (default: [branches] kinds)")
            ->delimiter(',');
        cmd->add_option("--jobs", o->jobs,
                        "processes at a time (default: [branches] jobs; 0: cores)");
        cmd->add_option("--out", o->out,
                        "with a snapshot file or --at-strain: write OUTDIR/<kind>/ (the run "
                        "directory is then only read)");
        cmd->add_option("--at-strain", o->at_strain,
                        "branch from the first shear step with strain >= G (replayed from the "
                        "nearest earlier snapshot; saved as branches/at_gamma_<G>/state.gfsnap)");
        cmd->add_option(
            "--at-event", o->at_event,
            "branch from the state rewound to just before a catalogued event "
            "(events.csv): its ID, peak, or largest:N (the N largest drops); made "
            "by replay if the run has not rewound it (events/event_<id>_before.gfsnap)");
        cmd->add_option("--set", o->settings,
                        "with --out: override a [branches] key of the run's config, "
                        "branches.KEY=VALUE in TOML syntax (repeatable), e.g. "
                        "--set branches.relaxation_time=5700 --set "
                        "'branches.relaxation_start_velocity=\"streaming\"'");
        cmd->add_flag("--status", o->status,
                      "print done / running / failed / missing per job (exit 0 only if all done)");
        cmd->add_option("--retries", o->retries,
                        "re-runs of a crashed or timed-out job (default: [branches] retries)");
        cmd->add_option("--timeout", o->timeout,
                        "seconds per attempt, 0: none (default: [branches] timeout_seconds)");
        cmd->add_flag("--quiet", o->quiet, "only failures on stderr");
        cmd->add_option("--skin", o->skin,
                        "neighbor-list skin of the --at-strain replay (performance only)")
            ->capture_default_str();
        cmd->callback([o, cmd] { run_branch_command(*o, cmd); });
    }
    {
        struct ExecOpts {
            std::string spec;
            int attempt = 1;
        };
        auto o = std::make_shared<ExecOpts>();
        CLI::App* cmd = app.add_subcommand("branch-exec", "run one branch job (internal)");
        cmd->group("");  // hidden: the scheduler's entry point into a fresh process
        cmd->add_option("SPEC", o->spec, "JOB/spec.json")->required();
        cmd->add_option("--attempt", o->attempt, "attempt number (recorded in provenance.json)");
        cmd->callback([o] {
            // a rewind of the events (run/EventRewind) or a branch test
            set_exit(is_rewind_spec(o->spec) ? exec_rewind_job(o->spec)
                                             : exec_branch_job(o->spec, o->attempt));
        });
    }
}

}  // namespace grainfork::cli
