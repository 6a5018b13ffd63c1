#pragma once
#include <Eigen/Core>
#include <optional>
#include <unsupported/Eigen/NonLinearOptimization>

namespace grainfork::analysis {

/// Parameter covariance of a least-squares fit, cov = s²·(JᵀJ)⁻¹, with J the Jacobian of the
/// residuals with respect to the parameters at the solution (n rows, p columns) and s² the
/// residual variance Σr²/(n − p) (pass 1 for residuals already divided by absolute σ_k).
///
/// The inverse is taken through the SVD of J with its columns scaled to unit norm, so parameters
/// of very different magnitude (a stress of 1e-4 next to an exponent of 2) do not make the
/// matrix look singular. Returns nullopt when J is rank-deficient (smallest scaled singular value
/// below 1e-10 of the largest), i.e. some parameter combination is not determined by the data.
std::optional<Eigen::MatrixXd> least_squares_covariance(const Eigen::MatrixXd& jacobian, double s2);

/// Whether Eigen's Levenberg–Marquardt stopped at an optimum: a reduction or error criterion
/// was met, or a tolerance is too small for any further improvement.
bool lm_converged(Eigen::LevenbergMarquardtSpace::Status s);

}  // namespace grainfork::analysis
