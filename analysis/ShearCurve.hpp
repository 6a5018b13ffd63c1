#pragma once
#include <cstddef>
#include <span>
#include <string>

#include "analysis/Status.hpp"

namespace grainfork::analysis {

/// Inertial number I = |γ̇|·d̄·sqrt(ρ/P) (MODEL.md §1; never rescaled to match the paper's
/// labels). γ̇ in 1/time, d̄ length, ρ mass per area, P stress (force per length in 2D):
/// I is dimensionless. Returns NaN unless P > 0 (an unjammed packing has no inertial number).
double inertial_number(double shear_rate, double mean_diameter, double density, double pressure);

/// The time series of one simple-shear run, one entry per sample. Compressive stress positive
/// (MODEL.md §6): τ = −σ_xy, P = (σ_xx + σ_yy)/2. `z` and `phi` may be empty (then their features
/// are NaN); the others must all have the length of `strain`.
struct ShearCurve {
    std::span<const double> strain;    ///< accumulated shear strain γ
    std::span<const double> tau;       ///< shear stress τ
    std::span<const double> pressure;  ///< P
    std::span<const double> syy;       ///< σ_yy (the controlled normal stress)
    std::span<const double> z;         ///< coordination number Z
    std::span<const double> phi;       ///< packing fraction φ
};

struct ShearCurveOptions {
    /// Strain window [begin, end] (inclusive up to 1e-9) of the stationary stage (paper: past
    /// γ ≈ 0.15, run to 0.3).
    double stationary_begin = 0.15;
    double stationary_end = 0.3;
};

/// Features of a shear curve (MODEL.md §8).
struct ShearCurveFeatures {
    Status status = Status::no_fit;  ///< peak and end features
    std::string reason;

    std::size_t peak_index = 0;  ///< sample of the largest finite τ (the first one if tied)
    double peak_tau = 0.0, peak_strain = 0.0, peak_pressure = 0.0, peak_z = 0.0, peak_phi = 0.0;
    /// The last sample (at γ ≥ gamma_max: the paper's "plateau" values τ_plt, Z_plt at γ = 0.3).
    double end_strain = 0.0, end_tau = 0.0, end_pressure = 0.0, end_z = 0.0, end_phi = 0.0;
    /// The first sample (the state at γ = 0 when the curve starts with the shear).
    double start_strain = 0.0, start_tau = 0.0, start_pressure = 0.0, start_z = 0.0,
           start_phi = 0.0;

    /// Stationary friction μ = mean(τ/σ_yy) over the stationary window, with the sample
    /// standard deviation of the per-sample ratios and their count (samples with a non-finite
    /// ratio, e.g. σ_yy = 0, are skipped). no_fit if no sample is usable.
    Status stationary_status = Status::no_fit;
    std::string stationary_reason;
    double stationary_mu = 0.0;
    double stationary_mu_std = 0.0;
    std::size_t stationary_count = 0;
    /// Means of P, Z, φ over the samples of the stationary window with a finite value (NaN if
    /// none): the plateau values of the stationary stage.
    double stationary_pressure = 0.0, stationary_z = 0.0, stationary_phi = 0.0;

    bool ok() const { return status == Status::ok; }
};

/// Peak, end and stationary-stage features of `curve`. Throws std::invalid_argument for
/// mismatched lengths or an inverted window; an empty curve or one without a finite τ is no_fit.
ShearCurveFeatures shear_curve_features(const ShearCurve& curve,
                                        const ShearCurveOptions& options = {});

}  // namespace grainfork::analysis
