#include "analysis/Oscillation.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "analysis/LeastSquaresCovariance.hpp"

namespace grainfork::analysis {

namespace {

OscillationFit no_fit(OscillationFit r, std::string reason) {
    r.status = Status::no_fit;
    r.reason = std::move(reason);
    for (double* v :
         {&r.strain_amplitude, &r.stress_amplitude, &r.strain_phase, &r.stress_phase, &r.phase_lag,
          &r.storage_modulus, &r.loss_modulus, &r.storage_modulus_stderr, &r.loss_modulus_stderr,
          &r.strain_residual_rms, &r.stress_residual_rms, &r.principal_axis_slope})
        *v = kNaN;
    return r;
}

double sample_std(const Eigen::VectorXd& v) {
    const double mean = v.mean();
    return std::sqrt((v.array() - mean).square().sum() / static_cast<double>(v.size() - 1));
}

}  // namespace

SampleWindow select_time_window(std::span<const double> t, double t_begin, double t_end) {
    if (!std::isfinite(t_begin) || !std::isfinite(t_end) || t_end < t_begin)
        throw std::invalid_argument("select_time_window: need finite t_begin <= t_end");
    const double tol = 1e-9 * (t_end - t_begin);
    SampleWindow w{t.size(), t.size()};
    for (std::size_t k = 0; k < t.size(); ++k) {
        if (t[k] >= t_begin - tol) {
            w.first = k;
            break;
        }
    }
    w.last = w.first;
    while (w.last < t.size() && t[w.last] <= t_end + tol) ++w.last;
    return w;
}

SampleWindow select_last_cycles(std::span<const double> t, double period, double n_cycles) {
    if (!(period > 0.0) || !std::isfinite(period) || !(n_cycles > 0.0) || !std::isfinite(n_cycles))
        throw std::invalid_argument("select_last_cycles: need period > 0 and n_cycles > 0");
    if (t.empty()) return {};
    return select_time_window(t, t.back() - n_cycles * period, t.back());
}

double principal_axis_slope(std::span<const double> x, std::span<const double> y, double scale_x,
                            double scale_y) {
    if (x.size() != y.size() || x.size() < 2)
        throw std::invalid_argument("principal_axis_slope: x and y need the same size >= 2");
    if (!(scale_x > 0.0) || !(scale_y > 0.0))
        throw std::invalid_argument("principal_axis_slope: scales must be > 0");
    const auto n = static_cast<Eigen::Index>(x.size());
    const Eigen::VectorXd xs = Eigen::Map<const Eigen::VectorXd>(x.data(), n) / scale_x;
    const Eigen::VectorXd ys = Eigen::Map<const Eigen::VectorXd>(y.data(), n) / scale_y;
    const Eigen::ArrayXd dx = xs.array() - xs.mean();
    const Eigen::ArrayXd dy = ys.array() - ys.mean();
    Eigen::Matrix2d c;
    c(0, 0) = (dx * dx).mean();
    c(1, 1) = (dy * dy).mean();
    c(0, 1) = c(1, 0) = (dx * dy).mean();
    if (c(1, 1) == 0.0) return 0.0;  // a horizontal line: zero slope
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(c);
    const Eigen::Vector2d lambda = eig.eigenvalues();  // ascending
    if (!(lambda[1] - lambda[0] > 1e-12 * (lambda[1] + lambda[0]))) return kNaN;
    const Eigen::Vector2d major = eig.eigenvectors().col(1);
    return major[1] / major[0] * (scale_y / scale_x);
}

OscillationFit fit_oscillation(std::span<const double> t, std::span<const double> strain,
                               std::span<const double> stress, double period,
                               const OscillationOptions& options) {
    if (t.size() != strain.size() || t.size() != stress.size())
        throw std::invalid_argument("fit_oscillation: t, strain and stress differ in length");
    if (!(period > 0.0) || !std::isfinite(period))
        throw std::invalid_argument("fit_oscillation: period must be finite and > 0");
    if (options.trend_order < 0 || options.trend_order > 2)
        throw std::invalid_argument("fit_oscillation: trend_order must be 0, 1 or 2");

    OscillationFit r;
    const std::size_t n = t.size();
    r.samples = n;
    if (n < 8) return no_fit(r, "too few samples: " + std::to_string(n) + " < 8");
    for (std::size_t k = 0; k < n; ++k)
        if (!std::isfinite(t[k]) || !std::isfinite(strain[k]) || !std::isfinite(stress[k]))
            return no_fit(r, "non-finite value in input at sample " + std::to_string(k));
    for (std::size_t k = 1; k < n; ++k)
        if (!(t[k] > t[k - 1]))
            return no_fit(r, "times not strictly increasing at sample " + std::to_string(k));

    const double span = t[n - 1] - t[0];
    // Each sample stands for one mean interval, so a half-open window of whole cycles counts
    // exactly as many cycles as it holds.
    r.cycles = span * static_cast<double>(n) / (static_cast<double>(n - 1) * period);
    if (r.cycles < 1.0 - 1e-9)
        return no_fit(r,
                      "window shorter than one period (" + std::to_string(r.cycles) + " cycles)");
    if (static_cast<double>(n) / r.cycles < 3.0)
        return no_fit(r, "undersampled: fewer than 3 samples per period");

    const int n_trend = options.trend_order + 1;
    const int p = n_trend + 2;
    const auto ni = static_cast<Eigen::Index>(n);
    const double omega = 2.0 * std::numbers::pi / period;
    const double t_mid = 0.5 * (t[0] + t[n - 1]);
    const double half = 0.5 * span;
    Eigen::MatrixXd x(ni, p);
    for (Eigen::Index k = 0; k < ni; ++k) {
        const double u = (t[k] - t_mid) / half;
        double uj = 1.0;
        for (int j = 0; j < n_trend; ++j, uj *= u) x(k, j) = uj;
        x(k, n_trend) = std::sin(omega * t[k]);
        x(k, n_trend + 1) = std::cos(omega * t[k]);
    }
    const Eigen::Map<const Eigen::VectorXd> e(strain.data(), ni);
    const Eigen::Map<const Eigen::VectorXd> s(stress.data(), ni);

    if (e.maxCoeff() == e.minCoeff()) return no_fit(r, "flat strain");

    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(x);
    if (qr.rank() < p)
        return no_fit(r, "design matrix rank-deficient (the sampling aliases the period)");
    const Eigen::VectorXd ce = qr.solve(e);
    const Eigen::VectorXd cs = qr.solve(s);
    const Eigen::VectorXd re = x * ce - e;
    const Eigen::VectorXd rs = x * cs - s;
    const double dof = static_cast<double>(n - p);
    r.strain_residual_rms = std::sqrt(re.squaredNorm() / static_cast<double>(n));
    r.stress_residual_rms = std::sqrt(rs.squaredNorm() / static_cast<double>(n));

    const double ae = ce[n_trend], be = ce[n_trend + 1];
    const double as = cs[n_trend], bs = cs[n_trend + 1];
    const double ze2 = ae * ae + be * be;
    r.strain_amplitude = std::sqrt(ze2);
    r.stress_amplitude = std::hypot(as, bs);

    // Standard errors of all coefficients for unit residual variance: (XᵀX)⁻¹ (X is the
    // Jacobian of the linear residuals).
    const auto unit_cov = least_squares_covariance(x, 1.0);
    if (!unit_cov)
        return no_fit(r, "design matrix rank-deficient (the sampling aliases the period)");
    const Eigen::Matrix2d sin_cos_cov = unit_cov->bottomRightCorner(2, 2);
    // Standard error of A = |(a, b)|: gradient (a, b)/A through the (a, b) covariance.
    const Eigen::Vector2d g_amp = Eigen::Vector2d(ae, be) / r.strain_amplitude;
    const double strain_amp_se = std::sqrt(re.squaredNorm() / dof * g_amp.dot(sin_cos_cov * g_amp));
    if (!(r.strain_amplitude > 5.0 * strain_amp_se))
        return no_fit(r, "strain sinusoid not resolved above its fit noise (amplitude " +
                             std::to_string(r.strain_amplitude) + " <= 5 standard errors)");

    r.strain_phase = std::atan2(be, ae);
    r.stress_phase = std::atan2(bs, as);
    // E* = Z_s / Z_e with Z = a + i b.
    r.storage_modulus = (as * ae + bs * be) / ze2;
    r.loss_modulus = (bs * ae - as * be) / ze2;
    r.phase_lag = std::atan2(r.loss_modulus, r.storage_modulus);
    const Eigen::Matrix2d cov_s = rs.squaredNorm() / dof * sin_cos_cov;
    const Eigen::Vector2d g_storage(ae / ze2, be / ze2);
    const Eigen::Vector2d g_loss(-be / ze2, ae / ze2);
    r.storage_modulus_stderr = std::sqrt(g_storage.dot(cov_s * g_storage));
    r.loss_modulus_stderr = std::sqrt(g_loss.dot(cov_s * g_loss));

    // Principal axis of the detrended loop: subtract the fitted trend, keep sinusoid + noise.
    const Eigen::VectorXd de = e - x.leftCols(n_trend) * ce.head(n_trend);
    const Eigen::VectorXd ds = s - x.leftCols(n_trend) * cs.head(n_trend);
    double scale_e = 0.0, scale_s = 0.0;
    if (options.axis_normalization == AxisNormalization::standard_deviation) {
        scale_e = sample_std(de);
        scale_s = sample_std(ds);
    } else {
        scale_e = r.strain_amplitude;
        scale_s = r.stress_amplitude;
    }
    if (!(scale_s > 0.0))
        r.principal_axis_slope = 0.0;  // no stress oscillation at all
    else
        r.principal_axis_slope =
            principal_axis_slope(std::span<const double>(de.data(), n),
                                 std::span<const double>(ds.data(), n), scale_e, scale_s);

    r.status = Status::ok;
    return r;
}

OscillationFit fit_last_cycles(std::span<const double> t, std::span<const double> strain,
                               std::span<const double> stress, double period, double cycles,
                               const OscillationOptions& options) {
    if (t.size() != strain.size() || t.size() != stress.size())
        throw std::invalid_argument("fit_last_cycles: t, strain and stress differ in length");
    OscillationFit r;
    if (t.empty()) return no_fit(r, "the record has no samples");
    for (double x : t)
        if (!std::isfinite(x)) return no_fit(r, "non-finite time in the record");
    const SampleWindow w = select_last_cycles(t, period, cycles);
    r.samples = w.size();
    const auto ws = w.slice(stress);
    if (w.size() >= 2 && std::all_of(ws.begin(), ws.end(), [&](double v) { return v == ws[0]; }))
        return no_fit(r, "flat stress signal in the analysis window (no stress response)");
    r = fit_oscillation(w.slice(t), w.slice(strain), ws, period, options);
    if (r.ok() && r.cycles < cycles - 0.5) {
        char buf[120];
        std::snprintf(buf, sizeof buf, "record shorter than %.12g cycles: fitted on %.12g", cycles,
                      r.cycles);
        r.reason = buf;
    }
    return r;
}

}  // namespace grainfork::analysis
