#include "branches/BranchStages.hpp"

#include <algorithm>
#include <cmath>

#include "engine/Error.hpp"

namespace grainfork {

namespace {

std::uint64_t elapsed(const Simulation& sim) {
    return sim.step_count() - sim.protocol().stage_start_step;
}

/// Tilt difference reduced to the nearest image (a cell flip changes xy by ±L_x, no physics).
double tilt_change(double xy, double xy0, double lx) {
    const double d = xy - xy0;
    return d - std::round(d / lx) * lx;
}

}  // namespace

void add_streaming_velocity(State& s) {
    const Box& b = s.box;
    const Box& r = s.box_rate;
    // L = Ḣ H⁻¹ for H = [[lx, xy], [0, ly]] (the gradient "consistent" kinematics uses)
    const double g00 = r.lx / b.lx;
    const double g01 = (r.xy - g00 * b.xy) / b.ly;
    const double g11 = r.ly / b.ly;
    Particles& p = s.particles;
    const std::size_t n = p.size();
    std::vector<std::size_t> by_id(n);
    for (std::size_t i = 0; i < n; ++i) by_id[i] = i;
    std::sort(by_id.begin(), by_id.end(),
              [&](std::size_t a, std::size_t c) { return p.id[a] < p.id[c]; });
    double mass = 0.0, px = 0.0, py = 0.0;  // id order: the same sums for any storage order
    for (std::size_t i : by_id) {
        mass += p.mass[i];
        px += p.mass[i] * (g00 * p.x[i] + g01 * p.y[i]);
        py += p.mass[i] * (g11 * p.y[i]);
    }
    const double ux = px / mass, uy = py / mass;
    for (std::size_t i = 0; i < n; ++i) {
        p.vx[i] += (g00 * p.x[i] + g01 * p.y[i]) - ux;
        p.vy[i] += g11 * p.y[i] - uy;
    }
}

State branch_start_state(State parent, const BranchSpec& spec) {
    const BranchKind kind = spec.kind;
    parent.protocol = ProtocolState{};
    if (kind == BranchKind::Relaxation && spec.relaxation.start == RelaxationStart::Streaming) {
        add_streaming_velocity(parent);
        parent.forces_valid = false;
    }
    parent.box_rate = Box{0.0, 0.0, 0.0};
    if (is_oscillatory(kind)) {
        auto& p = parent.particles;
        std::fill(p.vx.begin(), p.vx.end(), 0.0);
        std::fill(p.vy.begin(), p.vy.end(), 0.0);
        std::fill(p.omega.begin(), p.omega.end(), 0.0);
        parent.forces_valid = false;
    }
    return parent;
}

void OscillationStage::begin(Simulation& sim) const {
    if (!is_oscillatory(kind))
        throw Error("OscillationStage: kind relaxation is not an oscillation");
    sim.zero_velocities();
    const Box b0 = sim.box();
    const double t0 = sim.time();
    const double a = params.amplitude, tp = params.period;
    Deformation d;
    switch (kind) {
        case BranchKind::OscillatoryShear:
            d.x = AxisDrive::oscillate(b0.lx, 0.5 * a, tp, t0);
            d.y = AxisDrive::oscillate(b0.ly, -0.5 * a, tp, t0);
            d.xy = AxisDrive::oscillate(b0.xy, 0.5 * a * b0.xy / b0.ly, tp, t0);
            break;
        case BranchKind::OscillatoryBulk:
            d.x = AxisDrive::oscillate(b0.lx, 0.5 * a, tp, t0);
            d.y = AxisDrive::oscillate(b0.ly, 0.5 * a, tp, t0);
            d.xy = AxisDrive::oscillate(b0.xy, 0.5 * a * b0.xy / b0.ly, tp, t0);
            break;
        case BranchKind::OscillatorySimpleShear:
            d.xy = AxisDrive::oscillate(b0.xy, a, tp, t0);
            break;
        case BranchKind::Relaxation:
            break;
    }
    Dynamics dyn = sim.dynamics();
    dyn.dt = params.dt;
    dyn.deformation = d;
    sim.set_dynamics(dyn);
    sim.protocol().aux = static_cast<double>(params.steps());
}

bool OscillationStage::done(Simulation& sim) const {
    return static_cast<double>(elapsed(sim)) >= sim.protocol().aux;
}

double OscillationStage::progress(const Simulation& sim) const {
    const double n = sim.protocol().aux;
    return n > 0 ? static_cast<double>(elapsed(sim)) / n : 1.0;
}

void RelaxationTestStage::begin(Simulation& sim) const {
    Dynamics dyn = sim.dynamics();
    dyn.deformation = Deformation{};
    sim.set_dynamics(dyn);
    sim.protocol().aux = static_cast<double>(whole_steps(params.duration, dyn.dt));
}

bool RelaxationTestStage::done(Simulation& sim) const {
    return static_cast<double>(elapsed(sim)) >= sim.protocol().aux;
}

double RelaxationTestStage::progress(const Simulation& sim) const {
    const double n = sim.protocol().aux;
    return n > 0 ? static_cast<double>(elapsed(sim)) / n : 1.0;
}

std::vector<std::uint64_t> relaxation_sample_steps(const RelaxationParams& p, double dt) {
    const std::uint64_t n = whole_steps(p.duration, dt);
    std::vector<std::uint64_t> out{0};
    const double ln = std::log(static_cast<double>(std::max<std::uint64_t>(n, 1)));
    for (std::uint64_t k = 0; k < p.samples; ++k) {
        const double f = static_cast<double>(k) / static_cast<double>(p.samples - 1);
        auto s = static_cast<std::uint64_t>(std::llround(std::exp(f * ln)));
        s = std::clamp<std::uint64_t>(s, 1, std::max<std::uint64_t>(n, 1));
        if (k + 1 == p.samples) s = n;
        if (s > out.back()) out.push_back(s);
    }
    return out;
}

void OscillationRecorder::on_event(const Event& e, Simulation& sim) {
    if (e.kind == Event::Kind::StageStarted) {
        const Observables o = sim.observe();  // the run-start evaluation: the start box
        lx0_ = o.lx;
        ly0_ = o.ly;
        xy0_ = o.xy;
        t0_ = sim.time();
        step0_ = sim.step_count();
        rows_.clear();
        rows_.reserve(static_cast<std::size_t>(sim.protocol().aux) + 1);
        record(sim);
    } else if (e.kind == Event::Kind::Every) {
        record(sim);
    }
}

void OscillationRecorder::record(const Simulation& sim) {
    const Observables o = sim.observe();
    OscillationRow r{};
    r.step = o.step - step0_;
    r.time = o.time - t0_;
    switch (kind_) {
        case BranchKind::OscillatoryShear:  // γ = L_x/L_x0 − L_y/L_y0, stress (σ_xx − σ_yy)/2
            r.strain = o.lx / lx0_ - o.ly / ly0_;
            r.stress = o.pure_shear;
            break;
        case BranchKind::OscillatoryBulk:  // ε = L_x/L_x0 + L_y/L_y0 − 2, stress P
            r.strain = (o.lx / lx0_ - 1.0) + (o.ly / ly0_ - 1.0);
            r.stress = o.pressure;
            break;
        case BranchKind::OscillatorySimpleShear:  // γ = (xy − xy0)/L_y0, stress τ = −σ_xy
            r.strain = tilt_change(o.xy, xy0_, o.lx) / ly0_;
            r.stress = o.tau;
            break;
        case BranchKind::Relaxation:
            break;
    }
    r.sxx = o.sxx;
    r.syy = o.syy;
    r.sxy = o.sxy;
    r.pressure = o.pressure;
    r.tau = o.tau;
    r.z = o.z;
    r.ke = o.ke;
    rows_.push_back(r);
}

void RelaxationRecorder::on_event(const Event& e, Simulation& sim) {
    if (e.kind == Event::Kind::StageStarted) {
        t0_ = sim.time();
        step0_ = sim.step_count();
        next_ = 0;
        rows_.clear();
        rows_.reserve(steps_.size());
    } else if (e.kind != Event::Kind::Every) {
        return;
    }
    const std::uint64_t k = sim.step_count() - step0_;
    if (next_ >= steps_.size() || k != steps_[next_]) return;
    ++next_;
    const Observables o = sim.observe();
    rows_.push_back(
        {k, o.time - t0_, o.pressure, o.tau, o.sxx, o.syy, o.sxy, o.z, o.z_nonrattler, o.ke});
}

}  // namespace grainfork
