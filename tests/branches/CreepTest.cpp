// The creep kind against an elastic solid: a frictionless crystal sheared affinely (its response
// is affine, so τ = τ_0 + G_s Δγ) whose shear stress is then held at a fraction f of τ_0 must
// step by Δγ = (f − 1) τ_0/G_s, with G_s measured by the oscillatory-simple-shear kind on the same
// state, and then stay: J = Δγ/(f τ_0) = (f − 1)/(f G_s), the compliance of an elastic solid.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "BranchTestUtil.hpp"
#include "branches/BranchRunner.hpp"
#include "kinds/KindRegistry.hpp"
#include "snapshot/StateHash.hpp"

using namespace grainfork;
using namespace grainfork::test;

namespace {

constexpr double kPreShear = 1e-5;  // small: the Hertz nonlinearity at Δγ/δ = 1e-2 stays < 0.5%

BranchSpec spec(const std::string& kind, const State& parent) {
    return make_spec(find_kind(kind, "test"), RunConfig::from_string("", "defaults"), "parent",
                     state_hash(parent));
}

template <class T>
T field(const BranchOutput& out, const std::string& name) {
    for (const auto& [k, v] : out.summary)
        if (k == name) return std::get<T>(v);
    ADD_FAILURE() << "no summary field " << name;
    return T{};
}

}  // namespace

TEST(Creep, AnElasticSolidStepsByTheElasticStrainAndHoldsTheStress) {
    const State parent = sheared_crystal(kPreShear);
    const double tau_0 = Simulation(parent).observe().tau;
    ASSERT_GT(tau_0, 0.0);
    const BranchOutput osc = run_branch(parent, spec("oscillatory-simple-shear", parent));
    ASSERT_TRUE(osc.ok) << osc.message;
    const double G_s = field<double>(osc, "modulus");
    ASSERT_GT(G_s, 0.0);

    const double f = 0.5;
    BranchSpec s = spec("creep", parent);
    s.params["creep_fraction"] = f;
    // the feedback time t_p B_ref/(G_s Δt) ≈ 300 steps: 5000 steps are 16 of them
    s.params["creep_time"] = 5000 * parent.dynamics.dt;
    s.params["creep_samples"] = std::uint64_t{30};
    const BranchOutput out = run_branch(parent, s);
    ASSERT_TRUE(out.ok) << out.message;

    // what the stage imposed: the tilt holding f τ_0 of the start state, σ_yy held as before
    const Deformation& d = out.final_state.dynamics.deformation;
    EXPECT_EQ(d.xy.mode, AxisDrive::Mode::Stress);
    EXPECT_EQ(d.xy.component, StressComponent::Shear);
    EXPECT_EQ(d.xy.target, f * tau_0);
    EXPECT_EQ(d.y, parent.dynamics.deformation.y);
    EXPECT_EQ(d.x.mode, AxisDrive::Mode::Fixed);
    EXPECT_EQ(out.final_state.dynamics.dt, parent.dynamics.dt);
    EXPECT_EQ(out.final_state.step - parent.step, 5000u);

    // what it recorded: the start state first (γ − γ_0 = 0, τ = τ_0), then the step
    const std::vector<double> strain = out.record.numbers("strain"),
                              tau = out.record.numbers("stress");
    EXPECT_EQ(strain.front(), 0.0);
    EXPECT_EQ(tau.front(), tau_0);
    // Stated tolerances: the held stress to 1e-4 relative (16 feedback times: e^-16), the step to
    // 1% of itself (the secant against the tangent modulus over Δγ = 5e-6 at δ = 1e-3, and
    // G_s from a ±2e-7 oscillation; measured below 0.1%).
    EXPECT_NEAR(tau.back(), f * tau_0, 1e-4 * f * tau_0);
    const double step = (f - 1.0) * tau_0 / G_s;
    EXPECT_NEAR(strain.back(), step, 1e-2 * std::abs(step));
    // the compliance: result.json and the analysis from the same record
    EXPECT_EQ(field<std::string>(out, "J_status"), "ok");
    EXPECT_EQ(field<double>(out, "compliance_end"), strain.back() / (f * tau_0));
    EXPECT_NEAR(field<double>(out, "compliance_end"), (f - 1.0) / (f * G_s), 1e-2 / (f * G_s));
    // and it stays: over the last decade of the record (t ≥ 0.7, 1.6 feedback times in) only the
    // tail of the step moves, ~e^-1.6 = 20% of it (measured 9%)
    const double t_end = out.record.numbers("time").back();
    EXPECT_LT(std::abs(field<double>(out, "strain_rate_end")) * 0.9 * t_end, 0.25 * std::abs(step));
    const KindCells c = find_kind("creep", "test").analyze(out.record, s.params, RunContext{});
    ASSERT_EQ(c.curve.size(), out.record.rows());
    EXPECT_EQ(c.curve.back()[3], strain.back() / (f * tau_0));  // J(t) = (γ − γ_0)/τ_hold
}

TEST(Creep, HoldingTheSnapshotsStressKeepsAStaticSolidWhereItIs) {
    const State parent = sheared_crystal(kPreShear);
    BranchSpec s = spec("creep", parent);
    s.params["creep_time"] = 500 * parent.dynamics.dt;
    s.params["creep_samples"] = std::uint64_t{10};
    const BranchOutput out = run_branch(parent, s);
    ASSERT_TRUE(out.ok) << out.message;
    EXPECT_LT(std::abs(out.record.numbers("strain").back()), 1e-3 * kPreShear);
}

TEST(Creep, NoComplianceWithoutAHeldStress) {
    // the unsheared crystal has τ = 0: J would be noise over zero
    const State parent = sheared_crystal(0.0);
    BranchSpec s = spec("creep", parent);
    s.params["creep_time"] = 20 * parent.dynamics.dt;
    s.params["creep_samples"] = std::uint64_t{5};
    const BranchOutput out = run_branch(parent, s);
    ASSERT_TRUE(out.ok) << out.message;
    EXPECT_EQ(field<std::string>(out, "J_status"), "no_fit");
    EXPECT_NE(field<std::string>(out, "J_reason").find("below 1e-3 of the pressure"),
              std::string::npos);
    const auto j = nlohmann::json::parse(out.result_json);
    EXPECT_TRUE(j["summary"]["compliance_end"].is_null());
}
