#include "run/Pipeline.hpp"

#include <cstdio>
#include <memory>

#include "engine/Error.hpp"
#include "engine/Packing.hpp"
#include "io/Sha256.hpp"
#include "io/TextFile.hpp"
#include "run/Observers.hpp"
#include "run/RunDirectory.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

namespace fs = std::filesystem;

namespace {

Provenance provenance(const fs::path& dir, const std::string& parent_hash) {
    Provenance p = current_provenance();
    p.parent_hash = parent_hash;
    p.config_hash = sha256_hex(read_text(dir / layout::kConfig));
    return p;
}

RunStatus finish(RunOutcome out, Manifest& m, const fs::path& dir, Simulation& sim,
                 const std::string& parent_hash, bool quiet) {
    if (out.kind == RunOutcome::Kind::BlowUp) {
        m.shear_status = "failed";
        m.message = out.message;
        m.write(dir);
        std::fprintf(stderr, "grainfork: %s\n", out.message.c_str());
        return RunStatus::BlowUp;
    }
    // interrupted: a checkpoint to resume from
    save_snapshot(dir / layout::kCheckpoint, sim.state(), provenance(dir, parent_hash));
    m.checkpoint_hash = state_hash(sim.state());
    m.checkpoint_step = sim.step_count();
    m.shear_status = "interrupted";
    m.write(dir);
    if (!quiet)
        std::fprintf(stderr,
                     "grainfork: interrupted at step %llu; checkpoint written, continue with "
                     "`grainfork shear %s --resume`\n",
                     static_cast<unsigned long long>(sim.step_count()), dir.c_str());
    return RunStatus::Interrupted;
}

}  // namespace

void truncate_thermo(const fs::path& file, std::uint64_t step) {
    if (!fs::exists(file)) return;
    const std::string text = read_text(file);
    std::string out;
    std::size_t pos = 0;
    bool header = true;
    while (pos < text.size()) {
        std::size_t end = text.find('\n', pos);
        if (end == std::string::npos) break;  // a partial last line is dropped
        const std::string line = text.substr(pos, end - pos + 1);
        pos = end + 1;
        if (header) {
            out += line;
            header = false;
            continue;
        }
        if (std::stoull(line.substr(0, line.find(','))) <= step) out += line;
    }
    write_text_atomic(file, out);
}

RunStatus prepare_run(const RunConfig& config, const fs::path& dir, const RunOptions& options) {
    if (fs::exists(dir / layout::kManifest))
        throw Error(dir.string() + ": already holds a run (manifest.json); choose another --out");
    fs::create_directories(dir);
    write_text_atomic(dir / layout::kConfig, config.to_toml());
    State s = random_gas(config.system.n, config.preparation.phi_initial, config.system.seed,
                         Bidisperse{config.system.size_ratio});
    s.dynamics.law = config.preparation_law();
    s.dynamics.kinematics = config.kinematics();
    s.dynamics.dt = config.preparation.dt;
    s.dynamics.max_overlap_fraction = config.material.max_overlap_fraction;
    Simulation sim(std::move(s), SimulationOptions{options.skin});
    const Protocol protocol = config.preparation_protocol();
    ThermoCsv csv(dir / layout::kThermo, true);
    ThermoObserver thermo(csv, config.output.thermo_every);
    ProgressObserver progress(protocol);
    std::vector<Observer*> obs{&thermo};
    if (!options.quiet) obs.push_back(&progress);
    Manifest m;
    m.config_hash = sha256_hex(read_text(dir / layout::kConfig));
    const RunOutcome out = run_protocol(protocol, sim, obs, options.stop);
    csv.flush();
    if (out.kind != RunOutcome::Kind::Finished) {
        m.shear_status = "not started";
        m.message =
            "preparation " +
            std::string(out.kind == RunOutcome::Kind::BlowUp ? "blew up: " : "interrupted: ") +
            out.message;
        m.write(dir);
        std::fprintf(stderr, "grainfork: %s (preparation is not resumable; run prepare again)\n",
                     m.message.c_str());
        return out.kind == RunOutcome::Kind::BlowUp ? RunStatus::BlowUp : RunStatus::Interrupted;
    }
    save_snapshot(dir / layout::kPrepared, sim.state(), provenance(dir, ""));
    m.prepared_hash = state_hash(sim.state());
    m.prepared_step = sim.step_count();
    m.write(dir);
    return RunStatus::Ok;
}

RunStatus shear_run(const fs::path& dir, bool resume, const RunOptions& options) {
    Manifest m = Manifest::read(dir);
    const RunConfig config = RunConfig::from_file(dir / layout::kConfig);
    if (m.prepared_hash.empty())
        throw Error(dir.string() + ": the preparation has not finished (run `grainfork prepare`)");
    if (m.shear_status == "complete" && resume) {
        if (!options.quiet)
            std::fprintf(stderr, "grainfork: shear already complete in %s\n", dir.c_str());
        return RunStatus::Ok;
    }
    // the starting point: prepared state, or the latest resume point
    fs::path start = dir / layout::kPrepared;
    std::uint64_t start_step = m.prepared_step;
    bool fresh = true;
    if (resume) {
        if (!m.checkpoint_hash.empty() && m.checkpoint_step >= start_step &&
            fs::exists(dir / layout::kCheckpoint)) {
            start = dir / layout::kCheckpoint;
            start_step = m.checkpoint_step;
            fresh = false;
        }
        for (const auto& e : m.snapshots)
            if (e.step > start_step || (fresh && e.step >= start_step)) {
                start = dir / e.file;
                start_step = e.step;
                fresh = false;
            }
    }
    Snapshot snap = load_snapshot(start);
    const std::string start_hash = state_hash(snap.state);
    if (fresh) {
        if (start_hash != m.prepared_hash)
            throw Error(start.string() + ": state hash does not match manifest.json prepared_hash");
        snap.state.protocol = ProtocolState{};
        m.snapshots.clear();
        m.checkpoint_hash.clear();
        m.checkpoint_step = 0;
        fs::remove(dir / layout::kCheckpoint);
    }
    truncate_thermo(dir / layout::kThermo, start_step);
    // drop manifest entries the resumed run will write again
    std::erase_if(m.snapshots, [&](const SnapshotEntry& e) { return e.step > start_step; });
    m.shear_status = "running";
    m.final_hash.clear();
    m.message.clear();
    m.write(dir);
    fs::create_directories(dir / layout::kSnapshots);

    Simulation sim(std::move(snap.state), SimulationOptions{options.skin});
    const Protocol protocol = config.shear_protocol();
    ThermoCsv csv(dir / layout::kThermo, true, true);
    ThermoObserver thermo(csv, config.output.thermo_every);
    ProgressObserver progress(protocol);
    std::string parent = start_hash;
    CallbackObserver snapshots(Event::Kind::StrainReached, [&](const Event& e, Simulation& s) {
        const std::string rel = layout::snapshot_file(e.index, e.target_strain);
        const State& st = s.state();
        save_snapshot(dir / rel, st, provenance(dir, parent));
        SnapshotEntry entry{e.index,        e.target_strain,
                            st.strain,      st.step,
                            st.time,        rel,
                            state_hash(st), static_cast<std::uint64_t>(fs::file_size(dir / rel))};
        parent = entry.state_hash;
        m.put(entry);
        csv.flush();
        m.write(dir);
        if (options.on_snapshot) options.on_snapshot(entry);
    });
    CallbackObserver checkpoints(
        Event::Kind::Every,
        [&](const Event&, Simulation& s) {
            save_snapshot(dir / layout::kCheckpoint, s.state(), provenance(dir, parent));
            m.checkpoint_hash = state_hash(s.state());
            m.checkpoint_step = s.step_count();
            csv.flush();
            m.write(dir);
        },
        config.output.checkpoint_every);
    std::vector<Observer*> obs{&thermo, &snapshots};
    if (config.output.checkpoint_every > 0) obs.push_back(&checkpoints);
    if (!options.quiet) obs.push_back(&progress);
    const RunOutcome out = run_protocol(protocol, sim, obs, options.stop);
    csv.flush();
    if (out.kind != RunOutcome::Kind::Finished)
        return finish(out, m, dir, sim, parent, options.quiet);
    m.shear_status = "complete";
    m.final_hash = state_hash(sim.state());
    m.write(dir);
    return RunStatus::Ok;
}

}  // namespace grainfork
