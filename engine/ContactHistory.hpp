#pragma once
#include <cstdint>
#include <vector>

namespace grainfork {

/// Tangential spring of one touching pair, keyed by (lo, hi) = (min id, max id). The spring
/// (sx, sy), in d̄, is expressed for the branch vector l = x_lo − x_hi. It exists while the
/// pair touched at the last force evaluation; a new contact starts at s = 0.
struct ContactRecord {
    std::uint64_t lo = 0, hi = 0;
    double sx = 0.0, sy = 0.0;
    bool operator==(const ContactRecord&) const = default;
};

/// The canonical contact history: touching pairs sorted by (lo, hi). Independent of storage
/// order and neighbor-list timing, so it is what snapshots store and hashes cover.
using ContactHistory = std::vector<ContactRecord>;

}  // namespace grainfork
