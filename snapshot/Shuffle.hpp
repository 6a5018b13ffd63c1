#pragma once
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>

// Byte shuffling of 8-byte words (the Blosc "shuffle" filter): n words become 8 planes of n
// bytes, plane k holding byte k of every word. The exponent and high mantissa bytes of doubles
// that share a scale then sit next to each other, where zstd finds them; the low mantissa
// bytes, which are noise, no longer break up the runs.
namespace grainfork::shuffle {

static_assert(std::endian::native == std::endian::little,
              "the snapshot codec stores little-endian words and assumes a little-endian host");

/// Transposes the 8x8 byte matrix whose row i is x[i] (byte k = column k); its own inverse.
inline void transpose8x8(std::uint64_t x[8]) {
    for (int i = 0; i < 4; ++i) {  // swap the off-diagonal 4x4 blocks
        const std::uint64_t a = x[i], b = x[i + 4];
        x[i] = (a & 0x00000000FFFFFFFFull) | (b << 32);
        x[i + 4] = (a >> 32) | (b & 0xFFFFFFFF00000000ull);
    }
    for (int i : {0, 1, 4, 5}) {  // then the 2x2 blocks of 16-bit pairs
        const std::uint64_t a = x[i], b = x[i + 2];
        x[i] = (a & 0x0000FFFF0000FFFFull) | ((b & 0x0000FFFF0000FFFFull) << 16);
        x[i + 2] = ((a >> 16) & 0x0000FFFF0000FFFFull) | (b & 0xFFFF0000FFFF0000ull);
    }
    for (int i = 0; i < 8; i += 2) {  // then single bytes
        const std::uint64_t a = x[i], b = x[i + 1];
        x[i] = (a & 0x00FF00FF00FF00FFull) | ((b & 0x00FF00FF00FF00FFull) << 8);
        x[i + 1] = ((a >> 8) & 0x00FF00FF00FF00FFull) | (b & 0xFF00FF00FF00FF00ull);
    }
}

inline std::uint64_t load64(const std::uint8_t* p) {
    std::uint64_t v;
    std::memcpy(&v, p, 8);
    return v;
}
inline void store64(std::uint8_t* p, std::uint64_t v) {
    std::memcpy(p, &v, 8);
}

/// Shuffles n words into `out` (n*8 bytes): word i is `load(i)`, called in increasing i.
template <class Load>
void shuffle8(std::size_t n, std::uint8_t* out, Load load) {
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        std::uint64_t x[8];
        for (int r = 0; r < 8; ++r) x[r] = load(i + r);
        transpose8x8(x);
        for (int k = 0; k < 8; ++k) store64(out + k * n + i, x[k]);
    }
    for (; i < n; ++i) {
        const std::uint64_t w = load(i);
        for (int k = 0; k < 8; ++k) out[k * n + i] = static_cast<std::uint8_t>(w >> (8 * k));
    }
}

/// Inverse of shuffle8: rebuilds the n words of `in` and hands word i to `store(i, w)`, in
/// increasing i.
template <class Store>
void unshuffle8(const std::uint8_t* in, std::size_t n, Store store) {
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        std::uint64_t x[8];
        for (int k = 0; k < 8; ++k) x[k] = load64(in + k * n + i);
        transpose8x8(x);
        for (int r = 0; r < 8; ++r) store(i + r, x[r]);
    }
    for (; i < n; ++i) {
        std::uint64_t w = 0;
        for (int k = 0; k < 8; ++k) w |= std::uint64_t{in[k * n + i]} << (8 * k);
        store(i, w);
    }
}

}  // namespace grainfork::shuffle
