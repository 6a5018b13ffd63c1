#pragma once
#include <cstdint>
#include <filesystem>
#include <vector>

namespace grainfork::analysis::test {

/// A synthetic run directory written exactly as docs/branches.md and run/RunDirectory.hpp
/// describe (manifest.json, config.toml, thermo.csv with shear rows, branches/<stem>/<kind>/ with
/// spec.json, timeseries.csv, result.json), with known moduli and relaxation parameters so that
/// the analysis can be checked against the truth before (and independently of) the branch
/// engine. The numbers mimic the paper qualitatively: τ peaks near γ ≈ 1e-3 and is stationary
/// past 0.15, Z drops from 3.8 to 2.7, G and K fall with γ, residual stresses vanish with damage.
struct FixtureSpec {
    std::uint64_t seed = 1;
    std::uint64_t n = 600;
    double sigma_yy = 1.014e-4;
    double shear_rate = 1e-4;
    /// τ/σ_yy in the stationary window (exactly, up to the noise of `noise`).
    double mu_stationary = 0.3;
    double G0 = 0.05, K0 = 0.12;
    /// Relative seed-to-seed scatter of the moduli (G = G_true(γ)·(1 + scatter·N(0,1))).
    double modulus_scatter = 0.0;
    /// Relative noise of the shear curve samples.
    double noise = 0.0;
    /// Make snapshots 3..7 degenerate (see kDegenerate* below).
    bool degenerate = true;
    bool write_config = true;
    bool write_thermo = true;
};

/// Snapshot indices of the degenerate cases (with FixtureSpec::degenerate).
inline constexpr std::size_t kFailedShear = 3;      ///< oscillatory-shear failed (failure.json)
inline constexpr std::size_t kMissingBranches = 4;  ///< no oscillatory-bulk, no relaxation dir
inline constexpr std::size_t kFlat = 5;      ///< bulk stress flat; τ relaxation flat; P noise only
inline constexpr std::size_t kTooShort = 6;  ///< oscillatory-shear 5 rows; NaN in relaxation P
inline constexpr std::size_t kIncomplete = 7;  ///< relaxation without result.json

struct FixtureTruth {
    std::vector<double> target;  ///< target strains of the snapshots, index order
    std::vector<double> G, G_loss, K, K_loss;
    std::vector<double> P_0, P_c, P_beta, P_iota, tau_0, tau_c, tau_beta, tau_iota;
    double stationary_pressure = 0.0;  ///< mean P over γ ∈ [0.15, 0.3]
};

/// The default snapshot strains: 0 and 18 log-spaced from 1e-4 to 0.3 (MODEL.md §7.5).
std::vector<double> fixture_strains();

/// Writes the run directory `dir` (created; existing content is replaced).
FixtureTruth write_run_fixture(const std::filesystem::path& dir, const FixtureSpec& spec = {});

/// A fresh empty directory under the system temp dir, unique to this process and `name`.
std::filesystem::path fresh_dir(const std::string& name);

}  // namespace grainfork::analysis::test
