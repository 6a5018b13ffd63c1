// grainfork replay: deterministic re-runs from snapshots; --verify re-derives a whole run.
#include <cstdio>
#include <memory>

#include "cli/Command.hpp"
#include "cli/MaterialFlags.hpp"
#include "engine/Constants.hpp"
#include "engine/Error.hpp"
#include "engine/Simulation.hpp"
#include "io/LammpsData.hpp"
#include "io/MicroExport.hpp"
#include "io/TextFile.hpp"
#include "run/Replay.hpp"
#include "run/RunDirectory.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork::cli {

namespace {

struct ReplayOpts {
    std::string input;
    std::uint64_t to_step = 0;
    double to_strain = 0.0;
    std::string out;
    bool verify = false;
    std::uint64_t dump_every = 0;
    std::string dump;
    std::string dump_format;
    int threads = 0;
    double skin = kDefaultSkin;
};

void run_replay(const ReplayOpts& o, CLI::App* cmd) {
    apply_threads(o.threads);
    if (o.verify) {
        const auto results = verify_run(o.input, o.skin);
        bool all = true;
        for (const auto& r : results) {
            std::printf("%s step %llu %s %s\n", r.snapshot.c_str(),
                        static_cast<unsigned long long>(r.step), r.match() ? "match" : "MISMATCH",
                        r.match() ? r.actual.c_str()
                                  : ("expected " + r.expected + " got " + r.actual).c_str());
            all = all && r.match();
        }
        std::printf("%zu snapshots, %s\n", results.size(), all ? "all match" : "MISMATCHES FOUND");
        if (!all) set_exit(kFailure);
        return;
    }
    const bool has_step = cmd->count("--to-step") > 0, has_strain = cmd->count("--to-strain") > 0;
    if (has_step == has_strain) throw Error("replay: give exactly one of --to-step or --to-strain");
    if (o.out.empty()) throw Error("replay: --out FILE is required");
    if (!o.dump.empty() && o.dump_every == 0)
        throw Error("replay: --dump needs --dump-every K (K >= 1)");
    Snapshot start = load_snapshot(o.input);
    const std::string parent = state_hash(start.state);
    ReplayTarget t;
    if (has_step) t.step = o.to_step;
    if (has_strain) t.strain = o.to_strain;
    std::string frames;
    ReplayOptions ro{o.dump.empty() ? 0 : o.dump_every, o.dump.empty() ? nullptr : &frames, o.skin};
    // --dump-format: the micro-mechanical fields (io/MicroExport.hpp), the start as frame 0
    std::unique_ptr<MicroSequenceWriter> seq;
    if (!o.dump_format.empty()) {
        if (o.dump.empty()) throw Error("replay: --dump-format needs --dump FILE");
        seq = std::make_unique<MicroSequenceWriter>(
            o.dump, export_format(o.dump_format, "--dump-format"), select_fields({}, true, ""));
        seq->add(start.state);
        ro.on_frame = [&](const State& s) { seq->add(s); };
    }
    const auto dir = run_dir_of(o.input);
    const State end = replay(std::move(start.state), t, dir ? &*dir : nullptr, ro);
    Provenance p = current_provenance();
    p.parent_hash = parent;
    p.config_hash = start.provenance.config_hash;
    p.note = "replay of " + o.input;
    save_snapshot(o.out, end, p);
    if (seq)
        seq->finish();
    else if (!o.dump.empty())
        write_text_atomic(o.dump, frames);
    std::printf("%s step %llu strain %.17g state_hash %s\n", o.out.c_str(),
                static_cast<unsigned long long>(end.step), end.strain, state_hash(end).c_str());
}

}  // namespace

void register_replay(CLI::App& app) {
    auto o = std::make_shared<ReplayOpts>();
    CLI::App* cmd =
        app.add_subcommand("replay",
                           "re-run deterministically from a snapshot to a later step or strain, or "
                           "--verify every snapshot of a run directory");
    cmd->add_option("INPUT", o->input, "snapshot file (or, with --verify, a run directory)")
        ->required();
    cmd->add_option("--to-step", o->to_step, "stop at this step (absolute step count)");
    cmd->add_option("--to-strain", o->to_strain, "stop at the first step whose strain is >= this");
    cmd->add_option("--out", o->out, "snapshot file to write at the target");
    cmd->add_flag("--verify", o->verify,
                  "re-derive each snapshot of the run directory INPUT from its predecessor; one "
                  "line per snapshot; exit 0 only if all match");
    cmd->add_option("--dump-every", o->dump_every, "with --dump: a frame every K steps");
    cmd->add_option("--dump", o->dump, "write extended-XYZ frames (OVITO) to this file");
    cmd->add_option("--dump-format", o->dump_format,
                    "with --dump: the micro-mechanical fields instead, as vtu (FILE is the .pvd "
                    "collection), xyz, contacts (LAMMPS dump local) or csv (FILE_<step>.csv); "
                    "the start is frame 0, the reference of ux, uy, d2min (docs/micro.md)");
    add_threads_flag(cmd, o->threads);
    cmd->add_option("--skin", o->skin, "neighbor-list skin [d̄] (performance only)")
        ->capture_default_str();
    cmd->callback([o, cmd] { run_replay(*o, cmd); });
}

void register_import(CLI::App& app) {
    struct Opts {
        std::string data, out;
        MaterialFlags material;
        double dt = 1.4e-3;
    };
    auto o = std::make_shared<Opts>();
    CLI::App* cmd = app.add_subcommand(
        "import",
        "turn a LAMMPS data file into a snapshot (contact history starts empty, as "
        "LAMMPS starts from a data file)");
    cmd->add_option("FILE", o->data, "LAMMPS data file (atom_style sphere, 2D)")
        ->required()
        ->check(CLI::ExistingFile);
    cmd->add_option("--out", o->out, "snapshot file to write")->required();
    cmd->add_option("--dt", o->dt, "time step Δt [τ] stored in the snapshot (default 1.4e-3)");
    o->material.add_to(cmd);
    cmd->callback([o] {
        State s = read_lammps_data(o->data);
        o->material.apply(s.dynamics);
        require(o->dt > 0.0, "--dt", o->dt, "> 0");
        s.dynamics.dt = o->dt;
        // The run-start force evaluation happens here, so the snapshot is ready to step.
        Simulation sim(std::move(s));
        Provenance p = current_provenance();
        p.note = "imported from " + o->data;
        save_snapshot(o->out, sim.state(), p);
        std::printf("%s n %zu state_hash %s\n", o->out.c_str(), sim.size(),
                    state_hash(sim.state()).c_str());
    });
}

}  // namespace grainfork::cli
