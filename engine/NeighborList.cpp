#include "engine/NeighborList.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace grainfork {

namespace {
inline bool within(const Particles& p, const Box& box, std::uint32_t a, std::uint32_t b,
                   double skin) {
    double dx = p.x[a] - p.x[b];
    double dy = p.y[a] - p.y[b];
    box.minimum_image(dx, dy);
    const double rc = p.radius[a] + p.radius[b] + skin;
    return dx * dx + dy * dy < rc * rc;
}

double max_radius(const Particles& p) {
    double r = 0.0;
    for (double v : p.radius) r = std::max(r, v);
    return r;
}
}  // namespace

std::uint32_t NeighborList::Grid::cell(const Box& box, double x, double y) const {
    const double sy = y / box.ly;
    const double sx = (x - box.xy * sy) / box.lx;
    int cx = static_cast<int>(std::floor(sx * ncx)) % ncx;
    int cy = static_cast<int>(std::floor(sy * ncy)) % ncy;
    if (cx < 0) cx += ncx;
    if (cy < 0) cy += ncy;
    return static_cast<std::uint32_t>(cy * ncx + cx);
}

bool NeighborList::cells_usable(const Box& box, double rmax, Grid& g) const {
    const double rlist = 2.0 * rmax + skin_;
    if (!(box.width_x() / rlist >= 3.0 && box.width_y() / rlist >= 3.0)) return false;
    g.ncx = static_cast<int>(box.width_x() / rlist);
    g.ncy = static_cast<int>(box.width_y() / rlist);
    return true;
}

std::vector<std::size_t> NeighborList::spatial_order(const Particles& p, const Box& box) const {
    const std::size_t n = p.size();
    std::vector<std::size_t> perm(n);
    std::iota(perm.begin(), perm.end(), std::size_t{0});
    Grid g;
    if (!cells_usable(box, max_radius(p), g)) return perm;
    const std::size_t ncell = static_cast<std::size_t>(g.ncx) * g.ncy;
    std::vector<std::uint32_t> start(ncell + 1, 0), cell(n);
    for (std::size_t i = 0; i < n; ++i) {
        cell[i] = g.cell(box, p.x[i], p.y[i]);
        ++start[cell[i] + 1];
    }
    for (std::size_t c = 0; c < ncell; ++c) start[c + 1] += start[c];
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) perm[fill[cell[i]]++] = i;
    for (std::size_t c = 0; c < ncell; ++c)  // a few grains per cell
        std::sort(perm.begin() + start[c], perm.begin() + start[c + 1],
                  [&](std::size_t a, std::size_t b) { return p.id[a] < p.id[b]; });
    return perm;
}

template <class Visit>
void NeighborList::cell_partners(const Particles& p, const Box& box, const Grid& g, std::uint32_t i,
                                 Visit&& visit) const {
    const int ncx = g.ncx, ncy = g.ncy;
    const int cx = static_cast<int>(cell_of_[i] % ncx), cy = static_cast<int>(cell_of_[i] / ncx);
    for (int oy = -1; oy <= 1; ++oy)
        for (int ox = -1; ox <= 1; ++ox) {
            const int c = ((cy + oy + ncy) % ncy) * ncx + (cx + ox + ncx) % ncx;
            for (std::uint32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
                const std::uint32_t j = cell_items_[k];
                if (j > i && within(p, box, i, j, skin_)) visit(j);
            }
        }
}

void NeighborList::build(const Particles& p, const Box& box,
                         const std::vector<std::uint32_t>& order_by_id) {
    const std::size_t n = p.size();
    rmax_ = max_radius(p);
    Grid g;
    const bool cells = search_ == NeighborSearch::Cells && cells_usable(box, rmax_, g);
    if (cells) fill_cells(p, box, g);
    // Each grain's partners of higher storage index, into the pair array itself (no array per
    // grain): in one pass on one thread, or counted then filled in place on a team. Pairs in
    // storage order of their first member, each grain's by partner index, then oriented by id.
    auto partners = [&](std::uint32_t i, auto&& visit) {
        if (cells)
            cell_partners(p, box, g, i, visit);
        else
            for (std::uint32_t j = i + 1; j < n; ++j)
                if (within(p, box, i, j, skin_)) visit(j);
    };
    // grain a's pairs out[0…c): by partner index, then oriented by id
    auto finish_grain = [&](std::uint32_t a, Pair* out, std::uint32_t c) {
        std::sort(out, out + c, [](const Pair& u, const Pair& v) { return u.j < v.j; });
        for (std::uint32_t t = 0; t < c; ++t)
            if (p.id[out[t].j] < p.id[a]) out[t] = Pair{out[t].j, a};
    };
    if (!cells || omp_get_max_threads() == 1) {  // one pass
        pairs_.clear();
        for (std::uint32_t a = 0; a < n; ++a) {
            const std::size_t first = pairs_.size();
            partners(a, [&](std::uint32_t b) { pairs_.push_back(Pair{a, b}); });
            finish_grain(a, pairs_.data() + first,
                         static_cast<std::uint32_t>(pairs_.size() - first));
        }
        // growth by doubling can leave up to twice the room needed (8 bytes a pair)
        if (pairs_.capacity() > pairs_.size() + pairs_.size() / 8) pairs_.shrink_to_fit();
    } else {  // on the team: count, then fill in place (the same pairs in the same order)
        std::vector<std::uint32_t> start(n + 1, 0);
#pragma omp parallel for schedule(static)
        for (std::size_t i = 0; i < n; ++i) {
            std::uint32_t c = 0;
            partners(static_cast<std::uint32_t>(i), [&](std::uint32_t) { ++c; });
            start[i + 1] = c;
        }
        for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
        pairs_.resize(start[n]);
#pragma omp parallel for schedule(static)
        for (std::size_t i = 0; i < n; ++i) {
            const auto a = static_cast<std::uint32_t>(i);
            Pair* const out = pairs_.data() + start[i];
            std::uint32_t c = 0;
            partners(a, [&](std::uint32_t b) { out[c++] = Pair{a, b}; });
            finish_grain(a, out, c);
        }
    }
    // adjacency, each grain's entries sorted by partner id
    adj_start_.assign(n + 1, 0);
    for (const Pair& pr : pairs_) {
        ++adj_start_[pr.i + 1];
        ++adj_start_[pr.j + 1];
    }
    for (std::size_t k = 0; k < n; ++k) adj_start_[k + 1] += adj_start_[k];
    adj_.resize(2 * pairs_.size());
    std::vector<std::uint32_t> fill(adj_start_.begin(), adj_start_.end() - 1);
    for (std::uint32_t k = 0; k < pairs_.size(); ++k) {
        adj_[fill[pairs_[k].i]++] = k << 1;
        adj_[fill[pairs_[k].j]++] = (k << 1) | 1u;
    }
    auto partner_id = [&](std::uint32_t e) {
        const Pair& pr = pairs_[e >> 1];
        return p.id[(e & 1u) ? pr.i : pr.j];
    };
    for (std::size_t q = 0; q < n; ++q)
        std::sort(adj_.begin() + adj_start_[q], adj_.begin() + adj_start_[q + 1],
                  [&](std::uint32_t a, std::uint32_t b) { return partner_id(a) < partner_id(b); });
    // (id_i, id_j) order: grains by id, then each grain's pairs with higher-id partners, which
    // its adjacency already lists by partner id
    key_order_.clear();
    key_order_.reserve(pairs_.size());
    for (std::uint32_t q : order_by_id)
        for (std::uint32_t e = adj_start_[q]; e < adj_start_[q + 1]; ++e)
            if (!(adj_[e] & 1u)) key_order_.push_back(adj_[e] >> 1);
    xb_ = p.x;
    yb_ = p.y;
    box_b_ = box;
    ++builds_;
}

void NeighborList::fill_cells(const Particles& p, const Box& box, const Grid& g) {
    const std::size_t n = p.size();
    const std::size_t ncell = static_cast<std::size_t>(g.ncx) * g.ncy;
    cell_start_.assign(ncell + 1, 0);
    cell_of_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        cell_of_[i] = g.cell(box, p.x[i], p.y[i]);
        ++cell_start_[cell_of_[i] + 1];
    }
    for (std::size_t c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
    cell_items_.resize(n);
    std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::uint32_t i = 0; i < n; ++i) cell_items_[fill[cell_of_[i]]++] = i;
}

NeighborList::Validity NeighborList::validity(const Box& box) const {
    Validity v;
    v.f00 = box.lx / box_b_.lx;
    v.f01 = (box.xy - v.f00 * box_b_.xy) / box_b_.ly;
    v.f11 = box.ly / box_b_.ly;
    const double e00 = v.f00 - 1.0, e11 = v.f11 - 1.0;
    const double eps = std::sqrt(e00 * e00 + v.f01 * v.f01 + e11 * e11);
    const double budget = skin_ - eps * (2.0 * rmax_ + skin_);
    v.possible = budget > 0.0;
    const double dlim = 0.5 * budget;
    v.dlim2 = dlim * dlim;
    return v;
}

std::size_t NeighborList::memory_bytes() const {
    std::size_t b = vector_bytes(pairs_) + vector_bytes(adj_start_) + vector_bytes(adj_) +
                    vector_bytes(key_order_) + vector_bytes(xb_) + vector_bytes(yb_) +
                    vector_bytes(cell_start_) + vector_bytes(cell_items_) + vector_bytes(cell_of_);
    return b;
}

}  // namespace grainfork
