#pragma once
#include <Eigen/Core>
#include <cstddef>
#include <span>
#include <string>

#include "analysis/Status.hpp"

namespace grainfork::analysis {

struct RelaxationFitOptions {
    /// Fraction of the samples (the last ones) whose mean is the initial guess of σ_c and
    /// whose scatter about their least-squares line in t estimates the noise; at least 3
    /// samples are used.
    double tail_fraction = 0.1;
    /// Bounds on β, enforced by the parameterisation ln β = ln β_min + ln(β_max/β_min)·s(u)
    /// with s the logistic function; a fit that runs into a bound is reported as no_fit.
    double beta_min = 0.05;
    double beta_max = 10.0;
    /// No fit unless |σ_0 − σ_c| exceeds noise_factor × (noise of the tail samples).
    double noise_factor = 5.0;
    /// A relaxation decays: no fit if |σ_c| ≥ |σ_0| (a stress that grows in magnitude, e.g. a
    /// monotonic increase of a positive pressure). A negative τ relaxing up towards 0 is a decay.
    bool require_decay = true;
    /// No fit if ι* exceeds the record duration: less than 1 − 1/e of the relaxation would
    /// have been observed and σ_c would be an extrapolation.
    bool require_iota_within_record = true;
    /// Function evaluations allowed to each Levenberg–Marquardt start.
    int max_evaluations = 2000;
};

/// Fit of a stress relaxation (MODEL.md §7 item 7, and the paper's section "Stress relaxation"):
///
///     (σ(t) − σ_c)/(σ_0 − σ_c) = exp(−(t/ι*)^β),     t* = ∫₀^∞ exp(−(t/ι*)^β) dt = (ι*/β)·Γ(1/β)
///
/// σ_0 is fixed to the first sample and t is measured from it (record the starting state of
/// the relaxation test as the first sample, at t = 0). Free parameters: σ_c (residual stress,
/// units of σ), β (dimensionless; > 1 compressed, < 1 stretched) and ι* (units of t).
///
/// Method: Eigen's Levenberg–Marquardt (unsupported NonLinearOptimization module) with an
/// analytic Jacobian, on stress scaled by the guessed amplitude and time by the guessed ι*, with
/// ln ι* and a bounded logistic transform of ln β as the optimised variables (keeps ι* > 0 and
/// β inside its bounds). Initial guess: σ_c = mean of the tail, then β and ι* from the line
/// ln(−ln y) = β ln t − β ln ι* through the points with y in (0.02, 0.98); the fit is also
/// started from β = 0.6, 1 and 2 and the lowest residual wins.
///
/// Uncertainties are 1-sigma, from cov = s²(JᵀJ)⁻¹ with J the Jacobian of the residuals with
/// respect to (σ_c, β, ι*) at the solution and s² = Σr²/(n − 3) over the n samples after the
/// first (the first one's residual is zero by construction). t*'s uncertainty is propagated
/// linearly through the full covariance.
struct RelaxationFit {
    Status status = Status::no_fit;
    std::string reason;

    std::size_t samples = 0;  ///< samples given, including the first (σ_0)
    double sigma_0 = 0.0;     ///< the first sample, fixed

    double sigma_c = 0.0;  ///< residual stress, units of σ
    double beta = 0.0;     ///< exponent, dimensionless
    double iota = 0.0;     ///< timescale ι*, units of t
    double t_star = 0.0;   ///< characteristic time (ι*/β)·Γ(1/β), units of t

    double sigma_c_err = 0.0;  ///< 1-sigma uncertainties
    double beta_err = 0.0;
    double iota_err = 0.0;
    double t_star_err = 0.0;
    /// Covariance of (σ_c, β, ι*) in that order.
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();

    double r_squared = 0.0;  ///< 1 − Σr²/Σ(σ − mean σ)², over all samples
    double rms = 0.0;        ///< sqrt(Σr²/n) over the samples after the first, units of σ
    int lm_info = 0;         ///< Eigen::LevenbergMarquardtSpace::Status of the accepted start
    int evaluations = 0;     ///< function evaluations of the accepted start

    bool ok() const { return status == Status::ok; }
};

/// Fit (σ(t) − σ_c)/(σ_0 − σ_c) = exp(−(t/ι*)^β) to the curve (t_k, σ_k); t strictly increasing
/// (log-spaced in practice). Returns no_fit with a reason, never garbage, for: fewer than 8
/// samples, a non-finite value, t not strictly increasing, a flat signal, no relaxation above
/// the noise, a stress growing in magnitude (see require_decay), non-convergence, β at a bound,
/// ι* before the first sampled time (decay not resolved) or beyond the record (see
/// require_iota_within_record), or parameters the data do not determine (singular JᵀJ). Throws
/// std::invalid_argument only for mismatched lengths or inconsistent options.
RelaxationFit fit_relaxation(std::span<const double> t, std::span<const double> sigma,
                             const RelaxationFitOptions& options = {});

/// t* = (ι*/β)·Γ(1/β), the time integral of exp(−(t/ι*)^β) from 0 to ∞ (units of ι*).
double relaxation_time(double iota, double beta);

/// The model σ(t) = σ_c + (σ_0 − σ_c)·exp(−(t/ι*)^β).
double relaxation_model(double t, double sigma_0, double sigma_c, double beta, double iota);

}  // namespace grainfork::analysis
