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

// ---------------------------------------------------------------------------------------------
// The paper's relaxation: σ_c measured at the end of the record, β and ι* fitted with σ_c fixed.

struct ResidualStressOptions {
    /// The final window is t − t_0 ≥ window_start × (t_last − t_0), i.e. the second half of the
    /// record by default. With t* ≤ T_r/10 (a finished decay) the window starts past 5 t*, where
    /// a compressed or exponential decay (β ≥ 1) has less than 1% of its amplitude left; on the
    /// log-spaced record of a relaxation test it holds ~9 (paper T_r) to ~13 (quickstart) of the
    /// 200 samples. A window in time, not a count of rows, does not depend on the sampling.
    double window_start = 0.5;
    /// The window is widened backwards to at least this many samples (short records).
    std::size_t min_samples = 3;
};

/// σ_c = mean of σ over the final window of the record, with its standard error s/sqrt(m) (s the
/// sample standard deviation of the m window samples). Non-finite samples are skipped. `value` is
/// finite for any record with a finite sample in its window; `err` and `scatter` need m ≥ 2.
/// Note that successive samples of a slowly drifting record are correlated, so `err` is a lower
/// bound on the uncertainty of σ_c as an estimate of the asymptote.
struct ResidualStress {
    double value = 0.0;         ///< σ_c, units of σ
    double err = 0.0;           ///< standard error of the mean, units of σ
    double scatter = 0.0;       ///< sample standard deviation s of the window, units of σ
    std::size_t samples = 0;    ///< m, the finite samples averaged
    double window_begin = 0.0;  ///< t − t_0 of the first window sample, units of t
};

/// Throws std::invalid_argument for mismatched lengths or window_start outside [0, 1].
ResidualStress residual_stress(std::span<const double> t, std::span<const double> sigma,
                               const ResidualStressOptions& options = {});

/// Outcome of analyze_relaxation: `ok` (σ_c, β, ι*, t* finite), `no_decay` (the record does not
/// decay: σ_c finite, β, ι*, t* NaN) or `no_fit` (it decays but the fit failed: σ_c finite, the
/// rest NaN, the reason says why).
enum class RelaxationStatus { ok, no_decay, no_fit };
const char* to_string(RelaxationStatus s);

struct RelaxationOptions {
    ResidualStressOptions residual;
    /// The record decays if |σ_0| − |σ_c| > significance × (standard error of σ_c); otherwise
    /// (σ_c not significantly below σ_0 in magnitude, or above it) the status is no_decay.
    double significance = 3.0;
    /// The decay is finished within the record if t* ≤ finished_fraction × T_r (T_r = t_last −
    /// t_0). The paper requires t* ≪ T_r; an unfinished decay keeps its fit (flagged).
    double finished_fraction = 0.1;
    /// Bounds on β (as for RelaxationFitOptions); a fit running into one is no_fit.
    double beta_min = 0.05;
    double beta_max = 10.0;
    int max_evaluations = 2000;
    /// A fit whose R² is not above this is no_fit: the decay from σ_0 to σ_c then describes the
    /// record no better than its mean does (a record that first moves away from σ_c, then back,
    /// is not one decay).
    double min_r_squared = 0.0;
    /// The free-σ_c fit reported alongside (fit_relaxation); t* beyond the record makes it
    /// no_fit there, since its σ_c would be an extrapolation.
    RelaxationFitOptions free;
};

/// The relaxation as the paper defines it (its Eqs. for the normalised decay and the mean time):
///
///     (σ(t) − σ_c)/(σ_0 − σ_c) = exp(−(t/ι*)^β),     t* = (ι*/β)·Γ(1/β)
///
/// with σ_0 the first sample, σ_c = residual_stress(t, σ) (the final-window mean, always
/// reported) and only β and ι* fitted (Levenberg–Marquardt on the stress, samples after the
/// first, the same parameterisation and starts as fit_relaxation). 1-sigma errors: s²(JᵀJ)⁻¹
/// from the Jacobian J in (β, ι*) with s² = Σr²/(n − 2), plus the standard error of σ_c carried
/// through the solution's sensitivity to it (dθ/dσ_c = −(JᵀJ)⁻¹Jᵀ ∂r/∂σ_c); t*'s error
/// propagated linearly from that covariance. `free` holds the three-parameter fit.
struct RelaxationAnalysis {
    RelaxationStatus status = RelaxationStatus::no_fit;
    std::string reason;

    std::size_t samples = 0;  ///< samples given, including the first
    double sigma_0 = 0.0;     ///< the first sample
    ResidualStress residual;  ///< σ_c with its error and window

    double beta = 0.0, beta_err = 0.0;
    double iota = 0.0, iota_err = 0.0;                     ///< units of t
    double t_star = 0.0, t_star_err = 0.0;                 ///< units of t
    Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();  ///< of (β, ι*)
    double r_squared = 0.0;  ///< 1 − Σr²/Σ(σ − mean σ)², over all samples
    double rms = 0.0;        ///< sqrt(Σr²/n) over the samples after the first, units of σ
    double duration = 0.0;   ///< T_r = t_last − t_0
    /// t* ≤ finished_fraction × T_r (false without a fit).
    bool finished = false;

    RelaxationFit free;  ///< σ_c as a third free parameter

    bool ok() const { return status == RelaxationStatus::ok; }
    double sigma_c() const { return residual.value; }
};

/// Never throws for bad data: a record with fewer than 3 samples, a non-finite σ_0, times not
/// strictly increasing or non-finite is no_fit (σ_c still reported if a finite window sample
/// exists). Throws std::invalid_argument for mismatched lengths or inconsistent options.
RelaxationAnalysis analyze_relaxation(std::span<const double> t, std::span<const double> sigma,
                                      const RelaxationOptions& options = {});

}  // namespace grainfork::analysis
