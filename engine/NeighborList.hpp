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
/// Indices are storage indices of the Particles passed to build(). Every pair is stored once,
/// oriented so that id[i] < id[j] (the orientation of the branch vector l = x_i − x_j and of the
/// contact history); the pair array itself is in storage order, which after spatial_order() is
/// spatial order, so the pair loop touches nearby memory. Two orders fixed by ids alone make
/// every sum independent of storage order, thread count and rebuild schedule:
/// - `adjacency(p)` lists the pairs of grain p sorted by partner id (the per-grain force sum);
/// - `key_order()` lists all pairs sorted by (id_i, id_j) (global sums, the contact history).
class NeighborList {
  public:
    struct Pair {
        std::uint32_t i, j;
    };

    NeighborList(double skin, NeighborSearch search) : skin_(skin), search_(search) {}

    /// `order_by_id[k]` is the storage index of the k-th smallest id.
    void build(const Particles& p, const Box& box, const std::vector<std::uint32_t>& order_by_id);

    /// A storage order that puts grains of the same search cell next to each other, cells in
    /// row-major order, grains within a cell by id (so the order depends on the configuration
    /// only): new index k holds old index perm[k]. Storage order changes no result.
    std::vector<std::size_t> spatial_order(const Particles& p, const Box& box) const;

    /// What a per-grain validity test needs (see valid()): the list stays valid while every
    /// grain's non-affine displacement d since the build, with the affine stretch ε = ‖F − I‖ of
    /// the cell since then, satisfies 2 d + ε (2 r_max + skin) < skin.
    struct Validity {
        bool possible = false;             ///< false if the cell alone has used up the skin
        double f00 = 1, f01 = 0, f11 = 1;  ///< F = H H_b^{-1}, H = [[lx, xy], [0, ly]]
        double dlim2 = 0;                  ///< (largest allowed d)²
    };
    Validity validity(const Box& box) const;
    /// True if grain `k` (at x, y in cell `box`) has not moved too far since the build.
    bool valid(const Validity& v, const Box& box, std::size_t k, double x, double y) const {
        double dx = x - (v.f00 * xb_[k] + v.f01 * yb_[k]);
        double dy = y - v.f11 * yb_[k];
        box.minimum_image(dx, dy);
        return dx * dx + dy * dy < v.dlim2;
    }

    /// The positions at the build (valid()'s reference), by storage index.
    const double* build_x() const { return xb_.data(); }
    const double* build_y() const { return yb_.data(); }

    const std::vector<Pair>& pairs() const { return pairs_; }
    /// Adjacency entries of grain p: entry e encodes pair index e >> 1, and e & 1 = 1 if p is the
    /// pair's j (higher id), so the pair's force on p is −F (F is the force on i).
    std::uint32_t adj_begin(std::size_t p) const { return adj_start_[p]; }
    std::uint32_t adj_end(std::size_t p) const { return adj_start_[p + 1]; }
    std::uint32_t adj(std::uint32_t e) const { return adj_[e]; }
    const std::vector<std::uint32_t>& key_order() const { return key_order_; }
    std::uint64_t builds() const { return builds_; }
    /// Bytes of the list and its scratch (capacities).
    std::size_t memory_bytes() const;

  private:
    struct Grid {
        int ncx = 0, ncy = 0;
        std::uint32_t cell(const Box& box, double x, double y) const;
    };
    bool cells_usable(const Box& box, double rmax, Grid& g) const;
    /// The cell list of `p` (cell_start_, cell_items_, cell_of_).
    void fill_cells(const Particles& p, const Box& box, const Grid& g);
    /// visit(j) for every grain j > i within the list range of i, from the cell list.
    template <class Visit>
    void cell_partners(const Particles& p, const Box& box, const Grid& g, std::uint32_t i,
                       Visit&& visit) const;

    double skin_;
    NeighborSearch search_;
    std::vector<Pair> pairs_;
    std::vector<std::uint32_t> adj_start_, adj_, key_order_;
    std::vector<double> xb_, yb_;  // positions at build
    Box box_b_;
    double rmax_ = 0.0;
    std::uint64_t builds_ = 0;
    // scratch, kept to avoid allocation per build
    std::vector<std::uint32_t> cell_start_, cell_items_, cell_of_;
};

}  // namespace grainfork
