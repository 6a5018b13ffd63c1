#include "analysis/ShearCurve.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "analysis/Ensemble.hpp"

namespace grainfork::analysis {

namespace {

double at(std::span<const double> v, std::size_t k) {
    return v.empty() ? kNaN : v[k];
}
}  // namespace

double inertial_number(double shear_rate, double mean_diameter, double density, double pressure) {
    if (!(pressure > 0.0)) return kNaN;
    return std::abs(shear_rate) * mean_diameter * std::sqrt(density / pressure);
}

ShearCurveFeatures shear_curve_features(const ShearCurve& c, const ShearCurveOptions& options) {
    const std::size_t n = c.strain.size();
    if (c.tau.size() != n || c.pressure.size() != n || c.syy.size() != n ||
        (!c.z.empty() && c.z.size() != n) || (!c.phi.empty() && c.phi.size() != n))
        throw std::invalid_argument("shear_curve_features: series differ in length");
    if (!(options.stationary_end >= options.stationary_begin))
        throw std::invalid_argument("shear_curve_features: stationary_end < stationary_begin");

    ShearCurveFeatures f;
    for (double* v : {&f.peak_tau,       &f.peak_strain,       &f.peak_pressure,
                      &f.peak_z,         &f.peak_phi,          &f.end_strain,
                      &f.end_tau,        &f.end_pressure,      &f.end_z,
                      &f.end_phi,        &f.start_strain,      &f.start_tau,
                      &f.start_pressure, &f.start_z,           &f.start_phi,
                      &f.stationary_mu,  &f.stationary_mu_std, &f.stationary_pressure,
                      &f.stationary_z,   &f.stationary_phi})
        *v = kNaN;
    if (n == 0) {
        f.reason = "empty curve";
        f.stationary_reason = "empty curve";
        return f;
    }

    bool found = false;
    for (std::size_t k = 0; k < n; ++k)
        if (std::isfinite(c.tau[k]) && (!found || c.tau[k] > c.tau[f.peak_index])) {
            f.peak_index = k;
            found = true;
        }
    if (found) {
        const std::size_t k = f.peak_index;
        f.peak_tau = c.tau[k];
        f.peak_strain = c.strain[k];
        f.peak_pressure = c.pressure[k];
        f.peak_z = at(c.z, k);
        f.peak_phi = at(c.phi, k);
        f.status = Status::ok;
    } else {
        f.reason = "no finite shear stress";
    }
    f.end_strain = c.strain[n - 1];
    f.end_tau = c.tau[n - 1];
    f.end_pressure = c.pressure[n - 1];
    f.end_z = at(c.z, n - 1);
    f.end_phi = at(c.phi, n - 1);
    f.start_strain = c.strain[0];
    f.start_tau = c.tau[0];
    f.start_pressure = c.pressure[0];
    f.start_z = at(c.z, 0);
    f.start_phi = at(c.phi, 0);

    const double tol = 1e-9 * std::max(1.0, std::abs(options.stationary_end));
    std::vector<double> ratio, pressure, z, phi;
    for (std::size_t k = 0; k < n; ++k) {
        if (!(c.strain[k] >= options.stationary_begin - tol &&
              c.strain[k] <= options.stationary_end + tol))
            continue;
        const double mu = c.tau[k] / c.syy[k];
        if (std::isfinite(mu)) ratio.push_back(mu);
        pressure.push_back(c.pressure[k]);
        z.push_back(at(c.z, k));
        phi.push_back(at(c.phi, k));
    }
    // summarize() skips NaN: a window without a value gives NaN
    f.stationary_pressure = summarize(pressure).mean;
    f.stationary_z = summarize(z).mean;
    f.stationary_phi = summarize(phi).mean;
    const EnsembleStats s = summarize(ratio);
    f.stationary_count = s.count;
    if (s.count == 0) {
        f.stationary_reason = "no usable sample in the stationary strain window";
    } else {
        f.stationary_mu = s.mean;
        f.stationary_mu_std = s.stddev;  // NaN with a single sample
        f.stationary_status = Status::ok;
    }
    return f;
}

}  // namespace grainfork::analysis
