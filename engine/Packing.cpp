#include "engine/Packing.hpp"

#include <cmath>
#include <numbers>
#include <vector>

#include "engine/Error.hpp"
#include "engine/Random.hpp"

namespace grainfork {

namespace {
constexpr std::uint32_t kGasStream = 0x6761u;  // "ga"
}

State random_gas(std::size_t n, double phi, std::uint64_t seed, Bidisperse sizes) {
    require(n >= 2, "system.n", static_cast<double>(n), ">= 2");
    require(phi > 0.0 && phi < 0.5, "phi_initial", phi, "in (0, 0.5)");
    require(sizes.size_ratio >= 1.0 && sizes.size_ratio <= 10.0, "size_ratio", sizes.size_ratio,
            "in [1, 10]");
    const std::size_t n_large = (n + 1) / 2;
    const double rl = 0.5 * sizes.d_large(), rs = 0.5 * sizes.d_small();
    const double area_grains = std::numbers::pi * (static_cast<double>(n_large) * rl * rl +
                                                   static_cast<double>(n - n_large) * rs * rs);
    const double L = std::sqrt(area_grains / phi);
    State s;
    s.box = Box{L, L, 0.0};
    s.seed = seed;
    // grid of cells at least one large diameter wide for the overlap check
    const int nc = std::max(1, static_cast<int>(L / (2.0 * rl)));
    const double cw = L / nc;
    std::vector<std::vector<std::uint32_t>> grid(static_cast<std::size_t>(nc) * nc);
    const Philox rng(seed, kGasStream);
    for (std::size_t k = 0; k < n; ++k) {
        const std::uint64_t gid = k + 1;
        const double r = k < n_large ? rl : rs;
        bool placed = false;
        for (std::uint32_t attempt = 0; attempt < 100000 && !placed; ++attempt) {
            const double x = rng.uniform(gid, 2 * attempt) * L;
            const double y = rng.uniform(gid, 2 * attempt + 1) * L;
            const int cx = std::min(nc - 1, static_cast<int>(x / cw));
            const int cy = std::min(nc - 1, static_cast<int>(y / cw));
            bool free = true;
            for (int oy = -1; oy <= 1 && free; ++oy)
                for (int ox = -1; ox <= 1 && free; ++ox) {
                    const auto& cell = grid[((cy + oy + nc) % nc) * nc + (cx + ox + nc) % nc];
                    for (std::uint32_t q : cell) {
                        double dx = x - s.particles.x[q], dy = y - s.particles.y[q];
                        s.box.minimum_image(dx, dy);
                        const double rr = r + s.particles.radius[q];
                        if (dx * dx + dy * dy < rr * rr) {
                            free = false;
                            break;
                        }
                    }
                }
            if (nc < 3) {  // tiny cells: check everything
                free = true;
                for (std::size_t q = 0; q < s.particles.size() && free; ++q) {
                    double dx = x - s.particles.x[q], dy = y - s.particles.y[q];
                    s.box.minimum_image(dx, dy);
                    const double rr = r + s.particles.radius[q];
                    free = dx * dx + dy * dy >= rr * rr;
                }
            }
            if (!free) continue;
            grid[cy * nc + cx].push_back(static_cast<std::uint32_t>(s.particles.size()));
            s.particles.add(gid, r, x, y);
            placed = true;
        }
        if (!placed)
            throw Error("random_gas: could not place grain " + std::to_string(gid) +
                        " without overlap; lower phi_initial");
    }
    return s;
}

State hexagonal_crystal(std::size_t nx, std::size_t ny, double d, double a) {
    require(ny % 2 == 0 && ny >= 4 && nx >= 4, "hexagonal_crystal size", static_cast<double>(ny),
            "nx >= 4 and ny even >= 4");
    State s;
    const double h = a * std::sqrt(3.0) / 2.0;
    s.box = Box{a * static_cast<double>(nx), h * static_cast<double>(ny), 0.0};
    std::uint64_t gid = 1;
    for (std::size_t r = 0; r < ny; ++r)
        for (std::size_t c = 0; c < nx; ++c) {
            const double x = (static_cast<double>(c) + (r % 2 ? 0.5 : 0.0) + 0.25) * a;
            const double y = (static_cast<double>(r) + 0.5) * h;
            s.particles.add(gid++, 0.5 * d, x, y);
        }
    return s;
}

}  // namespace grainfork
