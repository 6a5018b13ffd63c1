#include "analysis/RelaxationFit.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <unsupported/Eigen/NonLinearOptimization>
#include <vector>

#include "analysis/LeastSquaresCovariance.hpp"

namespace grainfork::analysis {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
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

bool converged(Eigen::LevenbergMarquardtSpace::Status s) {
    using namespace Eigen::LevenbergMarquardtSpace;
    switch (s) {
        case RelativeReductionTooSmall:
        case RelativeErrorTooSmall:
        case RelativeErrorAndReductionTooSmall:
        case CosinusTooSmall:
        // "tolerance too small": no further improvement is possible, i.e. at the optimum
        case FtolTooSmall:
        case XtolTooSmall:
        case GtolTooSmall:
            return true;
        default:
            return false;
    }
}

// ψ(x) = d ln Γ/dx by a central difference of lgamma (relative accuracy ~1e-9, which is
// plenty for an error bar).
double digamma(double x) {
    const double h = 1e-5 * std::max(1.0, x);
    return (std::lgamma(x + h) - std::lgamma(x - h)) / (2.0 * h);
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
    std::vector<double> tp(n);
    for (std::size_t k = 0; k < n; ++k) tp[k] = t[k] - t[0];
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int np = 0;
    for (std::size_t k = 1; k < n; ++k) {
        const double y = (sigma[k] - tail_mean) / amp;
        if (y > 0.02 && y < 0.98) {
            const double lx = std::log(tp[k]), ly = std::log(-std::log(y));
            sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
            ++np;
        }
    }
    double beta_guess = kNaN, iota_guess = kNaN;
    if (np >= 2) {
        const double den = np * sxx - sx * sx;
        if (den > 0.0) {
            beta_guess = (np * sxy - sx * sy) / den;
            const double intercept = (sy - beta_guess * sx) / np;
            iota_guess = std::exp(-intercept / beta_guess);
        }
    }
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
        if (!converged(info) || !x.allFinite()) continue;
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
