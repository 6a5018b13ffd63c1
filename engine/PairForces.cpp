#include "engine/PairForces.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>

namespace grainfork {

void PairForces::rebuild(const NeighborList& list, const Particles& p, const ContactHistory& h) {
    const auto& pairs = list.pairs();
    const std::size_t m = pairs.size();
    pair_.resize(m);
    pstate_.resize(m);
    touch_scratch_.resize(m);
    for (std::size_t k = 0; k < m; ++k) {
        const std::uint32_t i = pairs[k].i, j = pairs[k].j;
        pair_[k] = PairData{i, j, p.radius[i] + p.radius[j]};
        pstate_[k] = PairState{p.radius[i], p.radius[j],
                               p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]), 0.0, 0.0};
    }
    pforce_.assign(m, PairForce{0.0, 0.0, 0.0, 0.0, 0.0});
    vir_.resize(m);
    ptouch_.assign(m, 0);
    pslide_.assign(m, 0);
    // the history: merge two lists sorted by (lo, hi)
    const auto& key = list.key_order();
    const auto& id = p.id;
    std::size_t t = 0;
    for (const ContactRecord& c : h) {
        auto key_less = [&](std::size_t q) {
            const PairData& d = pair_[key[q]];
            return id[d.i] < c.lo || (id[d.i] == c.lo && id[d.j] < c.hi);
        };
        while (t < m && key_less(t)) ++t;
        if (t < m && id[pair_[key[t]].i] == c.lo && id[pair_[key[t]].j] == c.hi) {
            pstate_[key[t]].sx = c.sx;
            pstate_[key[t]].sy = c.sy;
            ptouch_[key[t]] = 1;
        }
    }
    touching_stale_ = true;
}

ContactHistory PairForces::history(const NeighborList& list, const Particles& p) const {
    ContactHistory h;
    const auto& id = p.id;
    for (std::uint32_t k : list.key_order())
        if (ptouch_[k]) h.push_back({id[pair_[k].i], id[pair_[k].j], pstate_[k].sx, pstate_[k].sy});
    return h;  // (lo, hi) order
}

PairForces::AffineFlow PairForces::affine_flow(const Setup& s) {
    // affine velocity gradient L = Ḣ H^{-1} of the last box step (consistent kinematics)
    const Box& box = s.box;
    const Box& hr = s.box_rate;
    const double g00 = hr.lx / box.lx;
    return {g00, (hr.xy - g00 * box.xy) / box.ly, hr.ly / box.ly, s.consistent};
}

inline ContactGeometry PairForces::pair_geometry(std::uint32_t k, double lx, double ly,
                                                 const Particles& p, const AffineFlow& flow) const {
    const std::uint32_t i = pair_[k].i, j = pair_[k].j;
    const PairState& st = pstate_[k];
    ContactGeometry g;
    g.lx = lx;
    g.ly = ly;
    g.rsq = lx * lx + ly * ly;
    g.ri = st.ri;
    g.rj = st.rj;
    g.meff = st.meff;
    g.vrx = p.vx[i] - p.vx[j];
    g.vry = p.vy[i] - p.vy[j];
    if (flow.consistent) {
        g.vrx += flow.g00 * lx + flow.g01 * ly;
        g.vry += flow.g11 * ly;
    }
    g.wsum = st.ri * p.omega[i] + st.rj * p.omega[j];
    return g;
}

std::size_t PairForces::compute(const ContactLaw& law, const Particles& p, const Setup& s) {
    return std::visit([&](const auto& l) { return compute_with(l, p, s); }, law);
}

template <class Law>
std::size_t PairForces::compute_with(const Law& law, const Particles& p, const Setup& s) {
    const double* const x = p.x.data();
    const double* const y = p.y.data();
    const Box box = s.box;
    const double dt = s.dt;
    const double frac = s.max_overlap_fraction;
    const bool advance = s.advance;
    const bool keep = s.keep_memory;
    const AffineFlow flow = affine_flow(s);
    // Two passes over this thread's share of the pairs (a fixed split, the same for both). The
    // distance pass lists the touching pairs without a branch: which pairs touch looks random
    // from one pair to the next (about a third do), so branching on it would be mispredicted
    // at every other pair. The force pass then runs the contact law on that list only.
    const std::size_t m = pair_.size();
    const std::size_t nth = static_cast<std::size_t>(omp_get_num_threads());
    const std::size_t tid = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t begin = m * tid / nth, end = m * (tid + 1) / nth;
    Touch* const touch = touch_scratch_.data();
    const bool tally = s.tally;
    std::size_t nt = begin;
    std::size_t bad = kNone;
    bool changed = false;
    for (std::size_t k = begin; k < end; ++k) {
        const PairData& d = pair_[k];
        double lx = x[d.i] - x[d.j];
        double ly = y[d.i] - y[d.j];
        box.minimum_image(lx, ly);
        const double rsq = lx * lx + ly * ly;
        const bool touching = rsq < d.rad * d.rad;
        touch[nt] = Touch{static_cast<std::uint32_t>(k), lx, ly};
        nt += touching ? 1 : 0;
        // It stopped touching: the spring is deleted (a pair that was not touching holds zeros
        // already). `&`, not `&&`: one branch on a rarely true value, instead of a branch on
        // `touching` first.
        if (static_cast<unsigned>(ptouch_[k]) & static_cast<unsigned>(!touching)) {
            if (keep) {  // remembered, apart here: no force, the memory untouched
                pforce_[k] = PairForce{0.0, 0.0, 0.0, lx, ly};
                continue;
            }
            changed = true;
            pforce_[k] = PairForce{0.0, 0.0, 0.0, 0.0, 0.0};
            ptouch_[k] = 0;
            pslide_[k] = 0;
            pstate_[k].sx = 0.0;
            pstate_[k].sy = 0.0;
        }
    }
    auto geometry = [&](const Touch& t) { return pair_geometry(t.k, t.lx, t.ly, p, flow); };
    // stores one pair's result: force on i, torque factor, spring, sliding flag, overlap
    auto finish = [&](std::uint32_t k, const ContactGeometry& g, double fx, double fy, double tq,
                      double sx, double sy, bool sliding, double delta) {
        if (keep && !ptouch_[k]) {  // not remembered: stays a pair without force or spring
            pforce_[k] = PairForce{0.0, 0.0, 0.0, 0.0, 0.0};
            return;
        }
        pforce_[k] = PairForce{fx, fy, tq, g.lx, g.ly};
        if (tally) vir_[k] = Tally{g.lx * fx, g.ly * fy};
        if (keep) {  // a remembered contact keeps its spring
            pslide_[k] = sliding ? 1 : 0;
        } else {
            pstate_[k].sx = sx;
            pstate_[k].sy = sy;
            changed = changed || !ptouch_[k];
            ptouch_[k] = 1;
            pslide_[k] = sliding ? 1 : 0;
        }
        // delta is (r_i + r_j) − sqrt(rsq), the very value rad − sqrt(rsq) (rad = r_i + r_j)
        if (!(delta <= frac * std::min(g.ri, g.rj)) || !std::isfinite(fx + fy + tq))
            bad = std::min<std::size_t>(bad, k);
    };
    // The contact law on two pairs at a time (SSE2 lanes: same bits as one at a time, about
    // twice the division and square-root throughput), the odd one out alone.
    std::size_t u = begin;
    for (; u + 1 < nt; u += 2) {
        const Touch ta = touch[u], tb = touch[u + 1];
        const ContactGeometry a = geometry(ta), b = geometry(tb);
        using lanes::D2;
        ContactGeometryT<D2> g2;
        g2.lx = D2::of(a.lx, b.lx);
        g2.ly = D2::of(a.ly, b.ly);
        g2.rsq = D2::of(a.rsq, b.rsq);
        g2.ri = D2::of(a.ri, b.ri);
        g2.rj = D2::of(a.rj, b.rj);
        g2.meff = D2::of(a.meff, b.meff);
        g2.vrx = D2::of(a.vrx, b.vrx);
        g2.vry = D2::of(a.vry, b.vry);
        g2.wsum = D2::of(a.wsum, b.wsum);
        const PairState &sa = pstate_[ta.k], &sb = pstate_[tb.k];
        const ContactForceT<D2> f =
            law.force(g2, D2::of(sa.sx, sb.sx), D2::of(sa.sy, sb.sy), advance, dt);
        const D2 fx = f.fx(), fy = f.fy();
        finish(ta.k, a, fx.lane0(), fy.lane0(), f.tq.lane0(), f.sx.lane0(), f.sy.lane0(),
               lanes::lane0(f.sliding), f.delta.lane0());
        finish(tb.k, b, fx.lane1(), fy.lane1(), f.tq.lane1(), f.sx.lane1(), f.sy.lane1(),
               lanes::lane1(f.sliding), f.delta.lane1());
    }
    if (u < nt) {
        const ContactGeometry g = geometry(touch[u]);
        const ContactForce f =
            law.force(g, pstate_[touch[u].k].sx, pstate_[touch[u].k].sy, advance, dt);
        finish(touch[u].k, g, f.fx(), f.fy(), f.tq, f.sx, f.sy, f.sliding, f.delta);
    }
    Slot& mine = slots_.mine();
    mine.bad_pair = bad;
    mine.touch_changed = changed;
#pragma omp barrier
    std::size_t all = kNone;
    for (int t = 0; t < omp_get_num_threads(); ++t) {
        all = std::min(all, slots_[t].bad_pair);
        changed = changed || slots_[t].touch_changed;
    }
    if (changed) {  // the same value is written by every thread
#pragma omp master
        touching_stale_ = true;
    }
    return all;
}

const std::vector<std::uint32_t>& PairForces::touching_by_key(const NeighborList& list) const {
    if (!touching_stale_) return touching_by_key_;
    const auto& key = list.key_order();
    touching_by_key_.resize(key.size());
    std::size_t c = 0;
    for (std::uint32_t k : key) {  // branch-free compaction
        touching_by_key_[c] = k;
        c += ptouch_[k];
    }
    touching_by_key_.resize(c);
    touching_stale_ = false;
    return touching_by_key_;
}

std::size_t PairForces::first_bad_by_key(const NeighborList& list, double frac) const {
    for (std::uint32_t k : list.key_order()) {
        if (!ptouch_[k]) continue;
        const PairForce& f = pforce_[k];
        const double delta = pair_[k].rad - std::sqrt(f.lx * f.lx + f.ly * f.ly);
        if (!(delta <= frac * std::min(pstate_[k].ri, pstate_[k].rj)) ||
            !std::isfinite(f.fx + f.fy + f.tq))
            return k;
    }
    return kNone;
}

std::vector<PairForces::Evaluation> PairForces::evaluate_touching(const ContactLaw& law,
                                                                  const Particles& p,
                                                                  const Setup& s,
                                                                  const NeighborList& list) const {
    const AffineFlow flow = affine_flow(s);
    std::vector<Evaluation> out;
    out.reserve(touching_by_key(list).size());
    std::visit(
        [&](const auto& l) {
            for (std::uint32_t k : touching_by_key(list)) {
                const PairForce& pf = pforce_[k];
                const ContactGeometry g = pair_geometry(k, pf.lx, pf.ly, p, flow);
                const PairState& st = pstate_[k];
                if (!(g.rsq < pair_[k].rad * pair_[k].rad)) {  // remembered, apart here
                    ContactForce f{};
                    f.sx = st.sx;
                    f.sy = st.sy;
                    f.delta = pair_[k].rad - std::sqrt(g.rsq);
                    out.push_back({k, g, st.sx, st.sy, f});
                    continue;
                }
                out.push_back({k, g, st.sx, st.sy, l.force(g, st.sx, st.sy, s.advance, s.dt)});
            }
        },
        law);
    return out;
}

}  // namespace grainfork
