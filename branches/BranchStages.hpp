#pragma once
#include <cstdint>
#include <vector>

#include "branches/BranchSpec.hpp"
#include "engine/protocol/Protocol.hpp"

namespace grainfork {

/// The branch tests as protocol stages (MODEL.md §7.6–7.7). They keep the contact law, the
/// kinematics and the blow-up limit of the parent state; only the time step (oscillations) and
/// the imposed deformation change. Like every Stage they keep no mutable state of their own.

/// The state a branch starts from, made from its parent: the protocol record is cleared (the
/// branch is a one-stage protocol of its own) and the affine box rate is zeroed (the box stops
/// moving with the parent's shear). Oscillatory kinds also zero velocities and spins and mark
/// the forces stale, so the run-start evaluation recomputes them at rest (the parent's forces
/// hold damping terms of the discarded velocities; the spring history is not advanced).
/// Relaxation keeps velocities and forces (its dynamics continue those of the parent), unless it
/// starts from the streaming velocities (RelaxationStart): then the affine flow of the parent's
/// last box step is added to every velocity and the forces are marked stale (their damping
/// terms saw the old velocities).
State branch_start_state(State parent, const BranchSpec& spec);

/// Adds the affine flow of the last box step, u(x) = L·x with L = Ḣ H⁻¹ from `box_rate`, to the
/// velocities, minus its mass-weighted mean (total momentum unchanged). Positions are the
/// wrapped ones. A fixed box (zero rate) adds exactly nothing.
void add_streaming_velocity(State& s);

/// Oscillation about the box at the stage start B0 = (L_x0, L_y0, xy0), t from the stage start,
/// s(t) = sin(2π t/T_p), A the amplitude (MODEL.md §7.6):
///   oscillatory-shear:        L_x = L_x0 (1 + A s/2), L_y = L_y0 (1 − A s/2)
///   oscillatory-bulk:         L_x = L_x0 (1 + A s/2), L_y = L_y0 (1 + A s/2)
///   oscillatory-simple-shear: xy = xy0 + A L_y0 s, lengths fixed
/// For the first two the tilt follows L_x (xy = xy0 (1 + A s/2) up to O(A²)), so the imposed
/// deformation gradient is diagonal also in a tilted (sheared) cell; with xy held fixed, a
/// change of L_x alone would add a simple shear of −ε_xx·xy0/L_y0. Velocities and spins are
/// zeroed at the start. Runs whole steps covering `cycles` periods at Δt_p.
struct OscillationStage final : Stage {
    BranchKind kind = BranchKind::OscillatoryShear;
    OscillationParams params;
    std::string name() const override { return to_string(kind); }
    void begin(Simulation& sim) const override;
    bool done(Simulation& sim) const override;
    double progress(const Simulation& sim) const override;
};

/// Relaxation (MODEL.md §7.7): every box degree of freedom Fixed, velocities kept, the parent's
/// Δt, for whole steps covering `duration`.
struct RelaxationTestStage final : Stage {
    RelaxationParams params;
    std::string name() const override { return to_string(BranchKind::Relaxation); }
    void begin(Simulation& sim) const override;
    bool done(Simulation& sim) const override;
    double progress(const Simulation& sim) const override;
};

/// Steps (counted from the branch start) at which a relaxation is recorded: 0, then `samples`
/// values round(n^(k/(samples−1))) for k = 0 … samples−1 (1 … n, log-spaced), duplicates
/// dropped; n = whole_steps(duration, dt) is always the last one.
std::vector<std::uint64_t> relaxation_sample_steps(const RelaxationParams& p, double dt);

/// One row of an oscillatory record: a force evaluation, its stress and the strain of the box
/// it was computed on. `step`/`time` count from the branch start (the state after the step);
/// since the box of a step is deformed after its force evaluation, strain_k = γ(t_k − Δt_p)
/// for k >= 1 (row 0 is the start state, strain 0).
struct OscillationRow {
    std::uint64_t step;
    double time, strain, stress, sxx, syy, sxy, pressure, tau, z, ke;
};

/// One row of a relaxation record (step/time from the branch start).
struct RelaxationRow {
    std::uint64_t step;
    double time, pressure, tau, sxx, syy, sxy, z, z_nr, ke;
};

/// Records every force evaluation of an OscillationStage: the start state when the stage
/// starts, then one row per step. Strain and stress use the signs of docs/branches.md.
class OscillationRecorder final : public Observer {
  public:
    explicit OscillationRecorder(BranchKind kind) : kind_(kind) {}
    std::uint64_t every() const override { return 1; }
    void on_event(const Event& e, Simulation& sim) override;
    const std::vector<OscillationRow>& rows() const { return rows_; }

  private:
    void record(const Simulation& sim);
    BranchKind kind_;
    double lx0_ = 0.0, ly0_ = 0.0, xy0_ = 0.0, t0_ = 0.0;
    std::uint64_t step0_ = 0;
    std::vector<OscillationRow> rows_;
};

/// Records a RelaxationTestStage at relaxation_sample_steps().
class RelaxationRecorder final : public Observer {
  public:
    RelaxationRecorder(const RelaxationParams& p, double dt)
        : steps_(relaxation_sample_steps(p, dt)) {}
    std::uint64_t every() const override { return 1; }
    void on_event(const Event& e, Simulation& sim) override;
    const std::vector<RelaxationRow>& rows() const { return rows_; }

  private:
    std::vector<std::uint64_t> steps_;
    std::size_t next_ = 0;
    double t0_ = 0.0;
    std::uint64_t step0_ = 0;
    std::vector<RelaxationRow> rows_;
};

}  // namespace grainfork
