#pragma once
#include <cmath>
#include <cstdint>

namespace grainfork {

/// std::round (halves away from zero, sign of zero kept), bit for bit, without the libm call:
/// the baseline x86-64 target has no SSE4.1 `roundsd`, so std::round is an out-of-line call
/// that cost ~12% of a step inside minimum_image. Truncation through int64 is exact for
/// |v| < 2^52; v − t is then exact too, so the half-way test is exact. Larger |v| are already
/// integral; infinities and NaN come back as std::round returns them.
inline double round_half_away(double v) {
    if (!(std::abs(v) < 4503599627370496.0))  // 2^52
        return std::isfinite(v) ? v : v + v;  // v + v quiets a NaN, as glibc's round does
    double t = static_cast<double>(static_cast<std::int64_t>(v));
    const double frac = v - t;
    if (frac >= 0.5)
        t += 1.0;
    else if (frac <= -0.5)
        t -= 1.0;
    return std::copysign(t, v);  // round(-0.3) is -0.0
}

/// Triclinic periodic cell in 2D with its origin at (0, 0): edge vectors a = (lx, 0) and
/// b = (xy, ly). Lengths in mean grain diameters d̄. Every displacement between grains goes
/// through minimum_image(); every position through wrap().
///
/// Fractional coordinates s satisfy x = lx*s_x + xy*s_y, y = ly*s_y, with s in [0, 1)^2 for a
/// wrapped position.
struct Box {
    double lx = 1.0;
    double ly = 1.0;
    double xy = 0.0;

    double area() const { return lx * ly; }

    /// Distance between the two lines s_x = const one cell apart (the cell's width across x).
    double width_x() const { return lx * ly / std::sqrt(xy * xy + ly * ly); }
    /// Distance between the lines s_y = const one cell apart.
    double width_y() const { return ly; }

    /// Reduces a displacement (dx, dy) to its minimum image. Exact for any displacement whose
    /// shortest image has |dx| < lx/2 and |dy| < ly/2, which holds for contact distances in any
    /// cell wider than twice the interaction range and |xy| <= lx/2 (kept so by flip()).
    ///
    /// Written as dy −= round(dy/ly)·ly etc. The common case |d| < L/4 skips the division: there
    /// round(d/L) is ±0 with the sign of d, which is what the fast path uses, so the subtractions
    /// that follow see the very same operands (signed zeros included) and give the same bits.
    void minimum_image(double& dx, double& dy) const {
        const double ny =
            std::abs(dy) < 0.25 * ly ? std::copysign(0.0, dy) : round_half_away(dy / ly);
        dy -= ny * ly;
        dx -= ny * xy;
        const double nx =
            std::abs(dx) < 0.25 * lx ? std::copysign(0.0, dx) : round_half_away(dx / lx);
        dx -= nx * lx;
    }

    /// Brings a position into the primary cell, s in [0, 1)^2.
    void wrap(double& x, double& y) const {
        if (y < 0.0 || y >= ly) {
            const double n = std::floor(y / ly);
            y -= n * ly;
            x -= n * xy;
            if (y >= ly) {  // y slightly negative rounds up to exactly ly
                y -= ly;
                x -= xy;
            }
            if (y < 0.0) y = 0.0;
        }
        const double sx = (x - xy * (y / ly)) / lx;
        if (sx < 0.0 || sx >= 1.0) {
            x -= std::floor(sx) * lx;
            if ((x - xy * (y / ly)) / lx >= 1.0) x -= lx;
        }
    }

    /// wrap() for the many positions of one step in this cell (below).
    struct Wrap;
    Wrap wrapper() const;

    /// The affine map from this cell to another (x' = H' H^-1 x, Box::remap), with the ratios
    /// of the two cells taken once for many points.
    struct Remap {
        double ly, xy;
        double dxy;     ///< to.xy − xy
        double fx, fy;  ///< to.lx/lx − 1, to.ly/ly − 1
        bool lx_changes, ly_changes;
        void operator()(double& x, double& y) const {
            const double sy = y / ly;
            const double xr = x - xy * sy;  // x measured from the cell's sheared left edge
            x += dxy * sy;
            if (lx_changes) x += fx * xr;
            if (ly_changes) y += fy * y;
        }
    };
    Remap remap_to(const Box& to) const {
        return {ly, xy, to.xy - xy, to.lx / lx - 1.0, to.ly / ly - 1.0, to.lx != lx, to.ly != ly};
    }

    /// Moves a point affinely from this cell to `to` (x' = H' H^-1 x), written as an increment
    /// so that a pure tilt change leaves y untouched and changes x by exactly (Δxy)*s_y.
    void remap(const Box& to, double& x, double& y) const { remap_to(to)(x, y); }

    /// True if |xy| > lx/2: the cell should be flipped to the equivalent, less tilted one.
    bool needs_flip() const { return std::abs(xy) > 0.5 * lx; }
    /// The same lattice with the tilt reduced by one lx (no physical change).
    Box flipped() const {
        Box b = *this;
        b.xy += (xy > 0.0) ? -lx : lx;
        return b;
    }

    bool operator==(const Box&) const = default;
};

/// wrap() for the many positions of one step in this cell, with the same results: a
/// position clearly inside the cell, which wrap() leaves as it is, is recognised without
/// wrap()'s two divisions (multiplying by 1/L_y, whose few ulps of error the margin
/// covers); only positions within ~1e-12 of an edge, or outside, take wrap() itself.
struct Box::Wrap {
    Box box;
    double inv_ly;
    void operator()(double& x, double& y) const {
        if (y >= 0.0 && y < box.ly) {  // wrap()'s first branch is not taken
            // x − xy·s_y differs from wrap()'s by a few ulps of |x| + |xy|; inside a margin
            // of 1e-12 (|x| + |xy| + L_x) from both edges, wrap()'s s_x is in [0, 1) too
            // (s_x >= 1 needs x − xy·s_y >= L_x (1 − 2^-52))
            const double u = x - box.xy * (y * inv_ly);
            const double m = 1e-12 * (std::abs(x) + std::abs(box.xy) + box.lx);
            if (u > m && u < box.lx - m) return;
        }
        box.wrap(x, y);
    }
};

inline Box::Wrap Box::wrapper() const {
    return {*this, 1.0 / ly};
}

}  // namespace grainfork
