#include "engine/Simulation.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <numeric>

#include "engine/BoxControl.hpp"
#include "engine/Drift.hpp"
#include "engine/Error.hpp"
#include "engine/ObservablesCompute.hpp"

namespace grainfork {

Simulation::Simulation(State state, SimulationOptions options)
    : state_(std::move(state)),
      options_(options),
      law_(make_law(state_.dynamics.law)),
      list_(options.skin, options.search) {
    require(std::isfinite(options_.skin) && options_.skin > 0.0, "skin", options_.skin, "> 0");
    state_.dynamics.validate();
    pairs_.set_lanes(options.lanes);
    for (double r : state_.particles.radius) rmax_ = std::max(rmax_, r);
    validate_state();
    const std::size_t n = state_.particles.size();
    for (std::size_t i = 0; i < n; ++i)
        state_.box.wrap(state_.particles.x[i], state_.particles.y[i]);
    // the grains move into the working copy; state() makes the export copy when asked
    work_ = std::move(state_.particles);
    state_.particles = Particles{};
    orig_.resize(n);
    std::iota(orig_.begin(), orig_.end(), 0u);
    order_by_id_ = orig_;
    const auto& id = work_.id;
    std::sort(order_by_id_.begin(), order_by_id_.end(),
              [&](std::uint32_t a, std::uint32_t b) { return id[a] < id[b]; });
    for (std::size_t k = 1; k < n; ++k)
        if (id[order_by_id_[k]] == id[order_by_id_[k - 1]])
            throw Error("particle id " + std::to_string(id[order_by_id_[k]]) + " appears twice");
    grains_area_ = ObservablesCompute::grains_area(work_, order_by_id_);
    rebuild_with(state_.contacts);
    state_.contacts = ContactHistory{};  // now in the pair arrays
    eval_box_ = state_.box;
    eval_strain_ = state_.strain;
    if (!state_.forces_valid) {
        evaluate_forces(false);
        state_.forces_valid = true;
    } else {
        // Forces and contacts come from the state. The pair arrays are evaluated for observe()
        // with the contact memory kept as loaded (the positions are those after the last step's
        // affine remap, not the ones the forces and contacts were evaluated at), and the forces
        // are put back: the next step continues exactly as the saving run's did.
        const auto fx = work_.fx, fy = work_.fy, tq = work_.torque;
        evaluate_forces(false, true);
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
    if (p.tracks_theta() && p.theta.size() != n)
        throw Error("state: particles.theta has " + std::to_string(p.theta.size()) +
                    " entries for " + std::to_string(n) + " particles (0: not tracked)");
    auto check = [&](bool ok, std::size_t i, const char* what, double v, const char* allowed) {
        if (!ok) require(false, "particle id " + std::to_string(p.id[i]) + " " + what, v, allowed);
    };
    for (std::size_t i = 0; i < n; ++i) {
        check(std::isfinite(p.radius[i]) && p.radius[i] > 0.0, i, "radius", p.radius[i], "> 0");
        check(std::isfinite(p.mass[i]) && p.mass[i] > 0.0, i, "mass", p.mass[i], "> 0");
        check(std::isfinite(p.inertia[i]) && p.inertia[i] > 0.0, i, "inertia", p.inertia[i], "> 0");
        for (double v : {p.x[i], p.y[i], p.vx[i], p.vy[i], p.omega[i]})
            check(std::isfinite(v), i, "position/velocity", v, "finite");
        if (p.tracks_theta()) check(std::isfinite(p.theta[i]), i, "theta", p.theta[i], "finite");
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
    if (out.size() != n) {  // released by run(): allocate it again
        for (auto* v : {&out.radius, &out.mass, &out.inertia, &out.x, &out.y, &out.vx, &out.vy,
                        &out.omega, &out.fx, &out.fy, &out.torque})
            v->resize(n);
        out.id.resize(n);
        out.theta.resize(w.tracks_theta() ? n : 0);
    }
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
    if (w.tracks_theta())
        for (std::size_t k = 0; k < n; ++k) out.theta[orig_[k]] = w.theta[k];
    particles_dirty_ = false;
}

void Simulation::release_export() {
    if (!state_.particles.id.empty()) state_.particles = Particles{};
    if (!state_.contacts.empty()) state_.contacts = ContactHistory{};
    particles_dirty_ = true;
    history_dirty_ = true;
}

const Particles& Simulation::particles() const {
    sync_particles();
    return state_.particles;
}

const State& Simulation::state() {
    sync_particles();
    if (history_dirty_) {
        state_.contacts = pairs_.history(list_, work_);
        history_dirty_ = false;
    }
    return state_;
}

void Simulation::rebuild() {
    rebuild_with(pairs_.history(list_, work_));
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
    pairs_.rebuild(list_, work_, h);
    kin_xx_.resize(n);
    kin_yy_.resize(n);
}

PairForces::Setup Simulation::pair_setup(bool advance, bool keep_memory) const {
    const Dynamics& d = state_.dynamics;
    return {state_.box,
            state_.box_rate,
            d.dt,
            d.max_overlap_fraction,
            d.kinematics == Kinematics::Consistent,
            advance,
            tally_.xx,
            tally_.yy,
            keep_memory};
}

// Orphaned worksharing (ends with the loop's barrier): the forces of the pair phase onto the
// grains, and the kicks `kick` asks for (Simulation.hpp). One loop per kind, each without a
// test of it per grain.
void Simulation::gather(Kick kick) {
    switch (kick) {
        case Kick::None:
            return gather_with<Kick::None>();
        case Kick::Second:
            return gather_with<Kick::Second>();
        case Kick::SecondAndNextFirst:
            return gather_with<Kick::SecondAndNextFirst>();
    }
}

template <Simulation::Kick K>
void Simulation::gather_with() {
    Particles& p = work_;
    const bool tally_xx = tally_.xx && K != Kick::None, tally_yy = tally_.yy && K != Kick::None;
    // the flags by value and the new velocities in registers: through references and the
    // arrays they would be loaded again after every store
    pairs_.gather(list_, p,
                  [&, tally_xx, tally_yy](std::size_t q, double fx, double fy, double tq) {
                      if constexpr (K != Kick::SecondAndNextFirst) {  // (Kick)
                          p.fx[q] = fx;
                          p.fy[q] = fy;
                          p.torque[q] = tq;
                      }
                      if constexpr (K != Kick::None) {
                          // kick_v_[q] = 0.5 * dt / mass[q], kick_w_[q] = 0.5 * dt / inertia[q]
                          const double kv = kick_v_[q], kw = kick_w_[q];
                          const double vx = p.vx[q] + kv * fx;  // the step's end
                          const double vy = p.vy[q] + kv * fy;
                          const double w = p.omega[q] + kw * tq;
                          if (tally_xx) kin_xx_[q] = p.mass[q] * vx * vx;
                          if (tally_yy) kin_yy_[q] = p.mass[q] * vy * vy;
                          if constexpr (K == Kick::SecondAndNextFirst) {
                              // the next step's half kick: the drift's operations, on the same
                              // values
                              p.vx[q] = vx + kv * fx;
                              p.vy[q] = vy + kv * fy;
                              p.omega[q] = w + kw * tq;
                          } else {
                              p.vx[q] = vx;
                              p.vy[q] = vy;
                              p.omega[q] = w;
                          }
                      }
                  });
}

void Simulation::evaluate_forces(bool advance, bool keep_memory) {
    pairs_.fit_team();
    const PairForces::Setup setup = pair_setup(advance, keep_memory);
#pragma omp parallel
    {
        // the run-start evaluation reports no blow-up; each step reports its own
        pairs_.compute(law_, work_, setup);
        gather(Kick::None);
    }
    eval_box_ = state_.box;
    eval_strain_ = state_.strain;
    history_dirty_ = true;
    particles_dirty_ = true;
}

std::string Simulation::blowup_message(std::size_t k) const {
    const PairForces::PairData& pr = pairs_.pair(k);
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
// and second half kick, with the next step's half kick of (A) where that step follows; (E)
// serial: stress for the controller, new box; (F) affine remap (in the next step's (A), or after
// the last step). Every thread takes the same branches: decisions come
// from values all threads read after a barrier.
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
    release_export();
    drift_slots_.fit_team();
    pairs_.fit_team();
    if (kick_v_.size() != work_.size() || kick_dt_ != state_.dynamics.dt) update_kick_factors();
    // a stress-controlled tilt needs σ_xy, which is not tallied: it takes stress_sample() instead
    const Deformation& deformation = state_.dynamics.deformation;
    tally_ = deformation.tilt_stress() ? Deformation::NormalStressNeeds{}
                                       : deformation.normal_stress_needs();
    Particles& p = work_;
    const std::size_t n = p.size();
    const double dt = state_.dynamics.dt;
    // shared between the threads; written in `single` blocks, read after their barrier
    std::size_t bad_particle = kNone;
    std::string message;
    std::exception_ptr error;
    BoxControl::Step box_step;
    bool stop = false;
    const bool kick_ahead = !deformation.tilt_stress();
#pragma omp parallel
    {
        const int nthreads = omp_get_num_threads();
        const std::size_t tid = static_cast<std::size_t>(omp_get_thread_num());
        const std::size_t share_begin = n * tid / static_cast<std::size_t>(nthreads);
        const std::size_t share_end = n * (tid + 1) / static_cast<std::size_t>(nthreads);
        bool kicked = false;         // (D) of the last step gave this step's first half kick
        bool remap_pending = false;  // (F) of the last step not applied yet (the same on all)
        for (std::uint64_t s = 0; s < nsteps; ++s) {
            // (F) of the previous step + (A) half kick + drift + wrap + list validity
            // (engine/Drift.hpp), this thread's share of the grains
            DriftStep d;
            d.dt = dt;
            d.kick_v = kick_v_.data();  // kick_v_[i] = 0.5 * dt / mass[i]
            d.kick_w = kick_w_.data();  // kick_w_[i] = 0.5 * dt / inertia[i]
            d.orig = orig_.data();
            d.moved = remap_pending;
            d.kicked = kicked;
            d.remap = box_step;  // box_step is written again in (E)
            d.box = state_.box;
            d.wrap = d.box.wrapper();
            d.list = &list_;
            d.validity = list_.validity(d.box);
            remap_pending = false;
            const DriftResult a = drift(p, d, share_begin, share_end, pairs_.wide());
            drift_slots_.mine() = DriftSlot{a.bad, a.list_ok};
            std::size_t bad = kNone;
            team_barrier();
            bool list_ok = !options_.rebuild_every_step;
            for (int t = 0; t < nthreads; ++t) {
                bad = std::min(bad, drift_slots_[t].bad_particle);
                list_ok = list_ok && drift_slots_[t].list_ok;
            }
            if (bad != kNone) {
#pragma omp master
                bad_particle = bad;
                break;
            }
            if (!list_ok) {
#pragma omp single nowait
                rebuild();
                team_barrier();
            }
            // (C) pair forces
            const std::size_t bad_pair = pairs_.compute(law_, work_, pair_setup(true));
            // (D) gather + second half kick, and the next step's first where that step
            // follows for sure (this is not the run's last step, nothing blew up) and nothing
            // reads the velocities of the step's end in between (a stress-controlled tilt's σ
            // does): one pass over the velocities, the forces and the kick factors fewer, and
            // the forces not stored
            const bool next = kick_ahead && s + 1 < nsteps && bad_pair == kNone;
            gather(next ? Kick::SecondAndNextFirst : Kick::Second);
            kicked = next;
            // (E) serial: the box of the next step
#pragma omp single nowait
            {
                eval_box_ = state_.box;
                eval_strain_ = state_.strain;
                history_dirty_ = true;
                if (bad_pair != kNone) {
                    message = blowup_message(pairs_.first_bad_by_key(
                        list_, work_, state_.dynamics.max_overlap_fraction));
                    stop = true;
                }
                try {
                    // At a flip the list is kept: its validity test (F = H H_b^{-1} includes the
                    // flip) asks for a rebuild at the next step, and until then the pair arrays
                    // still describe the evaluated configuration for observe().
                    // a stress-controlled tilt needs σ_xy, which is not tallied
                    const StressSample sigma =
                        state_.dynamics.deformation.tilt_stress() ? observables().stress()
                        : tally_.any() ? observables().stress_from_tally(kin_xx_, kin_yy_, tally_)
                                       : StressSample{};
                    box_step = BoxControl::Step{};  // none if advance() throws
                    box_step = BoxControl::advance(state_, sigma);
                    if (box_step.moved) check_box();
                } catch (...) {
                    error = std::current_exception();
                    stop = true;
                }
                state_.step += 1;
                state_.time += dt;
            }
            team_barrier();
            // (F) affine remap with the cell (and into the flipped cell): in the next (A), which
            // treats the same grains on the same thread (the same share), or below
            remap_pending = box_step.moved;
            if (stop) break;
        }
        if (remap_pending) {
            const BoxControl::Step bs = box_step;
            for (std::size_t i = share_begin; i < share_end; ++i) bs.remap(p.x[i], p.y[i]);
        }
        // stopped after a gather that kicked ahead: the forces of that evaluation (Kick)
        if (kicked) gather(Kick::None);
    }
    particles_dirty_ = true;
    tally_ = {};
    if (error) std::rethrow_exception(error);
    if (bad_particle != kNone)
        return {false, "numerical blow-up at step " + std::to_string(state_.step) + ": particle " +
                           std::to_string(particles().id[bad_particle]) +
                           " has a non-finite position"};
    if (!message.empty()) return {false, message};
    return {};
}

ObservablesCompute Simulation::observables() const {
    return ObservablesCompute(work_, pairs_, list_, order_by_id_, eval_box_, grains_area_);
}

Observables Simulation::observe() const {
    Observables o = observables().observe();
    o.step = state_.step;
    o.time = state_.time;
    o.strain = eval_strain_;
    return o;
}

Simulation::Memory Simulation::memory() const {
    Memory m;
    m.state = state_.particles.memory_bytes() + vector_bytes(state_.contacts);
    m.grains = work_.memory_bytes() + vector_bytes(orig_) + vector_bytes(order_by_id_) +
               vector_bytes(kick_v_) + vector_bytes(kick_w_) + vector_bytes(kin_xx_) +
               vector_bytes(kin_yy_);
    m.list = list_.memory_bytes();
    m.pairs = pairs_.memory_bytes();
    return m;
}

Observables Simulation::observe_mechanics() const {
    Observables o = observables().observe(false);
    o.step = state_.step;
    o.time = state_.time;
    o.strain = eval_strain_;
    return o;
}

StressSample Simulation::stress_sample() const {
    return observables().stress();
}

double Simulation::normal_energy() const {
    return observables().normal_energy(law_);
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
