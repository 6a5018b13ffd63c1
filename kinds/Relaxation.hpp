#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "kinds/BranchKind.hpp"

namespace grainfork {

/// The parameters of `relaxation` ([branches] relaxation_time, relaxation_samples,
/// relaxation_start_velocity): box frozen, the state's own Δt, for `duration` (whole steps:
/// ceil(duration/Δt)); recorded at t = 0 and at `samples` log-spaced times in [Δt, duration]
/// rounded to whole steps (duplicates dropped, the last one exactly the end).
struct RelaxationParams {
    double duration = 0.0;
    std::uint64_t samples = 0;
    /// The velocities it starts from (docs/branches.md):
    ///   "non-affine": the stored ones, i.e. relative to the affine flow of the stopped shear;
    ///     what LAMMPS does when `fix deform ... remap x` is unfixed, the setup MODEL.md §5
    ///     attributes to the paper (the default);
    ///   "streaming": plus the affine flow of the last box step (add_streaming_velocity): the
    ///     grains keep the lab-frame motion they had when the shear stopped. In the frozen
    ///     periodic cell this profile slips by γ̇·L_y across the y boundary.
    std::string start = "non-affine";
    static RelaxationParams from(const ParamValues& p);
};

/// Steps (counted from the branch start) at which a relaxation is recorded:
/// log_spaced_steps(whole_steps(duration, dt), samples).
std::vector<std::uint64_t> relaxation_sample_steps(const RelaxationParams& p, double dt);

/// Adds the affine flow of the last box step, u(x) = L·x with L = Ḣ H⁻¹ from `box_rate`, to the
/// velocities, minus its mass-weighted mean (total momentum unchanged). Positions are the
/// wrapped ones. A fixed box (zero rate) adds exactly nothing.
void add_streaming_velocity(State& s);

}  // namespace grainfork
