#include "run/Replay.hpp"

#include <atomic>
#include <cmath>

#include "engine/Error.hpp"
#include "engine/protocol/Protocol.hpp"
#include "io/LammpsData.hpp"
#include "run/RunConfig.hpp"
#include "run/RunDirectory.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

namespace fs = std::filesystem;

namespace {

/// Stops the run loop once the target is reached; dumps frames on the way.
struct ReplayObserver final : Observer {
    const ReplayTarget& target;
    const ReplayOptions& options;
    std::atomic<bool>& stop;
    ReplayObserver(const ReplayTarget& t, const ReplayOptions& o, std::atomic<bool>& s)
        : target(t), options(o), stop(s) {}
    std::uint64_t every() const override { return 1; }
    void on_event(const Event& e, Simulation& sim) override {
        if (e.kind != Event::Kind::Every) return;
        if (options.frames && options.dump_every && sim.step_count() % options.dump_every == 0)
            append_xyz_frame(*options.frames, sim.state());
        if (reached(sim, target)) stop.store(true);
    }
};

}  // namespace

bool reached(const Simulation& sim, const ReplayTarget& t) {
    if (t.step && sim.step_count() >= *t.step) return true;
    if (t.strain && sim.strain() >= *t.strain) return true;
    return false;
}

void step_to(Simulation& sim, const ReplayTarget& target,
             const std::function<void(Simulation&)>& after_step) {
    if (target.step && *target.step < sim.step_count())
        throw Error("replay: --to-step " + std::to_string(*target.step) +
                    " is before the snapshot's step " + std::to_string(sim.step_count()));
    if (target.strain && !std::isfinite(*target.strain))
        throw Error("replay: --to-strain must be finite");
    const AxisDrive& xy = sim.dynamics().deformation.xy;
    if (!target.step && target.strain && !reached(sim, target) &&
        (xy.mode == AxisDrive::Mode::Fixed || (xy.mode == AxisDrive::Mode::Rate && xy.rate <= 0.0)))
        throw Error("replay: --to-strain " + std::to_string(*target.strain) +
                    " is never reached: the strain is " + std::to_string(sim.strain()) +
                    " and the tilt is " +
                    (xy.mode == AxisDrive::Mode::Fixed ? "fixed" : "driven at a rate <= 0"));
    while (!reached(sim, target)) {
        const StepStatus st = sim.step();
        if (!st) throw BlowUp(st.message);
        if (after_step) after_step(sim);
    }
}

State replay(State start, const ReplayTarget& target, const fs::path* run_dir,
             const ReplayOptions& options) {
    if (!target.step && !target.strain) throw Error("replay: give --to-step or --to-strain");
    if (target.step && *target.step < start.step)
        throw Error("replay: --to-step " + std::to_string(*target.step) +
                    " is before the snapshot's step " + std::to_string(start.step));
    if (target.strain && !std::isfinite(*target.strain))
        throw Error("replay: --to-strain must be finite");
    Simulation sim(std::move(start), SimulationOptions{options.skin});
    std::optional<RunConfig> config;
    if (run_dir) config = RunConfig::from_file(*run_dir / layout::kConfig);
    const bool shear = sim.protocol().stage == "shear";
    const bool prepared = config && sim.protocol().stage.empty() &&
                          sim.protocol().stage_index == config->preparation_protocol().size();
    if (config && (shear || prepared)) {
        if (prepared) sim.protocol() = ProtocolState{};
        const Protocol protocol = config->shear_protocol();
        std::atomic<bool> stop{reached(sim, target)};
        ReplayObserver obs(target, options, stop);
        const RunOutcome out = run_protocol(protocol, sim, {&obs}, &stop);
        if (out.kind == RunOutcome::Kind::BlowUp) throw BlowUp(out.message);
        if (!reached(sim, target))
            throw Error("replay: the shear ended (strain " + std::to_string(sim.strain()) +
                        ") before reaching the target");
    } else {
        std::atomic<bool> stop{false};
        ReplayObserver obs(target, options, stop);
        step_to(sim, target,
                [&](Simulation& s) { obs.on_event({Event::Kind::Every, s.protocol().stage}, s); });
    }
    return sim.state();
}

std::vector<VerifyResult> verify_run(const fs::path& dir, double skin) {
    const Manifest m = Manifest::read(dir);
    std::vector<VerifyResult> out;
    if (m.snapshots.empty()) throw Error(dir.string() + ": manifest.json lists no snapshots");
    State prev = load_snapshot(dir / layout::kPrepared).state;
    for (const SnapshotEntry& e : m.snapshots) {
        const Snapshot saved = load_snapshot(dir / e.file);
        VerifyResult r{e.file, e.step, e.state_hash, ""};
        if (state_hash(saved.state) != e.state_hash) {
            r.actual = "file hash " + state_hash(saved.state) + " differs from the manifest";
            out.push_back(r);
            prev = saved.state;
            continue;
        }
        ReplayTarget t;
        t.step = e.step;
        const State derived = replay(prev, t, &dir, ReplayOptions{0, nullptr, skin});
        r.actual = state_hash(derived);
        out.push_back(r);
        prev = saved.state;
    }
    return out;
}

}  // namespace grainfork
