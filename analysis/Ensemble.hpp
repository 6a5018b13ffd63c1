#pragma once
#include <cstddef>
#include <limits>
#include <span>
#include <vector>

namespace grainfork::analysis {

/// Statistics of one quantity over an ensemble of realizations (e.g. the 30 seeds of the
/// paper). NaN entries (a realization that did not produce the value) are ignored and `count`
/// says how many entries were used; ±inf is kept, so a blown-up realization shows in the mean
/// instead of vanishing silently. Units: those of the values.
struct EnsembleStats {
    std::size_t count = 0;
    double mean = std::numeric_limits<double>::quiet_NaN();  ///< NaN if count = 0
    /// Sample standard deviation sqrt(Σ(x − mean)²/(count − 1)); NaN if count < 2.
    double stddev = std::numeric_limits<double>::quiet_NaN();
    /// Standard error of the mean, stddev/sqrt(count); NaN if count < 2.
    double sem = std::numeric_limits<double>::quiet_NaN();
};

/// Statistics of `values`, ignoring NaN (two-pass: mean, then squared deviations).
EnsembleStats summarize(std::span<const double> values);

struct KeyedStats {
    double key = 0.0;
    EnsembleStats stats;
};

/// Statistics grouped by key: the pairs (keys[k], values[k]) with exactly equal keys form one
/// group (keys written from the same configuration value are bit-identical across
/// realizations). Sorted by ascending key; pairs with a NaN key are skipped. Throws
/// std::invalid_argument if the lengths differ.
std::vector<KeyedStats> summarize_by_key(std::span<const double> keys,
                                         std::span<const double> values);

}  // namespace grainfork::analysis
