#include "analysis/LeastSquaresCovariance.hpp"

#include <Eigen/SVD>
#include <cmath>

namespace grainfork::analysis {

std::optional<Eigen::MatrixXd> least_squares_covariance(const Eigen::MatrixXd& jacobian,
                                                        double s2) {
    const Eigen::Index p = jacobian.cols();
    if (p == 0 || jacobian.rows() < p || !jacobian.allFinite() || !std::isfinite(s2))
        return std::nullopt;
    // Column scaling J = J̃·D⁻¹ with D = diag(1/|col|): (JᵀJ)⁻¹ = D (J̃ᵀJ̃)⁻¹ D.
    Eigen::VectorXd d(p);
    for (Eigen::Index j = 0; j < p; ++j) {
        const double n = jacobian.col(j).norm();
        if (!(n > 0.0)) return std::nullopt;  // a parameter the residuals do not depend on
        d[j] = 1.0 / n;
    }
    const Eigen::MatrixXd scaled = jacobian * d.asDiagonal();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(scaled, Eigen::ComputeThinV);
    const Eigen::VectorXd& sv = svd.singularValues();
    if (!(sv[p - 1] > 1e-10 * sv[0])) return std::nullopt;
    const Eigen::MatrixXd& v = svd.matrixV();
    const Eigen::VectorXd inv_s2 = sv.cwiseAbs2().cwiseInverse();
    const Eigen::MatrixXd inv = v * inv_s2.asDiagonal() * v.transpose();
    return Eigen::MatrixXd(s2 * (d.asDiagonal() * inv * d.asDiagonal()));
}

bool lm_converged(Eigen::LevenbergMarquardtSpace::Status s) {
    using namespace Eigen::LevenbergMarquardtSpace;
    switch (s) {
        case RelativeReductionTooSmall:
        case RelativeErrorTooSmall:
        case RelativeErrorAndReductionTooSmall:
        case CosinusTooSmall:
        case FtolTooSmall:
        case XtolTooSmall:
        case GtolTooSmall:
            return true;
        default:
            return false;
    }
}

}  // namespace grainfork::analysis
