#pragma once
#include <cstdint>
#include <vector>

#include "engine/Box.hpp"
#include "engine/Particles.hpp"

namespace grainfork {

enum class NeighborSearch { Cells, BruteForce };

/// Verlet list of candidate pairs within r_i + r_j + skin, built with a cell list in fractional
/// coordinates (correct for any tilt |xy| <= lx/2) or by O(N²) brute force (the test oracle and
/// the fallback for cells fewer than 3 wide).
///
/// Pairs are stored once, oriented so that id[i] < id[j], and sorted by (id[i], id[j]). For the
/// per-grain gather, `adjacency(p)` lists the pairs of grain p sorted by partner id, so each
/// grain sums its contacts in an order fixed by ids alone: results do not depend on storage
/// order, thread count or when the list was rebuilt.
class NeighborList {
public:
    struct Pair {
        std::uint32_t i, j;
    };

    NeighborList(double skin, NeighborSearch search) : skin_(skin), search_(search) {}

    /// `order_by_id[k]` is the storage index of the k-th smallest id.
    void build(const Particles& p, const Box& box, const std::vector<std::uint32_t>& order_by_id);

    /// False once some pair outside the list could have come into contact: the largest
    /// non-affine displacement d since the build, and the affine stretch ε = ‖F − I‖ of the cell
    /// since then, satisfy 2 d + ε (2 r_max + skin) >= skin.
    bool still_valid(const Particles& p, const Box& box) const;

    const std::vector<Pair>& pairs() const { return pairs_; }
    std::size_t size() const { return pairs_.size(); }
    std::uint32_t adj_begin(std::size_t p) const { return adj_start_[p]; }
    std::uint32_t adj_end(std::size_t p) const { return adj_start_[p + 1]; }
    std::uint32_t adj(std::uint32_t k) const { return adj_[k]; }
    std::uint64_t builds() const { return builds_; }
    double skin() const { return skin_; }

private:
    void find_cells(const Particles& p, const Box& box, const std::vector<std::uint32_t>& order,
                    double rmax);
    void find_brute(const Particles& p, const Box& box, const std::vector<std::uint32_t>& order);

    double skin_;
    NeighborSearch search_;
    std::vector<Pair> pairs_;
    std::vector<std::uint32_t> adj_start_, adj_;
    std::vector<double> xb_, yb_;  // positions at build
    Box box_b_;
    double rmax_ = 0.0;
    std::uint64_t builds_ = 0;
    // scratch, kept to avoid allocation per build
    std::vector<std::uint32_t> cell_start_, cell_items_, rank_;
    std::vector<std::vector<std::uint32_t>> partners_;
};

}  // namespace grainfork
