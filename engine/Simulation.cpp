#include "engine/Simulation.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <numbers>
#include <numeric>

#include "engine/Error.hpp"

namespace grainfork {

namespace {
constexpr std::size_t kNone = static_cast<std::size_t>(-1);
constexpr double kSign[2] = {1.0, -1.0};

/// Slots for every thread a parallel region opened now can have (resized outside regions only).
void size_slots(auto& slots) {
    const std::size_t t = static_cast<std::size_t>(std::max(1, omp_get_max_threads()));
    if (slots.size() < t) slots.resize(t);
}
}  // namespace

Simulation::Simulation(State state, SimulationOptions options)
    : state_(std::move(state)),
      options_(options),
      law_(make_law(state_.dynamics.law)),
      list_(options.skin, options.search) {
    require(std::isfinite(options_.skin) && options_.skin > 0.0, "skin", options_.skin, "> 0");
    state_.dynamics.validate();
    for (double r : state_.particles.radius) rmax_ = std::max(rmax_, r);
    validate_state();
    const std::size_t n = state_.particles.size();
    for (std::size_t i = 0; i < n; ++i)
        state_.box.wrap(state_.particles.x[i], state_.particles.y[i]);
    work_ = state_.particles;
    orig_.resize(n);
    std::iota(orig_.begin(), orig_.end(), 0u);
    order_by_id_ = orig_;
    const auto& id = work_.id;
    std::sort(order_by_id_.begin(), order_by_id_.end(),
              [&](std::uint32_t a, std::uint32_t b) { return id[a] < id[b]; });
    for (std::size_t k = 1; k < n; ++k)
        if (id[order_by_id_[k]] == id[order_by_id_[k - 1]])
            throw Error("particle id " + std::to_string(id[order_by_id_[k]]) + " appears twice");
    rebuild_with(state_.contacts);
    eval_box_ = state_.box;
    eval_strain_ = state_.strain;
    if (!state_.forces_valid) {
        evaluate_forces(false);
        state_.forces_valid = true;
    } else {
        // Forces come from the state; recompute the pair arrays for observe() without touching
        // the forces or the history (the run-start evaluation leaves a valid state unchanged
        // unless a contact is sliding, so it is not used here).
        const auto fx = work_.fx, fy = work_.fy, tq = work_.torque;
        std::vector<double> sx(pair_.size()), sy(pair_.size());
        for (std::size_t k = 0; k < pair_.size(); ++k) {
            sx[k] = pstate_[k].sx;
            sy[k] = pstate_[k].sy;
        }
        evaluate_forces(false);
        for (std::size_t k = 0; k < pair_.size(); ++k)
            if (ptouch_[k]) {  // a pair not touching keeps s = 0 (the force loop relies on it)
                pstate_[k].sx = sx[k];
                pstate_[k].sy = sy[k];
            }
        work_.fx = fx;
        work_.fy = fy;
        work_.torque = tq;
    }
    history_dirty_ = true;
    particles_dirty_ = true;
}

void Simulation::validate_state() const {
    const Particles& p = state_.particles;
    const std::size_t n = p.size();
    if (n < 2) throw Error("state: needs at least 2 particles, has " + std::to_string(n));
    if (n > 0x7fffffffu) throw Error("state: more than 2^31 - 1 particles");
    for (auto* v : {&p.radius, &p.mass, &p.inertia, &p.x, &p.y, &p.vx, &p.vy, &p.omega, &p.fx,
                    &p.fy, &p.torque})
        if (v->size() != n) throw Error("state: particle arrays have inconsistent lengths");
    for (std::size_t i = 0; i < n; ++i) {
        const std::string who = "particle id " + std::to_string(p.id[i]);
        require(std::isfinite(p.radius[i]) && p.radius[i] > 0.0, who + " radius", p.radius[i],
                "> 0");
        require(std::isfinite(p.mass[i]) && p.mass[i] > 0.0, who + " mass", p.mass[i], "> 0");
        require(std::isfinite(p.inertia[i]) && p.inertia[i] > 0.0, who + " inertia", p.inertia[i],
                "> 0");
        for (double v : {p.x[i], p.y[i], p.vx[i], p.vy[i], p.omega[i]})
            require(std::isfinite(v), who + " position/velocity", v, "finite");
    }
    check_box();
}

void Simulation::check_box() const {
    const Box& b = state_.box;
    require(std::isfinite(b.lx) && b.lx > 0.0, "box.lx", b.lx, "> 0");
    require(std::isfinite(b.ly) && b.ly > 0.0, "box.ly", b.ly, "> 0");
    require(std::isfinite(b.xy) && std::abs(b.xy) <= 0.5 * b.lx * (1.0 + 1e-12), "box.xy", b.xy,
            "|xy| <= lx/2");
    const double w = std::min(b.width_x(), b.width_y());
    require(w > 4.0 * rmax_, "box width", w, "more than two contact diameters (4 r_max)");
}

void Simulation::sync_particles() const {
    if (!particles_dirty_) return;
    Particles& out = state_.particles;
    const Particles& w = work_;
    const std::size_t n = w.size();
    for (std::size_t k = 0; k < n; ++k) {
        const std::uint32_t o = orig_[k];
        out.id[o] = w.id[k];
        out.radius[o] = w.radius[k];
        out.mass[o] = w.mass[k];
        out.inertia[o] = w.inertia[k];
        out.x[o] = w.x[k];
        out.y[o] = w.y[k];
        out.vx[o] = w.vx[k];
        out.vy[o] = w.vy[k];
        out.omega[o] = w.omega[k];
        out.fx[o] = w.fx[k];
        out.fy[o] = w.fy[k];
        out.torque[o] = w.torque[k];
    }
    particles_dirty_ = false;
}

const Particles& Simulation::particles() const {
    sync_particles();
    return state_.particles;
}

const State& Simulation::state() {
    sync_particles();
    if (history_dirty_) {
        state_.contacts = export_history();
        history_dirty_ = false;
    }
    return state_;
}

ContactHistory Simulation::export_history() const {
    ContactHistory h;
    const auto& id = work_.id;
    for (std::uint32_t k : list_.key_order())
        if (ptouch_[k]) h.push_back({id[pair_[k].i], id[pair_[k].j], pstate_[k].sx, pstate_[k].sy});
    return h;  // (lo, hi) order
}

void Simulation::import_history(const ContactHistory& h) {
    const auto& key = list_.key_order();
    const std::size_t m = key.size();
    const auto& id = work_.id;
    std::size_t t = 0;
    for (const ContactRecord& c : h) {  // merge two lists sorted by (lo, hi)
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
        // A record whose pair is not within list range is not touching any more: the next
        // evaluation would delete it anyway.
    }
}

void Simulation::rebuild() {
    rebuild_with(export_history());
}

/// Re-sorts the grains spatially, rebuilds the list and carries the contact history `h` over.
/// The pair forces are cleared: a force evaluation follows before anything reads them.
void Simulation::rebuild_with(const ContactHistory& h) {
    const std::vector<std::size_t> perm = list_.spatial_order(work_, state_.box);
    work_.permute(perm);
    const std::size_t n = perm.size();
    std::vector<std::uint32_t> new_index(n), orig(n);
    for (std::size_t k = 0; k < n; ++k) {
        new_index[perm[k]] = static_cast<std::uint32_t>(k);
        orig[k] = orig_[perm[k]];
    }
    orig_.swap(orig);
    for (std::uint32_t& q : order_by_id_) q = new_index[q];
    update_kick_factors();  // in the new order
    list_.build(work_, state_.box, order_by_id_);

    const auto& pairs = list_.pairs();
    const std::size_t m = pairs.size();
    const Particles& p = work_;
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
    kin_.resize(n);
    ptouch_.assign(m, 0);
    pslide_.assign(m, 0);
    import_history(h);
    touching_stale_ = true;
}

// Orphaned worksharing: called by every thread of a team (or serially outside a region). Returns
// the lowest index of a blown-up pair over all threads (the same value on every thread).
template <class Law>
std::size_t Simulation::compute_pairs(const Law& law, bool advance) {
    const Particles& p = work_;
    const double* const x = p.x.data();
    const double* const y = p.y.data();
    const double* const vx = p.vx.data();
    const double* const vy = p.vy.data();
    const double* const om = p.omega.data();
    const Box box = state_.box;
    const double dt = state_.dynamics.dt;
    const double frac = state_.dynamics.max_overlap_fraction;
    const bool consistent = state_.dynamics.kinematics == Kinematics::Consistent;
    // affine velocity gradient L = Ḣ H^{-1} of the last box step (consistent kinematics)
    const Box& hr = state_.box_rate;
    const double g00 = hr.lx / box.lx;
    const double g01 = (hr.xy - g00 * box.xy) / box.ly;
    const double g11 = hr.ly / box.ly;
    // Two passes over this thread's share of the pairs (a fixed split, the same for both). The
    // distance pass lists the touching pairs without a branch: which pairs touch looks random
    // from one pair to the next (about a third do), so branching on it would be mispredicted
    // at every other pair. The force pass then runs the contact law on that list only.
    const std::size_t m = pair_.size();
    const std::size_t nth = static_cast<std::size_t>(omp_get_num_threads());
    const std::size_t tid = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t begin = m * tid / nth, end = m * (tid + 1) / nth;
    Touch* const touch = touch_scratch_.data();
    const bool tally = tally_;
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
            changed = true;
            pforce_[k] = PairForce{0.0, 0.0, 0.0, 0.0, 0.0};
            ptouch_[k] = 0;
            pslide_[k] = 0;
            pstate_[k].sx = 0.0;
            pstate_[k].sy = 0.0;
        }
    }
    auto geometry = [&](const Touch& t) {
        const std::uint32_t i = pair_[t.k].i, j = pair_[t.k].j;
        const PairState& st = pstate_[t.k];
        ContactGeometry g;
        g.lx = t.lx;
        g.ly = t.ly;
        g.rsq = t.lx * t.lx + t.ly * t.ly;
        g.ri = st.ri;
        g.rj = st.rj;
        g.meff = st.meff;
        g.vrx = vx[i] - vx[j];
        g.vry = vy[i] - vy[j];
        if (consistent) {
            g.vrx += g00 * t.lx + g01 * t.ly;
            g.vry += g11 * t.ly;
        }
        g.wsum = st.ri * om[i] + st.rj * om[j];
        return g;
    };
    auto finish = [&](std::uint32_t k, const ContactGeometry& g, const ContactForce& f) {
        pforce_[k] = PairForce{f.fx, f.fy, f.tq, g.lx, g.ly};
        if (tally) vir_[k] = Tally{g.lx * f.fx, g.ly * f.fy};
        pstate_[k].sx = f.sx;
        pstate_[k].sy = f.sy;
        changed = changed || !ptouch_[k];
        ptouch_[k] = 1;
        pslide_[k] = f.sliding ? 1 : 0;
        // f.delta is (r_i + r_j) − sqrt(rsq), the very value rad − sqrt(rsq) (rad = r_i + r_j)
        if (!(f.delta <= frac * std::min(g.ri, g.rj)) || !std::isfinite(f.fx + f.fy + f.tq))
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
        const ContactForceT<D2> f = law.template force_lanes<D2>(g2, D2::of(sa.sx, sb.sx),
                                                                 D2::of(sa.sy, sb.sy), advance, dt);
        finish(ta.k, a,
               ContactForce{f.fx.lane0(), f.fy.lane0(), f.tq.lane0(), f.sx.lane0(), f.sy.lane0(),
                            lanes::lane0(f.sliding), f.delta.lane0()});
        finish(tb.k, b,
               ContactForce{f.fx.lane1(), f.fy.lane1(), f.tq.lane1(), f.sx.lane1(), f.sy.lane1(),
                            lanes::lane1(f.sliding), f.delta.lane1()});
    }
    if (u < nt) {
        const ContactGeometry g = geometry(touch[u]);
        finish(touch[u].k, g,
               law.force(g, pstate_[touch[u].k].sx, pstate_[touch[u].k].sy, advance, dt));
    }
    ThreadSlot& mine = slots_[static_cast<std::size_t>(omp_get_thread_num())];
    mine.bad_pair = bad;
    mine.touch_changed = changed;
#pragma omp barrier
    std::size_t all = kNone;
    for (int t = 0; t < omp_get_num_threads(); ++t) {
        all = std::min(all, slots_[static_cast<std::size_t>(t)].bad_pair);
        changed = changed || slots_[static_cast<std::size_t>(t)].touch_changed;
    }
    if (changed) {  // the same value is written by every thread
#pragma omp master
        touching_stale_ = true;
    }
    return all;
}

std::size_t Simulation::compute_pairs_any(bool advance) {
    return std::visit([&](const auto& law) { return compute_pairs(law, advance); }, law_);
}

// Orphaned worksharing (ends with the loop's barrier). Each grain sums its pairs in partner-id
// order; with `kick`, the second half kick of velocity Verlet follows at once.
void Simulation::gather(bool kick) {
    Particles& p = work_;
    const std::size_t n = p.size();
    const PairForce* const pf = pforce_.data();
    const bool tally = tally_ && kick;
#pragma omp for schedule(static)
    for (std::size_t q = 0; q < n; ++q) {
        double fx = 0.0, fy = 0.0, tq = 0.0;
        const double rq = p.radius[q];
        for (std::uint32_t e = list_.adj_begin(q); e < list_.adj_end(q); ++e) {
            const std::uint32_t a = list_.adj(e);
            const PairForce& f = pf[a >> 1];
            // q is the pair's j: subtract. x − y is x + (−y) in IEEE arithmetic, so the signed
            // add is the same bits as the subtraction; the sign comes from a table, not a branch
            // (which the mixed i/j pattern would mispredict).
            const double sg = kSign[a & 1u];
            fx += sg * f.fx;
            fy += sg * f.fy;
            tq += rq * f.tq;
        }
        p.fx[q] = fx;
        p.fy[q] = fy;
        p.torque[q] = tq;
        if (kick) {  // kick_v_[q] = 0.5 * dt / mass[q], kick_w_[q] = 0.5 * dt / inertia[q]
            p.vx[q] += kick_v_[q] * fx;
            p.vy[q] += kick_v_[q] * fy;
            p.omega[q] += kick_w_[q] * tq;
            if (tally)
                kin_[q] = Tally{p.mass[q] * p.vx[q] * p.vx[q], p.mass[q] * p.vy[q] * p.vy[q]};
        }
    }
}

void Simulation::evaluate_forces(bool advance) {
    size_slots(slots_);
    std::size_t bad = kNone;
#pragma omp parallel
    {
        const std::size_t b = compute_pairs_any(advance);
        gather(false);
#pragma omp master
        bad = b;
    }
    bad_pair_ = bad;
    eval_box_ = state_.box;
    eval_strain_ = state_.strain;
    history_dirty_ = true;
    particles_dirty_ = true;
}

std::size_t Simulation::first_bad_pair_by_key() const {
    // the force loop's test, replayed on its stored results in (id_i, id_j) order
    const double frac = state_.dynamics.max_overlap_fraction;
    for (std::uint32_t k : list_.key_order()) {
        if (!ptouch_[k]) continue;
        const PairForce& f = pforce_[k];
        const double delta = pair_[k].rad - std::sqrt(f.lx * f.lx + f.ly * f.ly);
        if (!(delta <= frac * std::min(pstate_[k].ri, pstate_[k].rj)) ||
            !std::isfinite(f.fx + f.fy + f.tq))
            return k;
    }
    return kNone;
}

std::string Simulation::blowup_message(std::size_t k) const {
    const PairData& pr = pair_[k];
    const Particles& p = work_;
    double lx = p.x[pr.i] - p.x[pr.j], ly = p.y[pr.i] - p.y[pr.j];
    state_.box.minimum_image(lx, ly);
    const double delta = p.radius[pr.i] + p.radius[pr.j] - std::sqrt(lx * lx + ly * ly);
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "numerical blow-up at step %llu: particles %llu and %llu overlap by %.6g "
                  "(limit %.3g of the smaller radius %.6g) or have non-finite forces",
                  static_cast<unsigned long long>(state_.step),
                  static_cast<unsigned long long>(p.id[pr.i]),
                  static_cast<unsigned long long>(p.id[pr.j]), delta,
                  state_.dynamics.max_overlap_fraction, std::min(p.radius[pr.i], p.radius[pr.j]));
    return buf;
}

StepStatus Simulation::step() {
    return run(1);
}

// One OpenMP team for all the steps. Per step: (A) half kick, drift, wrap and the list validity
// test per grain, fused with (F) of the previous step; [rebuild]; (C) pair forces; (D) gather
// and second half kick; (E) serial: stress for the controller, new box; (F) affine remap. Every
// thread takes the same branches: decisions come from values all threads read after a barrier.
// Per grain and per pair the arithmetic is exactly that of the plain loops, in the same order.
void Simulation::update_kick_factors() {
    const double dt = state_.dynamics.dt;
    const std::size_t n = work_.size();
    kick_v_.resize(n);
    kick_w_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        kick_v_[i] = 0.5 * dt / work_.mass[i];
        kick_w_[i] = 0.5 * dt / work_.inertia[i];
    }
    kick_dt_ = dt;
}

StepStatus Simulation::run(std::uint64_t nsteps) {
    if (nsteps == 0) return {};
    size_slots(slots_);
    if (kick_v_.size() != work_.size() || kick_dt_ != state_.dynamics.dt) update_kick_factors();
    // a stress-controlled tilt needs σ_xy, which is not tallied: it takes stress_sample() instead
    tally_ = state_.dynamics.deformation.any_stress() && !state_.dynamics.deformation.tilt_stress();
    Particles& p = work_;
    const std::size_t n = p.size();
    const double dt = state_.dynamics.dt;
    const Deformation& def = state_.dynamics.deformation;
    // shared between the threads; written in `single` blocks, read after their barrier
    std::size_t bad_particle = kNone;
    std::string message;
    std::exception_ptr error;
    Box remap_from, remap_to, flip_to;
    bool remap = false, flipped = false, stop = false;
#pragma omp parallel
    {
        const std::size_t tid = static_cast<std::size_t>(omp_get_thread_num());
        const int nthreads = omp_get_num_threads();
        for (std::uint64_t s = 0; s < nsteps; ++s) {
            // (A) half kick + drift + wrap + list validity
            const Box box = state_.box;
            const NeighborList::Validity v = list_.validity(box);
            std::size_t bad = kNone;
            bool ok = v.possible;
#pragma omp for schedule(static) nowait
            for (std::size_t i = 0; i < n; ++i) {
                p.vx[i] += kick_v_[i] * p.fx[i];  // kick_v_[i] = 0.5 * dt / mass[i]
                p.vy[i] += kick_v_[i] * p.fy[i];
                p.omega[i] += kick_w_[i] * p.torque[i];  // kick_w_[i] = 0.5 * dt / inertia[i]
                p.x[i] += dt * p.vx[i];
                p.y[i] += dt * p.vy[i];
                if (!std::isfinite(p.x[i]) || !std::isfinite(p.y[i])) {
                    bad = std::min<std::size_t>(bad, orig_[i]);
                    continue;
                }
                box.wrap(p.x[i], p.y[i]);
                if (ok && !list_.valid(v, box, i, p.x[i], p.y[i])) ok = false;
            }
            slots_[tid].bad_particle = bad;
            slots_[tid].list_ok = ok;
#pragma omp barrier
            bool list_ok = !options_.rebuild_every_step;
            for (int t = 0; t < nthreads; ++t) {
                bad = std::min(bad, slots_[static_cast<std::size_t>(t)].bad_particle);
                list_ok = list_ok && slots_[static_cast<std::size_t>(t)].list_ok;
            }
            if (bad != kNone) {
#pragma omp master
                bad_particle = bad;
                break;
            }
            if (!list_ok) {
#pragma omp single
                rebuild();
            }
            // (C) pair forces
            const std::size_t bad_pair = compute_pairs_any(true);
            // (D) gather + second half kick
            gather(true);
            // (E) serial: the box of the next step
#pragma omp single
            {
                eval_box_ = state_.box;
                eval_strain_ = state_.strain;
                history_dirty_ = true;
                bad_pair_ = bad_pair;
                if (bad_pair != kNone) {
                    message = blowup_message(first_bad_pair_by_key());
                    stop = true;
                }
                remap = flipped = false;
                try {
                    if (def.is_fixed()) {
                        state_.box_rate = Box{0.0, 0.0, 0.0};
                    } else {
                        const StressSample sigma = def.tilt_stress() ? stress_sample()
                                                   : tally_          ? stress_tally()
                                                                     : StressSample{};
                        const Box old = state_.box;
                        const Box nb = deform(old, def, sigma, dt, state_.time + dt);
                        state_.strain += (nb.xy - old.xy) / old.ly;
                        state_.box_rate = Box{(nb.lx - old.lx) / dt, (nb.ly - old.ly) / dt,
                                              (nb.xy - old.xy) / dt};
                        state_.box = nb;
                        remap = true;
                        remap_from = old;
                        remap_to = nb;
                        if (nb.needs_flip()) {
                            // The list is kept: its validity test (F = H H_b^{-1} includes the
                            // flip) asks for a rebuild at the next step, and until then the pair
                            // arrays still describe the evaluated configuration for observe().
                            flip_to = nb.flipped();
                            AxisDrive& xy = state_.dynamics.deformation.xy;
                            if (xy.mode == AxisDrive::Mode::Oscillate) xy.ref += flip_to.xy - nb.xy;
                            state_.box = flip_to;
                            flipped = true;
                        }
                        check_box();
                    }
                } catch (...) {
                    error = std::current_exception();
                    stop = true;
                }
                state_.step += 1;
                state_.time += dt;
            }
            // (F) affine remap with the cell (and into the flipped cell). The next (A) treats the
            // same grains on the same thread (same static schedule), so no barrier is needed.
            if (remap) {
#pragma omp for schedule(static) nowait
                for (std::size_t i = 0; i < n; ++i) {
                    remap_from.remap(remap_to, p.x[i], p.y[i]);
                    if (flipped) flip_to.wrap(p.x[i], p.y[i]);
                }
            }
            if (stop) break;
        }
    }
    particles_dirty_ = true;
    tally_ = false;
    if (error) std::rethrow_exception(error);
    if (bad_particle != kNone)
        return {false, "numerical blow-up at step " + std::to_string(state_.step) + ": particle " +
                           std::to_string(state_.particles.id[bad_particle]) +
                           " has a non-finite position"};
    if (!message.empty()) return {false, message};
    return {};
}

void Simulation::refresh_touching() const {
    if (!touching_stale_) return;
    const auto& key = list_.key_order();
    touching_by_key_.resize(key.size());
    std::size_t c = 0;
    for (std::uint32_t k : key) {  // branch-free compaction
        touching_by_key_[c] = k;
        c += ptouch_[k];
    }
    touching_by_key_.resize(c);
    touching_stale_ = false;
}

namespace {
/// Σ contact(t) over t < nc and Σ grain(t) over t < n, each in index order. Each sum is a chain
/// of dependent additions (their order is fixed), so it runs at add latency: walking both in
/// one loop lets the core run the chains side by side.
template <class Contact, class Grain>
void interleaved(std::size_t nc, std::size_t n, Contact&& contact, Grain&& grain) {
    std::size_t t = 0;
    for (; t < std::min(nc, n); ++t) {
        contact(t);
        grain(t);
    }
    for (std::size_t u = t; u < nc; ++u) contact(u);
    for (std::size_t u = t; u < n; ++u) grain(u);
}
}  // namespace

StressSample Simulation::stress_sample() const {
    // The same sums in the same order as observe(), restricted to what the controllers need:
    // touching pairs in (id_i, id_j) order, grains in id order.
    const Particles& p = work_;
    refresh_touching();
    double wxx = 0, wyy = 0, wxy = 0, kxx = 0, kyy = 0, kxy = 0;
    interleaved(
        touching_by_key_.size(), order_by_id_.size(),
        [&](std::size_t t) {
            const PairForce& f = pforce_[touching_by_key_[t]];
            wxx += f.lx * f.fx;
            wyy += f.ly * f.fy;
            wxy += f.lx * f.fy;
        },
        [&](std::size_t t) {
            const std::uint32_t q = order_by_id_[t];
            kxx += p.mass[q] * p.vx[q] * p.vx[q];
            kyy += p.mass[q] * p.vy[q] * p.vy[q];
            kxy += p.mass[q] * p.vx[q] * p.vy[q];
        });
    const double area = eval_box_.area();
    return {(kxx + wxx) / area, (kyy + wyy) / area, (kxy + wxy) / area};
}

StressSample Simulation::stress_tally() const {
    // stress_sample() from the products the force loop and the gather of this step stored
    // (the same products, so the same bits)
    refresh_touching();
    double wxx = 0, wyy = 0, kxx = 0, kyy = 0;
    interleaved(
        touching_by_key_.size(), order_by_id_.size(),
        [&](std::size_t t) {
            const Tally& v = vir_[touching_by_key_[t]];
            wxx += v.xx;
            wyy += v.yy;
        },
        [&](std::size_t t) {
            const Tally& v = kin_[order_by_id_[t]];
            kxx += v.xx;
            kyy += v.yy;
        });
    const double area = eval_box_.area();
    return {(kxx + wxx) / area, (kyy + wyy) / area};
}

Observables Simulation::observe() const {
    const Particles& p = work_;
    const std::size_t n = p.size();
    Observables o;
    o.step = state_.step;
    o.time = state_.time;
    o.strain = eval_strain_;
    double wxx = 0, wyy = 0, wxy = 0, wyx = 0, kxx = 0, kyy = 0, kxy = 0, ke = 0, area_p = 0;
    std::uint64_t nc = 0, ns = 0;
    std::vector<std::uint32_t> deg(n, 0);
    for (std::uint32_t q : order_by_id_) {  // fixed (id) order for every global sum
        for (std::uint32_t e = list_.adj_begin(q); e < list_.adj_end(q); ++e) {
            const std::uint32_t a = list_.adj(e);
            const std::uint32_t k = a >> 1;
            if (!ptouch_[k]) continue;
            ++deg[q];
            if (a & 1u) continue;  // counted from the pair's i
            const PairForce& f = pforce_[k];
            wxx += f.lx * f.fx;
            wyy += f.ly * f.fy;
            wxy += f.lx * f.fy;
            wyx += f.ly * f.fx;
            ++nc;
            ns += pslide_[k];
        }
        const double m = p.mass[q];
        kxx += m * p.vx[q] * p.vx[q];
        kyy += m * p.vy[q] * p.vy[q];
        kxy += m * p.vx[q] * p.vy[q];
        ke += 0.5 * (m * (p.vx[q] * p.vx[q] + p.vy[q] * p.vy[q]) +
                     p.inertia[q] * p.omega[q] * p.omega[q]);
        area_p += std::numbers::pi * p.radius[q] * p.radius[q];
    }
    const double area = eval_box_.area();
    o.sxx = (kxx + wxx) / area;
    o.syy = (kyy + wyy) / area;
    o.sxy = (kxy + wxy) / area;
    o.syx = (kxy + wyx) / area;
    o.pressure = 0.5 * (o.sxx + o.syy);
    o.tau = -o.sxy;
    o.pure_shear = 0.5 * (o.sxx - o.syy);
    o.contacts = nc;
    o.sliding = ns;
    o.z = 2.0 * static_cast<double>(nc) / static_cast<double>(n);
    o.phi = area_p / area;
    o.ke = ke;
    o.lx = eval_box_.lx;
    o.ly = eval_box_.ly;
    o.xy = eval_box_.xy;
    // rattlers: remove grains with fewer than 2 contacts, repeatedly (removal order does not
    // change the fixed point)
    std::vector<std::uint8_t> removed(n, 0);
    std::vector<std::uint32_t> stack;
    for (std::uint32_t q = 0; q < n; ++q)
        if (deg[q] < 2) {
            removed[q] = 1;
            stack.push_back(q);
        }
    const auto& pairs = list_.pairs();
    while (!stack.empty()) {
        const std::uint32_t q = stack.back();
        stack.pop_back();
        for (std::uint32_t e = list_.adj_begin(q); e < list_.adj_end(q); ++e) {
            const std::uint32_t k = list_.adj(e) >> 1;
            if (!ptouch_[k]) continue;
            const std::uint32_t other = pairs[k].i == q ? pairs[k].j : pairs[k].i;
            if (removed[other]) continue;
            if (--deg[other] < 2) {
                removed[other] = 1;
                stack.push_back(other);
            }
        }
    }
    std::uint64_t kept = 0, kept_contacts2 = 0;
    for (std::uint32_t q = 0; q < n; ++q)
        if (!removed[q]) {
            ++kept;
            kept_contacts2 += deg[q];
        }
    o.rattlers = n - kept;
    o.z_nonrattler = kept ? static_cast<double>(kept_contacts2) / static_cast<double>(kept) : 0.0;
    return o;
}

double Simulation::normal_energy() const {
    const Particles& p = work_;
    double u = 0.0;
    for (std::uint32_t k : list_.key_order()) {  // (id_i, id_j) order
        if (!ptouch_[k]) continue;
        const std::uint32_t i = pair_[k].i, j = pair_[k].j;
        const PairForce& f = pforce_[k];
        const double delta = p.radius[i] + p.radius[j] - std::sqrt(f.lx * f.lx + f.ly * f.ly);
        u += std::visit(
            [&](const auto& law) { return law.normal_energy(delta, p.radius[i], p.radius[j]); },
            law_);
    }
    return u;
}

void Simulation::set_dynamics(const Dynamics& d) {
    d.validate();
    const bool law_changed = !(d.law == state_.dynamics.law);
    state_.dynamics = d;
    law_ = make_law(d.law);
    if (law_changed) evaluate_forces(false);
}

void Simulation::zero_velocities() {
    Particles& p = work_;
    std::fill(p.vx.begin(), p.vx.end(), 0.0);
    std::fill(p.vy.begin(), p.vy.end(), 0.0);
    std::fill(p.omega.begin(), p.omega.end(), 0.0);
    particles_dirty_ = true;
}

}  // namespace grainfork
