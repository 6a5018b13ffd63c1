#include "engine/NeighborList.hpp"

#include <algorithm>
#include <cmath>

namespace grainfork {

namespace {
bool within(const Particles& p, const Box& box, std::uint32_t a, std::uint32_t b, double skin) {
    double dx = p.x[a] - p.x[b];
    double dy = p.y[a] - p.y[b];
    box.minimum_image(dx, dy);
    const double rc = p.radius[a] + p.radius[b] + skin;
    return dx * dx + dy * dy < rc * rc;
}
}  // namespace

void NeighborList::build(const Particles& p, const Box& box,
                         const std::vector<std::uint32_t>& order_by_id) {
    const std::size_t n = p.size();
    rmax_ = 0.0;
    for (double r : p.radius) rmax_ = std::max(rmax_, r);
    rank_.resize(n);
    for (std::size_t k = 0; k < n; ++k) rank_[order_by_id[k]] = static_cast<std::uint32_t>(k);
    partners_.resize(n);
    for (auto& v : partners_) v.clear();

    const double rlist = 2.0 * rmax_ + skin_;
    const bool cells_ok = box.width_x() / rlist >= 3.0 && box.width_y() / rlist >= 3.0;
    if (search_ == NeighborSearch::Cells && cells_ok)
        find_cells(p, box, order_by_id, rmax_);
    else
        find_brute(p, box, order_by_id);

    // partners_[i] holds higher-id partners of i; emit pairs in (id_i, id_j) order.
    pairs_.clear();
    for (std::size_t k = 0; k < n; ++k) {
        const std::uint32_t i = order_by_id[k];
        auto& list = partners_[i];
        std::sort(list.begin(), list.end(),
                  [&](std::uint32_t a, std::uint32_t b) { return rank_[a] < rank_[b]; });
        for (std::uint32_t j : list) pairs_.push_back({i, j});
    }
    // adjacency: appending pairs in key order gives every grain its pairs sorted by partner id
    // (partners with lower id come from earlier pairs (k, p), higher ones from pairs (p, j)).
    adj_start_.assign(n + 1, 0);
    for (const Pair& pr : pairs_) {
        ++adj_start_[pr.i + 1];
        ++adj_start_[pr.j + 1];
    }
    for (std::size_t k = 0; k < n; ++k) adj_start_[k + 1] += adj_start_[k];
    adj_.resize(2 * pairs_.size());
    std::vector<std::uint32_t> fill(adj_start_.begin(), adj_start_.end() - 1);
    for (std::uint32_t k = 0; k < pairs_.size(); ++k) {
        adj_[fill[pairs_[k].i]++] = k;
        adj_[fill[pairs_[k].j]++] = k;
    }
    xb_ = p.x;
    yb_ = p.y;
    box_b_ = box;
    ++builds_;
}

void NeighborList::find_brute(const Particles& p, const Box& box,
                              const std::vector<std::uint32_t>& order) {
    const std::size_t n = p.size();
    for (std::size_t a = 0; a < n; ++a)
        for (std::size_t b = a + 1; b < n; ++b) {
            const std::uint32_t i = order[a], j = order[b];
            if (within(p, box, i, j, skin_)) partners_[i].push_back(j);
        }
}

void NeighborList::find_cells(const Particles& p, const Box& box,
                              const std::vector<std::uint32_t>& order, double rmax) {
    const std::size_t n = p.size();
    const double rlist = 2.0 * rmax + skin_;
    const int ncx = static_cast<int>(box.width_x() / rlist);
    const int ncy = static_cast<int>(box.width_y() / rlist);
    const std::size_t ncell = static_cast<std::size_t>(ncx) * ncy;
    auto cell_of = [&](std::size_t i) {
        const double sy = p.y[i] / box.ly;
        const double sx = (p.x[i] - box.xy * sy) / box.lx;
        int cx = static_cast<int>(std::floor(sx * ncx)) % ncx;
        int cy = static_cast<int>(std::floor(sy * ncy)) % ncy;
        if (cx < 0) cx += ncx;
        if (cy < 0) cy += ncy;
        return static_cast<std::uint32_t>(cy * ncx + cx);
    };
    cell_start_.assign(ncell + 1, 0);
    std::vector<std::uint32_t> cell(n);
    for (std::size_t i = 0; i < n; ++i) {
        cell[i] = cell_of(i);
        ++cell_start_[cell[i] + 1];
    }
    for (std::size_t c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
    cell_items_.resize(n);
    std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t k = 0; k < n; ++k) {  // id order within each cell (not needed, but tidy)
        const std::uint32_t i = order[k];
        cell_items_[fill[cell[i]]++] = i;
    }
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
        const int cx = static_cast<int>(cell[i] % ncx), cy = static_cast<int>(cell[i] / ncx);
        for (int oy = -1; oy <= 1; ++oy)
            for (int ox = -1; ox <= 1; ++ox) {
                const int c = ((cy + oy + ncy) % ncy) * ncx + (cx + ox + ncx) % ncx;
                for (std::uint32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
                    const std::uint32_t j = cell_items_[k];
                    if (rank_[j] > rank_[i] && within(p, box, static_cast<std::uint32_t>(i), j, skin_))
                        partners_[i].push_back(j);
                }
            }
    }
}

bool NeighborList::still_valid(const Particles& p, const Box& box) const {
    if (p.size() != xb_.size()) return false;
    // F = H H_b^{-1} with H = [[lx, xy], [0, ly]]
    const double f00 = box.lx / box_b_.lx;
    const double f01 = (box.xy - f00 * box_b_.xy) / box_b_.ly;
    const double f11 = box.ly / box_b_.ly;
    const double e00 = f00 - 1.0, e11 = f11 - 1.0;
    const double eps = std::sqrt(e00 * e00 + f01 * f01 + e11 * e11);
    const double budget = skin_ - eps * (2.0 * rmax_ + skin_);
    if (budget <= 0.0) return false;
    const double dlim = 0.5 * budget;
    const double dlim2 = dlim * dlim;
    const std::size_t n = p.size();
    int ok = 1;
#pragma omp parallel for schedule(static) reduction(min : ok)
    for (std::size_t i = 0; i < n; ++i) {
        double dx = p.x[i] - (f00 * xb_[i] + f01 * yb_[i]);
        double dy = p.y[i] - f11 * yb_[i];
        box.minimum_image(dx, dy);
        if (!(dx * dx + dy * dy < dlim2)) ok = 0;
    }
    return ok == 1;
}

}  // namespace grainfork
