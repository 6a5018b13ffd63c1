#pragma once
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

namespace grainfork::analysis::test {

/// Reproducible Gaussian noise for synthetic test data: std::mt19937_64's output sequence is
/// fixed by the standard, std::normal_distribution's is not, so the normal deviates are made
/// here by Box–Muller from 53-bit uniforms in (0, 1).
class GaussianNoise {
  public:
    explicit GaussianNoise(std::uint64_t seed) : engine_(seed) {}

    double uniform() { return (static_cast<double>(engine_() >> 11) + 0.5) * 0x1.0p-53; }

    /// Standard normal deviate (mean 0, variance 1).
    double normal() {
        if (has_spare_) {
            has_spare_ = false;
            return spare_;
        }
        const double r = std::sqrt(-2.0 * std::log(uniform()));
        const double a = 2.0 * std::numbers::pi * uniform();
        spare_ = r * std::sin(a);
        has_spare_ = true;
        return r * std::cos(a);
    }

  private:
    std::mt19937_64 engine_;
    double spare_ = 0.0;
    bool has_spare_ = false;
};

}  // namespace grainfork::analysis::test
