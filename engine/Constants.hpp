#pragma once
// Engine-side constants, in one place.
#include <cstddef>

namespace grainfork {

/// "No index": no blow-up found, no bad particle.
inline constexpr std::size_t kNone = static_cast<std::size_t>(-1);

/// Verlet skin in d̄ by default: performance only, results do not depend on it. 0.15 rather
/// than 0.3: fewer candidate pairs for the distance pass, for rebuilds that stay rare (none in
/// 2e4 steps of a dense 1e4-grain shear up to I ~ 0.1; a 1e4-grain preparation 4% faster too;
/// docs/performance.md).
inline constexpr double kDefaultSkin = 0.15;

/// A step stops with a blow-up status if an overlap exceeds this fraction of the smaller radius.
inline constexpr double kDefaultMaxOverlapFraction = 0.5;

/// The paper's time steps (MODEL.md §4): shear and relaxation, and 10× that for the preparation.
inline constexpr double kPaperDt = 1.4e-3;
inline constexpr double kPaperPreparationDt = 1.4e-2;

/// The paper's loading (MODEL.md §7.4–7.5): target pressure / σ_yy and the strain a shear ends at.
inline constexpr double kPaperPressure = 1.014e-4;
inline constexpr double kPaperGammaMax = 0.3;

}  // namespace grainfork
