#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "analysis/Oscillation.hpp"
#include "tests/analysis/GaussianNoise.hpp"

namespace grainfork::analysis {
namespace {

// An oscillatory test as the protocol records it (MODEL.md §7.6): T_p = 7.1e-4, one sample per
// Δt_p = 1.4e-5 (≈ 50.7 samples per cycle, not an integer), 40 cycles, γ_A = 2e-7.
constexpr double kPeriod = 7.1e-4;
constexpr double kDt = 1.4e-5;
constexpr double kAmp = 2e-7;

struct Loop {
    std::vector<double> t, strain, stress;
};

struct LoopSpec {
    double storage = 0.05, loss = 0.004;  // E', E'' (stress per unit strain)
    double strain_phase = 0.03;           // the recorded strain is offset in phase (rad)
    double strain_noise = 1e-9;           // 0.5% of γ_A
    double stress_noise = 5e-10;          // 5% of the stress amplitude E'·γ_A = 1e-8
    // Settling drift of the stress, c0 + c1 (t/t_end) + c2 (t/t_end)²: over the last 10 cycles the
    // linear part alone moves the stress by 1e-7, ten times the oscillation amplitude.
    double c0 = 1e-4, c1 = -4e-7, c2 = 0.0;
    double strain_drift = 0.0;  // per t_end
    std::uint64_t seed = 42;
};

Loop make_loop(const LoopSpec& p) {
    test::GaussianNoise rng(p.seed);
    const double omega = 2 * std::numbers::pi / kPeriod;
    const int n = static_cast<int>(40 * kPeriod / kDt) + 1;
    const double t_end = (n - 1) * kDt;
    Loop l;
    for (int k = 0; k < n; ++k) {
        const double t = k * kDt, x = t / t_end;
        const double ph = omega * t + p.strain_phase;
        l.t.push_back(t);
        l.strain.push_back(kAmp * std::sin(ph) + p.strain_drift * x +
                           p.strain_noise * rng.normal());
        // σ = E'·γ + E''·γ(ωt + 90°) on the true strain sinusoid, plus drift and noise.
        l.stress.push_back(p.c0 + p.c1 * x + p.c2 * x * x +
                           kAmp * (p.storage * std::sin(ph) + p.loss * std::cos(ph)) +
                           p.stress_noise * rng.normal());
    }
    return l;
}

OscillationFit fit_last_10(const Loop& l, const OscillationOptions& o = {}) {
    const SampleWindow w = select_last_cycles(l.t, kPeriod, 10);
    return fit_oscillation(w.slice(l.t), w.slice(l.strain), w.slice(l.stress), kPeriod, o);
}

void expect_no_fit(const OscillationFit& r, const std::string& word) {
    EXPECT_EQ(r.status, Status::no_fit);
    EXPECT_NE(r.reason.find(word), std::string::npos) << r.reason;
    EXPECT_TRUE(std::isnan(r.storage_modulus));
    EXPECT_TRUE(std::isnan(r.principal_axis_slope));
}

TEST(Oscillation, LastCyclesWindowCoversTheLastTenPeriods) {
    const Loop l = make_loop({});
    const SampleWindow w = select_last_cycles(l.t, kPeriod, 10);
    EXPECT_EQ(w.last, l.t.size());
    EXPECT_GE(l.t[w.first], l.t.back() - 10 * kPeriod - 1e-15);
    EXPECT_LT(l.t[w.first - 1], l.t.back() - 10 * kPeriod);
    EXPECT_NEAR(static_cast<double>(w.size()), 10 * kPeriod / kDt, 1.0);
    const SampleWindow all = select_time_window(l.t, -1.0, 1.0);
    EXPECT_EQ(all.first, 0u);
    EXPECT_EQ(all.last, l.t.size());
    EXPECT_EQ(select_time_window(l.t, 5.0, 6.0).size(), 0u);
}

// Tolerances: E' and E'' within 5 of their reported standard errors (fixed seed; a Gaussian
// estimate is outside ±5σ with probability 6e-7) and the errors themselves small. The expected
// standard error is σ_noise·sqrt(2/n)/γ_A ≈ 1.6e-4 with n ≈ 507 samples: 0.3% of E', 4% of E''.
TEST(Oscillation, RecoversStorageAndLossModuliUnderLinearDrift) {
    const LoopSpec p;
    const OscillationFit r = fit_last_10(make_loop(p));
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.cycles, 10.0, 0.05);
    EXPECT_NEAR(r.storage_modulus, p.storage, 5 * r.storage_modulus_stderr);
    EXPECT_NEAR(r.loss_modulus, p.loss, 5 * r.loss_modulus_stderr);
    EXPECT_NEAR(r.storage_modulus_stderr, 1.6e-4, 0.5e-4);
    EXPECT_NEAR(r.loss_modulus_stderr, 1.6e-4, 0.5e-4);
    // Amplitudes within 1% (strain: noise 0.5% per sample, averaged over ~500 samples).
    EXPECT_NEAR(r.strain_amplitude / kAmp, 1.0, 1e-2);
    EXPECT_NEAR(r.stress_amplitude / (kAmp * std::hypot(p.storage, p.loss)), 1.0, 1e-2);
    EXPECT_NEAR(r.strain_phase, p.strain_phase, 1e-2);
    // δ = atan(E''/E') = 0.080 rad; its error is ≈ SE(E'')/E' = 3e-3.
    EXPECT_NEAR(r.phase_lag, std::atan2(p.loss, p.storage), 1.5e-2);
    // Residual RMS estimates the noise (±3% at 1 sigma for 500 samples; allow 15%).
    EXPECT_NEAR(r.stress_residual_rms / p.stress_noise, 1.0, 0.15);
    EXPECT_NEAR(r.strain_residual_rms / p.strain_noise, 1.0, 0.15);
}

TEST(Oscillation, QuadraticDriftNeedsTrendOrderTwo) {
    LoopSpec p;
    p.c1 = -8e-7;
    p.c2 = 4e-7;
    p.seed = 7;
    const Loop l = make_loop(p);
    OscillationOptions o;
    o.trend_order = 2;
    const OscillationFit r = fit_last_10(l, o);
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.storage_modulus, p.storage, 5 * r.storage_modulus_stderr);
    EXPECT_NEAR(r.loss_modulus, p.loss, 5 * r.loss_modulus_stderr);
    // With only a constant, the drift (50x the oscillation) stays in the residual: the fit
    // residual is no longer the noise and the moduli lose an order of magnitude in precision.
    o.trend_order = 0;
    const OscillationFit c = fit_last_10(l, o);
    ASSERT_TRUE(c.ok()) << c.reason;
    EXPECT_GT(c.stress_residual_rms, 10 * r.stress_residual_rms);
    EXPECT_GT(c.loss_modulus_stderr, 10 * r.loss_modulus_stderr);
}

TEST(Oscillation, StrainPhaseOffsetDoesNotLeakIntoLossModulus) {
    // A purely elastic response sampled with a strain phase offset of 0.1 rad: fitting the stress
    // against sin(ωt) alone would report E'' = E'·sin(0.1) = 0.005; against the fitted strain it
    // is zero within noise.
    LoopSpec p;
    p.loss = 0.0;
    p.strain_phase = 0.1;
    const OscillationFit r = fit_last_10(make_loop(p));
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.loss_modulus, 0.0, 5 * r.loss_modulus_stderr);
    EXPECT_LT(5 * r.loss_modulus_stderr, 0.005);
    EXPECT_NEAR(r.strain_phase, 0.1, 1e-2);
}

// Principal-axis slope: noise-free it is |E*| = sqrt(E'² + E''²) (Oscillation.hpp). The stress
// noise inflates s_stress by sqrt(1 + 2·0.05²) = 1.0025 and the strain noise s_strain by
// 1.0000125, so the slope sits 0.25% above |E*|; accept 1%.
TEST(Oscillation, PrincipalAxisSlopeIsTheModulusMagnitude) {
    const LoopSpec p;
    const Loop l = make_loop(p);
    for (auto norm : {AxisNormalization::standard_deviation, AxisNormalization::fitted_amplitude}) {
        OscillationOptions o;
        o.axis_normalization = norm;
        const OscillationFit r = fit_last_10(l, o);
        ASSERT_TRUE(r.ok()) << r.reason;
        EXPECT_NEAR(r.principal_axis_slope / std::hypot(p.storage, p.loss), 1.0, 1e-2);
    }
    // Noise-free and with the two normalisations: equal to |E*| up to the window's non-integer
    // cycle count (a partial cycle leaves a small bias of order 1/(cycles·samples per cycle)).
    LoopSpec clean = p;
    clean.strain_noise = clean.stress_noise = 0;
    const OscillationFit r = fit_last_10(make_loop(clean));
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.principal_axis_slope / std::hypot(p.storage, p.loss), 1.0, 2e-3);
    EXPECT_NEAR(r.storage_modulus / p.storage, 1.0, 1e-9);
    EXPECT_NEAR(r.loss_modulus / p.loss, 1.0, 1e-7);
}

TEST(Oscillation, EstimatorsAreInvariantToStressUnits) {
    const Loop l = make_loop({});
    Loop k = l;
    for (double& s : k.stress) s *= 1000.0;  // e.g. stress in mPa instead of Pa
    for (auto norm : {AxisNormalization::standard_deviation, AxisNormalization::fitted_amplitude}) {
        OscillationOptions o;
        o.axis_normalization = norm;
        const OscillationFit a = fit_last_10(l, o);
        const OscillationFit b = fit_last_10(k, o);
        ASSERT_TRUE(a.ok() && b.ok());
        // Only rounding differs (the 1e-4 stress offset costs ~4 digits in the fit of a 1e-8
        // oscillation, leaving ~1e-12 relative).
        EXPECT_NEAR(b.principal_axis_slope / (1000 * a.principal_axis_slope), 1.0, 1e-9);
        EXPECT_NEAR(b.storage_modulus / (1000 * a.storage_modulus), 1.0, 1e-9);
        EXPECT_NEAR(b.loss_modulus / (1000 * a.loss_modulus), 1.0, 1e-9);
        EXPECT_NEAR(b.phase_lag, a.phase_lag, 1e-9);
    }
    // And to strain units: scaling the strain by 1e6 scales the moduli by 1e-6.
    Loop m = l;
    for (double& e : m.strain) e *= 1e6;
    const OscillationFit a = fit_last_10(l), c = fit_last_10(m);
    ASSERT_TRUE(c.ok());
    EXPECT_NEAR(c.principal_axis_slope * 1e6 / a.principal_axis_slope, 1.0, 1e-9);
}

TEST(Oscillation, PrincipalAxisSlopeOfALine) {
    const std::vector<double> x{1, 2, 3, 4, 5}, y{3, 5, 7, 9, 11};  // y = 2x + 1
    EXPECT_NEAR(principal_axis_slope(x, y, 1.0, 1.0), 2.0, 1e-12);
    EXPECT_NEAR(principal_axis_slope(x, y, 3.0, 1e-3), 2.0, 1e-12);
    const std::vector<double> flat{4, 4, 4, 4, 4};
    EXPECT_EQ(principal_axis_slope(x, flat, 1.0, 1.0), 0.0);
    EXPECT_THROW(principal_axis_slope(x, y, 0.0, 1.0), std::invalid_argument);
}

TEST(Oscillation, DegenerateInputsGiveNoFitWithReason) {
    const Loop l = make_loop({});
    const SampleWindow w = select_last_cycles(l.t, kPeriod, 10);
    auto sub = [&](const std::vector<double>& v) {
        return std::vector<double>(v.begin() + w.first, v.end());
    };
    const std::vector<double> t = sub(l.t), e = sub(l.strain), s = sub(l.stress);
    {
        const std::vector<double> t5(t.begin(), t.begin() + 5), e5(e.begin(), e.begin() + 5),
            s5(s.begin(), s.begin() + 5);
        expect_no_fit(fit_oscillation(t5, e5, s5, kPeriod), "too few");
    }
    {
        auto s2 = s;
        s2[17] = std::numeric_limits<double>::quiet_NaN();
        expect_no_fit(fit_oscillation(t, e, s2, kPeriod), "non-finite");
    }
    {
        const std::vector<double> e2(t.size(), 1e-3);
        expect_no_fit(fit_oscillation(t, e2, s, kPeriod), "flat strain");
    }
    {  // strain is noise and drift only: no oscillation to divide by
        test::GaussianNoise rng(3);
        std::vector<double> e2;
        for (double tk : t) e2.push_back(1e-7 * tk / t.back() + 1e-9 * rng.normal());
        expect_no_fit(fit_oscillation(t, e2, s, kPeriod), "not resolved");
    }
    {  // half a period
        const std::size_t h = 25;
        const std::vector<double> th(t.begin(), t.begin() + h), eh(e.begin(), e.begin() + h),
            sh(s.begin(), s.begin() + h);
        expect_no_fit(fit_oscillation(th, eh, sh, kPeriod), "shorter than one period");
    }
    {
        auto t2 = t;
        std::swap(t2[3], t2[4]);
        expect_no_fit(fit_oscillation(t2, e, s, kPeriod), "increasing");
    }
    {  // sampled once per period: every sample at the same phase
        std::vector<double> ta, ea, sa;
        for (int k = 0; k < 20; ++k) {
            ta.push_back(k * kPeriod);
            ea.push_back(1e-7 * k);
            sa.push_back(1e-4);
        }
        expect_no_fit(fit_oscillation(ta, ea, sa, kPeriod), "undersampled");
    }
}

TEST(Oscillation, ProgrammerErrorsThrow) {
    const std::vector<double> a(20, 0.0), b(19, 0.0);
    EXPECT_THROW(fit_oscillation(a, a, b, kPeriod), std::invalid_argument);
    EXPECT_THROW(fit_oscillation(a, a, a, 0.0), std::invalid_argument);
    OscillationOptions o;
    o.trend_order = 3;
    EXPECT_THROW(fit_oscillation(a, a, a, kPeriod, o), std::invalid_argument);
    EXPECT_THROW(select_last_cycles(a, -1.0, 10), std::invalid_argument);
}

}  // namespace
}  // namespace grainfork::analysis
