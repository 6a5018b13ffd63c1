// Branch physics against analytic results: on a frictionless hexagonal crystal of equal Hertz
// disks (every grain a centre of inversion, so the response to a homogeneous strain is exactly
// affine), the oscillatory tests must recover the affine moduli computed here bond by bond; the
// recorded strain is the imposed sine; a relaxation keeps the box frozen and continues the
// parent's dynamics with its velocities.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>

#include "analysis/Oscillation.hpp"
#include "analysis/RelaxationFit.hpp"
#include "branches/BranchRunner.hpp"
#include "engine/Error.hpp"
#include "engine/Packing.hpp"
#include "kinds/KindRegistry.hpp"
#include "kinds/Oscillation.hpp"
#include "kinds/Relaxation.hpp"
#include "run/RunConfig.hpp"
#include "snapshot/StateHash.hpp"

using namespace grainfork;

namespace {

constexpr double kSpacing = 0.999;  // overlap δ = 1e-3 of unit disks

HertzHistory::Params frictionless() {
    HertzHistory::Params p;  // paper K_N and damping
    p.kt = 0.0;
    p.mu = 0.0;
    return p;
}

/// An nx × ny crystal of unit disks, frictionless Hertz, optionally in a cell tilted by
/// `tilt_sites` lattice spacings (the same infinite lattice: (m a, L_y) is a lattice vector
/// because ny is even).
State crystal(int tilt_sites = 0) {
    State s = hexagonal_crystal(8, 8, 1.0, kSpacing);
    s.box.xy = tilt_sites * kSpacing;
    s.dynamics.law = frictionless();
    s.dynamics.dt = 1.4e-3;
    s.forces_valid = false;
    return Simulation(std::move(s)).state();
}

struct Tensor {
    double xx = 0, xy = 0, yx = 0, yy = 0;
};

/// First-order change of the virial stress (compressive positive) of a static packing of
/// central Hertz contacts under the affine displacement gradient ε (x' = (I + ε) x). Per bond
/// l = r n with force f n (f = K_N sqrt(R δ) δ, k = df/dδ = 3f/(2δ)):
///   Δ(l_α F_β) = f r (ε n nᵀ + n nᵀ εᵀ)_αβ − (k r² + f r)(n·ε n) n_α n_β,
/// and Δσ = (1/A) Σ Δ(l F) − σ tr ε (the area grows by tr ε).
Tensor affine_response(const State& s, const Tensor& e) {
    const Particles& p = s.particles;
    const double kn = std::get<HertzHistory::Params>(s.dynamics.law).kn;
    Tensor d, sigma;
    for (std::size_t i = 0; i < p.size(); ++i)
        for (std::size_t j = i + 1; j < p.size(); ++j) {
            double lx = p.x[i] - p.x[j], ly = p.y[i] - p.y[j];
            s.box.minimum_image(lx, ly);
            const double r = std::hypot(lx, ly), delta = p.radius[i] + p.radius[j] - r;
            if (delta <= 0) continue;
            const double reff = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
            const double f = kn * std::sqrt(reff * delta) * delta, k = 1.5 * f / delta;
            const double nx = lx / r, ny = ly / r;
            const double enx = e.xx * nx + e.xy * ny, eny = e.yx * nx + e.yy * ny;  // ε n
            const double en = nx * enx + ny * eny;
            const double a = f * r, b = k * r * r + f * r;
            d.xx += a * 2 * enx * nx - b * en * nx * nx;
            d.yy += a * 2 * eny * ny - b * en * ny * ny;
            d.xy += a * (enx * ny + nx * eny) - b * en * nx * ny;
            sigma.xx += a * nx * nx;
            sigma.yy += a * ny * ny;
            sigma.xy += a * nx * ny;
        }
    const double area = s.box.area(), tr = e.xx + e.yy;
    return {d.xx / area - sigma.xx / area * tr, d.xy / area - sigma.xy / area * tr,
            d.xy / area - sigma.xy / area * tr, d.yy / area - sigma.yy / area * tr};
}

struct Moduli {
    double g, k, gs;
};

Moduli affine_moduli(const State& s) {
    const Tensor ps = affine_response(s, {0.5, 0, 0, -0.5});  // γ = 1 pure shear
    const Tensor bu = affine_response(s, {0.5, 0, 0, 0.5});   // ε = 1 biaxial
    const Tensor ss = affine_response(s, {0, 1, 0, 0});       // γ = 1 simple shear
    return {-0.5 * (ps.xx - ps.yy), -0.5 * (bu.xx + bu.yy), -ss.xy};
}

const OscillationKind& oscillation(const std::string& name) {
    return dynamic_cast<const OscillationKind&>(find_kind(name, "test"));
}

BranchSpec spec_for(const std::string& kind, const State& parent) {
    const RunConfig c = RunConfig::from_string("", "paper defaults");
    return make_spec(find_kind(kind, "test"), c, "crystal", state_hash(parent));
}

/// The recorded column `name` of a branch's output.
std::vector<double> column(const BranchOutput& out, const std::string& name) {
    return out.record.numbers(name);
}

}  // namespace

TEST(BranchPhysics, AffineModuliOfTheCrystalMatchTheClosedForm) {
    // Triangular lattice with bond stiffness k and bond force f at spacing r: G = √3k/4 − 3P/4 … in
    // the per-bond form G = (3N/8A)k r² − (3/4)P, K = (3N/4A)k r² + P/2, G_s = G (isotropy).
    const State s = crystal();
    const Moduli m = affine_moduli(s);
    const double delta = 1.0 - kSpacing, reff = 0.25,
                 kn = std::get<HertzHistory::Params>(s.dynamics.law).kn;
    const double f = kn * std::sqrt(reff * delta) * delta, k = 1.5 * f / delta, r = kSpacing;
    const double n_over_a = static_cast<double>(s.particles.size()) / s.box.area();
    const double p = 1.5 * n_over_a * f * r;  // P = (1/2A) Σ f r, three bonds per grain
    EXPECT_NEAR(m.g, 3.0 / 8.0 * n_over_a * k * r * r - 0.75 * p, 1e-12);
    EXPECT_NEAR(m.k, 0.75 * n_over_a * k * r * r + 0.5 * p, 1e-12);
    EXPECT_NEAR(m.gs, m.g, 1e-12);
    EXPECT_NEAR(Simulation(s).observe().pressure, p, 1e-12);
}

TEST(BranchPhysics, OscillatoryTestsRecoverTheAffineModuli) {
    for (int tilt : {0, 2}) {
        SCOPED_TRACE("cell tilted by " + std::to_string(tilt) + " lattice spacings");
        const State s = crystal(tilt);
        const Moduli m = affine_moduli(s);
        struct Case {
            const char* kind;
            double expected;
        };
        for (const Case& c : {Case{"oscillatory-shear", m.g}, Case{"oscillatory-bulk", m.k},
                              Case{"oscillatory-simple-shear", m.gs}}) {
            SCOPED_TRACE(c.kind);
            const BranchSpec spec = spec_for(c.kind, s);
            const OscillationParams op = OscillationParams::from(spec.params);
            const BranchOutput out = run_branch(s, spec);
            ASSERT_TRUE(out.ok) << out.message;
            const analysis::OscillationFit fit = oscillation(c.kind).fit(out.record, op);
            ASSERT_TRUE(fit.ok()) << fit.reason;
            // Stated tolerance 1e-6 relative (measured: 2e-10 … 8e-9). The response is affine by
            // symmetry and the stress is paired with the strain of its own configuration, so
            // what is left is the Hertz nonlinearity at γ_A/δ = 2e-4, second order in γ_A.
            EXPECT_NEAR(fit.storage_modulus, c.expected, 1e-6 * c.expected);
            EXPECT_LT(std::abs(fit.loss_modulus), 1e-6 * c.expected);  // no non-affine motion
            EXPECT_NEAR(fit.principal_axis_slope, c.expected, 1e-6 * c.expected);
            EXPECT_NEAR(fit.strain_amplitude, op.amplitude, 1e-9 * op.amplitude);
            // result.json's summary is that fit: the positive modulus, and the storage modulus
            // with the sign of the recorded stress against the recorded strain
            const double sign = oscillation(c.kind).sign;
            for (const auto& [name, v] : out.summary) {
                if (name == "modulus") {
                    EXPECT_EQ(std::get<double>(v), fit.storage_modulus);
                }
                if (name == "storage_modulus") {
                    EXPECT_EQ(std::get<double>(v), sign * fit.storage_modulus);
                }
            }
            // 2029 steps + the start state; whole steps covering 40 periods
            ASSERT_EQ(out.record.rows(), op.steps() + 1);
            EXPECT_GE(column(out, "time").back(), 40 * op.period);
            if (std::string(c.kind) != "oscillatory-shear") continue;
            // Pure shear of a tilted cell is diagonal: the tilt follows L_x, so σ_xy (which a
            // spurious simple-shear component −ε_xx·xy0/L_y0 would drive at ~7% of the stress
            // amplitude) stays flat.
            const auto sxy = analysis::fit_last_cycles(column(out, "time"), column(out, "strain"),
                                                       column(out, "sxy"), op.period, 10);
            EXPECT_LT(sxy.stress_amplitude, 1e-6 * fit.stress_amplitude);
        }
    }
}

TEST(BranchPhysics, RecordedStrainIsTheImposedSine) {
    const State s = crystal(1);
    for (const char* k : {"oscillatory-shear", "oscillatory-bulk", "oscillatory-simple-shear"}) {
        SCOPED_TRACE(k);
        const BranchSpec spec = spec_for(k, s);
        const OscillationParams op = OscillationParams::from(spec.params);
        const BranchOutput out = run_branch(s, spec);
        ASSERT_TRUE(out.ok) << out.message;
        const Record& r = out.record;
        const auto time = column(out, "time"), strain = column(out, "strain");
        const double a = op.amplitude, tp = op.period;
        EXPECT_EQ(r.step(0), 0u);
        EXPECT_EQ(time[0], 0.0);
        EXPECT_EQ(strain[0], 0.0);
        double worst = 0.0;
        for (std::size_t i = 1; i < r.rows(); ++i) {
            EXPECT_EQ(r.step(i), i);
            EXPECT_NEAR(time[i], static_cast<double>(i) * op.dt, 1e-12);
            // the box a stress was computed on was deformed at the end of the previous step
            const double imposed = a * std::sin(2.0 * std::numbers::pi * time[i - 1] / tp);
            worst = std::max(worst, std::abs(strain[i] - imposed));
        }
        EXPECT_LT(worst, 1e-8 * a);  // rounding of L/L0 ratios only (measured ~1e-9·γ_A)
        // velocities and spins were zeroed at the start: the start state has no kinetic energy
        EXPECT_EQ(column(out, "ke")[0], 0.0);
    }
}

namespace {
/// A parent in mid-shear: the crystal's tilt driven at a constant rate for 50 steps, grains
/// moving.
State mid_shear_parent() {
    State s = crystal();
    s.dynamics.deformation.xy = AxisDrive::with_rate(1e-2);
    for (std::size_t i = 0; i < s.particles.size(); ++i) {  // the crystal alone stays at rest
        s.particles.vx[i] = 1e-4 * std::sin(1.0 + 3.0 * static_cast<double>(i));
        s.particles.vy[i] = 1e-4 * std::cos(2.0 + 5.0 * static_cast<double>(i));
    }
    s.forces_valid = false;
    Simulation shear(s);
    if (!shear.run(50)) throw Error("mid_shear_parent: the shear blew up");
    return shear.state();
}
}  // namespace

TEST(BranchPhysics, RelaxationKeepsTheBoxFrozenAndContinuesTheDynamics) {
    const State parent = mid_shear_parent();
    double v2 = 0;
    for (std::size_t i = 0; i < parent.particles.size(); ++i)
        v2 += parent.particles.vx[i] * parent.particles.vx[i] +
              parent.particles.vy[i] * parent.particles.vy[i];
    ASSERT_GT(v2, 0.0);

    BranchSpec spec = spec_for("relaxation", parent);
    spec.params["relaxation_time"] = 200.5 * parent.dynamics.dt;  // 200.5 steps: 201 whole steps
    spec.params["relaxation_samples"] = std::uint64_t{30};
    const BranchOutput out = run_branch(parent, spec);
    ASSERT_TRUE(out.ok) << out.message;
    EXPECT_EQ(out.final_state.box, parent.box);  // bitwise: Box == compares the doubles
    EXPECT_EQ(out.final_state.step - parent.step, 201u);
    EXPECT_EQ(out.final_state.dynamics.dt, parent.dynamics.dt);
    EXPECT_TRUE(out.final_state.dynamics.deformation.is_fixed());
    ASSERT_GT(out.record.rows(), 0u);
    EXPECT_EQ(out.record.step(0), 0u);
    EXPECT_EQ(out.record.step(out.record.rows() - 1), 201u);

    // The same steps taken directly, with the parent's velocities and a frozen box.
    State direct = parent;
    direct.dynamics.deformation = Deformation{};
    direct.box_rate = Box{0.0, 0.0, 0.0};
    Simulation sim(direct);
    ASSERT_TRUE(sim.run(201));
    EXPECT_EQ(sim.state().particles, out.final_state.particles);

    // the t = 0 sample is the parent's own last force evaluation
    const Observables o0 = Simulation(parent).observe();
    EXPECT_EQ(column(out, "P").front(), o0.pressure);
    EXPECT_EQ(column(out, "tau").front(), o0.tau);

    // result.json's P_c and tau_c are the analysis's σ_c of the same record (one definition)
    const std::vector<double> t = column(out, "time"), p = column(out, "P"),
                              tau = column(out, "tau");
    const auto summary = nlohmann::json::parse(out.result_json).at("summary");
    const analysis::ResidualStress pc = analysis::residual_stress(t, p);
    const analysis::ResidualStress tc = analysis::residual_stress(t, tau);
    EXPECT_EQ(summary.at("P_c").get<double>(), pc.value);
    EXPECT_EQ(summary.at("P_c_err").get<double>(), pc.err);
    EXPECT_EQ(summary.at("tau_c").get<double>(), tc.value);
    EXPECT_EQ(summary.at("tail_rows").get<std::size_t>(), pc.samples);
    EXPECT_GE(summary.at("tail_start_time").get<double>(), 0.5 * t.back());
    EXPECT_EQ(summary.at("P_0").get<double>(), p.front());
}

// A log-spaced recorder asks for its samples only (LogSpacedRecorder::steps_to_next), so the
// steps in between run as one: the record and the end state are those of one step at a time.
TEST(BranchPhysics, LogSpacedRecordsInRunsOfStepsAreThoseOfOneStepAtATime) {
    const State parent = mid_shear_parent();
    for (const char* kind : {"relaxation", "creep"}) {
        SCOPED_TRACE(kind);
        BranchSpec spec = spec_for(kind, parent);
        spec.params[std::string(kind) + "_time"] = 3000.5 * parent.dynamics.dt;  // 3001 steps
        auto record = [&](std::uint64_t max_run, std::uint64_t& runs, std::string& end) {
            Simulation sim(branch_start_state(parent, spec));
            Protocol p;
            p.push_back(spec.kind->stage(spec.params));
            const std::unique_ptr<BranchRecorder> rec = spec.kind->recorder(spec.params, sim);
            const RunOutcome o = run_protocol(p, sim, {rec.get()}, nullptr, max_run);
            EXPECT_EQ(o.kind, RunOutcome::Kind::Finished) << o.message;
            runs = o.runs;
            end = state_hash(sim.state());
            return rec->record();
        };
        std::uint64_t runs_a = 0, runs_b = 0;
        std::string end_a, end_b;
        const Record a = record(1, runs_a, end_a), b = record(0, runs_b, end_b);
        EXPECT_EQ(runs_a, 3001u);
        EXPECT_LE(runs_b, b.rows());  // one run to each sample (the first is the start)
        ASSERT_GT(b.rows(), 10u);
        ASSERT_EQ(a.rows(), b.rows());
        ASSERT_EQ(a.columns(), b.columns());
        for (std::size_t r = 0; r < a.rows(); ++r) {
            EXPECT_EQ(a.step(r), b.step(r));
            for (std::size_t c = 0; c < a.columns().size(); ++c)
                EXPECT_EQ(a.at(r, c), b.at(r, c)) << "row " << r << " " << a.columns()[c];
        }
        EXPECT_EQ(end_a, end_b);
    }
}

TEST(BranchPhysics, StreamingStartAddsTheAffineFlowOfTheStoppedShear) {
    // A parent sheared at γ̇ = 1e-2 (tilt rate γ̇ L_y, L_x fixed) while L_y shrinks: with
    // H = [[L_x, xy], [0, L_y]], L = Ḣ H⁻¹ has L_00 = 0, L_01 = ẋy/L_y, L_11 = L̇_y/L_y, and the
    // streaming start adds u = L·x minus its mass-weighted mean.
    State parent = crystal();
    parent.box_rate = Box{0.0, -2e-3, 1e-2 * parent.box.ly};
    parent.box.xy = 0.3;
    const double g01 = parent.box_rate.xy / parent.box.ly;
    const double g11 = parent.box_rate.ly / parent.box.ly;
    State s = parent;
    add_streaming_velocity(s);
    const Particles &a = parent.particles, &b = s.particles;
    double mx = 0, my = 0, m = 0, px = 0, py = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        mx += a.mass[i] * g01 * a.y[i];
        my += a.mass[i] * g11 * a.y[i];
        m += a.mass[i];
        px += b.mass[i] * b.vx[i];
        py += b.mass[i] * b.vy[i];
    }
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_NEAR(b.vx[i] - a.vx[i], g01 * a.y[i] - mx / m, 1e-15);
        EXPECT_NEAR(b.vy[i] - a.vy[i], g11 * a.y[i] - my / m, 1e-15);
    }
    EXPECT_NEAR(px, 0.0, 1e-14);  // the crystal starts at rest: the added flow has no momentum
    EXPECT_NEAR(py, 0.0, 1e-14);
    // a frozen box adds nothing, bit for bit
    State fixed = crystal();
    State f2 = fixed;
    add_streaming_velocity(f2);
    EXPECT_EQ(f2.particles, fixed.particles);

    // The relaxation branch with the streaming start begins from those velocities (forces
    // recomputed) and otherwise runs as the non-affine one; it ends elsewhere.
    State sheared = crystal();
    sheared.dynamics.deformation.xy = AxisDrive::with_rate(1e-2);
    sheared.forces_valid = false;
    Simulation shear(sheared);
    ASSERT_TRUE(shear.run(50));
    const State p2 = shear.state();
    BranchSpec spec = spec_for("relaxation", p2);
    spec.params["relaxation_time"] = 20 * p2.dynamics.dt;
    spec.params["relaxation_samples"] = std::uint64_t{5};
    const BranchOutput plain = run_branch(p2, spec);
    spec.params["relaxation_start_velocity"] = std::string("streaming");
    const BranchOutput streaming = run_branch(p2, spec);
    ASSERT_TRUE(plain.ok && streaming.ok);
    EXPECT_NE(plain.final_state.particles, streaming.final_state.particles);
    State direct = p2;
    add_streaming_velocity(direct);
    direct.dynamics.deformation = Deformation{};
    direct.box_rate = Box{0.0, 0.0, 0.0};
    direct.forces_valid = false;
    Simulation sim(direct);
    ASSERT_TRUE(sim.run(20));
    EXPECT_EQ(sim.state().particles, streaming.final_state.particles);
}
