#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "analysis/MuIFit.hpp"
#include "tests/analysis/GaussianNoise.hpp"

namespace grainfork::analysis {
namespace {

// μ_1 = 0.28 (the paper's value), μ_2 = 0.6, I_0 = 0.3. μ_2 and I_0 are only determined if the
// data reach past I_0, so I spans 1e-3 … 10 (16 points log-spaced): at I = 10, μ is within 3%
// of μ_2 − μ_1 from μ_2.
constexpr double kMu1 = 0.28, kMu2 = 0.6, kI0 = 0.3;

struct Points {
    std::vector<double> i, mu, sigma;
};

Points make_points(double noise, std::uint64_t seed, bool varying_sigma = false) {
    test::GaussianNoise rng(seed);
    Points p;
    const int n = 16;
    for (int k = 0; k < n; ++k) {
        const double i = 1e-3 * std::pow(1e4, k / double(n - 1));
        const double s = varying_sigma ? noise * (1.0 + k / 5.0) : noise;
        p.i.push_back(i);
        p.sigma.push_back(s);
        p.mu.push_back(mu_of_i(i, kMu1, kMu2, kI0) + s * rng.normal());
    }
    return p;
}

TEST(MuIFit, ModelLimits) {
    EXPECT_NEAR(mu_of_i(1e-12, kMu1, kMu2, kI0), kMu1, 1e-11);
    EXPECT_NEAR(mu_of_i(1e12, kMu1, kMu2, kI0), kMu2, 1e-11);
    EXPECT_DOUBLE_EQ(mu_of_i(kI0, kMu1, kMu2, kI0), 0.5 * (kMu1 + kMu2));
}

TEST(MuIFit, ExactPointsAreRecovered) {
    const Points p = make_points(0.0, 1);
    const MuIFit r = fit_mu_of_i(p.i, p.mu);
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.mu_1, kMu1, 1e-9);
    EXPECT_NEAR(r.mu_2, kMu2, 1e-9);
    EXPECT_NEAR(r.i_0 / kI0, 1.0, 1e-8);
}

// Tolerance: each parameter within 4 of its reported 1-sigma errors (fixed seed) and the error
// bars small enough to make that meaningful. Noise 0.003 on μ is ~1% of μ_2 − μ_1.
TEST(MuIFit, RecoversKnownParametersFromNoisyPoints) {
    const Points p = make_points(0.003, 2024);
    const MuIFit r = fit_mu_of_i(p.i, p.mu);
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.mu_1, kMu1, 4 * r.mu_1_err);
    EXPECT_NEAR(r.mu_2, kMu2, 4 * r.mu_2_err);
    EXPECT_NEAR(r.i_0, kI0, 4 * r.i_0_err);
    EXPECT_LT(r.mu_1_err, 0.01);
    EXPECT_LT(r.mu_2_err, 0.02);
    EXPECT_LT(r.i_0_err, 0.1 * kI0);
    EXPECT_GT(r.r_squared, 0.99);
}

TEST(MuIFit, WeightedFitWithAbsoluteSigmaHasChiSquareNearOne) {
    const Points p = make_points(0.002, 99, true);
    MuIFitOptions o;
    o.absolute_sigma = true;
    const MuIFit r = fit_mu_of_i(p.i, p.mu, p.sigma, o);
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.mu_1, kMu1, 4 * r.mu_1_err);
    EXPECT_NEAR(r.mu_2, kMu2, 4 * r.mu_2_err);
    EXPECT_NEAR(r.i_0, kI0, 4 * r.i_0_err);
    // χ²/13 lies in [0.33, 2.1] with 99% probability for correct weights.
    EXPECT_GT(r.chi2_reduced, 0.33);
    EXPECT_LT(r.chi2_reduced, 2.1);
    // Relative weights: the covariance is rescaled by χ²_red.
    const MuIFit rel = fit_mu_of_i(p.i, p.mu, p.sigma);
    ASSERT_TRUE(rel.ok());
    EXPECT_NEAR(rel.mu_1, r.mu_1, 1e-12);
    EXPECT_NEAR(rel.mu_1_err / r.mu_1_err, std::sqrt(r.chi2_reduced), 1e-9);
}

// As for the relaxation fit: the reported errors are the real scatter over 300 realizations
// (sample-std uncertainty 1/sqrt(598) = 4%; ±25% is a 6-sigma band).
TEST(MuIFit, ReportedErrorsMatchScatterOverRealizations) {
    const int runs = 300;
    double m1 = 0, m2 = 0, mi = 0, q1 = 0, q2 = 0, qi = 0, e1 = 0, e2 = 0, ei = 0;
    for (int k = 0; k < runs; ++k) {
        const Points p = make_points(0.003, 5000 + k);
        const MuIFit r = fit_mu_of_i(p.i, p.mu);
        ASSERT_TRUE(r.ok()) << r.reason;
        m1 += r.mu_1, m2 += r.mu_2, mi += r.i_0;
        q1 += r.mu_1 * r.mu_1, q2 += r.mu_2 * r.mu_2, qi += r.i_0 * r.i_0;
        e1 += r.mu_1_err / runs, e2 += r.mu_2_err / runs, ei += r.i_0_err / runs;
    }
    auto sd = [&](double s, double q) { return std::sqrt((q - s * s / runs) / (runs - 1)); };
    EXPECT_NEAR(sd(m1, q1) / e1, 1.0, 0.25);
    EXPECT_NEAR(sd(m2, q2) / e2, 1.0, 0.25);
    EXPECT_NEAR(sd(mi, qi) / ei, 1.0, 0.25);
}

TEST(MuIFit, DegenerateInputsGiveNoFitWithReason) {
    const Points p = make_points(0.003, 1);
    auto expect_no_fit = [](const MuIFit& r, const std::string& word) {
        EXPECT_EQ(r.status, Status::no_fit);
        EXPECT_NE(r.reason.find(word), std::string::npos) << r.reason;
        EXPECT_TRUE(std::isnan(r.mu_1));
    };
    const std::vector<double> i3(p.i.begin(), p.i.begin() + 3), m3(p.mu.begin(), p.mu.begin() + 3);
    expect_no_fit(fit_mu_of_i(i3, m3), "too few");
    auto bad_i = p.i;
    bad_i[2] = 0.0;
    expect_no_fit(fit_mu_of_i(bad_i, p.mu), "> 0");
    auto nan_mu = p.mu;
    nan_mu[5] = std::numeric_limits<double>::quiet_NaN();
    expect_no_fit(fit_mu_of_i(p.i, nan_mu), "non-finite");
    const std::vector<double> flat(p.i.size(), 0.3);
    expect_no_fit(fit_mu_of_i(p.i, flat), "does not vary");
    auto bad_sigma = p.sigma;
    bad_sigma[0] = -1.0;
    expect_no_fit(fit_mu_of_i(p.i, p.mu, bad_sigma), "sigma");
    const std::vector<double> same_i(p.i.size(), 1e-3);
    expect_no_fit(fit_mu_of_i(same_i, p.mu), "same I");
}

TEST(MuIFit, MismatchedLengthsAreAProgrammerError) {
    const std::vector<double> a(5, 0.1), b(4, 0.3);
    EXPECT_THROW(fit_mu_of_i(a, b), std::invalid_argument);
    EXPECT_THROW(fit_mu_of_i(a, a, b), std::invalid_argument);
}

// Which parameters the data constrain: the whole range (1e-3 … 10 around I_0 = 0.3) all three;
// points far below I_0 (as the paper's loading table alone, I ≤ 2.6e-3) only μ_1; points far
// above only μ_2. The formal errors alone would not say so: an extrapolated I_0 can come with
// a modest error bar.
TEST(MuIFit, ReportsWhichParametersTheDataConstrain) {
    const Points all = make_points(0.003, 2024);
    const MuIFit full = fit_mu_of_i(all.i, all.mu);
    ASSERT_TRUE(full.ok()) << full.reason;
    EXPECT_TRUE(full.mu_1_constrained && full.mu_2_constrained && full.i_0_constrained);
    EXPECT_EQ(full.i_min, all.i.front());
    EXPECT_EQ(full.i_max, all.i.back());

    auto subset = [&](double lo, double hi) {
        Points p;
        for (int k = 0; k < 12; ++k) {
            const double i = lo * std::pow(hi / lo, k / 11.0);
            p.i.push_back(i);
            p.mu.push_back(mu_of_i(i, kMu1, kMu2, kI0) + 1e-4 * std::sin(7.0 * k));
        }
        return fit_mu_of_i(p.i, p.mu);
    };
    // far below I_0 the fit usually does not converge (I_0 runs away); if it does, only μ_1
    // may be flagged (the noise-free case below converges)
    const MuIFit low = subset(5e-5, 3e-3);
    if (low.ok()) {
        EXPECT_FALSE(low.mu_2_constrained) << low.mu_2 << " +- " << low.mu_2_err;
        EXPECT_FALSE(low.i_0_constrained) << low.i_0 << " +- " << low.i_0_err;
    } else {
        EXPECT_FALSE(low.mu_1_constrained || low.mu_2_constrained || low.i_0_constrained);
    }
    const MuIFit high = subset(2.0, 50.0);
    ASSERT_TRUE(high.ok()) << high.reason;
    EXPECT_FALSE(high.mu_1_constrained) << high.mu_1 << " +- " << high.mu_1_err;
    EXPECT_TRUE(high.mu_2_constrained) << high.mu_2 << " +- " << high.mu_2_err;
    EXPECT_FALSE(high.i_0_constrained);
    // a parameter outside the data's regime but with a tiny error is still not constrained
    MuIFitOptions loose;
    loose.max_relative_error = 1e9;
    const Points p = make_points(0.0, 1);
    std::vector<double> i(p.i.begin(), p.i.begin() + 6), mu(p.mu.begin(), p.mu.begin() + 6);
    const MuIFit r = fit_mu_of_i(i, mu, {}, loose);  // I ≤ 1.2e-2 ≪ I_0 = 0.3, no noise
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_TRUE(r.mu_1_constrained);
    EXPECT_FALSE(r.mu_2_constrained);
    EXPECT_FALSE(r.i_0_constrained);
}

}  // namespace
}  // namespace grainfork::analysis
