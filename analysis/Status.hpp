#pragma once
#include <limits>
#include <string>

namespace grainfork::analysis {

/// Outcome of an estimator or fit. Degenerate data (too few points, NaN, a flat signal, a fit
/// that does not converge) is not an error: the estimator returns `no_fit` with a reason that
/// names what was wrong, and the numeric fields of the result are NaN. Exceptions are kept for
/// programmer errors only (mismatched vector lengths, a non-positive period, ...).
enum class Status { ok, no_fit };

/// The value of a number that is not defined (a failed fit, a missing column): NaN.
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

inline const char* to_string(Status s) {
    return s == Status::ok ? "ok" : "no_fit";
}

}  // namespace grainfork::analysis
