#include "analysis/Ensemble.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

namespace grainfork::analysis {

EnsembleStats summarize(std::span<const double> values) {
    EnsembleStats s;
    double sum = 0.0;
    for (double v : values)
        if (!std::isnan(v)) {
            sum += v;
            ++s.count;
        }
    if (s.count == 0) return s;
    s.mean = sum / static_cast<double>(s.count);
    if (s.count < 2) return s;
    double ss = 0.0;
    for (double v : values)
        if (!std::isnan(v)) ss += (v - s.mean) * (v - s.mean);
    s.stddev = std::sqrt(ss / static_cast<double>(s.count - 1));
    s.sem = s.stddev / std::sqrt(static_cast<double>(s.count));
    return s;
}

std::vector<KeyedStats> summarize_by_key(std::span<const double> keys,
                                         std::span<const double> values) {
    if (keys.size() != values.size())
        throw std::invalid_argument("summarize_by_key: keys and values differ in length");
    std::map<double, std::vector<double>> groups;
    for (std::size_t k = 0; k < keys.size(); ++k)
        if (!std::isnan(keys[k])) groups[keys[k]].push_back(values[k]);
    std::vector<KeyedStats> out;
    out.reserve(groups.size());
    for (const auto& [key, vals] : groups) out.push_back({key, summarize(vals)});
    return out;
}

}  // namespace grainfork::analysis
