#include "run/Replay.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>

#include "engine/Error.hpp"
#include "engine/protocol/Protocol.hpp"
#include "engine/protocol/Stages.hpp"
#include "io/LammpsData.hpp"
#include "run/RunConfig.hpp"
#include "run/RunDirectory.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

namespace fs = std::filesystem;

namespace {

/// Inside the protocol: calls back every k steps and stops the run loop at the target.
struct DriverObserver final : Observer {
    const ReplayTarget& target;
    std::uint64_t k;
    const std::function<void(Simulation&)>& every_k;
    std::atomic<bool>& stop;
    DriverObserver(const ReplayTarget& t, std::uint64_t k_,
                   const std::function<void(Simulation&)>& f, std::atomic<bool>& s)
        : target(t), k(k_), every_k(f), stop(s) {}
    // the first step that may reach the target, or the next callback
    std::uint64_t steps_to_next(const Simulation& sim) const override {
        const std::uint64_t step = sim.step_count();
        std::uint64_t n = max_steps_per_run(sim.size());
        if (target.step) n = std::min(n, *target.step > step ? *target.step - step : 1);
        if (target.strain) n = std::min(n, steps_below_strain(sim, *target.strain));
        if (every_k) n = std::min(n, k - step % k);
        return n;
    }
    void on_event(const Event& e, Simulation& sim) override {
        if (e.kind != Event::Kind::Every) return;
        if (every_k && sim.step_count() % k == 0) every_k(sim);
        if (reached(sim, target)) stop.store(true);
    }
};

}  // namespace

bool reached(const Simulation& sim, const ReplayTarget& t) {
    if (t.step && sim.step_count() >= *t.step) return true;
    if (t.strain && sim.strain() >= *t.strain) return true;
    return false;
}

ReplayDriver::ReplayDriver(State start, const fs::path* run_dir, const SimulationOptions& options)
    : sim_(std::move(start), options) {
    if (!run_dir) return;
    const RunConfig config = RunConfig::from_file(*run_dir / layout::kConfig);
    const bool shear = sim_.protocol().stage == "shear";
    const bool prepared = sim_.protocol().stage.empty() &&
                          sim_.protocol().stage_index == config.preparation_protocol().size();
    if (!shear && !prepared) return;
    start_shear_ = prepared;
    protocol_ = config.shear_protocol();
}

void ReplayDriver::advance(const ReplayTarget& target, std::uint64_t k,
                           const std::function<void(Simulation&)>& every_k) {
    if (!target.step && !target.strain) throw Error("replay: give --to-step or --to-strain");
    if (target.step && *target.step < sim_.step_count())
        throw Error("replay: --to-step " + std::to_string(*target.step) +
                    " is before the snapshot's step " + std::to_string(sim_.step_count()));
    if (target.strain && !std::isfinite(*target.strain))
        throw Error("replay: --to-strain must be finite");
    if (every_k && k == 0) throw Error("every = 0: must be >= 1 with a callback");
    // (a shear about to start sets its own tilt drive)
    const AxisDrive& xy = sim_.dynamics().deformation.xy;
    if (!target.step && !start_shear_ && !reached(sim_, target) &&
        (xy.mode == AxisDrive::Mode::Fixed || (xy.mode == AxisDrive::Mode::Rate && xy.rate <= 0.0)))
        throw Error("replay: --to-strain " + std::to_string(*target.strain) +
                    " is never reached: the strain is " + std::to_string(sim_.strain()) +
                    " and the tilt is " +
                    (xy.mode == AxisDrive::Mode::Fixed ? "fixed" : "driven at a rate <= 0"));
    if (protocol_driven()) {
        if (start_shear_) sim_.protocol() = ProtocolState{};  // the shear starts from stage 0
        start_shear_ = false;
        // A target the start already satisfies still lets a fresh shear stage begin (its
        // dynamics set, its start events fired), as the run did before its first step.
        std::atomic<bool> stop{reached(sim_, target)};
        DriverObserver obs(target, k, every_k, stop);
        const RunOutcome out = run_protocol(protocol_, sim_, {&obs}, &stop);
        if (out.kind == RunOutcome::Kind::BlowUp) throw BlowUp(out.message);
        if (!reached(sim_, target))
            throw Error("replay: the shear ended (strain " + std::to_string(sim_.strain()) +
                        ") before reaching the target");
        return;
    }
    while (!reached(sim_, target)) {
        std::uint64_t n = 1;
        if (!target.strain) {
            n = *target.step - sim_.step_count();
            if (every_k) n = std::min(n, k - sim_.step_count() % k);
        }
        const StepStatus st = sim_.run(n);
        if (!st) throw BlowUp(st.message);
        if (every_k && sim_.step_count() % k == 0) every_k(sim_);
    }
}

State replay(State start, const ReplayTarget& target, const fs::path* run_dir,
             const ReplayOptions& options) {
    if (!target.step && !target.strain) throw Error("replay: give --to-step or --to-strain");
    ReplayDriver driver(std::move(start), run_dir, SimulationOptions{options.skin});
    const bool dump = (options.frames || options.on_frame) && options.dump_every;
    driver.advance(target, dump ? options.dump_every : 0,
                   dump ? std::function<void(Simulation&)>([&](Simulation& sim) {
                       if (options.on_frame)
                           options.on_frame(sim.state());
                       else
                           append_xyz_frame(*options.frames, sim.state());
                   })
                        : std::function<void(Simulation&)>());
    return driver.simulation().state();
}

std::vector<VerifyResult> verify_run(const fs::path& dir, double skin) {
    const Manifest m = Manifest::read(dir);
    std::vector<VerifyResult> out;
    if (m.snapshots.empty()) throw Error(dir.string() + ": manifest.json lists no snapshots");
    // the states of the shear itself (snapshots and keyframes), each from its predecessor
    struct Listed {
        std::uint64_t step;
        std::string file, hash;
    };
    std::vector<Listed> chain;
    for (const SnapshotEntry& e : m.snapshots) chain.push_back({e.step, e.file, e.state_hash});
    for (const KeyframeEntry& k : m.keyframes) chain.push_back({k.step, k.file, k.state_hash});
    std::stable_sort(chain.begin(), chain.end(),
                     [](const Listed& a, const Listed& b) { return a.step < b.step; });
    const auto check = [&](const Listed& e, const State& from) {
        const Snapshot saved = load_snapshot(dir / e.file);
        VerifyResult r{e.file, e.step, e.hash, ""};
        if (state_hash(saved.state) != e.hash) {
            r.actual = "file hash " + state_hash(saved.state) + " differs from the manifest";
        } else {
            ReplayTarget t;
            t.step = e.step;
            r.actual = state_hash(replay(from, t, &dir, ReplayOptions{0, nullptr, skin}));
        }
        out.push_back(r);
        return saved.state;
    };
    State prev = load_snapshot(dir / layout::kPrepared).state;
    for (const Listed& e : chain) prev = check(e, prev);
    // the rewound event states, from the base each was replayed from
    for (const EventSnapshotEntry& e : m.event_snapshots)
        check({e.step, e.file, e.state_hash}, load_snapshot(dir / e.base).state);
    return out;
}

}  // namespace grainfork
