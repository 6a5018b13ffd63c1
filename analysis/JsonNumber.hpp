#pragma once
#include <cmath>
#include <nlohmann/json.hpp>

namespace grainfork::analysis {

/// A number for summary.json and the other JSON files: JSON has no NaN or infinity, so a
/// non-finite value (a failed or missing fit) is written as null.
inline nlohmann::ordered_json json_number(double v) {
    return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

}  // namespace grainfork::analysis
