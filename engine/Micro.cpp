#include "engine/Micro.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <unordered_map>
#include <utility>

#include "engine/Error.hpp"
#include "engine/ObservablesCompute.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {

MicroFields micro_fields(const State& state) {
    const Simulation sim(state);  // the run-start evaluation of `state`
    const Particles& w = sim.work_;
    const std::vector<PairForces::Evaluation> evals =
        sim.pairs_.evaluate_touching(sim.law_, w, sim.pair_setup(false), sim.list_);
    const std::size_t n = w.size();
    MicroFields out;
    out.grains.resize(n);
    out.contacts.reserve(evals.size());
    std::vector<std::pair<std::uint32_t, std::uint32_t>> touching;  // storage indices
    touching.reserve(evals.size());
    for (const PairForces::Evaluation& e : evals) {
        const PairForces::PairData& d = sim.pairs_.pair(e.k);
        const ContactForce& f = e.f;
        ContactField c;
        c.i = w.id[d.i];
        c.j = w.id[d.j];
        c.a = sim.orig_[d.i];
        c.b = sim.orig_[d.j];
        c.lx = e.g.lx;
        c.ly = e.g.ly;
        c.overlap = f.delta;
        c.fnx = f.fnx;
        c.fny = f.fny;
        c.ftx = f.ftx;
        c.fty = f.fty;
        c.fn = std::sqrt(f.fnx * f.fnx + f.fny * f.fny);
        c.ft = std::sqrt(f.ftx * f.ftx + f.fty * f.fty);
        c.sx = e.sx;
        c.sy = e.sy;
        c.sliding = f.sliding;
        out.contacts.push_back(c);
        touching.emplace_back(c.a, c.b);
        const double fx = f.fx(), fy = f.fy();
        for (const std::uint32_t q : {c.a, c.b}) {
            GrainField& g = out.grains[q];
            ++g.z;
            g.wxx += 0.5 * c.lx * fx;
            g.wxy += 0.5 * c.lx * fy;
            g.wyx += 0.5 * c.ly * fx;
            g.wyy += 0.5 * c.ly * fy;
        }
    }
    const std::vector<std::uint8_t> rattler = rattlers(n, touching);
    const Particles& p = state.particles;
    for (std::size_t q = 0; q < n; ++q) {
        GrainField& g = out.grains[q];
        const double m = p.mass[q];
        g.rattler = rattler[q] != 0;
        g.wxx += m * p.vx[q] * p.vx[q];
        g.wxy += m * p.vx[q] * p.vy[q];
        g.wyx += m * p.vy[q] * p.vx[q];
        g.wyy += m * p.vy[q] * p.vy[q];
        g.kinetic = 0.5 * m * (p.vx[q] * p.vx[q] + p.vy[q] * p.vy[q]);
        g.spin = 0.5 * p.inertia[q] * p.omega[q] * p.omega[q];
    }
    return out;
}

namespace {

/// Storage index in `s` of every id, or an error if the two states hold different grains.
std::vector<std::size_t> match_ids(const State& from, const State& to) {
    const Particles &a = from.particles, &b = to.particles;
    if (a.size() != b.size())
        throw Error("the two states hold different grains: " + std::to_string(a.size()) + " and " +
                    std::to_string(b.size()) + " grains (not frames of the same run)");
    std::unordered_map<std::uint64_t, std::size_t> index;
    index.reserve(a.size());
    for (std::size_t k = 0; k < a.size(); ++k) index.emplace(a.id[k], k);
    std::vector<std::size_t> from_of(b.size());
    for (std::size_t k = 0; k < b.size(); ++k) {
        const auto it = index.find(b.id[k]);
        if (it == index.end())
            throw Error("the two states hold different grains: id " + std::to_string(b.id[k]) +
                        " is in one only (not frames of the same run)");
        from_of[k] = it->second;
    }
    return from_of;
}

}  // namespace

NonAffine nonaffine_displacement(const State& from, const State& to) {
    const std::vector<std::size_t> from_of = match_ids(from, to);
    // to's cell with the flips since `from` undone: the tilt grows by about Δγ·L_y (the mean of
    // the two L_y; exact for a constant L_y), and a flip changes it by ±L_x
    const Box& h0 = from.box;
    Box h1 = to.box;
    const double expected = h0.xy + (to.strain - from.strain) * 0.5 * (h0.ly + h1.ly);
    h1.xy += round_half_away((expected - h1.xy) / h1.lx) * h1.lx;
    NonAffine u;
    u.f00 = h1.lx / h0.lx;
    u.f11 = h1.ly / h0.ly;
    u.f01 = (h1.xy - u.f00 * h0.xy) / h0.ly;
    const std::size_t n = to.particles.size();
    u.ux.resize(n);
    u.uy.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
        double x = from.particles.x[from_of[k]], y = from.particles.y[from_of[k]];
        h0.remap(h1, x, y);  // F x (the engine's own affine map)
        double dx = to.particles.x[k] - x, dy = to.particles.y[k] - y;
        to.box.minimum_image(dx, dy);
        u.ux[k] = dx;
        u.uy[k] = dy;
    }
    return u;
}

NonAffine continue_nonaffine(const NonAffine& total, const State& prev, const State& now) {
    NonAffine next = nonaffine_displacement(prev, now);
    const std::vector<std::size_t> prev_of = match_ids(prev, now);
    for (std::size_t k = 0; k < next.ux.size(); ++k) {
        next.ux[k] += total.ux[prev_of[k]];
        next.uy[k] += total.uy[prev_of[k]];
    }
    // F of the whole span: the product of the two (upper triangular)
    const NonAffine step = next;
    next.f00 = step.f00 * total.f00;
    next.f01 = step.f00 * total.f01 + step.f01 * total.f11;
    next.f11 = step.f11 * total.f11;
    return next;
}

std::vector<NonAffine> cumulative_nonaffine(const std::vector<State>& frames) {
    std::vector<NonAffine> out;
    if (frames.empty()) return out;
    out.push_back(nonaffine_displacement(frames[0], frames[0]));  // zero, F = 1
    for (std::size_t f = 1; f < frames.size(); ++f)
        out.push_back(continue_nonaffine(out.back(), frames[f - 1], frames[f]));
    return out;
}

std::vector<double> d2_min(const State& from, const State& to, const NonAffine& u,
                           const std::vector<ContactField>& from_contacts) {
    const std::vector<std::size_t> from_of = match_ids(from, to);
    const std::size_t n = to.particles.size();
    std::vector<std::size_t> to_of(n);
    for (std::size_t k = 0; k < n; ++k) to_of[from_of[k]] = k;
    // f(self, d, d') for both ends of every contact (to's storage order), d = x_other − x_self
    // in `from`, d' = F d + u_other − u_self
    auto for_each_neighbour = [&](auto&& f) {
        for (const ContactField& c : from_contacts) {
            const std::size_t ti = to_of[c.a], tj = to_of[c.b];
            for (int side = 0; side < 2; ++side) {
                const std::size_t self = side == 0 ? ti : tj, other = side == 0 ? tj : ti;
                const double dx = side == 0 ? -c.lx : c.lx, dy = side == 0 ? -c.ly : c.ly;
                const double ex = u.f00 * dx + u.f01 * dy + (u.ux[other] - u.ux[self]);
                const double ey = u.f11 * dy + (u.uy[other] - u.uy[self]);
                f(self, dx, dy, ex, ey);
            }
        }
    };
    // J = X Y^{-1} with X = Σ d' ⊗ d and Y = Σ d ⊗ d minimises Σ |d' − J d|²
    struct Local {
        double x00 = 0, x01 = 0, x10 = 0, x11 = 0, y00 = 0, y01 = 0, y11 = 0;
        double j00 = 0, j01 = 0, j10 = 0, j11 = 0;
        unsigned count = 0;
    };
    std::vector<Local> loc(n);
    for_each_neighbour([&](std::size_t q, double dx, double dy, double ex, double ey) {
        Local& s = loc[q];
        s.x00 += ex * dx;
        s.x01 += ex * dy;
        s.x10 += ey * dx;
        s.x11 += ey * dy;
        s.y00 += dx * dx;
        s.y01 += dx * dy;
        s.y11 += dy * dy;
        ++s.count;
    });
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> d2(n, nan);
    for (std::size_t k = 0; k < n; ++k) {
        Local& s = loc[k];
        const double det = s.y00 * s.y11 - s.y01 * s.y01;
        const double tr = s.y00 + s.y11;
        // neighbours that do not span the plane: det vanishes against tr², to round-off
        if (s.count < 2 || !(det > 1e-12 * tr * tr)) continue;
        const double i00 = s.y11 / det, i01 = -s.y01 / det, i11 = s.y00 / det;
        s.j00 = s.x00 * i00 + s.x01 * i01;
        s.j01 = s.x00 * i01 + s.x01 * i11;
        s.j10 = s.x10 * i00 + s.x11 * i01;
        s.j11 = s.x10 * i01 + s.x11 * i11;
        d2[k] = 0.0;
    }
    // the residual summed directly (not as Σ|d'|² − tr(J Xᵀ), which cancels)
    for_each_neighbour([&](std::size_t q, double dx, double dy, double ex, double ey) {
        if (std::isnan(d2[q])) return;
        const Local& s = loc[q];
        const double rx = ex - (s.j00 * dx + s.j01 * dy), ry = ey - (s.j10 * dx + s.j11 * dy);
        d2[q] += rx * rx + ry * ry;
    });
    return d2;
}

MicroMotion micro_motion(const State& ref, const State& state, const std::string& ref_name,
                         const std::string& name) {
    MicroMotion m;
    try {
        m.u = nonaffine_displacement(ref, state);
    } catch (const Error& e) {
        throw Error(ref_name + " and " + name + " are not states of the same run: " + e.what());
    }
    m.d2min = d2_min(ref, state, m.u, micro_fields(ref).contacts);
    return m;
}

}  // namespace grainfork
