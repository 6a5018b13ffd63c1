#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "analysis/ShearCurve.hpp"

namespace grainfork::analysis {
namespace {

TEST(ShearCurve, InertialNumber) {
    // MODEL.md §1: I = γ̇ d̄ sqrt(ρ/P); γ̇ = 5.25e-7, P = 1e-4 → 5.25e-5 (the paper labels it ~1e-4).
    EXPECT_NEAR(inertial_number(5.25e-7, 1.0, 1.0, 1e-4), 5.25e-5, 1e-18);
    EXPECT_NEAR(inertial_number(-2.0, 0.5, 4.0, 16.0), 0.5, 1e-15);  // |γ̇|·d·sqrt(ρ/P)
    EXPECT_TRUE(std::isnan(inertial_number(1e-6, 1.0, 1.0, 0.0)));
}

struct Series {
    std::vector<double> strain, tau, p, syy, z, phi;
    ShearCurve curve() const { return {strain, tau, p, syy, z, phi}; }
};

// Samples at γ = 0, 0.025, …, 0.3 (13 points). τ rises to a peak at γ = 0.05 and then settles;
// in the stationary window [0.15, 0.3] (γ = 0.15, 0.175, …, 0.3: 7 samples) the ratio τ/σ_yy is
// set by hand to {0.28, 0.30, 0.26, 0.28, 0.29, 0.27, 0.28}: mean 1.96/7 = 0.28, squared
// deviations 0 + 4e-4 + 4e-4 + 0 + 1e-4 + 1e-4 + 0 = 1e-3, sample std sqrt(1e-3/6).
Series make_series() {
    Series s;
    const double syy = 1e-4;
    const std::vector<double> mu{0.0,  0.35, 0.45, 0.4,  0.33, 0.31, 0.28,
                                 0.30, 0.26, 0.28, 0.29, 0.27, 0.28};
    for (std::size_t k = 0; k < mu.size(); ++k) {
        s.strain.push_back(0.025 * static_cast<double>(k));
        s.tau.push_back(mu[k] * syy);
        s.syy.push_back(syy);
        s.p.push_back(1.1e-4 + 1e-6 * static_cast<double>(k));
        s.z.push_back(3.8 - 0.1 * static_cast<double>(k));
        s.phi.push_back(0.84 - 0.001 * static_cast<double>(k));
    }
    s.strain.back() = 0.30000000000000004;  // accumulated strain overshooting 0.3 by rounding
    return s;
}

TEST(ShearCurve, PeakEndAndStationaryFeatures) {
    const Series s = make_series();
    const ShearCurveFeatures f = shear_curve_features(s.curve());
    ASSERT_TRUE(f.ok()) << f.reason;
    EXPECT_EQ(f.peak_index, 2u);
    EXPECT_DOUBLE_EQ(f.peak_tau, 0.45e-4);
    EXPECT_DOUBLE_EQ(f.peak_strain, 0.05);
    EXPECT_DOUBLE_EQ(f.peak_z, 3.6);
    EXPECT_DOUBLE_EQ(f.peak_phi, 0.838);
    EXPECT_DOUBLE_EQ(f.peak_pressure, 1.12e-4);
    EXPECT_DOUBLE_EQ(f.end_z, 3.8 - 1.2);
    EXPECT_DOUBLE_EQ(f.end_phi, 0.84 - 0.012);
    EXPECT_DOUBLE_EQ(f.end_tau, 0.28e-4);
    ASSERT_EQ(f.stationary_status, Status::ok) << f.stationary_reason;
    EXPECT_EQ(f.stationary_count, 7u);
    EXPECT_NEAR(f.stationary_mu, 0.28, 1e-14);
    EXPECT_NEAR(f.stationary_mu_std, std::sqrt(1e-3 / 6), 1e-14);
    // the start (γ = 0) and the means over the stationary window (k = 6 … 12)
    EXPECT_EQ(f.start_strain, 0.0);
    EXPECT_DOUBLE_EQ(f.start_z, 3.8);
    EXPECT_DOUBLE_EQ(f.start_phi, 0.84);
    EXPECT_DOUBLE_EQ(f.start_pressure, 1.1e-4);
    EXPECT_EQ(f.start_tau, 0.0);
    EXPECT_NEAR(f.stationary_z, 3.8 - 0.9, 1e-14);
    EXPECT_NEAR(f.stationary_phi, 0.84 - 0.009, 1e-14);
    EXPECT_NEAR(f.stationary_pressure, 1.1e-4 + 9e-6, 1e-18);
}

TEST(ShearCurve, ConfigurableWindowAndMissingColumns) {
    Series s = make_series();
    s.z.clear();
    s.phi.clear();
    s.tau[3] = kNaN;
    ShearCurveOptions o;
    o.stationary_begin = 0.25;  // γ = 0.25, 0.275, 0.3: ratios 0.29, 0.27, 0.28
    const ShearCurveFeatures f = shear_curve_features(s.curve(), o);
    ASSERT_TRUE(f.ok());
    EXPECT_TRUE(std::isnan(f.peak_z));
    EXPECT_TRUE(std::isnan(f.stationary_z));
    EXPECT_TRUE(std::isnan(f.start_phi));
    EXPECT_EQ(f.stationary_count, 3u);
    EXPECT_NEAR(f.stationary_mu, 0.28, 1e-14);
    EXPECT_NEAR(f.stationary_mu_std, 0.01, 1e-14);
}

TEST(ShearCurve, DegenerateCurves) {
    const Series empty;
    const ShearCurveFeatures e = shear_curve_features(empty.curve());
    EXPECT_EQ(e.status, Status::no_fit);
    EXPECT_FALSE(e.reason.empty());
    EXPECT_EQ(e.stationary_status, Status::no_fit);

    Series s = make_series();
    s.strain.resize(4);  // stops at γ = 0.075: no stationary stage
    s.tau.resize(4), s.p.resize(4), s.syy.resize(4), s.z.resize(4), s.phi.resize(4);
    const ShearCurveFeatures f = shear_curve_features(s.curve());
    EXPECT_TRUE(f.ok());
    EXPECT_EQ(f.stationary_status, Status::no_fit);
    EXPECT_FALSE(f.stationary_reason.empty());
    EXPECT_TRUE(std::isnan(f.stationary_mu));

    Series bad = make_series();
    bad.p.pop_back();
    EXPECT_THROW(shear_curve_features(bad.curve()), std::invalid_argument);
}

}  // namespace
}  // namespace grainfork::analysis
