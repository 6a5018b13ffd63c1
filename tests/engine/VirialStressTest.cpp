// The virial stress (MODEL.md §6) of a static frictionless undamped packing equals the strain
// derivative of its elastic energy. σ_αβ = (1/A) Σ l_α F_β; under the affine map
// x_β → x_β + e x_α of cell and grains (Box::remap), each branch vector changes by
// Δl_β = e l_α, so dU/de = Σ ∂U/∂l_β l_α = −Σ l_α F_β = −A σ_αβ (compressive positive):
//   L_x, xy → (1 + e) L_x, xy   gives σ_xx
//   L_y → L_y (1 + e)           gives σ_yy
//   xy → xy + e L_y (x += e y)  gives σ_yx (= σ_xy for central forces)
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <ostream>
#include <string>

#include "TestPackings.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {
namespace {

enum class Mode { XX, YY, Tilt };

/// Elastic energy of `s` after the affine deformation e in `mode` (box and grains, Box::remap).
double energy_after(const State& s, Mode mode, double e) {
    State d = s;
    Box to = s.box;
    switch (mode) {
        // x → (1 + e) x maps a = (L_x, 0) and b = (xy, L_y) to ((1 + e) L_x, 0) and
        // ((1 + e) xy, L_y): the tilt scales too (changing L_x alone in a tilted cell would add
        // a shear −e·xy/L_y)
        case Mode::XX:
            to.lx = s.box.lx * (1.0 + e);
            to.xy = s.box.xy * (1.0 + e);
            break;
        case Mode::YY:
            to.ly = s.box.ly * (1.0 + e);
            break;
        case Mode::Tilt:
            to.xy = s.box.xy + e * s.box.ly;
            break;
    }
    for (std::size_t k = 0; k < d.particles.size(); ++k)
        s.box.remap(to, d.particles.x[k], d.particles.y[k]);
    d.box = to;
    d.forces_valid = false;
    return Simulation(std::move(d)).normal_energy();
}

/// Central difference of U. Step e = 1e-6 against overlaps δ ≈ 2e-2: truncation
/// ~(e/δ)² ≈ 3e-9 relative; rounding ~ε_mach U/(e ∂U/∂e) ≈ 1e-16 δ/e ≈ 1e-12; a pair whose
/// gap is below e·d̄ may touch inside the stencil, but its energy ∝ δ^(5/2) (Hertz) is ~1e-16
/// of U. Tolerance: 1e-8 of the pressure for every component (measured: ~1e-10).
double minus_dU_over_A(const State& s, Mode mode) {
    const double e = 1e-6;
    const double up = energy_after(s, mode, e), um = energy_after(s, mode, -e);
    return -(up - um) / (2.0 * e) / s.box.area();
}

struct StressCase {
    std::string law;  // a registered law, with its damping and friction off
    double strain;    // pre-shear of the packing (0: isotropic compression only)
};

void PrintTo(const StressCase& c, std::ostream* os) {
    *os << c.law << ", pre-shear " << c.strain;
}

/// The paper's law on an isotropic packing, and every registered law on a sheared one.
std::vector<StressCase> stress_cases() {
    std::vector<StressCase> out{{"hertz", 0.0}};
    for (const std::string& law : law_names()) out.push_back({law, 0.2});
    return out;
}

class VirialStress : public ::testing::TestWithParam<StressCase> {};

TEST_P(VirialStress, EqualsStrainDerivativeOfEnergy) {
    const StressCase c = GetParam();
    test::PackingSpec spec;
    spec.n = 100;
    spec.seed = 31;
    State s = test::dense_packing(spec);
    if (c.strain > 0.0) s = test::shear_to(std::move(s), c.strain);
    test::set_law(s, test::conservative(test::params_like_named(c.law, test::paper_params())));
    test::zero_motion(s);
    Simulation sim(s);
    const Observables o = sim.observe();
    ASSERT_GT(o.pressure, 0.0);
    ASSERT_GT(o.contacts, s.particles.size());  // a jammed, contact-rich packing
    const double tol = 1e-8 * o.pressure;
    const double s_xx = minus_dU_over_A(s, Mode::XX), s_yy = minus_dU_over_A(s, Mode::YY);
    const double s_tilt = minus_dU_over_A(s, Mode::Tilt);
    EXPECT_NEAR(o.sxx, s_xx, tol);
    EXPECT_NEAR(o.syy, s_yy, tol);
    EXPECT_NEAR(o.syx, s_tilt, tol);
    EXPECT_NEAR(o.sxy, s_tilt, tol);  // central forces: σ symmetric
    // the shear component must be resolved, not just zero on both sides
    if (c.strain > 0.0) {
        EXPECT_GT(std::abs(o.sxy), 100.0 * tol);
    }
    EXPECT_EQ(o.ke, 0.0);
    const double worst = std::max({std::abs(o.sxx - s_xx), std::abs(o.syy - s_yy),
                                   std::abs(o.syx - s_tilt), std::abs(o.sxy - s_tilt)});
    test::report("max_abs_err_over_pressure", worst / o.pressure);
    test::report("sxy_over_pressure", o.sxy / o.pressure);
}

INSTANTIATE_TEST_SUITE_P(Laws, VirialStress, ::testing::ValuesIn(stress_cases()),
                         [](const auto& info) {
                             return test::identifier(info.param.law) +
                                    (info.param.strain > 0.0 ? "_sheared" : "_isotropic");
                         });

TEST(VirialStress, KineticPartIsMassWeightedVelocityProduct) {
    // A dilute gas without contacts: σ is the kinetic part (1/A) Σ m v_α v_β alone.
    State s = random_gas(50, 0.05, 3);
    const Philox rng(9, 1);
    double kxx = 0, kyy = 0, kxy = 0;
    for (std::size_t k = 0; k < s.particles.size(); ++k) {
        Particles& p = s.particles;
        p.vx[k] = test::uniform(rng, k, 0, -1.0, 1.0);
        p.vy[k] = test::uniform(rng, k, 1, -1.0, 1.0);
    }
    Simulation sim(s);
    const Particles& p = sim.state().particles;
    for (std::size_t k = 0; k < p.size(); ++k) {
        kxx += p.mass[k] * p.vx[k] * p.vx[k];
        kyy += p.mass[k] * p.vy[k] * p.vy[k];
        kxy += p.mass[k] * p.vx[k] * p.vy[k];
    }
    const Observables o = sim.observe();
    ASSERT_EQ(o.contacts, 0u);
    const double a = sim.state().box.area();
    EXPECT_NEAR(o.sxx, kxx / a, 1e-14 * kxx / a);
    EXPECT_NEAR(o.syy, kyy / a, 1e-14 * kyy / a);
    EXPECT_NEAR(o.sxy, kxy / a, 1e-14 * kxx / a);
    EXPECT_NEAR(o.pressure, 0.5 * (o.sxx + o.syy), 1e-16);
    EXPECT_EQ(o.tau, -o.sxy);
}

TEST(VirialStress, ObserveMechanicsIsObserveWithoutTheRattlerAnalysis) {
    // What the oscillatory tests record every step: every field with the bits of observe()
    // but the two of the rattler analysis.
    State s = test::dense_packing();
    Simulation sim(s);
    ASSERT_TRUE(sim.run(50));
    const Observables a = sim.observe(), b = sim.observe_mechanics();
    ASSERT_GT(a.contacts, 0u);
    ASSERT_GT(a.rattlers, 0u) << "the packing should have rattlers for this test to mean much";
    EXPECT_TRUE(std::isnan(b.z_nonrattler));
    EXPECT_EQ(b.rattlers, 0u);
    Observables c = b;
    c.z_nonrattler = a.z_nonrattler;
    c.rattlers = a.rattlers;
    const auto same = [](const Observables& x, const Observables& y) {
        return std::memcmp(&x, &y, sizeof x) == 0;  // every field bitwise (no padding in it)
    };
    EXPECT_TRUE(same(a, c));
}

}  // namespace
}  // namespace grainfork
