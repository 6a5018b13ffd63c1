#pragma once
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "engine/Simulation.hpp"
#include "engine/State.hpp"

namespace grainfork {

/// Where a replay stops: the first state with step >= `step`, or with strain >= `strain`.
struct ReplayTarget {
    std::optional<std::uint64_t> step;
    std::optional<double> strain;
};

struct ReplayOptions {
    std::uint64_t dump_every = 0;   ///< append an extended-XYZ frame every K steps (0: none)
    std::string* frames = nullptr;  ///< where the frames go
    double skin = 0.3;
};

/// True if `sim` has reached `target` (step >= target.step or strain >= target.strain).
bool reached(const Simulation& sim, const ReplayTarget& target);

/// Steps `sim` with its own dynamics, one step at a time, until `target` is reached (what
/// replay() does outside a run's shear; the Python module's run_to_strain). `after_step`, if
/// given, runs after every step. grainfork::BlowUp on a blow-up; grainfork::Error for a step
/// target before the current step, a non-finite strain target, or a strain target the tilt
/// cannot reach (a fixed tilt, or a rate <= 0).
void step_to(Simulation& sim, const ReplayTarget& target,
             const std::function<void(Simulation&)>& after_step = {});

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

/// Re-derives every listed snapshot from its predecessor (the first from prepared.gfsnap) and
/// compares state hashes; also checks that each file's own hash matches the manifest.
std::vector<VerifyResult> verify_run(const std::filesystem::path& dir, double skin = 0.3);

}  // namespace grainfork
