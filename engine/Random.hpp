#pragma once
#include <array>
#include <cstdint>

namespace grainfork {

/// Counter-based random numbers (Philox4x32-10, Salmon et al. SC'11): the output is a pure
/// function of (key, counter), so a value keyed by (stream, seed, particle id, draw) is the same
/// on every platform, thread count and storage order. Never use std:: distributions for
/// anything that must reproduce: their output is library-defined.
class Philox {
  public:
    /// @param seed   user seed; @param stream  which consumer (one constant per use site)
    Philox(std::uint64_t seed, std::uint32_t stream)
        : key_{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32)},
          stream_(stream) {}

    /// Four 32-bit words for counter (id, draw).
    std::array<std::uint32_t, 4> block(std::uint64_t id, std::uint32_t draw) const {
        std::array<std::uint32_t, 4> c{static_cast<std::uint32_t>(id),
                                       static_cast<std::uint32_t>(id >> 32), draw, stream_};
        std::array<std::uint32_t, 2> k = key_;
        for (int round = 0; round < 10; ++round) {
            const std::uint64_t p0 = std::uint64_t{0xD2511F53u} * c[0];
            const std::uint64_t p1 = std::uint64_t{0xCD9E8D57u} * c[2];
            c = {static_cast<std::uint32_t>(p1 >> 32) ^ c[1] ^ k[0], static_cast<std::uint32_t>(p1),
                 static_cast<std::uint32_t>(p0 >> 32) ^ c[3] ^ k[1],
                 static_cast<std::uint32_t>(p0)};
            k[0] += 0x9E3779B9u;
            k[1] += 0xBB67AE85u;
        }
        return c;
    }

    /// Uniform double in [0, 1) with 53 random bits, for counter (id, draw).
    double uniform(std::uint64_t id, std::uint32_t draw) const {
        const auto b = block(id, draw);
        const std::uint64_t bits = (std::uint64_t{b[0]} << 21) ^ (std::uint64_t{b[1]} >> 11);
        return static_cast<double>(bits & ((std::uint64_t{1} << 53) - 1)) * 0x1.0p-53;
    }

  private:
    std::array<std::uint32_t, 2> key_;
    std::uint32_t stream_;
};

}  // namespace grainfork
