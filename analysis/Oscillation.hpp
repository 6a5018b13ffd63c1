#pragma once
#include <cstddef>
#include <span>
#include <string>

#include "analysis/Status.hpp"

namespace grainfork::analysis {

/// A contiguous range of samples [first, last) of a time series.
struct SampleWindow {
    std::size_t first = 0;
    std::size_t last = 0;  ///< one past the final sample
    std::size_t size() const { return last - first; }
    /// The part of `v` this window covers (v must be the full series the window was taken from).
    std::span<const double> slice(std::span<const double> v) const {
        return v.subspan(first, size());
    }
};

/// Samples with t_begin ≤ t_k ≤ t_end, both ends inclusive up to a tolerance of
/// 1e-9·(t_end − t_begin) so that a sample landing on a cycle boundary through rounding is kept.
/// `t` must be sorted ascending (a time series); the result is empty if no sample falls inside.
/// Throws std::invalid_argument if t_end < t_begin or either is not finite.
SampleWindow select_time_window(std::span<const double> t, double t_begin, double t_end);

/// The last `n_cycles` periods of the record: select_time_window(t, t.back() − n_cycles·period,
/// t.back()). E.g. the last 10 of 40 cycles of an oscillatory test. Throws
/// std::invalid_argument unless period > 0 and n_cycles > 0.
SampleWindow select_last_cycles(std::span<const double> t, double period, double n_cycles);

/// How the two signals are made dimensionless before the principal-axis eigen-decomposition.
enum class AxisNormalization {
    /// Each detrended signal divided by its sample standard deviation. The 2x2 covariance
    /// then is the correlation matrix [[1, r], [r, 1]], whose major axis is always the diagonal
    /// y = sign(r)·x; the slope in physical units is therefore sign(r)·s_stress/s_strain (the
    /// "reduced major axis"). For a noise-free ellipse this is |E*| = sqrt(E'² + E''²); noise
    /// of variance n² on a channel of amplitude A inflates its s by sqrt(1 + 2n²/A²).
    standard_deviation,
    /// Each detrended signal divided by its fitted sinusoid amplitude. Noise-free this gives the
    /// same |E*|; with noise, equal relative noise on both channels leaves it unbiased, unequal
    /// relative noise tilts the axis away from the diagonal.
    fitted_amplitude,
};

struct OscillationOptions {
    /// Order of the slow polynomial trend fitted alongside the sinusoid: 0 (constant),
    /// 1 (linear drift, default) or 2 (quadratic). The trend absorbs the settling of the
    /// packing after its velocities are zeroed, which is far larger than the oscillation.
    int trend_order = 1;
    AxisNormalization axis_normalization = AxisNormalization::standard_deviation;
};

/// Moduli of one oscillatory test (MODEL.md §7 item 6), from samples of the analysis window.
///
/// Both signals are least-squares fitted to x(t) = Σ_{j≤order} c_j u^j + a sin(ωt) + b cos(ωt)
/// with ω = 2π/T, t the absolute time of the record and u = (t − t_mid)/(half the window span)
/// (a centred, scaled time that keeps the design matrix well-conditioned). The sinusoid is
/// written A sin(ωt + φ), A = sqrt(a² + b²), φ = atan2(b, a), and as a phasor Z = a + i·b = A
/// e^{iφ}. The complex modulus is E* = Z_stress / Z_strain = E' + i E'': the storage modulus E' is
/// the part of the stress in phase with the *fitted* strain sinusoid, the loss modulus E'' the part
/// in quadrature, so a small phase offset of the recorded strain (e.g. from the sampling) does not
/// leak into E''.
///
/// Units: moduli in stress units per unit strain, as the inputs. Sign convention: pass strain
/// and stress with the signs that make the modulus positive (shear: (σ_xx − σ_yy)/2 vs γ; bulk:
/// P vs −ε, compressive stress positive). E'' > 0 means the stress leads the strain (dissipation).
struct OscillationFit {
    Status status = Status::no_fit;
    std::string reason;

    std::size_t samples = 0;  ///< samples in the window
    double cycles = 0.0;      ///< window length in periods, counting each sample as one Δt

    double strain_amplitude = 0.0;  ///< A of the fitted strain sinusoid (≥ 0)
    double stress_amplitude = 0.0;  ///< A of the fitted stress sinusoid (≥ 0)
    double strain_phase = 0.0;      ///< φ of the strain sinusoid A sin(ωt + φ), rad
    double stress_phase = 0.0;      ///< φ of the stress sinusoid, rad
    /// δ = φ_stress − φ_strain wrapped to (−π, π], rad; positive when the stress leads.
    double phase_lag = 0.0;

    double storage_modulus = 0.0;  ///< E' = (A_stress/A_strain)·cos δ
    double loss_modulus = 0.0;     ///< E'' = (A_stress/A_strain)·sin δ
    /// 1-sigma standard errors of E' and E'' from the stress fit's covariance; the fitted strain
    /// is treated as exact (it is imposed, and its own residual is usually tiny).
    double storage_modulus_stderr = 0.0;
    double loss_modulus_stderr = 0.0;

    double strain_residual_rms = 0.0;  ///< RMS of strain − fitted strain, strain units
    double stress_residual_rms = 0.0;  ///< RMS of stress − fitted stress, stress units

    /// Slope of the major axis of the detrended (strain, stress) loop, in stress per unit
    /// strain: the paper's estimator, made independent of the units of either signal by
    /// options.axis_normalization (see AxisNormalization). Noise-free it equals |E*|, i.e.
    /// E'·sqrt(1 + tan²δ), which is E' to second order in δ. NaN if the normalised loop is a
    /// circle (δ = ±90° exactly), where no axis exists.
    double principal_axis_slope = 0.0;

    bool ok() const { return status == Status::ok; }
};

/// Fit the moduli of one oscillatory test. `t`, `strain`, `stress` are the samples of the
/// analysis window (see select_last_cycles), t strictly increasing; pair each stress sample with
/// the strain of the configuration it was computed on. `period` is the known period T > 0 in
/// the units of t.
///
/// Returns no_fit with a reason for: fewer than 8 samples, a non-finite value, t not strictly
/// increasing, a window shorter than one period, fewer than 3 samples per period, a rank-
/// deficient design (sampling that aliases the period), a flat strain or a strain sinusoid not
/// resolved above its fit noise (amplitude < 5 standard errors).
/// Throws std::invalid_argument for mismatched lengths, period ≤ 0 or trend_order outside 0..2.
OscillationFit fit_oscillation(std::span<const double> t, std::span<const double> strain,
                               std::span<const double> stress, double period,
                               const OscillationOptions& options = {});

/// The moduli of an oscillatory test from its whole record (t from the test start, strain and
/// stress signed as fit_oscillation wants them): fit_oscillation on the samples of the last
/// `cycles` periods (select_last_cycles). The one oscillation fit of grainfork: the branch's
/// result.json and the analysis tables both come from it. `samples` is the window's size
/// whatever the outcome. Besides fit_oscillation's reasons, no_fit for a record without samples,
/// a non-finite time, or a stress that does not change in the window ("flat stress signal ...");
/// an ok fit on a window shorter than `cycles` by more than half a period says so in `reason`.
/// Throws std::invalid_argument as fit_oscillation and for cycles <= 0.
OscillationFit fit_last_cycles(std::span<const double> t, std::span<const double> strain,
                               std::span<const double> stress, double period, double cycles,
                               const OscillationOptions& options = {});

/// Slope of the major axis of the point cloud (x, y), made unit-free: each coordinate is
/// divided by its scale (s_x, s_y > 0), the 2x2 covariance of the scaled, centred cloud is
/// eigen-decomposed, and the major eigenvector's slope m̃ is mapped back as m = m̃·s_y/s_x.
/// Multiplying y by c and s_y by c leaves m̃ unchanged and m scaled by c, as a modulus must be.
/// Returns 0 if y is constant, NaN if the scaled covariance is isotropic (no major axis).
/// Throws std::invalid_argument for mismatched lengths, fewer than 2 points or scales ≤ 0.
double principal_axis_slope(std::span<const double> x, std::span<const double> y, double scale_x,
                            double scale_y);

}  // namespace grainfork::analysis
