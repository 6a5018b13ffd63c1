#pragma once
#include <cstdint>
#include <string>

#include "engine/Box.hpp"
#include "engine/Constants.hpp"
#include "engine/ContactHistory.hpp"
#include "engine/ContactLaw.hpp"
#include "engine/Deformation.hpp"
#include "engine/Particles.hpp"

namespace grainfork {

/// Contact kinematics (MODEL.md §5). Lammps: relative velocities use the stored (non-affine)
/// velocities only, as LAMMPS's `fix deform ... remap x` does. Consistent: the relative
/// velocity of the imposed affine flow is added, so springs also see the affine motion.
enum class Kinematics { Lammps, Consistent };
std::string to_string(Kinematics k);
Kinematics kinematics_from_string(const std::string& name, const std::string& field);

/// Everything the next step's physics depends on besides the configuration.
struct Dynamics {
    ContactLawSpec law;
    double dt = kPaperDt;  ///< time step Δt in τ
    Kinematics kinematics = Kinematics::Lammps;
    Deformation deformation;
    /// A step stops with a blow-up status if an overlap exceeds this fraction of the smaller
    /// radius.
    double max_overlap_fraction = kDefaultMaxOverlapFraction;
    bool operator==(const Dynamics&) const = default;
    void validate() const;
};

/// Where a multi-stage protocol stands; the engine carries it without interpreting it, so a
/// snapshot taken mid-protocol resumes in the right stage with the right counters.
struct ProtocolState {
    std::string stage;              ///< name of the active stage ("" outside a protocol)
    std::uint32_t stage_index = 0;  ///< position of the active stage in its protocol
    std::uint64_t stage_start_step = 0;
    double stage_start_time = 0.0;
    double stage_start_strain = 0.0;
    std::uint32_t next_event = 0;  ///< index of the next strain event not yet fired
    double aux = 0.0;              ///< stage-specific scalar (documented by each stage)
    bool operator==(const ProtocolState&) const = default;
};

/// The whole simulation state as one value: a snapshot serializes it whole and
/// load(save(s)) == s bit for bit.
struct State {
    Particles particles;
    Box box;
    /// Ḣ of the last box deformation step: (dL_x/dt, dL_y/dt, dxy/dt). Feeds the affine relative
    /// velocity in "consistent" kinematics.
    Box box_rate{0.0, 0.0, 0.0};
    ContactHistory contacts;
    std::uint64_t step = 0;
    double time = 0.0;    ///< τ
    double strain = 0.0;  ///< accumulated shear strain γ = Σ Δxy / L_y
    /// True when particles.fx/fy/torque hold the forces of the current configuration, so the
    /// next step can start with its half kick (false for a fresh or imported state).
    bool forces_valid = false;
    Dynamics dynamics;
    ProtocolState protocol;
    std::uint64_t seed = 0;  ///< seed of the counter-based RNG streams (keyed by stream and id)

    bool operator==(const State&) const = default;
};

}  // namespace grainfork
