#pragma once
// Engine-side constants, in one place.
#include <cstddef>

namespace grainfork {

/// "No index": no blow-up found, no bad particle.
inline constexpr std::size_t kNone = static_cast<std::size_t>(-1);

/// Verlet skin in d̄ by default: performance only, results do not depend on it.
inline constexpr double kDefaultSkin = 0.3;

/// A step stops with a blow-up status if an overlap exceeds this fraction of the smaller radius.
inline constexpr double kDefaultMaxOverlapFraction = 0.5;

/// The paper's time steps (MODEL.md §4): shear and relaxation, and 10× that for the preparation.
inline constexpr double kPaperDt = 1.4e-3;
inline constexpr double kPaperPreparationDt = 1.4e-2;

/// The paper's loading (MODEL.md §7.4–7.5): target pressure / σ_yy and the strain a shear ends at.
inline constexpr double kPaperPressure = 1.014e-4;
inline constexpr double kPaperGammaMax = 0.3;

}  // namespace grainfork
