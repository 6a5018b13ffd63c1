#pragma once
#include <cstdint>
#include <vector>

#include "engine/Constants.hpp"
#include "engine/protocol/Protocol.hpp"

namespace grainfork {

/// The paper's preparation and shear (MODEL.md §7.1–7.5) as stages. Every parameter is in
/// reduced units (d̄, τ, E·d̄ for stress) and is validated by the configuration layer.

/// §7.2: isotropic compression of both axes at a constant true strain rate until φ >= target.
struct CompactionStage final : Stage {
    ContactLawSpec law;  ///< frictionless during preparation (μ_g = 0, K_T = 0)
    Kinematics kinematics = Kinematics::Lammps;
    double dt = kPaperPreparationDt;
    double rate = 1e-3;  ///< compression rate |ε̇| [1/τ] of each axis
    double phi_target = 0.8;
    std::string name() const override { return "compaction"; }
    void begin(Simulation& sim) const override;
    bool done(Simulation& sim) const override;
    std::uint64_t quiet_steps(const Simulation& sim) const override;
    double progress(const Simulation& sim) const override;
};

/// A stage that runs the whole steps it fixes when it starts (its begin() stores their count in
/// ProtocolState::aux): done once that many have run since the stage's start.
class FixedStepsStage : public Stage {
  public:
    bool done(Simulation& sim) const override;
    std::uint64_t quiet_steps(const Simulation& sim) const override;
    double progress(const Simulation& sim) const override;
};

/// §7.3: constant volume for a fixed duration (rounded up to whole steps).
struct RelaxationStage final : FixedStepsStage {
    ContactLawSpec law;
    Kinematics kinematics = Kinematics::Lammps;
    double dt = kPaperPreparationDt;
    double duration = 7e4;
    std::string name() const override { return "relaxation"; }
    void begin(Simulation& sim) const override;
};

/// §7.4: both axes stress-controlled (coupled, on P) until, at a check, |P − P_t| <= tol·P_t
/// and the kinetic energy per grain is below `ke_per_grain`. Throws grainfork::Error if that
/// has not happened within `max_time`.
struct PressureStage final : Stage {
    ContactLawSpec law;
    Kinematics kinematics = Kinematics::Lammps;
    double dt = kPaperPreparationDt;
    double pressure = kPaperPressure;
    double t_p = 6.0;
    double b_ref = 1e-2;
    double tolerance = 0.01;
    double ke_per_grain = 1e-9;
    std::uint64_t check_every = 1000;
    double min_time = 0.0;
    double max_time = 1e6;
    std::string name() const override { return "pressure"; }
    void begin(Simulation& sim) const override;
    bool done(Simulation& sim) const override;
    std::uint64_t quiet_steps(const Simulation& sim) const override;
};

/// §7.5: simple shear with friction: L_x fixed, σ_yy held by stress control of L_y, tilt at a
/// constant rate γ̇ until γ >= gamma_max; fires StrainReached at each snapshot strain.
struct ShearStage final : Stage {
    ContactLawSpec law;
    Kinematics kinematics = Kinematics::Lammps;
    double dt = kPaperDt;
    double rate = 2.625e-5;
    double sigma_yy = kPaperPressure;
    double t_p = 1.0;
    double b_ref = 1e-2;
    double gamma_max = kPaperGammaMax;
    std::vector<double> snapshot_strains;
    std::string name() const override { return "shear"; }
    void begin(Simulation& sim) const override;
    bool done(Simulation& sim) const override;
    std::uint64_t quiet_steps(const Simulation& sim) const override;
    double progress(const Simulation& sim) const override;
    const std::vector<double>& strain_targets() const override { return snapshot_strains; }
};

/// Steps that leave the accumulated strain below `goal` after each of them, for sure, under a
/// tilt driven at a constant rate γ̇ > 0 (half of what γ̇ Δt and the rounding allow); 1 for any
/// other tilt drive. A run loop's bound (Stage::quiet_steps).
std::uint64_t steps_below_strain(const Simulation& sim, double goal);

/// 0 and `n_log` values log-spaced from `lo` to `hi` (the default: 0, 1e-4 … 0.3, 19 strains).
std::vector<double> default_snapshot_strains(std::size_t n_log = 18, double lo = 1e-4,
                                             double hi = kPaperGammaMax);

/// Packing fraction Σ π r² / A.
double packing_fraction(const Particles& p, const Box& box);

}  // namespace grainfork
