#pragma once
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "engine/Constants.hpp"
#include "engine/Simulation.hpp"
#include "engine/State.hpp"
#include "engine/protocol/Protocol.hpp"

namespace grainfork {

/// Where a replay stops: the first state with step >= `step`, or with strain >= `strain`.
struct ReplayTarget {
    std::optional<std::uint64_t> step;
    std::optional<double> strain;
};

struct ReplayOptions {
    std::uint64_t dump_every = 0;   ///< append an extended-XYZ frame every K steps (0: none)
    std::string* frames = nullptr;  ///< where the frames go
    double skin = kDefaultSkin;
    /// Instead of `frames`: called with the state every `dump_every` steps.
    std::function<void(const State&)> on_frame = {};
};

/// True if `sim` has reached `target` (step >= target.step or strain >= target.strain).
bool reached(const Simulation& sim, const ReplayTarget& target);

/// Advances a state as `grainfork replay` does, in as many calls as wanted: if `run_dir` is
/// given and the state is the run's prepared state or inside its shear stage, the run's shear
/// protocol drives it (from the prepared state the shear starts exactly as `grainfork shear`
/// started it; strain events advance the ProtocolState as in the run); otherwise the state's
/// own dynamics are stepped. What replay() and the Python module's Simulation run.
class ReplayDriver {
  public:
    ReplayDriver(State start, const std::filesystem::path* run_dir,
                 const SimulationOptions& options = {});
    Simulation& simulation() { return sim_; }
    /// True if the run's shear protocol drives the state.
    bool protocol_driven() const { return !protocol_.empty(); }
    /// Steps until `target` is reached (no step if it already is). `every_k`, if given, runs
    /// after each step whose step count is a multiple of `k` (k >= 1). Stepping runs in chunks
    /// of Simulation::run() where nothing needs to look between steps (own dynamics, a step
    /// target), one step at a time otherwise: the same bits either way. grainfork::BlowUp on a
    /// blow-up; grainfork::Error for a step target before the current step, a non-finite strain
    /// target, a strain target the tilt cannot reach (fixed, or a rate <= 0) and a target
    /// beyond the end of the run's shear.
    void advance(const ReplayTarget& target, std::uint64_t k = 0,
                 const std::function<void(Simulation&)>& every_k = {});

  private:
    Simulation sim_;
    Protocol protocol_;         ///< the run's shear, or empty: the state's own dynamics
    bool start_shear_ = false;  ///< the prepared state: the first advance() starts the shear
};

/// Re-runs the dynamics from `start` to `target`, deterministically: the result is bitwise the
/// state the original run had at that step. If `run_dir` is given and the state is the
/// prepared state or inside the shear stage, the run's shear protocol drives it (so replaying
/// from the prepared state starts the shear exactly as `grainfork shear` did); otherwise the
/// state's own dynamics are stepped. grainfork::Error if the target lies before the start or
/// beyond the end of the shear. A start that already satisfies the target is returned as is.
State replay(State start, const ReplayTarget& target, const std::filesystem::path* run_dir,
             const ReplayOptions& options = {});

/// One line of `replay --verify`.
struct VerifyResult {
    std::string snapshot;  ///< file relative to the run directory
    std::uint64_t step = 0;
    std::string expected, actual;
    bool match() const { return expected == actual; }
};

/// Re-derives every listed snapshot and keyframe from its predecessor (the first from
/// prepared.gfsnap), and every rewound event state from the base it was replayed from, and
/// compares state hashes; also checks that each file's own hash matches the manifest.
std::vector<VerifyResult> verify_run(const std::filesystem::path& dir, double skin = kDefaultSkin);

}  // namespace grainfork
