// The stress-controlled tilt (engine/Deformation.hpp): xy ← xy + L_y·(Δt/t_p)(τ_target − τ)/B_ref
// with τ = −σ_xy of the step's force evaluation, checked as one analytic feedback step (alone and
// inside a Simulation step), by its validation, and by holding τ on a sheared packing.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "TestPackings.hpp"
#include "engine/Error.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {
namespace {

AxisDrive tilt_stress(double target, double t_p, double b_ref) {
    return AxisDrive::stress(target, StressComponent::Shear, t_p, b_ref);
}

TEST(TiltStress, OneFeedbackStepIsTheAnalyticIncrement) {
    // Exactly representable numbers: ΔL_y-scaled increment 8·(0.5/2)·(0.75 − 0.25)/0.25 = 4.
    Deformation d;
    d.xy = tilt_stress(0.75, 2.0, 0.25);
    StressSample s;
    s.xy = -0.25;  // τ = 0.25, below the target: the tilt grows
    const Box b{10.0, 8.0, 1.5};
    const Box out = deform(b, d, s, 0.5, 1.0);
    EXPECT_EQ(out.xy, 5.5);
    EXPECT_EQ(out.lx, b.lx);
    EXPECT_EQ(out.ly, b.ly);
    // above the target it shrinks; at the target it stays
    s.xy = -1.25;
    EXPECT_EQ(deform(b, d, s, 0.5, 1.0).xy, 1.5 - 4.0);
    s.xy = -0.75;
    EXPECT_EQ(deform(b, d, s, 0.5, 1.0).xy, 1.5);
    // a negative shear stress can be held too; the lengths' stress drives ignore σ_xy
    d.xy = tilt_stress(-0.75, 2.0, 0.25);
    d.y = AxisDrive::stress(0.5, StressComponent::YY, 2.0, 0.25);
    s = StressSample{0.0, 0.5, 0.75};  // τ = −0.75, σ_yy at its target
    const Box both = deform(b, d, s, 0.5, 1.0);
    EXPECT_EQ(both.xy, 1.5);
    EXPECT_EQ(both.ly, b.ly);
}

TEST(TiltStress, ValidationNamesTheDriveAndTheComponent) {
    auto message = [](const Deformation& d) {
        try {
            validate(d);
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    Deformation d;
    d.xy = tilt_stress(-1e-5, 1.0, 1e-2);
    EXPECT_EQ(message(d), "");
    d.xy = AxisDrive::stress(1e-4, StressComponent::YY, 1.0, 1e-2);
    EXPECT_EQ(message(d), "deformation.xy.component: the tilt follows the shear stress only");
    d.xy = tilt_stress(NAN, 1.0, 1e-2);
    EXPECT_EQ(message(d).rfind("deformation.xy.target = nan: must be finite", 0), 0u) << message(d);
    d.xy = tilt_stress(1e-5, 0.0, 1e-2);
    EXPECT_EQ(message(d).rfind("deformation.xy.t_p = 0: must be > 0", 0), 0u) << message(d);
    d = Deformation{};
    d.y = AxisDrive::stress(1e-4, StressComponent::Shear, 1.0, 1e-2);
    EXPECT_EQ(message(d),
              "deformation.y.component: a length follows xx, yy or the pressure, not the shear "
              "stress");
}

State sheared_packing() {
    test::PackingSpec spec;
    spec.n = 144;
    spec.seed = 17;
    State s = test::shear_to(test::dense_packing(spec), 0.05);
    // friction on, from rest, settled at the fixed box: a static packing that keeps part of its
    // shear stress (the paper damping acting on the fast shear's velocities would swamp it)
    test::set_law(s, test::paper_params());
    test::zero_motion(s);
    s.dynamics.dt = 5e-3;
    Simulation sim(std::move(s));
    if (!sim.run(400)) throw std::runtime_error("sheared_packing: blow-up");
    return sim.state();
}

TEST(TiltStress, SimulationStepAppliesTheFeedbackToItsOwnEvaluation) {
    State s = sheared_packing();
    const double target = 2.0 * Simulation(s).observe().tau;
    s.dynamics.deformation.xy = tilt_stress(target, 1.0, 1e-2);
    Simulation sim(s);
    const Box before = sim.box();
    ASSERT_TRUE(sim.run(1));
    // observe() reports the evaluation of that step (the box before it, the velocities after
    // the second half kick): the very σ_xy the controller saw, by the same sums
    const Observables o = sim.observe();
    EXPECT_EQ(sim.stress_sample().xy, o.sxy);
    const double dt = s.dynamics.dt;
    EXPECT_EQ(sim.box().xy, before.xy + before.ly * (dt / 1.0) * (target - o.tau) / 1e-2);
    EXPECT_EQ(sim.box().lx, before.lx);
    EXPECT_EQ(sim.box().ly, before.ly);
    // the accumulated strain follows the tilt
    EXPECT_EQ(sim.strain(), s.strain + (sim.box().xy - before.xy) / before.ly);
}

TEST(TiltStress, HoldsTheShearStressOfAShearedPacking) {
    // From a static packing sheared to γ = 0.05, hold τ at half its value while σ_yy is held as
    // in the shear: τ relaxes onto the target within a few feedback times t_p·B_ref/(G Δt)
    // steps, and then stays there to the noise of the packing.
    State s = sheared_packing();
    const Observables o0 = Simulation(s).observe();
    const double target = 0.5 * o0.tau;
    ASSERT_GT(target, 0.0);
    s.dynamics.deformation.y = AxisDrive::stress(o0.syy, StressComponent::YY, 1.0, 1e-2);
    s.dynamics.deformation.xy = tilt_stress(target, 1.0, 1e-2);
    Simulation sim(s);
    ASSERT_TRUE(sim.run(2000));
    double sum = 0.0;
    const int n = 200;
    for (int k = 0; k < n; ++k) {
        ASSERT_TRUE(sim.run(5));
        sum += sim.observe().tau;
    }
    // Stated tolerance: the mean over the last 1000 steps within 2% of the target (the
    // first-order loop leaves no offset; what remains is the packing's stress noise).
    EXPECT_NEAR(sum / n, target, 0.02 * target);           // measured: 0.2%
    EXPECT_LT(sim.strain(), s.strain);                     // half the stress: the packing unloads
    EXPECT_NEAR(sim.box().ly, s.box.ly, 1e-2 * s.box.ly);  // σ_yy held: L_y moves by little
}

}  // namespace
}  // namespace grainfork
