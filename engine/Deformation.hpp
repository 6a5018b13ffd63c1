#pragma once
#include <string>

#include "engine/Box.hpp"

namespace grainfork {

/// Which measured stress a stress-controlled drive responds to (compressive positive): σ_xx,
/// σ_yy or P for the lengths, the shear stress τ = −σ_xy for the tilt.
enum class StressComponent { XX, YY, Pressure, Shear };

/// How one box degree of freedom (L_x, L_y or the tilt xy) evolves, applied once at the end of
/// every step (MODEL.md §4–5). Times in τ, stresses in E·d̄ (2D: force per length).
struct AxisDrive {
    enum class Mode { Fixed, Rate, Stress, Oscillate };
    Mode mode = Mode::Fixed;
    /// Rate: for L, the true strain rate (L ← L·(1 + rate·Δt)); for xy, the shear rate γ̇
    /// (xy ← xy + γ̇·L_y·Δt, so the accumulated strain grows by γ̇·Δt per step).
    double rate = 0.0;
    /// Stress: first-order (Berendsen-like) feedback L ← L·(1 − (Δt/t_p)(σ_target − σ)/B_ref);
    /// for xy (component Shear) xy ← xy + L_y·(Δt/t_p)(τ_target − τ)/B_ref, so the strain grows
    /// by (Δt/t_p)(τ_target − τ)/B_ref per step (τ rises with the strain in an elastic solid).
    double target = 0.0;
    StressComponent component = StressComponent::Pressure;
    double t_p = 0.0;
    double b_ref = 0.0;
    /// Oscillate: L = ref·(1 + amplitude·sin(2π(t − t0)/period)), or for xy
    /// xy = ref + amplitude·L_y·sin(2π(t − t0)/period), t the time at the end of the step.
    double amplitude = 0.0;
    double period = 0.0;
    double t0 = 0.0;
    double ref = 0.0;

    static AxisDrive fixed() { return {}; }
    static AxisDrive with_rate(double r) {
        AxisDrive d;
        d.mode = Mode::Rate;
        d.rate = r;
        return d;
    }
    static AxisDrive stress(double target, StressComponent c, double t_p, double b_ref) {
        AxisDrive d;
        d.mode = Mode::Stress;
        d.target = target;
        d.component = c;
        d.t_p = t_p;
        d.b_ref = b_ref;
        return d;
    }
    static AxisDrive oscillate(double ref, double amplitude, double period, double t0) {
        AxisDrive d;
        d.mode = Mode::Oscillate;
        d.ref = ref;
        d.amplitude = amplitude;
        d.period = period;
        d.t0 = t0;
        return d;
    }
    bool operator==(const AxisDrive&) const = default;
};

/// The imposed deformation of the cell: L_x, L_y and the tilt xy, each driven independently
/// (two Stress drives on the same component give coupled isotropic control).
struct Deformation {
    AxisDrive x, y, xy;
    /// γ̇ of a constant-rate tilt, 0 for any other tilt drive (thermo's I column).
    double shear_rate() const { return xy.mode == AxisDrive::Mode::Rate ? xy.rate : 0.0; }
    /// The tilt stress controlled (it needs σ_xy).
    bool tilt_stress() const { return xy.mode == AxisDrive::Mode::Stress; }
    /// The normal stresses the length drives read: σ_xx for an xx or pressure target, σ_yy for
    /// a yy or pressure target.
    struct NormalStressNeeds {
        bool xx = false, yy = false;
        bool any() const { return xx || yy; }
    };
    NormalStressNeeds normal_stress_needs() const {
        NormalStressNeeds need;
        for (const AxisDrive* d : {&x, &y}) {
            if (d->mode != AxisDrive::Mode::Stress) continue;
            need.xx = need.xx || d->component != StressComponent::YY;
            need.yy = need.yy || d->component != StressComponent::XX;
        }
        return need;
    }
    bool is_fixed() const {
        return x.mode == AxisDrive::Mode::Fixed && y.mode == AxisDrive::Mode::Fixed &&
               xy.mode == AxisDrive::Mode::Fixed;
    }
    bool operator==(const Deformation&) const = default;
};

/// Stress components seen by the controllers (compressive positive).
struct StressSample {
    double xx = 0.0, yy = 0.0;
    double xy = 0.0;  ///< σ_xy; the shear stress is τ = −σ_xy
    double pressure() const { return 0.5 * (xx + yy); }
    double tau() const { return -xy; }
};

/// The box after one step of deformation from `box` at time `t_end` (end of the step).
Box deform(const Box& box, const Deformation& d, const StressSample& sigma, double dt,
           double t_end);

void validate(const Deformation& d);

}  // namespace grainfork
