#include "engine/protocol/Stages.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "engine/Error.hpp"

namespace grainfork {

namespace {
Dynamics with(const Simulation& sim, const ContactLawSpec& law, Kinematics k, double dt,
              const Deformation& d) {
    Dynamics dyn = sim.dynamics();
    dyn.law = law;
    dyn.kinematics = k;
    dyn.dt = dt;
    dyn.deformation = d;
    return dyn;
}
std::uint64_t elapsed_steps(const Simulation& sim) {
    return sim.step_count() - sim.protocol().stage_start_step;
}

/// Steps before a quantity that grows by at most `per_step` a step (a bound that covers its
/// rounding) can have covered `gap`: half of what the bound allows, so that a stage's runs
/// shrink geometrically towards its target and end on single steps there.
std::uint64_t steps_within(double gap, double per_step) {
    if (!(gap > 0.0 && per_step > 0.0)) return 1;
    const double k = std::floor(0.5 * gap / per_step);
    return k >= 1e15 ? std::uint64_t{1'000'000'000'000'000}
                     : std::max<std::uint64_t>(1, static_cast<std::uint64_t>(k));
}

constexpr double kEps = std::numeric_limits<double>::epsilon();
}  // namespace

double packing_fraction(const Particles& p, const Box& box) {
    double a = 0.0;
    for (double r : p.radius) a += std::numbers::pi * r * r;
    return a / box.area();
}

void CompactionStage::begin(Simulation& sim) const {
    Deformation d;
    d.x = AxisDrive::with_rate(-rate);
    d.y = AxisDrive::with_rate(-rate);
    sim.set_dynamics(with(sim, law, kinematics, dt, d));
    // aux: total grain area, so done() is O(1)
    sim.protocol().aux = packing_fraction(sim.particles(), Box{1.0, 1.0, 0.0});
}

bool CompactionStage::done(Simulation& sim) const {
    return sim.protocol().aux / sim.box().area() >= phi_target;
}

std::uint64_t CompactionStage::quiet_steps(const Simulation& sim) const {
    // both lengths L ← L (1 + rate Δt), rate < 0: ln φ grows by −ln(1 + rate_x Δt) − ln(1 +
    // rate_y Δt) a step, up to the rounding of the two products and of the area (a few ε)
    const Deformation& d = sim.dynamics().deformation;
    if (d.x.mode != AxisDrive::Mode::Rate || d.y.mode != AxisDrive::Mode::Rate) return 1;
    const double dt = sim.dynamics().dt;
    const double per_step = -std::log1p(d.x.rate * dt) - std::log1p(d.y.rate * dt) + 16.0 * kEps;
    const double phi = sim.protocol().aux / sim.box().area();
    return steps_within(std::log(phi_target / phi), per_step);
}

double CompactionStage::progress(const Simulation& sim) const {
    const auto& ps = sim.protocol();
    const double phi = ps.aux / sim.box().area();
    return std::min(1.0, std::log(phi) / std::log(phi_target));  // crude: phi grows from < 1
}

bool FixedStepsStage::done(Simulation& sim) const {
    return static_cast<double>(elapsed_steps(sim)) >= sim.protocol().aux;
}

std::uint64_t FixedStepsStage::quiet_steps(const Simulation& sim) const {
    const double left = sim.protocol().aux - static_cast<double>(elapsed_steps(sim));
    return left >= 1.0 ? static_cast<std::uint64_t>(left) : 1;
}

double FixedStepsStage::progress(const Simulation& sim) const {
    const double n = sim.protocol().aux;
    return n > 0 ? static_cast<double>(elapsed_steps(sim)) / n : 1.0;
}

void RelaxationStage::begin(Simulation& sim) const {
    sim.set_dynamics(with(sim, law, kinematics, dt, Deformation{}));
    sim.protocol().aux = std::ceil(duration / dt);
}

void PressureStage::begin(Simulation& sim) const {
    Deformation d;
    d.x = AxisDrive::stress(pressure, StressComponent::Pressure, t_p, b_ref);
    d.y = d.x;
    sim.set_dynamics(with(sim, law, kinematics, dt, d));
}

bool PressureStage::done(Simulation& sim) const {
    const std::uint64_t n = elapsed_steps(sim);
    if (n == 0 || n % check_every != 0) return false;
    const double t = static_cast<double>(n) * dt;
    if (t < min_time) return false;
    const Observables o = sim.observe();
    const bool converged = std::abs(o.pressure - pressure) <= tolerance * pressure &&
                           o.ke / static_cast<double>(sim.size()) < ke_per_grain;
    if (converged) return true;
    if (t >= max_time) {
        char buf[320];
        std::snprintf(buf, sizeof buf,
                      "preparation.pressure stage did not converge within max_time = %g: "
                      "P = %.6g (target %.6g, tolerance %g), kinetic energy per grain = %.3g "
                      "(threshold %.3g); raise max_time or relax the tolerances",
                      max_time, o.pressure, pressure, tolerance,
                      o.ke / static_cast<double>(sim.size()), ke_per_grain);
        throw Error(buf);
    }
    return false;
}

std::uint64_t PressureStage::quiet_steps(const Simulation& sim) const {
    return check_every - elapsed_steps(sim) % check_every;  // to the next check
}

void ShearStage::begin(Simulation& sim) const {
    Deformation d;
    d.y = AxisDrive::stress(sigma_yy, StressComponent::YY, t_p, b_ref);
    d.xy = AxisDrive::with_rate(rate);
    sim.set_dynamics(with(sim, law, kinematics, dt, d));
}

bool ShearStage::done(Simulation& sim) const {
    return sim.strain() >= gamma_max;
}

std::uint64_t ShearStage::quiet_steps(const Simulation& sim) const {
    const auto& targets = strain_targets();
    const std::size_t next = sim.protocol().next_event;
    return steps_below_strain(
        sim, next < targets.size() ? std::min(gamma_max, targets[next]) : gamma_max);
}

std::uint64_t steps_below_strain(const Simulation& sim, double goal) {
    // a step adds (xy' − xy)/L_y with xy' = xy + γ̇ L_y Δt: γ̇ Δt up to the rounding of the
    // product, of the sum (ε |xy|, |xy| <= L_x/2 between flips), of the difference and the
    // division, and of the accumulated strain (ε |γ|); 16 ε of each covers them all
    const AxisDrive& xy = sim.dynamics().deformation.xy;
    if (xy.mode != AxisDrive::Mode::Rate || !(xy.rate > 0.0)) return 1;
    const Box& b = sim.box();
    const double per_step = xy.rate * sim.dynamics().dt * (1.0 + 16.0 * kEps) +
                            16.0 * kEps * ((b.lx + std::abs(b.xy)) / b.ly + std::abs(goal) + 1.0);
    return steps_within(goal - sim.strain(), per_step);
}

double ShearStage::progress(const Simulation& sim) const {
    const auto& ps = sim.protocol();
    const double span = gamma_max - ps.stage_start_strain;
    return span > 0 ? (sim.strain() - ps.stage_start_strain) / span : 1.0;
}

std::vector<double> default_snapshot_strains(std::size_t n_log, double lo, double hi) {
    std::vector<double> g{0.0};
    for (std::size_t k = 0; k < n_log; ++k) {
        const double f = n_log > 1 ? static_cast<double>(k) / static_cast<double>(n_log - 1) : 0.0;
        g.push_back(lo * std::pow(hi / lo, f));
    }
    g.back() = hi;  // exactly the end strain
    return g;
}

}  // namespace grainfork
