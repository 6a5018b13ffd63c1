#include "analysis/MuIFit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unsupported/Eigen/NonLinearOptimization>

#include "analysis/LeastSquaresCovariance.hpp"

namespace grainfork::analysis {

namespace {

MuIFit no_fit(MuIFit r, std::string reason) {
    r.status = Status::no_fit;
    r.reason = std::move(reason);
    for (double* v : {&r.mu_1, &r.mu_2, &r.i_0, &r.mu_1_err, &r.mu_2_err, &r.i_0_err, &r.r_squared,
                      &r.rms, &r.chi2_reduced})
        *v = kNaN;
    r.covariance.setConstant(kNaN);
    return r;
}

// Weighted residuals r_k = (μ(I_k) − μ_k)/σ_k in x = (μ_1, μ_2, ln I_0).
struct MuIResiduals {
    Eigen::VectorXd i, mu, inv_sigma;
    int values() const { return static_cast<int>(mu.size()); }
    int inputs() const { return 3; }

    int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
        const double i0 = std::exp(x[2]);
        for (Eigen::Index k = 0; k < mu.size(); ++k)
            f[k] = (mu_of_i(i[k], x[0], x[1], i0) - mu[k]) * inv_sigma[k];
        return f.allFinite() ? 0 : -1;
    }

    int df(const Eigen::VectorXd& x, Eigen::MatrixXd& j) const {
        const double i0 = std::exp(x[2]);
        for (Eigen::Index k = 0; k < mu.size(); ++k) {
            const double g = i[k] / (i[k] + i0);  // 1/(I_0/I + 1)
            j(k, 0) = (1.0 - g) * inv_sigma[k];
            j(k, 1) = g * inv_sigma[k];
            // ∂g/∂ln I_0 = −I I_0/(I + I_0)² = −g(1 − g)
            j(k, 2) = -(x[1] - x[0]) * g * (1.0 - g) * inv_sigma[k];
        }
        return j.allFinite() ? 0 : -1;
    }
};

}  // namespace

double mu_of_i(double inertial_number, double mu_1, double mu_2, double i_0) {
    return mu_1 + (mu_2 - mu_1) / (i_0 / inertial_number + 1.0);
}

MuIFit fit_mu_of_i(std::span<const double> inertial_number, std::span<const double> mu,
                   std::span<const double> sigma, const MuIFitOptions& options) {
    if (inertial_number.size() != mu.size() || (!sigma.empty() && sigma.size() != mu.size()))
        throw std::invalid_argument(
            "fit_mu_of_i: inertial_number, mu (and sigma if given) differ in length");
    if (options.max_evaluations <= 0 || !(options.max_relative_error > 0.0) ||
        !(options.plateau_factor >= 1.0))
        throw std::invalid_argument(
            "fit_mu_of_i: need max_evaluations > 0, max_relative_error > 0, plateau_factor >= 1");

    MuIFit r;
    const std::size_t n = mu.size();
    r.samples = n;
    if (n < 4) return no_fit(r, "too few points: " + std::to_string(n) + " < 4");
    for (std::size_t k = 0; k < n; ++k) {
        if (!std::isfinite(inertial_number[k]) || !std::isfinite(mu[k]) ||
            (!sigma.empty() && !std::isfinite(sigma[k])))
            return no_fit(r, "non-finite value in input at point " + std::to_string(k));
        if (!(inertial_number[k] > 0.0))
            return no_fit(r, "inertial number must be > 0 (point " + std::to_string(k) + ")");
        if (!sigma.empty() && !(sigma[k] > 0.0))
            return no_fit(r, "sigma must be > 0 (point " + std::to_string(k) + ")");
    }
    const auto [lo, hi] = std::minmax_element(mu.begin(), mu.end());
    if (!(*hi - *lo > 1e-12 * std::max(std::abs(*lo), std::abs(*hi))))
        return no_fit(r, "mu does not vary with I");
    const auto [ilo, ihi] = std::minmax_element(inertial_number.begin(), inertial_number.end());
    r.i_min = *ilo, r.i_max = *ihi;
    if (*ilo == *ihi) return no_fit(r, "all points at the same I");

    MuIResiduals f;
    const auto ni = static_cast<Eigen::Index>(n);
    f.i = Eigen::Map<const Eigen::VectorXd>(inertial_number.data(), ni);
    f.mu = Eigen::Map<const Eigen::VectorXd>(mu.data(), ni);
    if (sigma.empty())
        f.inv_sigma = Eigen::VectorXd::Ones(ni);
    else
        f.inv_sigma = Eigen::Map<const Eigen::VectorXd>(sigma.data(), ni).cwiseInverse();
    const double log_geomean = f.i.array().log().mean();

    Eigen::VectorXd best;
    double best_norm = std::numeric_limits<double>::infinity();
    int last_info = 0;
    for (double log_i0 : {log_geomean, std::log(*ilo), std::log(*ihi)}) {
        Eigen::VectorXd x(3);
        x << *lo, 1.2 * *hi, log_i0;
        Eigen::LevenbergMarquardt<MuIResiduals> lm(f);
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

    // Jacobian in (μ_1, μ_2, I_0): the ln I_0 column divided by I_0.
    const double i0 = std::exp(best[2]);
    Eigen::MatrixXd jac(ni, 3);
    f.df(best, jac);
    jac.col(2) /= i0;
    Eigen::VectorXd res(ni);
    f(best, res);
    const double chi2 = res.squaredNorm();
    r.chi2_reduced = chi2 / static_cast<double>(n - 3);
    const bool scale = sigma.empty() || !options.absolute_sigma;
    const auto cov = least_squares_covariance(jac, scale ? r.chi2_reduced : 1.0);
    if (!cov) return no_fit(r, "parameters not determined by the data (singular J^T J)");

    double ssr = 0.0;
    for (Eigen::Index k = 0; k < ni; ++k) {
        const double d = mu_of_i(f.i[k], best[0], best[1], i0) - f.mu[k];
        ssr += d * d;
    }
    const double sst = (f.mu.array() - f.mu.mean()).square().sum();

    r.mu_1 = best[0];
    r.mu_2 = best[1];
    r.i_0 = i0;
    r.covariance = *cov;
    r.mu_1_err = std::sqrt((*cov)(0, 0));
    r.mu_2_err = std::sqrt((*cov)(1, 1));
    r.i_0_err = std::sqrt((*cov)(2, 2));
    r.r_squared = 1.0 - ssr / sst;
    r.rms = std::sqrt(ssr / static_cast<double>(n));
    if (!r.covariance.allFinite()) return no_fit(r, "non-finite fit result");
    r.status = Status::ok;
    const auto precise = [&](double v, double err) {
        return std::abs(err) < options.max_relative_error * std::abs(v);
    };
    r.mu_1_constrained = precise(r.mu_1, r.mu_1_err) && *ilo <= i0 / options.plateau_factor;
    r.mu_2_constrained = precise(r.mu_2, r.mu_2_err) && *ihi >= i0 * options.plateau_factor;
    r.i_0_constrained = precise(r.i_0, r.i_0_err) && *ilo < i0 && i0 < *ihi;
    return r;
}

}  // namespace grainfork::analysis
