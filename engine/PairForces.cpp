#include "engine/PairForces.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "engine/Error.hpp"

namespace grainfork {

void PairForces::rebuild(const NeighborList& list, const Particles& p, const ContactHistory& h) {
    const auto& pairs = list.pairs();
    const std::size_t m = pairs.size();
    pair_.resize(m);
    pstate_.resize(m);
    for (std::size_t k = 0; k < m; ++k) {
        const std::uint32_t i = pairs[k].i, j = pairs[k].j;
        pair_[k] = PairData{i, j, p.radius[i] + p.radius[j]};
        pstate_[k] = PairState{p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]), 0.0, 0.0};
    }
    pforce_.assign(m, PairForce{0.0, 0.0, 0.0});
    pbranch_.assign(m, Branch{0.0, 0.0});
    vir_xx_.resize(m);
    vir_yy_.resize(m);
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

inline PairForces::PairInputs<double> PairForces::pair_inputs(std::uint32_t k, double lx, double ly,
                                                              const Particles& p) const {
    const std::uint32_t i = pair_[k].i, j = pair_[k].j;
    return {lx,      ly,      p.radius[i], p.radius[j], pstate_[k].meff, p.vx[i],
            p.vx[j], p.vy[i], p.vy[j],     p.omega[i],  p.omega[j]};
}

template <class V>
inline ContactGeometryT<V> PairForces::assemble(const PairInputs<V>& in, const AffineFlow& flow) {
    ContactGeometryT<V> g;
    g.lx = in.lx;
    g.ly = in.ly;
    g.rsq = in.lx * in.lx + in.ly * in.ly;
    g.ri = in.ri;
    g.rj = in.rj;
    g.meff = in.meff;
    g.vrx = in.vxi - in.vxj;
    g.vry = in.vyi - in.vyj;
    if (flow.consistent) {
        g.vrx = g.vrx + (V(flow.g00) * in.lx + V(flow.g01) * in.ly);
        g.vry = g.vry + V(flow.g11) * in.ly;
    }
    g.wsum = in.ri * in.wi + in.rj * in.wj;
    return g;
}

namespace {

/// The lanes of the contact law: W pairs side by side, W = 2 (D2) or 4 (D4).
template <class V>
constexpr std::size_t kLaneWidth = sizeof(V) / sizeof(double);

inline void lane_store(lanes::D2 v, double* a) {
    a[0] = v.lane0();
    a[1] = v.lane1();
}
inline lanes::D2 lane_load(const double* a, lanes::D2*) {
    return lanes::D2::of(a[0], a[1]);
}
inline unsigned lane_bits(lanes::M2 m) {
    return (lanes::lane0(m) ? 1u : 0u) | (lanes::lane1(m) ? 2u : 0u);
}
#if defined(GRAINFORK_HAVE_D4)
GRAINFORK_AVX2 inline void lane_store(lanes::D4 v, double* a) {
    v.store(a);
}
// from the lanes' registers (a 256-bit load of four scalars just stored would wait for them)
GRAINFORK_AVX2 inline lanes::D4 lane_load(const double* a, lanes::D4*) {
    return lanes::D4(_mm256_set_pd(a[3], a[2], a[1], a[0]));
}
GRAINFORK_AVX2 inline unsigned lane_bits(lanes::M4 m) {
    return lanes::bits(m);
}
#endif

/// compute()'s blow-up test on an evaluation, true where it passes: the overlap within `frac` of
/// the smaller radius and the force and torque finite (a NaN fails both). δ is (r_i + r_j) − r,
/// the value first_bad_by_key() recomputes from the stored branch vector.
template <class V>
lanes::Mask<V> sound(const ContactForceT<V>& f, V ri, V rj, double frac) {
    using namespace lanes;
    const V total = (f.fx() + f.fy()) + f.tq;
    return (f.delta <= V(frac) * min(ri, rj)) &
           (abs(total) < V(std::numeric_limits<double>::infinity()));
}

/// The contact law on the touching pairs touch[u…nt) W at a time, as long as W remain: each
/// pair's inputs (`inputs(touch)`, a PairInputs<double>) into lanes, their geometry assembled
/// in lanes (`assemble(PairInputs<V>)`), the law, each lane's result to
/// `finish(k, lx, ly, fx, fy, tq, sx, sy, sliding)`, and the lowest pair failing the blow-up test
/// (sound()) to `bad`. Returns the first pair left. With `C` Deferred, a lane where the Coulomb
/// limit may bind is not finished but appended to deferred[nd++] (for an Exact evaluation
/// later).
template <class V, Coulomb C, class Law, class Touch, class State, class Inputs, class Assemble,
          class Finish>
inline std::size_t force_pairs(const Law& law, const Touch* touch, std::size_t u, std::size_t nt,
                               const State* st, bool advance, double dt, Inputs& inputs,
                               Assemble& assemble, Finish& finish, Touch* deferred, std::size_t& nd,
                               double frac, std::size_t& bad) {
    constexpr std::size_t W = kLaneWidth<V>;
    std::size_t n_deferred = nd;  // in a register (see distances_avx2)
    for (; u + W <= nt; u += W) {
        double lx[W], ly[W], ri[W], rj[W], meff[W], vxi[W], vxj[W], vyi[W], vyj[W], wi[W], wj[W],
            sx[W], sy[W];
        for (std::size_t w = 0; w < W; ++w) {
            const auto in = inputs(touch[u + w]);
            lx[w] = in.lx;
            ly[w] = in.ly;
            ri[w] = in.ri;
            rj[w] = in.rj;
            meff[w] = in.meff;
            vxi[w] = in.vxi;
            vxj[w] = in.vxj;
            vyi[w] = in.vyi;
            vyj[w] = in.vyj;
            wi[w] = in.wi;
            wj[w] = in.wj;
            sx[w] = st[touch[u + w].k].sx;
            sy[w] = st[touch[u + w].k].sy;
        }
        V* const tag = nullptr;
        const ContactGeometryT<V> gv = assemble(
            lane_load(lx, tag), lane_load(ly, tag), lane_load(ri, tag), lane_load(rj, tag),
            lane_load(meff, tag), lane_load(vxi, tag), lane_load(vxj, tag), lane_load(vyi, tag),
            lane_load(vyj, tag), lane_load(wi, tag), lane_load(wj, tag));
        const ContactForceT<V> f =
            law.template force<C>(gv, lane_load(sx, tag), lane_load(sy, tag), advance, dt);
        double fx[W], fy[W], tq[W], nsx[W], nsy[W];
        lane_store(f.fx(), fx);
        lane_store(f.fy(), fy);
        lane_store(f.tq, tq);
        lane_store(f.sx, nsx);
        lane_store(f.sy, nsy);
        const unsigned sliding = lane_bits(f.sliding);
        // a deferred lane's evaluation is not final: its exact one is tested
        constexpr unsigned kAll = (1u << W) - 1u;
        const unsigned failed = ~lane_bits(sound(f, gv.ri, gv.rj, frac)) & kAll &
                                (C == Coulomb::Deferred ? ~sliding : kAll);
        if (failed != 0) {
            for (std::size_t w = 0; w < W; ++w)
                if ((failed >> w) & 1u) bad = std::min<std::size_t>(bad, touch[u + w].k);
        }
        for (std::size_t w = 0; w < W; ++w) {
            const bool flag = ((sliding >> w) & 1u) != 0;
            if constexpr (C == Coulomb::Deferred) {
                deferred[n_deferred] = touch[u + w];
                n_deferred += flag ? 1 : 0;
                if (flag) continue;
            }
            finish(touch[u + w].k, lx[w], ly[w], fx[w], fy[w], tq[w], nsx[w], nsy[w], flag);
        }
    }
    nd = n_deferred;
    return u;
}

#if defined(GRAINFORK_HAVE_D4)
/// force_pairs with four lanes, compiled for AVX2 (flatten: the law and the lambdas are
/// inlined into it, so all of it is AVX2 code); called only where the CPU has AVX2.
template <Coulomb C, class Law, class Touch, class State, class Inputs, class Assemble,
          class Finish>
GRAINFORK_AVX2 __attribute__((flatten)) std::size_t force_pairs_avx2(
    const Law& law, const Touch* touch, std::size_t u, std::size_t nt, const State* st,
    bool advance, double dt, Inputs& inputs, Assemble& assemble, Finish& finish, Touch* deferred,
    std::size_t& nd, double frac, std::size_t& bad) {
    return force_pairs<lanes::D4, C>(law, touch, u, nt, st, advance, dt, inputs, assemble, finish,
                                     deferred, nd, frac, bad);
}

/// The same four lanes compiled with the AVX-512VL registers (32 instead of 16: the law's
/// intermediate values spill less); the same instructions otherwise (the intrinsics are AVX2's,
/// and no contraction into fused multiply-adds: -ffp-contract=off), so the same bits.
template <Coulomb C, class Law, class Touch, class State, class Inputs, class Assemble,
          class Finish>
__attribute__((target("avx2,avx512f,avx512vl"), flatten)) std::size_t force_pairs_avx512vl(
    const Law& law, const Touch* touch, std::size_t u, std::size_t nt, const State* st,
    bool advance, double dt, Inputs& inputs, Assemble& assemble, Finish& finish, Touch* deferred,
    std::size_t& nd, double frac, std::size_t& bad) {
    return force_pairs<lanes::D4, C>(law, touch, u, nt, st, advance, dt, inputs, assemble, finish,
                                     deferred, nd, frac, bad);
}

/// The distance pass (compute_with) on the pairs [k, k1) four at a time, as long as four
/// remain: the branch vectors with the operations of Box::minimum_image's no-image path (the
/// signed zeros included; a lane off that path takes minimum_image itself), each pair to
/// touch[nt] with nt advanced if it touches, `apart(k, lx, ly)` for a pair that was touching
/// and is not any more. Returns the first pair left; `nt` is updated.
template <class Pair, class Touch, class Apart>
GRAINFORK_AVX2 __attribute__((flatten)) std::size_t distances_avx2(
    const Pair* pair, const double* x, const double* y, const std::uint8_t* was_touching,
    const Box& box, std::size_t k, std::size_t k1, Touch* touch, std::size_t& nt_out,
    Apart& apart) {
    // the count in a register: through the reference it would go to memory and back at every
    // store into touch[], which may alias it
    std::size_t nt = nt_out;
    const __m256d sign = _mm256_set1_pd(-0.0);
    const __m256d qy = _mm256_set1_pd(0.25 * box.ly), qx = _mm256_set1_pd(0.25 * box.lx);
    const __m256d ly_box = _mm256_set1_pd(box.ly), lx_box = _mm256_set1_pd(box.lx),
                  xy_box = _mm256_set1_pd(box.xy);
    for (; k + 4 <= k1; k += 4) {
        const Pair &p0 = pair[k], &p1 = pair[k + 1], &p2 = pair[k + 2], &p3 = pair[k + 3];
        __m256d dx = _mm256_sub_pd(_mm256_set_pd(x[p3.i], x[p2.i], x[p1.i], x[p0.i]),
                                   _mm256_set_pd(x[p3.j], x[p2.j], x[p1.j], x[p0.j]));
        __m256d dy = _mm256_sub_pd(_mm256_set_pd(y[p3.i], y[p2.i], y[p1.i], y[p0.i]),
                                   _mm256_set_pd(y[p3.j], y[p2.j], y[p1.j], y[p0.j]));
        const __m256d rad = _mm256_set_pd(p3.rad, p2.rad, p1.rad, p0.rad);
        // minimum_image with n_y = ±0 and n_x = ±0 (the signs of dy and of the new dx)
        const __m256d near_y = _mm256_cmp_pd(_mm256_andnot_pd(sign, dy), qy, _CMP_LT_OQ);
        const __m256d ny = _mm256_and_pd(sign, dy);
        __m256d mx = _mm256_sub_pd(dx, _mm256_mul_pd(ny, xy_box));
        const __m256d my = _mm256_sub_pd(dy, _mm256_mul_pd(ny, ly_box));
        const __m256d near_x = _mm256_cmp_pd(_mm256_andnot_pd(sign, mx), qx, _CMP_LT_OQ);
        mx = _mm256_sub_pd(mx, _mm256_mul_pd(_mm256_and_pd(sign, mx), lx_box));
        alignas(32) double lx[4], ly[4];
        _mm256_store_pd(lx, mx);
        _mm256_store_pd(ly, my);
        const unsigned near =
            static_cast<unsigned>(_mm256_movemask_pd(_mm256_and_pd(near_x, near_y)));
        __m256d rsq;
        if (near != 0xF) {
            alignas(32) double ox[4], oy[4];
            _mm256_store_pd(ox, dx);
            _mm256_store_pd(oy, dy);
            for (unsigned w = 0; w < 4; ++w) {
                if (near & (1u << w)) continue;
                lx[w] = ox[w];
                ly[w] = oy[w];
                box.minimum_image(lx[w], ly[w]);
            }
            mx = _mm256_load_pd(lx);
            rsq = _mm256_add_pd(_mm256_mul_pd(mx, mx),
                                _mm256_mul_pd(_mm256_load_pd(ly), _mm256_load_pd(ly)));
        } else {
            rsq = _mm256_add_pd(_mm256_mul_pd(mx, mx), _mm256_mul_pd(my, my));
        }
        const unsigned t = static_cast<unsigned>(
            _mm256_movemask_pd(_mm256_cmp_pd(rsq, _mm256_mul_pd(rad, rad), _CMP_LT_OQ)));
        for (unsigned w = 0; w < 4; ++w) {
            touch[nt] = Touch{static_cast<std::uint32_t>(k + w), lx[w], ly[w]};
            nt += (t >> w) & 1u;
        }
        const unsigned was = (was_touching[k] ? 1u : 0u) | (was_touching[k + 1] ? 2u : 0u) |
                             (was_touching[k + 2] ? 4u : 0u) | (was_touching[k + 3] ? 8u : 0u);
        if (was & ~t) {
            for (unsigned w = 0; w < 4; ++w)
                if ((was & ~t) & (1u << w)) apart(k + w, lx[w], ly[w]);
        }
    }
    nt_out = nt;
    return k;
}
#endif

}  // namespace

bool avx2_available() {
#if defined(GRAINFORK_HAVE_D4)
    static const bool yes = __builtin_cpu_supports("avx2");
    return yes;
#else
    return false;
#endif
}

bool avx512vl_available() {
#if defined(GRAINFORK_HAVE_D4)
    static const bool yes =
        avx2_available() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl");
    return yes;
#else
    return false;
#endif
}

LaneWidth resolve_lanes(LaneWidth w) {
    switch (w) {
        case LaneWidth::Auto:
            return avx512vl_available() ? LaneWidth::Avx512vl
                   : avx2_available()   ? LaneWidth::Avx2
                                        : LaneWidth::Sse2;
        case LaneWidth::Sse2:
            return w;
        case LaneWidth::Avx2:
            if (!avx2_available()) throw Error("lanes avx2: this CPU (or build) has no AVX2");
            return w;
        case LaneWidth::Avx512vl:
            if (!avx512vl_available())
                throw Error("lanes avx512vl: this CPU (or build) has no AVX-512VL");
            return w;
    }
    throw Error("lanes: unknown width");
}

const char* lanes_name(LaneWidth w) {
    switch (w) {
        case LaneWidth::Auto:
            return "auto";
        case LaneWidth::Sse2:
            return "sse2";
        case LaneWidth::Avx2:
            return "avx2";
        case LaneWidth::Avx512vl:
            return "avx512vl";
    }
    return "?";
}

LaneWidth parse_lanes(const std::string& name, const std::string& what) {
    for (LaneWidth w : {LaneWidth::Auto, LaneWidth::Sse2, LaneWidth::Avx2, LaneWidth::Avx512vl})
        if (name == lanes_name(w)) return w;
    throw Error(what + " " + name + ": expected auto, sse2, avx2 or avx512vl");
}

std::size_t PairForces::compute(const ContactLaw& law, const Particles& p, const Setup& s) {
    // the observe-only evaluation compiled apart, so that the steps' has no branch on it
    return std::visit(
        [&](const auto& l) {
            return s.keep_memory ? compute_with<true>(l, p, s) : compute_with<false>(l, p, s);
        },
        law);
}

template <bool keep, class Law>
std::size_t PairForces::compute_with(const Law& law, const Particles& p, const Setup& s) {
    const double* const x = p.x.data();
    const double* const y = p.y.data();
    const Box box = s.box;
    const double dt = s.dt;
    const double frac = s.max_overlap_fraction;
    const bool advance = s.advance;
    const AffineFlow flow = affine_flow(s);
    // This thread's share of the pairs (a fixed split) in chunks, two passes each. The distance
    // pass lists the chunk's touching pairs without a branch: which pairs touch looks random
    // from one pair to the next (about a third do), so branching on it would be mispredicted
    // at every other pair. The force pass then runs the contact law on whole lane groups of that
    // list with the Coulomb limit deferred: the few pairs where it may bind (~4% in a dense
    // shear, but a quarter of the four-lane groups) are listed, again without a branch, and
    // evaluated exactly in lane groups of their own once four are listed, instead of a branch
    // per group on a long-latency root that goes the other way one time in four. The few
    // pairs left over in either list go to the front of the next chunk's, and the last ones two
    // at a time (SSE2), the odd one out alone. Every lane width gives the bits of one pair at a
    // time, so the grouping changes no result; the lists stay in L1 (no array per pair).
    const std::size_t m = pair_.size();
    const std::size_t nth = static_cast<std::size_t>(omp_get_num_threads());
    const std::size_t tid = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t begin = m * tid / nth, end = m * (tid + 1) / nth;
    constexpr std::size_t kChunk = 256;
    constexpr std::size_t kMaxLanes = 4;
    Touch touch[kChunk + kMaxLanes] = {};  // a chunk and the fewer than four left over
    // the pairs whose Coulomb limit may bind, for an exact evaluation in lanes of their own: at
    // most a chunk's worth and the fewer than four left over (touch[]'s, at the end)
    Touch deferred[kChunk + 2 * kMaxLanes] = {};
    const bool tally_xx = s.tally_xx, tally_yy = s.tally_yy;
    std::size_t bad = kNone;
    bool changed = false;
    auto inputs = [&](const Touch& t) { return pair_inputs(t.k, t.lx, t.ly, p); };
    // the lanes' geometry (generic: instantiated for the lane type of each width)
    auto assemble = [&](auto lx, auto ly, auto ri, auto rj, auto meff, auto vxi, auto vxj, auto vyi,
                        auto vyj, auto wi, auto wj) {
        using V = decltype(lx);
        return PairForces::assemble(PairInputs<V>{lx, ly, ri, rj, meff, vxi, vxj, vyi, vyj, wi, wj},
                                    flow);
    };
    // stores one pair's result: force on i, torque factor, spring, sliding flag
    auto finish = [&](std::uint32_t k, double lx, double ly, double fx, double fy, double tq,
                      double sx, double sy, bool sliding) {
        if (keep && !ptouch_[k]) {  // not remembered: stays a pair without force or spring
            pforce_[k] = PairForce{0.0, 0.0, 0.0};
            pbranch_[k] = Branch{0.0, 0.0};
            return;
        }
        pforce_[k] = PairForce{fx, fy, tq};
        pbranch_[k] = Branch{lx, ly};
        if (tally_xx) vir_xx_[k] = lx * fx;
        if (tally_yy) vir_yy_[k] = ly * fy;
        if constexpr (keep) {  // a remembered contact keeps its spring
            pslide_[k] = sliding ? 1 : 0;
        } else {
            pstate_[k].sx = sx;
            pstate_[k].sy = sy;
            changed = changed || !ptouch_[k];
            ptouch_[k] = 1;
            pslide_[k] = sliding ? 1 : 0;
        }
    };
    // It stopped touching: the spring is deleted (a pair that was not touching holds zeros
    // already).
    auto apart = [&](std::size_t k, double lx, double ly) {
        if constexpr (keep) {  // remembered, apart here: no force, the memory untouched
            pforce_[k] = PairForce{0.0, 0.0, 0.0};
            pbranch_[k] = Branch{lx, ly};
            return;
        }
        changed = true;
        pforce_[k] = PairForce{0.0, 0.0, 0.0};
        pbranch_[k] = Branch{0.0, 0.0};
        ptouch_[k] = 0;
        pslide_[k] = 0;
        pstate_[k].sx = 0.0;
        pstate_[k].sy = 0.0;
    };
    // The law on list[0…n) in whole lane groups of the width chosen, Coulomb limits deferred
    // (to deferred[nd…)) or exact; the pairs left over are moved to the front. Returns how many
    // were evaluated.
    using Deferred = std::integral_constant<Coulomb, Coulomb::Deferred>;
    using Exact = std::integral_constant<Coulomb, Coulomb::Exact>;
    std::size_t nd = 0;  // pairs in deferred[]
    auto evaluate = [&](auto c, Touch* list, std::size_t n) {
        constexpr Coulomb C = decltype(c)::value;
        const PairState* const st = pstate_.data();
        std::size_t u = 0;
        switch (lanes_) {
#if defined(GRAINFORK_HAVE_D4)
            case LaneWidth::Avx512vl:
                u = force_pairs_avx512vl<C>(law, list, 0, n, st, advance, dt, inputs, assemble,
                                            finish, deferred, nd, frac, bad);
                break;
            case LaneWidth::Avx2:
                u = force_pairs_avx2<C>(law, list, 0, n, st, advance, dt, inputs, assemble, finish,
                                        deferred, nd, frac, bad);
                break;
#endif
            default:
                u = force_pairs<lanes::D2, C>(law, list, 0, n, st, advance, dt, inputs, assemble,
                                              finish, deferred, nd, frac, bad);
        }
        std::copy(list + u, list + n, list);
        return u;
    };
    std::size_t nt = 0;  // pairs in touch[]
    for (std::size_t k0 = begin; k0 < end; k0 += kChunk) {
        const std::size_t k1 = std::min(end, k0 + kChunk);
        std::size_t k = k0;
#if defined(GRAINFORK_HAVE_D4)
        if (lanes_ != LaneWidth::Sse2)
            k = distances_avx2(pair_.data(), x, y, ptouch_.data(), box, k, k1, touch, nt, apart);
#endif
        for (; k < k1; ++k) {
            const PairData& d = pair_[k];
            double lx = x[d.i] - x[d.j];
            double ly = y[d.i] - y[d.j];
            box.minimum_image(lx, ly);
            const double rsq = lx * lx + ly * ly;
            const bool touching = rsq < d.rad * d.rad;
            touch[nt] = Touch{static_cast<std::uint32_t>(k), lx, ly};
            nt += touching ? 1 : 0;
            // `&`, not `&&`: one branch on a rarely true value, instead of a branch on
            // `touching` first.
            if (static_cast<unsigned>(ptouch_[k]) & static_cast<unsigned>(!touching))
                apart(k, lx, ly);
        }
        nt -= evaluate(Deferred{}, touch, nt);
        if (nd >= kMaxLanes) nd -= evaluate(Exact{}, deferred, nd);
    }
    // the fewer than four of each list left: all of them exactly, two at a time, then one
    std::copy(touch, touch + nt, deferred + nd);
    nd += nt;
    nd -= evaluate(Exact{}, deferred, nd);
    std::size_t unused = 0;
    const std::size_t u = force_pairs<lanes::D2, Coulomb::Exact>(
        law, deferred, 0, nd, pstate_.data(), advance, dt, inputs, assemble, finish, deferred,
        unused, frac, bad);
    if (u < nd) {
        const ContactGeometry g =
            pair_geometry(deferred[u].k, deferred[u].lx, deferred[u].ly, p, flow);
        const std::uint32_t k = deferred[u].k;
        const ContactForce f = law.force(g, pstate_[k].sx, pstate_[k].sy, advance, dt);
        if (!sound(f, g.ri, g.rj, frac)) bad = std::min<std::size_t>(bad, k);
        finish(k, g.lx, g.ly, f.fx(), f.fy(), f.tq, f.sx, f.sy, f.sliding);
    }
    Slot& mine = slots_.mine();
    mine.bad_pair = bad;
    mine.touch_changed = changed;
    team_barrier();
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

std::size_t PairForces::first_bad_by_key(const NeighborList& list, const Particles& p,
                                         double frac) const {
    for (std::uint32_t k : list.key_order()) {
        if (!ptouch_[k]) continue;
        const PairForce& f = pforce_[k];
        const Branch& l = pbranch_[k];
        const double delta = pair_[k].rad - std::sqrt(l.lx * l.lx + l.ly * l.ly);
        if (!(delta <= frac * std::min(p.radius[pair_[k].i], p.radius[pair_[k].j])) ||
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
                const Branch& b = pbranch_[k];
                const ContactGeometry g = pair_geometry(k, b.lx, b.ly, p, flow);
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

std::size_t PairForces::memory_bytes() const {
    return vector_bytes(pair_) + vector_bytes(pstate_) + vector_bytes(pforce_) +
           vector_bytes(pbranch_) + vector_bytes(vir_xx_) + vector_bytes(vir_yy_) +
           vector_bytes(ptouch_) + vector_bytes(pslide_) + vector_bytes(touching_by_key_);
}

}  // namespace grainfork
