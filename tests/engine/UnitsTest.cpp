// engine/Units.hpp: the paper's time unit, the mixture's mean mass against a real packing, the
// damping ratio of a Hertz contact against a numerically integrated oscillation about a preload.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "engine/Packing.hpp"
#include "engine/Units.hpp"

namespace grainfork {
namespace {

TEST(Units, PaperTimeUnitIsTheNormalContactPeriodWithItsMeanMass) {
    // 2π sqrt((π/4)/(1·2.2)): the ratio t_N/τ of the paper's parameters
    EXPECT_NEAR(units::normal_contact_period(2.2), 3.75417, 1e-5);
    EXPECT_DOUBLE_EQ(units::kPaperMeanMass, 0.25 * std::numbers::pi);
    EXPECT_NEAR(units::kPaperMeanMass, 0.785, 5e-4);  // the paper's Table 1: 7.85e-1
    // a linear spring of stiffness d·K_N on mass m has period 2π sqrt(m/(d·K_N))
    EXPECT_DOUBLE_EQ(units::normal_contact_period(4.0, 1.0, 1.0), std::numbers::pi);
}

TEST(Units, MixtureMeanMassIsTheMeanOverABidispersePacking) {
    const State s = random_gas(1000, 0.2, 7, Bidisperse{1.4});
    double sum = 0.0;
    for (double m : s.particles.mass) sum += m;
    EXPECT_NEAR(units::mixture_mean_mass(1.4), sum / 1000.0, 1e-12);
    EXPECT_NEAR(units::mixture_mean_mass(1.4), 0.8072, 1e-4);
    EXPECT_DOUBLE_EQ(units::mixture_mean_mass(1.0), units::kPaperMeanMass);
}

TEST(Units, PaperInertialNumberLabelsAreTheFormulaTimes1917) {
    EXPECT_DOUBLE_EQ(units::rate_from_inertial_number(1e-3, 1e-4), 1e-3 * std::sqrt(1e-4));
    EXPECT_NEAR(units::rate_from_paper_inertial_number(5e-3, 1.014e-4) / 2.625e-5, 1.0, 6e-4);
    EXPECT_NEAR(units::rate_from_paper_inertial_number(5e-3, 1.8e-4) / 3.5e-5, 1.0, 6e-4);
}

// The normal contact of MODEL.md §3 between a large and a small grain, held at an overlap δ0 by a
// constant force F0 = h(δ0) K_N δ0, then displaced by 1% of δ0: m_eff δ'' = F0 − h(δ)(K_N δ +
// m_eff Γ_N δ'). RK4 with 2000 steps per period; the damping ratio from the logarithmic decrement
// of successive maxima, ln(A_k/A_{k+1}) = 2πζ/sqrt(1 − ζ²), against the linearised formula.
double measured_damping_ratio(double gamma_n, double delta0) {
    const double rl = 0.5 * Bidisperse{}.d_large(), rs = 0.5 * Bidisperse{}.d_small();
    const double ml = std::numbers::pi * rl * rl, ms = std::numbers::pi * rs * rs;
    const double meff = ml * ms / (ml + ms), reff = rl * rs / (rl + rs), kn = 2.2;
    auto h = [&](double d) { return std::sqrt(std::max(d, 0.0) * reff); };
    const double f0 = h(delta0) * kn * delta0;
    auto acc = [&](double d, double v) {
        return (f0 - h(d) * (kn * d + meff * gamma_n * v)) / meff;
    };
    const double omega = std::sqrt(1.5 * kn * h(delta0) / meff);
    const double dt = 2.0 * std::numbers::pi / omega / 2000.0;
    double d = 1.01 * delta0, v = 0.0;
    std::vector<double> peaks;
    double prev = d - delta0, prev2 = prev;
    for (int k = 0; k < 2000 * 12 && peaks.size() < 6; ++k) {
        const double k1d = v, k1v = acc(d, v);
        const double k2d = v + 0.5 * dt * k1v, k2v = acc(d + 0.5 * dt * k1d, v + 0.5 * dt * k1v);
        const double k3d = v + 0.5 * dt * k2v, k3v = acc(d + 0.5 * dt * k2d, v + 0.5 * dt * k2v);
        const double k4d = v + dt * k3v, k4v = acc(d + dt * k3d, v + dt * k3v);
        d += dt / 6.0 * (k1d + 2 * k2d + 2 * k3d + k4d);
        v += dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
        const double x = d - delta0;
        if (k >= 2 && prev > prev2 && prev > x && prev > 0) peaks.push_back(prev);
        prev2 = prev, prev = x;
    }
    EXPECT_GE(peaks.size(), 4u);
    const double dec = std::log(peaks[1] / peaks[3]) / 2.0;
    return dec / std::sqrt(4.0 * std::numbers::pi * std::numbers::pi + dec * dec);
}

TEST(Units, HertzDampingRatioMatchesTheLinearisedOscillation) {
    const double rl = 0.5 * Bidisperse{}.d_large(), rs = 0.5 * Bidisperse{}.d_small();
    const double ml = std::numbers::pi * rl * rl, ms = std::numbers::pi * rs * rs;
    const double meff = ml * ms / (ml + ms), reff = rl * rs / (rl + rs);
    // weakly damped (ζ ≈ 0.02-0.1) at two overlaps: ζ ∝ Γ_N δ^(1/4). The 1% displacement and the
    // peak sampling of a discrete time series leave < 1% error.
    for (double delta0 : {1e-3, 1.6e-2})
        for (double gamma_n : {1.0, 4.0}) {
            const double zeta = units::hertz_normal_damping_ratio(gamma_n, 2.2, meff, reff, delta0);
            ASSERT_GT(zeta, 0.01);
            ASSERT_LT(zeta, 0.2);
            EXPECT_NEAR(measured_damping_ratio(gamma_n, delta0) / zeta, 1.0, 0.01)
                << "gamma_n " << gamma_n << " delta0 " << delta0;
        }
    // δ^(1/4): 16× the overlap doubles ζ
    EXPECT_NEAR(units::hertz_normal_damping_ratio(1.0, 2.2, meff, reff, 1.6e-2) /
                    units::hertz_normal_damping_ratio(1.0, 2.2, meff, reff, 1e-3),
                2.0, 1e-12);
    // tangential: spring h K_T, damping h m Γ_T
    EXPECT_NEAR(units::hertz_tangential_damping_ratio(2.0, 1.81, meff, reff, 1e-3),
                2.0 * std::sqrt(1e-3 * reff) * meff /
                    (2.0 * std::sqrt(1.81 * std::sqrt(1e-3 * reff) * meff)),
                1e-15);
}

}  // namespace
}  // namespace grainfork
