#include "analysis/RelaxationFit.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <stdexcept>
#include <unsupported/Eigen/NonLinearOptimization>
#include <vector>

#include "analysis/LeastSquaresCovariance.hpp"

namespace grainfork::analysis {

namespace {

// exp(-w) underflows to 0 long before w·exp(-w) overflows; past this w both are taken as 0 so
// that w = inf never produces inf·0.
constexpr double kExpCutoff = 700.0;

RelaxationFit no_fit(RelaxationFit r, std::string reason) {
    r.status = Status::no_fit;
    r.reason = std::move(reason);
    for (double* v : {&r.sigma_c, &r.beta, &r.iota, &r.t_star, &r.sigma_c_err, &r.beta_err,
                      &r.iota_err, &r.t_star_err, &r.r_squared, &r.rms})
        *v = kNaN;
    r.covariance.setConstant(kNaN);
    return r;
}

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

double logistic(double u) {
    return 1.0 / (1.0 + std::exp(-u));
}

// The scaled problem: z_k = (σ_k − σ_0)/S against τ_k = (t_k − t_0)/t_ref, model
// z = c·(1 − exp(−(τ/ι̂)^β)); variables x = (c, u, v) with β = exp(ln β_min + range·s(u)),
// ι̂ = exp(v). Scaling makes every variable O(1) whatever the units of σ and t.
struct ScaledKww {
    Eigen::VectorXd tau, z;
    double log_beta_min = 0.0, log_beta_range = 0.0;

    double beta(double u) const { return std::exp(log_beta_min + log_beta_range * logistic(u)); }
    int values() const { return static_cast<int>(z.size()); }
    int inputs() const { return 3; }

    int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
        const double c = x[0], b = beta(x[1]), iota = std::exp(x[2]);
        for (Eigen::Index k = 0; k < z.size(); ++k) {
            const double w = std::pow(tau[k] / iota, b);
            f[k] = c * (1.0 - (w > kExpCutoff ? 0.0 : std::exp(-w))) - z[k];
        }
        return f.allFinite() ? 0 : -1;  // a negative return stops the minimiser
    }

    int df(const Eigen::VectorXd& x, Eigen::MatrixXd& j) const {
        const double c = x[0], b = beta(x[1]), iota = std::exp(x[2]);
        const double s = logistic(x[1]);
        const double dbeta_du = b * log_beta_range * s * (1.0 - s);
        for (Eigen::Index k = 0; k < z.size(); ++k) {
            const double q = tau[k] / iota;
            const double w = std::pow(q, b);
            const double ew = w > kExpCutoff ? 0.0 : std::exp(-w);
            const double wew = w * ew;
            j(k, 0) = 1.0 - ew;                                             // ∂/∂c
            j(k, 1) = wew == 0.0 ? 0.0 : c * wew * std::log(q) * dbeta_du;  // ∂/∂u
            j(k, 2) = -c * wew * b;                                         // ∂/∂v
        }
        return j.allFinite() ? 0 : -1;
    }
};

// ψ(x) = d ln Γ/dx by a central difference of lgamma (relative accuracy ~1e-9, which is
// plenty for an error bar).
double digamma(double x) {
    const double h = 1e-5 * std::max(1.0, x);
    return (std::lgamma(x + h) - std::lgamma(x - h)) / (2.0 * h);
}

// The scaled problem with σ_c fixed: y_k = (σ_k − σ_c)/(σ_0 − σ_c) against τ_k = t_k/t_ref,
// model y = exp(−(τ/ι̂)^β); variables x = (u, v) as in ScaledKww.
struct ScaledDecay {
    Eigen::VectorXd tau, y;
    double log_beta_min = 0.0, log_beta_range = 0.0;

    double beta(double u) const { return std::exp(log_beta_min + log_beta_range * logistic(u)); }
    int values() const { return static_cast<int>(y.size()); }
    int inputs() const { return 2; }

    int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
        const double b = beta(x[0]), iota = std::exp(x[1]);
        for (Eigen::Index k = 0; k < y.size(); ++k) {
            const double w = std::pow(tau[k] / iota, b);
            f[k] = (w > kExpCutoff ? 0.0 : std::exp(-w)) - y[k];
        }
        return f.allFinite() ? 0 : -1;
    }

    int df(const Eigen::VectorXd& x, Eigen::MatrixXd& j) const {
        const double b = beta(x[0]), iota = std::exp(x[1]);
        const double s = logistic(x[0]);
        const double dbeta_du = b * log_beta_range * s * (1.0 - s);
        for (Eigen::Index k = 0; k < y.size(); ++k) {
            const double q = tau[k] / iota;
            const double w = std::pow(q, b);
            const double wew = w > kExpCutoff ? 0.0 : w * std::exp(-w);
            j(k, 0) = wew == 0.0 ? 0.0 : -wew * std::log(q) * dbeta_du;  // ∂/∂u
            j(k, 1) = wew * b;                                           // ∂/∂v
        }
        return j.allFinite() ? 0 : -1;
    }
};

// β and ι* of y = exp(−(t/ι*)^β) from the line ln(−ln y) = β ln t − β ln ι* through the samples
// with y in (0.02, 0.98) (k from 1: sample 0 is at t = 0); NaN if there are fewer than two.
std::pair<double, double> linearised_guess(std::span<const double> tp, std::span<const double> y) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int np = 0;
    for (std::size_t k = 1; k < tp.size(); ++k)
        if (y[k] > 0.02 && y[k] < 0.98) {
            const double lx = std::log(tp[k]), ly = std::log(-std::log(y[k]));
            sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
            ++np;
        }
    if (np < 2) return {kNaN, kNaN};
    const double den = np * sxx - sx * sx;
    if (!(den > 0.0)) return {kNaN, kNaN};
    const double beta = (np * sxy - sx * sy) / den;
    const double intercept = (sy - beta * sx) / np;
    return {beta, std::exp(-intercept / beta)};
}

}  // namespace

double relaxation_time(double iota, double beta) {
    return iota / beta * std::tgamma(1.0 / beta);
}

double relaxation_model(double t, double sigma_0, double sigma_c, double beta, double iota) {
    return sigma_c + (sigma_0 - sigma_c) * std::exp(-std::pow(t / iota, beta));
}

RelaxationFit fit_relaxation(std::span<const double> t, std::span<const double> sigma,
                             const RelaxationFitOptions& options) {
    if (t.size() != sigma.size())
        throw std::invalid_argument("fit_relaxation: t and sigma differ in length");
    if (!(options.beta_min > 0.0) || !(options.beta_max > options.beta_min) ||
        !(options.tail_fraction > 0.0 && options.tail_fraction <= 1.0) ||
        !(options.noise_factor >= 0.0) || options.max_evaluations <= 0)
        throw std::invalid_argument(
            "fit_relaxation: need 0 < beta_min < beta_max, 0 < tail_fraction <= 1, "
            "noise_factor >= 0, max_evaluations > 0");

    RelaxationFit r;
    const std::size_t n = t.size();
    r.samples = n;
    if (n < 8) return no_fit(r, "too few samples: " + std::to_string(n) + " < 8");
    for (std::size_t k = 0; k < n; ++k)
        if (!std::isfinite(t[k]) || !std::isfinite(sigma[k]))
            return no_fit(r, "non-finite value in input at sample " + std::to_string(k));
    for (std::size_t k = 1; k < n; ++k)
        if (!(t[k] > t[k - 1]))
            return no_fit(r, "times not strictly increasing at sample " + std::to_string(k));

    const double sigma_0 = sigma[0];
    r.sigma_0 = sigma_0;
    const auto [lo, hi] = std::minmax_element(sigma.begin(), sigma.end());
    const double range = *hi - *lo;
    const double max_abs = std::max(std::abs(*lo), std::abs(*hi));
    if (!(range > 1e-14 * max_abs)) return no_fit(r, "flat signal");

    // Tail: initial σ_c and the noise level.
    const std::size_t m = std::min(
        n - 1, std::max<std::size_t>(3, static_cast<std::size_t>(std::ceil(
                                            options.tail_fraction * static_cast<double>(n)))));
    double tail_mean = 0.0;
    for (std::size_t k = n - m; k < n; ++k) tail_mean += sigma[k];
    tail_mean /= static_cast<double>(m);
    // Noise: scatter of the tail about its least-squares line in t, so that a tail still
    // drifting slowly is not mistaken for noise.
    double t_mean = 0.0;
    for (std::size_t k = n - m; k < n; ++k) t_mean += t[k];
    t_mean /= static_cast<double>(m);
    double stt = 0.0, sts = 0.0;
    for (std::size_t k = n - m; k < n; ++k) {
        stt += (t[k] - t_mean) * (t[k] - t_mean);
        sts += (t[k] - t_mean) * (sigma[k] - tail_mean);
    }
    const double tail_slope = sts / stt;
    double tail_var = 0.0;
    for (std::size_t k = n - m; k < n; ++k) {
        const double d = sigma[k] - tail_mean - tail_slope * (t[k] - t_mean);
        tail_var += d * d;
    }
    const double noise = std::sqrt(tail_var / static_cast<double>(m - 2));
    const double amp = sigma_0 - tail_mean;
    if (!(std::abs(amp) > options.noise_factor * noise))
        return no_fit(
            r, "no relaxation above the noise: |sigma_0 - tail mean| = " + num(std::abs(amp)) +
                   " <= " + num(options.noise_factor) + " x tail noise " + num(noise));
    if (!(std::abs(amp) > 1e-3 * range))
        return no_fit(r, "no net relaxation: the tail returns to sigma_0");
    if (options.require_decay && std::abs(tail_mean) >= std::abs(sigma_0))
        return no_fit(r, "stress grows in magnitude (|tail mean| " + num(std::abs(tail_mean)) +
                             " >= |sigma_0| " + num(std::abs(sigma_0)) + "): not a relaxation");

    // Initial β, ι* from ln(−ln y) = β ln t − β ln ι* over y in (0.02, 0.98).
    std::vector<double> tp(n), y0(n);
    for (std::size_t k = 0; k < n; ++k) {
        tp[k] = t[k] - t[0];
        y0[k] = (sigma[k] - tail_mean) / amp;
    }
    auto [beta_guess, iota_guess] = linearised_guess(tp, y0);
    if (!(beta_guess > 0.0) || !std::isfinite(beta_guess) || !(iota_guess > 0.0) ||
        !std::isfinite(iota_guess)) {
        // Fallback: exponential through the 1/e crossing (or the middle of the record).
        beta_guess = 1.0;
        iota_guess = tp[n / 2];
        for (std::size_t k = 1; k < n; ++k)
            if ((sigma[k] - tail_mean) / amp < std::exp(-1.0)) {
                iota_guess = tp[k];
                break;
            }
    }
    const double beta_lo = std::max(1.5 * options.beta_min, 0.1);
    const double beta_hi = std::min(options.beta_max / 1.5, 5.0);
    beta_guess = std::clamp(beta_guess, beta_lo, beta_hi);
    iota_guess = std::clamp(iota_guess, tp[1], tp[n - 1]);

    // Scaled problem over the samples after the first.
    ScaledKww f;
    const auto nf = static_cast<Eigen::Index>(n - 1);
    f.tau.resize(nf);
    f.z.resize(nf);
    for (Eigen::Index k = 0; k < nf; ++k) {
        f.tau[k] = tp[k + 1] / iota_guess;
        f.z[k] = (sigma[k + 1] - sigma_0) / amp;
    }
    f.log_beta_min = std::log(options.beta_min);
    f.log_beta_range = std::log(options.beta_max / options.beta_min);
    auto u_of_beta = [&](double b) {
        const double s = std::clamp((std::log(b) - f.log_beta_min) / f.log_beta_range, 0.02, 0.98);
        return std::log(s / (1.0 - s));
    };

    Eigen::VectorXd best;
    double best_norm = std::numeric_limits<double>::infinity();
    int last_info = 0;
    for (double b0 : {beta_guess, 0.6, 1.0, 2.0}) {
        Eigen::VectorXd x(3);
        x << -1.0, u_of_beta(std::clamp(b0, beta_lo, beta_hi)), 0.0;
        Eigen::LevenbergMarquardt<ScaledKww> lm(f);
        lm.parameters.maxfev = options.max_evaluations;
        lm.parameters.ftol = 1e-12;
        lm.parameters.xtol = 1e-12;
        const auto info = lm.minimize(x);
        last_info = static_cast<int>(info);
        if (!lm_converged(info) || !x.allFinite()) continue;
        if (lm.fnorm < best_norm) {
            best_norm = lm.fnorm;
            best = x;
            r.lm_info = static_cast<int>(info);
            r.evaluations = static_cast<int>(lm.nfev);
        }
    }
    if (best.size() == 0)
        return no_fit(r, "Levenberg-Marquardt did not converge from any start (last info " +
                             std::to_string(last_info) + ")");

    const double s_beta = logistic(best[1]);
    if (s_beta < 1e-3 || s_beta > 1.0 - 1e-3)
        return no_fit(r, "beta ran into its bound (beta = " + num(f.beta(best[1])) + ", bounds " +
                             num(options.beta_min) + ".." + num(options.beta_max) + ")");
    const double sigma_c = sigma_0 + best[0] * amp;
    const double beta = f.beta(best[1]);
    const double iota = iota_guess * std::exp(best[2]);
    if (options.require_decay && std::abs(sigma_c) >= std::abs(sigma_0))
        return no_fit(r, "fitted stress grows in magnitude (|sigma_c| " + num(std::abs(sigma_c)) +
                             " >= |sigma_0| " + num(std::abs(sigma_0)) + "): not a relaxation");
    if (iota < tp[1])
        return no_fit(r, "iota* = " + num(iota) + " shorter than the first sampled time " +
                             num(tp[1]) + ": the decay is not resolved");
    if (options.require_iota_within_record && iota > tp[n - 1])
        return no_fit(r, "iota* = " + num(iota) + " beyond the record duration " + num(tp[n - 1]) +
                             ": sigma_c would be an extrapolation");

    // Residuals and Jacobian in physical parameters (σ_c, β, ι*) at the solution.
    Eigen::MatrixXd jac(nf, 3);
    double ssr = 0.0;
    const double d0 = sigma_0 - sigma_c;
    for (Eigen::Index k = 0; k < nf; ++k) {
        const double tk = tp[k + 1];
        const double q = tk / iota;
        const double w = std::pow(q, beta);
        const double ew = w > kExpCutoff ? 0.0 : std::exp(-w);
        const double wew = w * ew;
        const double res = sigma_c + d0 * ew - sigma[k + 1];
        ssr += res * res;
        jac(k, 0) = 1.0 - ew;
        jac(k, 1) = wew == 0.0 ? 0.0 : -d0 * wew * std::log(q);
        jac(k, 2) = d0 * wew * beta / iota;
    }
    const double s2 = ssr / static_cast<double>(nf - 3);
    const auto cov = least_squares_covariance(jac, s2);
    if (!cov) return no_fit(r, "parameters not determined by the data (singular J^T J)");

    double mean = 0.0;
    for (double v : sigma) mean += v;
    mean /= static_cast<double>(n);
    double sst = 0.0;
    for (double v : sigma) sst += (v - mean) * (v - mean);

    r.sigma_c = sigma_c;
    r.beta = beta;
    r.iota = iota;
    r.t_star = relaxation_time(iota, beta);
    r.covariance = *cov;
    r.sigma_c_err = std::sqrt((*cov)(0, 0));
    r.beta_err = std::sqrt((*cov)(1, 1));
    r.iota_err = std::sqrt((*cov)(2, 2));
    // t* = (ι/β)Γ(1/β): ∂t*/∂ι = t*/ι, ∂t*/∂β = −(t*/β)(1 + ψ(1/β)/β).
    const Eigen::Vector3d g(0.0, -r.t_star / beta * (1.0 + digamma(1.0 / beta) / beta),
                            r.t_star / iota);
    r.t_star_err = std::sqrt(g.dot(*cov * g));
    r.r_squared = 1.0 - ssr / sst;
    r.rms = std::sqrt(ssr / static_cast<double>(nf));
    if (!std::isfinite(r.t_star) || !std::isfinite(r.t_star_err) || !r.covariance.allFinite())
        return no_fit(r, "non-finite fit result");
    r.status = Status::ok;
    return r;
}

}  // namespace grainfork::analysis

namespace grainfork::analysis {

const char* to_string(RelaxationStatus s) {
    switch (s) {
        case RelaxationStatus::ok:
            return "ok";
        case RelaxationStatus::no_decay:
            return "no_decay";
        case RelaxationStatus::no_fit:
            return "no_fit";
    }
    return "?";
}

ResidualStress residual_stress(std::span<const double> t, std::span<const double> sigma,
                               const ResidualStressOptions& options) {
    if (t.size() != sigma.size())
        throw std::invalid_argument("residual_stress: t and sigma differ in length");
    if (!(options.window_start >= 0.0 && options.window_start <= 1.0))
        throw std::invalid_argument("residual_stress: window_start must be in [0, 1]");
    ResidualStress r;
    for (double* v : {&r.value, &r.err, &r.scatter, &r.window_begin}) *v = kNaN;
    const std::size_t n = t.size();
    if (n == 0) return r;
    const double t0 = t[0], start = t0 + options.window_start * (t[n - 1] - t0);
    // The window: samples from the first one at or past `start`, widened backwards to at least
    // min_samples (t is increasing in a record; a NaN time ends the window).
    std::size_t first = n;
    while (first > 0 && t[first - 1] >= start) --first;
    first = std::min(first, n - std::min(n, std::max<std::size_t>(1, options.min_samples)));
    double sum = 0.0;
    std::size_t m = 0;
    for (std::size_t k = first; k < n; ++k)
        if (std::isfinite(sigma[k])) sum += sigma[k], ++m;
    if (m == 0) return r;
    r.samples = m;
    r.value = sum / static_cast<double>(m);
    r.window_begin = t[first] - t0;
    if (m >= 2) {
        double ss = 0.0;
        for (std::size_t k = first; k < n; ++k)
            if (std::isfinite(sigma[k])) ss += (sigma[k] - r.value) * (sigma[k] - r.value);
        r.scatter = std::sqrt(ss / static_cast<double>(m - 1));
        r.err = r.scatter / std::sqrt(static_cast<double>(m));
    }
    return r;
}

namespace {

RelaxationAnalysis decay_not_fitted(RelaxationAnalysis r, RelaxationStatus status,
                                    std::string reason) {
    r.status = status;
    r.reason = std::move(reason);
    for (double* v : {&r.beta, &r.beta_err, &r.iota, &r.iota_err, &r.t_star, &r.t_star_err,
                      &r.r_squared, &r.rms})
        *v = kNaN;
    r.covariance.setConstant(kNaN);
    r.finished = false;
    return r;
}

}  // namespace

RelaxationAnalysis analyze_relaxation(std::span<const double> t, std::span<const double> sigma,
                                      const RelaxationOptions& options) {
    if (t.size() != sigma.size())
        throw std::invalid_argument("analyze_relaxation: t and sigma differ in length");
    if (!(options.beta_min > 0.0) || !(options.beta_max > options.beta_min) ||
        !(options.significance >= 0.0) || !(options.finished_fraction > 0.0) ||
        options.max_evaluations <= 0)
        throw std::invalid_argument(
            "analyze_relaxation: need 0 < beta_min < beta_max, significance >= 0, "
            "finished_fraction > 0, max_evaluations > 0");

    RelaxationAnalysis r;
    const std::size_t n = t.size();
    r.samples = n;
    r.sigma_0 = n > 0 ? sigma[0] : kNaN;
    r.duration = n > 0 ? t[n - 1] - t[0] : kNaN;
    r.residual = residual_stress(t, sigma, options.residual);
    r.free = fit_relaxation(t, sigma, options.free);
    if (r.free.ok() && !(r.free.t_star <= r.duration)) {
        // ι* inside the record is not enough for a very stretched fit (β ≪ 1): t*, the mean
        // relaxation time, can still lie far beyond it, and σ_c is then an extrapolation.
        r.free = no_fit(r.free, "t* = " + num(r.free.t_star) + " beyond the record duration " +
                                    num(r.duration) + " (beta = " + num(r.free.beta) +
                                    ", iota* = " + num(r.free.iota) +
                                    "): the relaxation is not resolved");
    }
    r.free.sigma_0 = r.sigma_0;  // the first sample whatever the free fit's outcome

    using S = RelaxationStatus;
    if (n < 3) return decay_not_fitted(r, S::no_fit, "too few samples: " + std::to_string(n));
    for (std::size_t k = 0; k < n; ++k)
        if (!std::isfinite(t[k]) || !std::isfinite(sigma[k]))
            return decay_not_fitted(r, S::no_fit,
                                    "non-finite value in input at sample " + std::to_string(k));
    for (std::size_t k = 1; k < n; ++k)
        if (!(t[k] > t[k - 1]))
            return decay_not_fitted(r, S::no_fit,
                                    "times not strictly increasing at sample " + std::to_string(k));

    const double sigma_0 = r.sigma_0, sigma_c = r.residual.value, err = r.residual.err;
    const double decay = std::abs(sigma_0) - std::abs(sigma_c);
    if (!(decay > options.significance * err) || !(decay > 0.0))
        return decay_not_fitted(r, S::no_decay,
                                "no significant decay: |sigma_0| - |sigma_c| = " + num(decay) +
                                    " <= " + num(options.significance) + " x standard error " +
                                    num(err) + " of sigma_c");

    // The normalised decay and the scaled problem over the samples after the first.
    const double amp = sigma_0 - sigma_c;
    std::vector<double> tp(n), y(n);
    for (std::size_t k = 0; k < n; ++k) {
        tp[k] = t[k] - t[0];
        y[k] = (sigma[k] - sigma_c) / amp;
    }
    auto [beta_guess, iota_guess] = linearised_guess(tp, y);
    if (!(beta_guess > 0.0) || !std::isfinite(beta_guess) || !(iota_guess > 0.0) ||
        !std::isfinite(iota_guess)) {
        beta_guess = 1.0;  // an exponential through the 1/e crossing (or mid-record)
        iota_guess = tp[n / 2];
        for (std::size_t k = 1; k < n; ++k)
            if (y[k] < std::exp(-1.0)) {
                iota_guess = tp[k];
                break;
            }
    }
    const double beta_lo = std::max(1.5 * options.beta_min, 0.1);
    const double beta_hi = std::min(options.beta_max / 1.5, 5.0);
    beta_guess = std::clamp(beta_guess, beta_lo, beta_hi);
    iota_guess = std::clamp(iota_guess, tp[1], tp[n - 1]);

    ScaledDecay f;
    const auto nf = static_cast<Eigen::Index>(n - 1);
    f.tau.resize(nf);
    f.y.resize(nf);
    for (Eigen::Index k = 0; k < nf; ++k) {
        f.tau[k] = tp[k + 1] / iota_guess;
        f.y[k] = y[k + 1];
    }
    f.log_beta_min = std::log(options.beta_min);
    f.log_beta_range = std::log(options.beta_max / options.beta_min);
    auto u_of_beta = [&](double b) {
        const double s = std::clamp((std::log(b) - f.log_beta_min) / f.log_beta_range, 0.02, 0.98);
        return std::log(s / (1.0 - s));
    };
    Eigen::VectorXd best;
    double best_norm = std::numeric_limits<double>::infinity();
    int last_info = 0;
    for (double b0 : {beta_guess, 0.6, 1.0, 2.0, 4.0}) {
        Eigen::VectorXd x(2);
        x << u_of_beta(std::clamp(b0, beta_lo, beta_hi)), 0.0;
        Eigen::LevenbergMarquardt<ScaledDecay> lm(f);
        lm.parameters.maxfev = options.max_evaluations;
        lm.parameters.ftol = 1e-12;
        lm.parameters.xtol = 1e-12;
        const auto info = lm.minimize(x);
        last_info = static_cast<int>(info);
        if (!lm_converged(info) || !x.allFinite()) continue;
        if (lm.fnorm < best_norm) {
            best_norm = lm.fnorm;
            best = x;
        }
    }
    if (best.size() == 0)
        return decay_not_fitted(r, S::no_fit,
                                "Levenberg-Marquardt did not converge from any start (last info " +
                                    std::to_string(last_info) + ")");
    const double s_beta = logistic(best[0]);
    if (s_beta < 1e-3 || s_beta > 1.0 - 1e-3)
        return decay_not_fitted(r, S::no_fit,
                                "beta ran into its bound (beta = " + num(f.beta(best[0])) +
                                    ", bounds " + num(options.beta_min) + ".." +
                                    num(options.beta_max) + ")");
    const double beta = f.beta(best[0]);
    const double iota = iota_guess * std::exp(best[1]);
    if (iota < tp[1])
        return decay_not_fitted(r, S::no_fit,
                                "iota* = " + num(iota) + " shorter than the first sampled time " +
                                    num(tp[1]) + ": the decay is not resolved");

    // Residuals and Jacobian in (β, ι*) at the solution, in stress units, and the derivative of
    // the residuals with respect to the fixed σ_c (σ_0 − σ_c multiplies the decay).
    Eigen::MatrixXd jac(nf, 2);
    Eigen::VectorXd dres_dsc(nf);
    double ssr = 0.0;
    for (Eigen::Index k = 0; k < nf; ++k) {
        const double q = tp[k + 1] / iota;
        const double w = std::pow(q, beta);
        const double ew = w > kExpCutoff ? 0.0 : std::exp(-w);
        const double wew = w * ew;
        const double res = sigma_c + amp * ew - sigma[k + 1];
        ssr += res * res;
        jac(k, 0) = wew == 0.0 ? 0.0 : -amp * wew * std::log(q);
        jac(k, 1) = amp * wew * beta / iota;
        dres_dsc[k] = 1.0 - ew;
    }
    if (nf <= 2)
        return decay_not_fitted(r, S::no_fit,
                                "too few samples for an error estimate: " + std::to_string(n));
    const auto inv = least_squares_covariance(jac, 1.0);  // (JᵀJ)⁻¹
    if (!inv)
        return decay_not_fitted(r, S::no_fit,
                                "parameters not determined by the data (singular J^T J)");
    // cov = s²(JᵀJ)⁻¹ from the residual scatter, plus the uncertainty of the fixed σ_c carried
    // through the solution's sensitivity dθ/dσ_c = −(JᵀJ)⁻¹Jᵀ ∂r/∂σ_c: at 1% noise, leaving
    // it out understates the error of ι* by a third.
    const Eigen::Vector2d dtheta = -(*inv) * (jac.transpose() * dres_dsc);
    const double err_c = std::isfinite(err) ? err : 0.0;
    const std::optional<Eigen::MatrixXd> cov =
        (*inv) * (ssr / static_cast<double>(nf - 2)) + dtheta * dtheta.transpose() * err_c * err_c;
    double mean = 0.0;
    for (double v : sigma) mean += v;
    mean /= static_cast<double>(n);
    double sst = 0.0;
    for (double v : sigma) sst += (v - mean) * (v - mean);

    r.beta = beta;
    r.iota = iota;
    r.t_star = relaxation_time(iota, beta);
    r.covariance = *cov;
    r.beta_err = std::sqrt((*cov)(0, 0));
    r.iota_err = std::sqrt((*cov)(1, 1));
    const Eigen::Vector2d g(-r.t_star / beta * (1.0 + digamma(1.0 / beta) / beta), r.t_star / iota);
    r.t_star_err = std::sqrt(g.dot(*cov * g));
    r.r_squared = 1.0 - ssr / sst;
    r.rms = std::sqrt(ssr / static_cast<double>(nf));
    if (!std::isfinite(r.t_star) || !std::isfinite(r.t_star_err) || !r.covariance.allFinite())
        return decay_not_fitted(r, S::no_fit, "non-finite fit result");
    if (!(r.r_squared > options.min_r_squared))
        return decay_not_fitted(r, S::no_fit,
                                "the fitted decay describes the record no better than its mean "
                                "(R^2 = " +
                                    num(r.r_squared) + " <= " + num(options.min_r_squared) +
                                    "): it is not one decay from sigma_0 to sigma_c");
    r.finished = r.t_star <= options.finished_fraction * r.duration;
    r.status = S::ok;
    return r;
}

}  // namespace grainfork::analysis
