#pragma once
#include <Eigen/Core>
#include <cstddef>
#include <span>
#include <string>

#include "analysis/Status.hpp"

namespace grainfork::analysis {

/// μ(I) = μ_1 + (μ_2 − μ_1)/(I_0/I + 1), the local rheology of dense granular flow
/// (GDR MiDi 2004; Jop, Forterre, Pouliquen 2006). I and I_0 dimensionless, μ = τ/σ_yy.
double mu_of_i(double inertial_number, double mu_1, double mu_2, double i_0);

struct MuIFitOptions {
    /// With per-point σ_k: false (default) treats them as relative weights and scales the
    /// covariance by the reduced χ² (cov = s²(JᵀJ)⁻¹); true takes them as absolute 1-sigma
    /// errors (cov = (JᵀJ)⁻¹). Without σ_k the covariance is always scaled by s².
    bool absolute_sigma = false;
    /// Function evaluations allowed to each Levenberg–Marquardt start.
    int max_evaluations = 2000;
    /// "Constrained" flags (MuIFit::mu_1_constrained, ...): a parameter's relative 1-sigma error
    /// must be below this, and the data must reach the regime it describes (see MuIFit).
    double max_relative_error = 0.25;
    /// μ(I) is within a quarter of its range from μ_1 for I < I_0/3 and from μ_2 for I > 3·I_0
    /// (1/(I_0/I + 1) = 1/4 and 3/4): the data constrain μ_1 only with a point below
    /// I_0/plateau_factor, μ_2 only with one above I_0·plateau_factor.
    double plateau_factor = 3.0;
};

/// Fit of μ(I) = μ_1 + (μ_2 − μ_1)/(I_0/I + 1) to points (I_k, μ_k[, σ_k]) with Eigen's
/// Levenberg–Marquardt (analytic Jacobian; I_0 optimised as ln I_0 to keep it positive).
/// Initial guess μ_1 = min μ, μ_2 = 1.2·max μ, I_0 = geometric mean of the I_k; the fit is also
/// started with I_0 at the smallest and the largest I_k, and the lowest χ² wins.
/// Uncertainties are 1-sigma from the Jacobian in (μ_1, μ_2, I_0) at the solution. μ_2 and I_0
/// are only determined if the I_k reach well past I_0; otherwise expect large errors or no_fit.
struct MuIFit {
    Status status = Status::no_fit;
    std::string reason;

    std::size_t samples = 0;
    double mu_1 = 0.0, mu_2 = 0.0, i_0 = 0.0;
    double mu_1_err = 0.0, mu_2_err = 0.0, i_0_err = 0.0;
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  ///< of (μ_1, μ_2, I_0)

    /// Which parameters the data determine (with an ok fit): μ_1 if some I_k ≤ I_0/3, μ_2 if
    /// some I_k ≥ 3·I_0, I_0 if min I_k < I_0 < max I_k, each also with a relative error below
    /// max_relative_error. A fit over I ≪ I_0 (the paper's loading table alone) constrains μ_1
    /// only: μ_2 and I_0 are then an extrapolation, however small their formal errors.
    bool mu_1_constrained = false, mu_2_constrained = false, i_0_constrained = false;
    double i_min = 0.0, i_max = 0.0;  ///< the range of the data

    double r_squared = 0.0;     ///< unweighted, 1 − Σ(μ − fit)²/Σ(μ − mean μ)²
    double rms = 0.0;           ///< unweighted RMS of μ − fit
    double chi2_reduced = 0.0;  ///< Σ((μ − fit)/σ)²/(n − 3) (σ = 1 without weights)
    int lm_info = 0;
    int evaluations = 0;

    bool ok() const { return status == Status::ok; }
};

/// Fit μ(I). `sigma` is empty (unweighted) or holds one σ_k > 0 per point. Returns no_fit with a
/// reason for fewer than 4 points, a non-finite value, I_k ≤ 0, σ_k ≤ 0, μ independent of I,
/// non-convergence or parameters not determined by the data. Throws std::invalid_argument only
/// for mismatched lengths or max_evaluations ≤ 0.
MuIFit fit_mu_of_i(std::span<const double> inertial_number, std::span<const double> mu,
                   std::span<const double> sigma = {}, const MuIFitOptions& options = {});

}  // namespace grainfork::analysis
