#include "engine/Drift.hpp"

#include <algorithm>
#include <cmath>

#include "engine/Lanes.hpp"

namespace grainfork {

namespace {

/// Phase (A) for grain i: the definition. Returns false if the grain's position is not finite
/// (it is then left unwrapped and untested).
inline bool drift_one(Particles& p, const DriftStep& s, std::size_t i, bool& list_ok) {
    if (s.moved) s.remap.remap(p.x[i], p.y[i]);  // with the cell, into a flipped one
    if (!s.kicked) {
        p.vx[i] += s.kick_v[i] * p.fx[i];
        p.vy[i] += s.kick_v[i] * p.fy[i];
        p.omega[i] += s.kick_w[i] * p.torque[i];
    }
    p.x[i] += s.dt * p.vx[i];
    p.y[i] += s.dt * p.vy[i];
    if (!p.theta.empty()) p.theta[i] += s.dt * p.omega[i];  // θ as x: with the half-step spin
    if (!std::isfinite(p.x[i]) || !std::isfinite(p.y[i])) return false;
    s.wrap(p.x[i], p.y[i]);
    if (list_ok && !s.list->valid(s.validity, s.box, i, p.x[i], p.y[i])) list_ok = false;
    return true;
}

void drift_scalar(Particles& p, const DriftStep& s, std::size_t begin, std::size_t end,
                  DriftResult& r) {
    for (std::size_t i = begin; i < end; ++i)
        if (!drift_one(p, s, i, r.list_ok)) r.bad = std::min<std::size_t>(r.bad, s.orig[i]);
}

#if defined(GRAINFORK_HAVE_D4)
using lanes::D4;
using lanes::M4;

/// drift_scalar four grains at a time. A group goes to drift_one whole if one of its positions
/// is not finite (nothing of it stored yet); a grain whose wrap or validity test leaves the
/// common path (Box::Wrap's and minimum_image's fast tests, the same comparisons) takes the
/// scalar wrap or test on the stored values.
GRAINFORK_AVX2 void drift_avx2(Particles& p, const DriftStep& s, std::size_t begin, std::size_t end,
                               DriftResult& r) {
    const bool remap = s.moved, theta = !p.theta.empty(), kicked = s.kicked;
    const Box::Remap& map = s.remap.map;
    const Box& box = s.box;
    const NeighborList::Validity& v = s.validity;
    const double* const xb = s.list->build_x();
    const double* const yb = s.list->build_y();
    const D4 inf(INFINITY);
    std::size_t i = begin;
    for (; i + 4 <= end; i += 4) {
        D4 x = D4::load(&p.x[i]), y = D4::load(&p.y[i]);
        if (remap) {  // Box::Remap
            const D4 sy = y / D4(map.ly);
            const D4 xr = x - D4(map.xy) * sy;
            x = x + D4(map.dxy) * sy;
            if (map.lx_changes) x = x + D4(map.fx) * xr;
            if (map.ly_changes) y = y + D4(map.fy) * y;
        }
        D4 vx, vy, w;
        if (kicked) {
            vx = D4::load(&p.vx[i]);
            vy = D4::load(&p.vy[i]);
            w = theta ? D4::load(&p.omega[i]) : D4(0.0);  // read for θ only
        } else {
            vx = D4::load(&p.vx[i]) + D4::load(&s.kick_v[i]) * D4::load(&p.fx[i]);
            vy = D4::load(&p.vy[i]) + D4::load(&s.kick_v[i]) * D4::load(&p.fy[i]);
            w = D4::load(&p.omega[i]) + D4::load(&s.kick_w[i]) * D4::load(&p.torque[i]);
        }
        x = x + D4(s.dt) * vx;
        y = y + D4(s.dt) * vy;
        if (bits((abs(x) < inf) & (abs(y) < inf)) != 0xF) {  // a non-finite position
            drift_scalar(p, s, i, i + 4, r);
            continue;
        }
        if (!kicked) {
            vx.store(&p.vx[i]);
            vy.store(&p.vy[i]);
            w.store(&p.omega[i]);
        }
        if (theta) (D4::load(&p.theta[i]) + D4(s.dt) * w).store(&p.theta[i]);
        // Box::Wrap's test for "clearly inside"
        const D4 u = x - D4(box.xy) * (y * D4(s.wrap.inv_ly));
        const D4 m = D4(1e-12) * ((abs(x) + D4(std::abs(box.xy))) + D4(box.lx));
        const M4 inside = (D4(0.0) <= y) & (y < D4(box.ly)) & (m < u) & (u < D4(box.lx) - m);
        x.store(&p.x[i]);
        y.store(&p.y[i]);
        const unsigned in = bits(inside);
        if (in != 0xF) {
            for (unsigned l = 0; l < 4; ++l)
                if (!(in & (1u << l))) box.wrap(p.x[i + l], p.y[i + l]);
        }
        if (!r.list_ok) continue;
        // NeighborList::valid; minimum_image's "no image" test (then it changes no magnitude)
        const D4 xw = in == 0xF ? x : D4::load(&p.x[i]), yw = in == 0xF ? y : D4::load(&p.y[i]);
        const D4 dx = xw - (D4(v.f00) * D4::load(&xb[i]) + D4(v.f01) * D4::load(&yb[i]));
        const D4 dy = yw - D4(v.f11) * D4::load(&yb[i]);
        const M4 near = (abs(dy) < D4(0.25 * box.ly)) & (abs(dx) < D4(0.25 * box.lx));
        const M4 within = dx * dx + dy * dy < D4(v.dlim2);
        const unsigned nr = bits(near);
        const unsigned ok = bits(near & within);
        if (ok == 0xF) continue;
        for (unsigned l = 0; l < 4 && r.list_ok; ++l) {
            if (ok & (1u << l)) continue;
            if ((nr & (1u << l)) || !s.list->valid(v, box, i + l, p.x[i + l], p.y[i + l]))
                r.list_ok = false;
        }
    }
    drift_scalar(p, s, i, end, r);
}
#endif

}  // namespace

DriftResult drift(Particles& p, const DriftStep& s, std::size_t begin, std::size_t end, bool wide) {
    DriftResult r;
    r.list_ok = s.validity.possible;
#if defined(GRAINFORK_HAVE_D4)
    if (wide && !(s.moved && s.remap.flipped)) {  // a flip (rare) wraps every grain again
        drift_avx2(p, s, begin, end, r);
        return r;
    }
#endif
    (void)wide;
    drift_scalar(p, s, begin, end, r);
    return r;
}

}  // namespace grainfork
