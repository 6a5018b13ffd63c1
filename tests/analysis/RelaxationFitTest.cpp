#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "analysis/RelaxationFit.hpp"
#include "tests/analysis/GaussianNoise.hpp"

namespace grainfork::analysis {
namespace {

struct Curve {
    std::vector<double> t, sigma;
};

// A relaxation test as recorded: the starting state at t = 0, then n log-spaced times from
// t_min to t_max (the paper's T_r = 5.7e3), σ = model + Gaussian noise of std `noise`.
Curve make_curve(double sigma_0, double sigma_c, double beta, double iota, double noise,
                 std::uint64_t seed, int n = 150, double t_min = 0.1, double t_max = 5.7e3) {
    test::GaussianNoise rng(seed);
    Curve c;
    c.t.push_back(0.0);
    c.sigma.push_back(sigma_0);  // σ_0 is the recorded starting stress (noise-free by definition)
    for (int k = 0; k < n; ++k) {
        const double t = t_min * std::pow(t_max / t_min, k / double(n - 1));
        c.t.push_back(t);
        c.sigma.push_back(relaxation_model(t, sigma_0, sigma_c, beta, iota) + noise * rng.normal());
    }
    return c;
}

// ∫₀^∞ exp(−(t/ι)^β) dt by Simpson's rule after t = ι e^s (independent of the Gamma formula).
double integrate_kww(double iota, double beta) {
    const double a = -40.0, b = 8.0;
    const int m = 200000;
    const double h = (b - a) / m;
    double sum = 0.0;
    for (int k = 0; k <= m; ++k) {
        const double s = a + k * h;
        const double f = std::exp(-std::exp(beta * s)) * std::exp(s);
        sum += f * ((k == 0 || k == m) ? 1.0 : (k % 2 ? 4.0 : 2.0));
    }
    return iota * sum * h / 3.0;
}

void expect_no_fit(const RelaxationFit& r) {
    EXPECT_EQ(r.status, Status::no_fit);
    EXPECT_FALSE(r.reason.empty());
    EXPECT_TRUE(std::isnan(r.beta));
    EXPECT_TRUE(std::isnan(r.sigma_c));
    EXPECT_TRUE(std::isnan(r.t_star));
}

TEST(RelaxationFit, ExactCurveIsRecoveredToSolverPrecision) {
    // No noise: the only error left is the optimiser's stopping tolerance (1e-12 relative).
    for (double beta : {0.6, 1.0, 1.8, 4.0}) {
        const Curve c = make_curve(1e-4, 3e-5, beta, 40.0, 0.0, 1);
        const RelaxationFit r = fit_relaxation(c.t, c.sigma);
        ASSERT_TRUE(r.ok()) << r.reason;
        EXPECT_NEAR(r.sigma_c / 3e-5, 1.0, 1e-7) << "beta " << beta;
        EXPECT_NEAR(r.beta / beta, 1.0, 1e-7);
        EXPECT_NEAR(r.iota / 40.0, 1.0, 1e-7);
        EXPECT_GT(r.r_squared, 1.0 - 1e-12);
    }
}

// Noise tolerances: a fit parameter is accepted within 4 of its own reported 1-sigma errors
// (two-sided probability 6e-5 for a Gaussian estimate, and the seed is fixed, so this is a
// deterministic check) AND the error bar itself must be small (the data are informative), so a
// huge error bar cannot make the first check vacuous.
TEST(RelaxationFit, RecoversCompressedExponential) {
    // Pressure-like: σ_0 = 1e-4 relaxing to σ_c = 3e-5, β = 1.8, ι* = 80; noise 1% of σ_0 − σ_c.
    const double s0 = 1e-4, sc = 3e-5, beta = 1.8, iota = 80.0, noise = 7e-7;
    const Curve c = make_curve(s0, sc, beta, iota, noise, 20260101);
    const RelaxationFit r = fit_relaxation(c.t, c.sigma);
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.sigma_c, sc, 4 * r.sigma_c_err);
    EXPECT_NEAR(r.beta, beta, 4 * r.beta_err);
    EXPECT_NEAR(r.iota, iota, 4 * r.iota_err);
    EXPECT_LT(r.sigma_c_err, 0.01 * sc);
    EXPECT_LT(r.beta_err, 0.05 * beta);
    EXPECT_LT(r.iota_err, 0.03 * iota);
    const double t_star_true = iota / beta * std::tgamma(1.0 / beta);
    EXPECT_NEAR(r.t_star, t_star_true, 4 * r.t_star_err);
    // The residual RMS estimates the noise (150 points: ±6% at 1 sigma; allow 20%).
    EXPECT_NEAR(r.rms / noise, 1.0, 0.2);
    EXPECT_GT(r.r_squared, 0.99);
}

TEST(RelaxationFit, RecoversStretchedExponential) {
    // Shear-stress-like: τ_0 = 3e-5 relaxing to 2e-6 with β = 0.6, ι* = 20 (the slow tail needs
    // the full record: at T_r = 285 ι*, exp(−285^0.6) ≈ 1e-13).
    const double s0 = 3e-5, sc = 2e-6, beta = 0.6, iota = 20.0, noise = 2.8e-7;
    const Curve c = make_curve(s0, sc, beta, iota, noise, 777);
    const RelaxationFit r = fit_relaxation(c.t, c.sigma);
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.sigma_c, sc, 4 * r.sigma_c_err);
    EXPECT_NEAR(r.beta, beta, 4 * r.beta_err);
    EXPECT_NEAR(r.iota, iota, 4 * r.iota_err);
    EXPECT_LT(r.sigma_c_err, 0.05 * sc);
    EXPECT_LT(r.beta_err, 0.05 * beta);
    EXPECT_LT(r.iota_err, 0.1 * iota);
    EXPECT_NEAR(r.t_star, iota / beta * std::tgamma(1.0 / beta), 4 * r.t_star_err);
}

TEST(RelaxationFit, NegativeShearStressRelaxingTowardsZeroIsADecay) {
    const Curve c = make_curve(-3e-5, -1e-6, 1.5, 30.0, 1e-7, 5);
    const RelaxationFit r = fit_relaxation(c.t, c.sigma);
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.beta, 1.5, 4 * r.beta_err);
    EXPECT_NEAR(r.sigma_c, -1e-6, 4 * r.sigma_c_err);
}

TEST(RelaxationFit, TStarIsTheIntegralOfTheFittedCurve) {
    const Curve c = make_curve(1e-4, 3e-5, 1.8, 80.0, 7e-7, 3);
    const RelaxationFit r = fit_relaxation(c.t, c.sigma);
    ASSERT_TRUE(r.ok()) << r.reason;
    // Same formula, same operations: agreement to rounding.
    EXPECT_NEAR(r.t_star, r.iota / r.beta * std::tgamma(1.0 / r.beta), 1e-12 * r.t_star);
    EXPECT_DOUBLE_EQ(relaxation_time(r.iota, r.beta), r.t_star);
    // Against direct quadrature (Simpson, 2e5 intervals in ln t: error far below 1e-8).
    for (double beta : {0.6, 1.0, 1.8, 3.0})
        EXPECT_NEAR(relaxation_time(80.0, beta) / integrate_kww(80.0, beta), 1.0, 1e-8)
            << "beta " << beta;
    EXPECT_NEAR(relaxation_time(5.0, 1.0), 5.0, 1e-13);  // exponential: t* = ι*
}

TEST(RelaxationFit, TStarUncertaintyMatchesFiniteDifferencePropagation) {
    const Curve c = make_curve(1e-4, 3e-5, 0.8, 50.0, 7e-7, 11);
    const RelaxationFit r = fit_relaxation(c.t, c.sigma);
    ASSERT_TRUE(r.ok()) << r.reason;
    // g = ∇t*(σ_c, β, ι) by central differences; σ_t*² = gᵀ C g.
    const double hb = 1e-6 * r.beta, hi = 1e-6 * r.iota;
    const Eigen::Vector3d g(
        0.0,
        (relaxation_time(r.iota, r.beta + hb) - relaxation_time(r.iota, r.beta - hb)) / (2 * hb),
        (relaxation_time(r.iota + hi, r.beta) - relaxation_time(r.iota - hi, r.beta)) / (2 * hi));
    EXPECT_NEAR(r.t_star_err, std::sqrt(g.dot(r.covariance * g)), 1e-5 * r.t_star_err);
}

TEST(RelaxationFit, StressUnitsDoNotChangeShapeParameters) {
    Curve c = make_curve(1e-4, 3e-5, 1.8, 80.0, 7e-7, 9);
    const RelaxationFit a = fit_relaxation(c.t, c.sigma);
    for (double& s : c.sigma) s *= 1000.0;
    const RelaxationFit b = fit_relaxation(c.t, c.sigma);
    ASSERT_TRUE(a.ok() && b.ok());
    // The fit works on stress scaled by its own amplitude: only rounding differs.
    EXPECT_NEAR(b.beta / a.beta, 1.0, 1e-8);
    EXPECT_NEAR(b.iota / a.iota, 1.0, 1e-8);
    EXPECT_NEAR(b.sigma_c / (1000 * a.sigma_c), 1.0, 1e-8);
    EXPECT_NEAR(b.sigma_c_err / (1000 * a.sigma_c_err), 1.0, 1e-6);
}

// The reported 1-sigma errors are the actual scatter of the estimates: refit 200 independent
// noisy curves and compare the sample standard deviation of each parameter with the mean
// reported error. The sample std of 200 draws is uncertain by 1/sqrt(2·199) = 5%, so ±25% is a
// 5-sigma band; a wrong covariance formula (e.g. a missing s² or a factor 2) fails it.
TEST(RelaxationFit, ReportedErrorsMatchScatterOverRealizations) {
    const int runs = 200;
    std::vector<double> beta, iota, sc;
    double beta_err = 0, iota_err = 0, sc_err = 0;
    for (int i = 0; i < runs; ++i) {
        const Curve c = make_curve(1e-4, 3e-5, 1.8, 80.0, 7e-7, 1000 + i);
        const RelaxationFit r = fit_relaxation(c.t, c.sigma);
        ASSERT_TRUE(r.ok()) << r.reason;
        beta.push_back(r.beta), iota.push_back(r.iota), sc.push_back(r.sigma_c);
        beta_err += r.beta_err / runs, iota_err += r.iota_err / runs,
            sc_err += r.sigma_c_err / runs;
    }
    auto sd = [](const std::vector<double>& v) {
        double m = 0;
        for (double x : v) m += x / v.size();
        double s = 0;
        for (double x : v) s += (x - m) * (x - m);
        return std::sqrt(s / (v.size() - 1));
    };
    EXPECT_NEAR(sd(beta) / beta_err, 1.0, 0.25);
    EXPECT_NEAR(sd(iota) / iota_err, 1.0, 0.25);
    EXPECT_NEAR(sd(sc) / sc_err, 1.0, 0.25);
}

TEST(RelaxationFit, DegenerateInputsGiveNoFitWithReason) {
    const Curve good = make_curve(1e-4, 3e-5, 1.8, 80.0, 7e-7, 4);
    {  // too few points
        const std::vector<double> t(good.t.begin(), good.t.begin() + 7);
        const std::vector<double> s(good.sigma.begin(), good.sigma.begin() + 7);
        const RelaxationFit r = fit_relaxation(t, s);
        expect_no_fit(r);
        EXPECT_NE(r.reason.find("too few"), std::string::npos) << r.reason;
    }
    {  // NaN
        Curve c = good;
        c.sigma[40] = std::numeric_limits<double>::quiet_NaN();
        const RelaxationFit r = fit_relaxation(c.t, c.sigma);
        expect_no_fit(r);
        EXPECT_NE(r.reason.find("non-finite"), std::string::npos) << r.reason;
    }
    {  // flat
        const std::vector<double> s(good.t.size(), 1e-4);
        const RelaxationFit r = fit_relaxation(good.t, s);
        expect_no_fit(r);
        EXPECT_NE(r.reason.find("flat"), std::string::npos) << r.reason;
    }
    {  // no relaxation: noise around a constant
        test::GaussianNoise rng(8);
        std::vector<double> s;
        for (std::size_t k = 0; k < good.t.size(); ++k) s.push_back(1e-4 + 1e-7 * rng.normal());
        const RelaxationFit r = fit_relaxation(good.t, s);
        expect_no_fit(r);
        EXPECT_NE(r.reason.find("noise"), std::string::npos) << r.reason;
    }
    {  // monotonic increase
        std::vector<double> s;
        for (double t : good.t) s.push_back(1e-4 + 1e-8 * t);
        const RelaxationFit r = fit_relaxation(good.t, s);
        expect_no_fit(r);
        EXPECT_NE(r.reason.find("grows"), std::string::npos) << r.reason;
    }
    {  // an exponential-like rise to a plateau is not a relaxation either
        const Curve c = make_curve(3e-5, 1e-4, 1.0, 50.0, 1e-7, 2);
        const RelaxationFit r = fit_relaxation(c.t, c.sigma);
        expect_no_fit(r);
    }
    {  // times out of order
        Curve c = good;
        std::swap(c.t[10], c.t[11]);
        const RelaxationFit r = fit_relaxation(c.t, c.sigma);
        expect_no_fit(r);
        EXPECT_NE(r.reason.find("increasing"), std::string::npos) << r.reason;
    }
    {  // relaxation barely started within the record: σ_c would be extrapolated
        const Curve c = make_curve(1e-4, 3e-5, 1.0, 1e5, 1e-8, 6);
        const RelaxationFit r = fit_relaxation(c.t, c.sigma);
        expect_no_fit(r);
    }
    {  // a step down at once, then flat: no timescale between samples to determine
        std::vector<double> s(good.t.size(), 3e-5);
        s[0] = 1e-4;
        const RelaxationFit r = fit_relaxation(good.t, s);
        expect_no_fit(r);
    }
}

TEST(RelaxationFit, MismatchedLengthsAreAProgrammerError) {
    const std::vector<double> t{0, 1, 2}, s{1, 2};
    EXPECT_THROW(fit_relaxation(t, s), std::invalid_argument);
    EXPECT_THROW(residual_stress(t, s), std::invalid_argument);
    EXPECT_THROW(analyze_relaxation(t, s), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// The paper's definition: σ_c the final-window mean, β and ι* fitted with σ_c fixed.

TEST(ResidualStress, IsTheMeanOfTheSecondHalfOfTheRecordWithItsStandardError) {
    // 0, 1, ..., 20: the window t >= 10 holds the 11 samples 10..20.
    std::vector<double> t, s;
    for (int k = 0; k <= 20; ++k) t.push_back(k), s.push_back(k % 2 ? 3.0 : 1.0);
    const ResidualStress r = residual_stress(t, s);
    EXPECT_EQ(r.samples, 11u);
    EXPECT_EQ(r.window_begin, 10.0);
    // 10, 12, ..., 20 give 1 (six samples), 11, ..., 19 give 3 (five): mean 21/11
    EXPECT_DOUBLE_EQ(r.value, 21.0 / 11.0);
    double ss = 0;
    for (int k = 10; k <= 20; ++k) ss += (s[k] - r.value) * (s[k] - r.value);
    EXPECT_DOUBLE_EQ(r.scatter, std::sqrt(ss / 10.0));
    EXPECT_DOUBLE_EQ(r.err, r.scatter / std::sqrt(11.0));
    // the window is in time, measured from the first sample
    for (double& x : t) x += 100.0;
    EXPECT_DOUBLE_EQ(residual_stress(t, s).value, r.value);
}

TEST(ResidualStress, ShortRecordsAreWidenedAndNonFiniteSamplesSkipped) {
    // log-spaced: only the last sample lies in [T/2, T]; the window takes the last three
    const std::vector<double> t{0, 1, 10, 100, 1000}, s{5, 4, 3, 2, 1};
    const ResidualStress r = residual_stress(t, s);
    EXPECT_EQ(r.samples, 3u);
    EXPECT_DOUBLE_EQ(r.value, 2.0);
    EXPECT_EQ(r.window_begin, 10.0);
    const std::vector<double> one_t{0}, one_s{7};
    const ResidualStress one = residual_stress(one_t, one_s);
    EXPECT_EQ(one.value, 7.0);  // finite for any readable record
    EXPECT_TRUE(std::isnan(one.err));
    std::vector<double> with_nan = s;
    with_nan[4] = std::numeric_limits<double>::quiet_NaN();
    EXPECT_DOUBLE_EQ(residual_stress(t, with_nan).value, 2.5);
    EXPECT_TRUE(std::isnan(residual_stress(std::vector<double>{}, std::vector<double>{}).value));
}

// Tolerances of the synthetic records below: β within 2% (the requirement; at 0.5%
// noise its 1-sigma error is ~0.3%, so this is a >5-sigma band), σ_c within 3 of its own
// standard errors (a fixed seed makes the check deterministic; 1-sigma would fail one seed in
// three) with the error itself small, t* within 4 of its errors and 2%.
void expect_recovered(const RelaxationAnalysis& r, double sigma_c, double beta, double iota) {
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.beta / beta, 1.0, 0.02);
    EXPECT_NEAR(r.sigma_c(), sigma_c, 3 * r.residual.err);
    EXPECT_GT(r.residual.err, 0.0);
    EXPECT_LT(r.residual.err, 0.01 * std::abs(r.sigma_0 - sigma_c));
    const double t_star = relaxation_time(iota, beta);
    EXPECT_NEAR(r.t_star, t_star, 4 * r.t_star_err);
    EXPECT_NEAR(r.t_star / t_star, 1.0, 0.02);
    EXPECT_NEAR(r.iota, iota, 4 * r.iota_err);
    EXPECT_TRUE(r.finished);
    EXPECT_GT(r.r_squared, 0.99);
}

TEST(Relaxation, RecoversCompressedExponentialWithResidualStress) {
    // pressure-like: 1e-4 relaxing to 3e-5, β = 2.2, ι* = 150 (t* = 133 ≪ T_r = 5.7e3), noise
    // 0.5% of the amplitude
    const double s0 = 1e-4, sc = 3e-5, beta = 2.2, iota = 150.0;
    for (std::uint64_t seed : {1u, 2u, 3u}) {
        const Curve c = make_curve(s0, sc, beta, iota, 3.5e-7, seed);
        expect_recovered(analyze_relaxation(c.t, c.sigma), sc, beta, iota);
    }
}

TEST(Relaxation, RecoversStretchedExponential) {
    // shear-stress-like: 3e-5 relaxing to 2e-6 with β = 0.6, ι* = 20 (t* = 30)
    const double s0 = 3e-5, sc = 2e-6, beta = 0.6, iota = 20.0;
    for (std::uint64_t seed : {4u, 5u, 6u}) {
        const Curve c = make_curve(s0, sc, beta, iota, 1.4e-7, seed);
        expect_recovered(analyze_relaxation(c.t, c.sigma), sc, beta, iota);
    }
}

TEST(Relaxation, ExactCurveGivesTheModelParameters) {
    for (double beta : {1.0, 1.8, 4.0}) {
        const Curve c = make_curve(1e-4, 3e-5, beta, 40.0, 0.0, 1);
        const RelaxationAnalysis r = analyze_relaxation(c.t, c.sigma);
        ASSERT_TRUE(r.ok()) << r.reason;
        // past T_r/2 = 71 ι* a decay with β >= 1 is σ_c to rounding
        EXPECT_NEAR(r.sigma_c() / 3e-5, 1.0, 1e-12) << "beta " << beta;
        EXPECT_NEAR(r.beta / beta, 1.0, 1e-7);
        EXPECT_NEAR(r.iota / 40.0, 1.0, 1e-7);
        // and the free fit, reported alongside, agrees
        ASSERT_TRUE(r.free.ok()) << r.free.reason;
        EXPECT_NEAR(r.free.beta / beta, 1.0, 1e-7);
    }
    // β = 0.6: exp(−71^0.6) = 3e-6 of the amplitude is left at T_r/2, so the window mean lies
    // that much above the asymptote (it is the mean of the model over the window, by definition)
    // and the fixed-σ_c fit absorbs it: β and ι* off by a few 1e-6, no more.
    const Curve c = make_curve(1e-4, 3e-5, 0.6, 40.0, 0.0, 1);
    const RelaxationAnalysis r = analyze_relaxation(c.t, c.sigma);
    ASSERT_TRUE(r.ok()) << r.reason;
    double window = 0;
    for (std::size_t k = c.t.size() - r.residual.samples; k < c.t.size(); ++k)
        window += c.sigma[k] / r.residual.samples;
    EXPECT_NEAR(r.sigma_c(), window, 1e-15);
    EXPECT_GT(r.sigma_c(), 3e-5);
    EXPECT_NEAR(r.beta / 0.6, 1.0, 1e-5);
    EXPECT_NEAR(r.iota / 40.0, 1.0, 1e-5);
}

TEST(Relaxation, ReportedErrorsMatchScatterOverRealizations) {
    // as for the free fit: 200 noisy curves, sample std of each estimate vs the mean reported
    // error, ±25% (5-sigma of the std's own sampling error)
    const int runs = 200;
    std::vector<double> beta, iota, t_star;
    double beta_err = 0, iota_err = 0, t_star_err = 0;
    for (int i = 0; i < runs; ++i) {
        const Curve c = make_curve(1e-4, 3e-5, 1.8, 80.0, 2e-6, 5000 + i);
        const RelaxationAnalysis r = analyze_relaxation(c.t, c.sigma);
        ASSERT_TRUE(r.ok()) << r.reason;
        beta.push_back(r.beta), iota.push_back(r.iota), t_star.push_back(r.t_star);
        beta_err += r.beta_err / runs, iota_err += r.iota_err / runs;
        t_star_err += r.t_star_err / runs;
    }
    auto sd = [](const std::vector<double>& v) {
        double m = 0;
        for (double x : v) m += x / v.size();
        double s = 0;
        for (double x : v) s += (x - m) * (x - m);
        return std::sqrt(s / (v.size() - 1));
    };
    // the errors include the standard error of the fixed σ_c (without it, ι*'s scatter is
    // 1.34× its reported error at this noise)
    EXPECT_NEAR(sd(beta) / beta_err, 1.0, 0.25);
    EXPECT_NEAR(sd(iota) / iota_err, 1.0, 0.25);
    EXPECT_NEAR(sd(t_star) / t_star_err, 1.0, 0.25);
}

TEST(Relaxation, TStarUncertaintyMatchesFiniteDifferencePropagation) {
    const Curve c = make_curve(1e-4, 3e-5, 0.8, 50.0, 7e-7, 11);
    const RelaxationAnalysis r = analyze_relaxation(c.t, c.sigma);
    ASSERT_TRUE(r.ok()) << r.reason;
    const double hb = 1e-6 * r.beta, hi = 1e-6 * r.iota;
    const Eigen::Vector2d g(
        (relaxation_time(r.iota, r.beta + hb) - relaxation_time(r.iota, r.beta - hb)) / (2 * hb),
        (relaxation_time(r.iota + hi, r.beta) - relaxation_time(r.iota - hi, r.beta)) / (2 * hi));
    EXPECT_NEAR(r.t_star_err, std::sqrt(g.dot(r.covariance * g)), 1e-5 * r.t_star_err);
    EXPECT_DOUBLE_EQ(r.t_star, relaxation_time(r.iota, r.beta));
}

TEST(Relaxation, RisingRecordIsNoDecayWithAFiniteResidualStress) {
    // a pressure that rises to a plateau (as at fixed box after a slight unloading)
    const Curve c = make_curve(3e-5, 4e-5, 1.0, 50.0, 1e-7, 2);
    const RelaxationAnalysis r = analyze_relaxation(c.t, c.sigma);
    EXPECT_EQ(r.status, RelaxationStatus::no_decay);
    EXPECT_STREQ(to_string(r.status), "no_decay");
    EXPECT_NE(r.reason.find("no significant decay"), std::string::npos) << r.reason;
    EXPECT_NEAR(r.sigma_c(), 4e-5, 4 * r.residual.err);
    EXPECT_TRUE(std::isfinite(r.residual.err));
    EXPECT_TRUE(std::isnan(r.beta) && std::isnan(r.iota) && std::isnan(r.t_star));
    EXPECT_FALSE(r.finished);
    EXPECT_EQ(r.sigma_0, 3e-5);
}

TEST(Relaxation, FlatNoisyRecordIsNoDecay) {
    test::GaussianNoise rng(8);
    const Curve good = make_curve(1e-4, 3e-5, 1.8, 80.0, 0.0, 4);
    std::vector<double> s;
    for (std::size_t k = 0; k < good.t.size(); ++k) s.push_back(1e-4 + 1e-7 * rng.normal());
    s[0] = 1e-4;
    const RelaxationAnalysis r = analyze_relaxation(good.t, s);
    EXPECT_EQ(r.status, RelaxationStatus::no_decay) << r.reason;
    EXPECT_NEAR(r.sigma_c(), 1e-4, 4e-7);
}

TEST(Relaxation, ARecordThatMovesAwayFromItsResidualStressFirstIsNoFit) {
    // As the shear stress of a relaxation from the isotropic packing (gamma = 0 of the N = 2000
    // run): 2.02e-6 at t = 0, a fast fall to 1.69e-6 by t ~ 0.3, then a slow rise to sigma_c =
    // 1.90e-6. |sigma_0| - |sigma_c| is far above the noise, but no decay from sigma_0 to
    // sigma_c describes the record (the best one has R^2 < 0).
    const Curve grid = make_curve(1.0, 0.0, 1.0, 1.0, 0.0, 1, 180, 1.4e-3);  // as the run samples
    std::vector<double> s;
    test::GaussianNoise rng(31);
    for (double t : grid.t)
        s.push_back(1.90e-6 + 0.12e-6 * std::exp(-t / 0.05) -
                    0.24e-6 * (1.0 - std::exp(-t / 0.05)) * std::exp(-std::sqrt(t / 20.0)) +
                    (t > 0.0 ? 1e-9 * rng.normal() : 0.0));
    const RelaxationAnalysis r = analyze_relaxation(grid.t, s);
    EXPECT_EQ(r.status, RelaxationStatus::no_fit) << r.reason << " R^2 " << r.r_squared;
    EXPECT_NE(r.reason.find("no better than its mean"), std::string::npos) << r.reason;
    EXPECT_TRUE(std::isnan(r.beta) && std::isnan(r.t_star));
    EXPECT_NEAR(r.sigma_c(), 1.9e-6, 2e-8);  // the residual stress stays
    RelaxationOptions lax;
    lax.min_r_squared = -1e9;  // the rule alone decides: without it the fit is accepted
    EXPECT_EQ(analyze_relaxation(grid.t, s, lax).status, RelaxationStatus::ok);
}

TEST(Relaxation, SignificanceIsMeasuredInStandardErrorsOfTheResidualStress) {
    // a decay of 2e-7 with window noise 1e-7 (standard error ~3e-8 over ~9 samples): about 6
    // standard errors, a decay at the default 3, none when 10 are required
    const Curve c = make_curve(1e-4, 1e-4 - 2e-7, 1.0, 30.0, 1e-7, 21);
    const RelaxationAnalysis r = analyze_relaxation(c.t, c.sigma);
    const double z = (c.sigma[0] - r.sigma_c()) / r.residual.err;
    ASSERT_GT(z, 3.5);
    ASSERT_LT(z, 9.5);
    EXPECT_NE(r.status, RelaxationStatus::no_decay) << r.reason;
    RelaxationOptions strict;
    strict.significance = 10.0;
    EXPECT_EQ(analyze_relaxation(c.t, c.sigma, strict).status, RelaxationStatus::no_decay);
}

TEST(Relaxation, NegativeShearStressRelaxingTowardsZeroIsADecay) {
    const Curve c = make_curve(-3e-5, -1e-6, 1.5, 30.0, 1e-7, 5);
    const RelaxationAnalysis r = analyze_relaxation(c.t, c.sigma);
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.beta / 1.5, 1.0, 0.02);
    EXPECT_NEAR(r.sigma_c(), -1e-6, 3 * r.residual.err);
}

TEST(Relaxation, DecayNotFinishedWithinTheRecordIsFlaggedNotDropped) {
    // ι* = 1500 of T_r = 5.7e3: t* = 1330 > T_r/10. The final window still decays, so σ_c is
    // above the true asymptote, but the fit and its values are reported, flagged unfinished.
    const Curve c = make_curve(1e-4, 3e-5, 1.5, 1500.0, 1e-7, 7);
    const RelaxationAnalysis r = analyze_relaxation(c.t, c.sigma);
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_FALSE(r.finished);
    EXPECT_GT(r.t_star, 0.1 * r.duration);
    EXPECT_TRUE(std::isfinite(r.beta) && std::isfinite(r.t_star));
    EXPECT_GT(r.sigma_c(), 3e-5 + 1e-6);  // the window mean lies above the asymptote
    // a finished one for contrast
    EXPECT_TRUE(analyze_relaxation(make_curve(1e-4, 3e-5, 1.5, 150.0, 1e-7, 7).t,
                                   make_curve(1e-4, 3e-5, 1.5, 150.0, 1e-7, 7).sigma)
                    .finished);
}

TEST(Relaxation, UnusableRecordsAreNoFitWithReasonAndKeepTheirResidualStress) {
    const Curve good = make_curve(1e-4, 3e-5, 1.8, 80.0, 7e-7, 4);
    {
        Curve c = good;
        std::swap(c.t[10], c.t[11]);
        const RelaxationAnalysis r = analyze_relaxation(c.t, c.sigma);
        EXPECT_EQ(r.status, RelaxationStatus::no_fit);
        EXPECT_NE(r.reason.find("increasing"), std::string::npos) << r.reason;
        EXPECT_TRUE(std::isfinite(r.sigma_c()));
        EXPECT_TRUE(std::isnan(r.beta));
    }
    {  // a step down at once, then flat: the decay happened before the first sampled time
        std::vector<double> s(good.t.size(), 3e-5);
        s[0] = 1e-4;
        s[5] = 3e-5 + 1e-9;  // a window with a nonzero scatter is not needed for the step
        const RelaxationAnalysis r = analyze_relaxation(good.t, s);
        EXPECT_EQ(r.status, RelaxationStatus::no_fit) << r.reason;
        EXPECT_DOUBLE_EQ(r.sigma_c(), 3e-5);
    }
    {
        const std::vector<double> t{0, 1}, s{2, 1};
        const RelaxationAnalysis r = analyze_relaxation(t, s);
        EXPECT_EQ(r.status, RelaxationStatus::no_fit);
        EXPECT_DOUBLE_EQ(r.sigma_c(), 1.5);
    }
}

TEST(Relaxation, FreeFitWithTStarBeyondTheRecordIsNoFitThere) {
    // β = 0.15: ι* = 20 lies in the record, t* = (20/0.15)Γ(6.67) ≈ 5e4 far beyond it
    const Curve c = make_curve(1e-4, 2e-5, 0.15, 20.0, 1e-8, 12);
    const RelaxationAnalysis r = analyze_relaxation(c.t, c.sigma);
    EXPECT_EQ(r.free.status, Status::no_fit);
    EXPECT_NE(r.free.reason.find("beyond the record"), std::string::npos) << r.free.reason;
    EXPECT_EQ(r.free.sigma_0, 1e-4);
    // the paper's fit still reports it, unfinished
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_FALSE(r.finished);
}

}  // namespace
}  // namespace grainfork::analysis
