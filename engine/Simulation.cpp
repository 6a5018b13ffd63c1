#include "engine/Simulation.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

#include "engine/Error.hpp"

namespace grainfork {

namespace {
constexpr std::size_t kNone = static_cast<std::size_t>(-1);
}

Simulation::Simulation(State state, SimulationOptions options)
    : state_(std::move(state)),
      options_(options),
      law_(make_law(state_.dynamics.law)),
      list_(options.skin, options.search) {
    require(std::isfinite(options_.skin) && options_.skin > 0.0, "skin", options_.skin, "> 0");
    state_.dynamics.validate();
    validate_state();
    const std::size_t n = state_.particles.size();
    order_by_id_.resize(n);
    std::iota(order_by_id_.begin(), order_by_id_.end(), 0u);
    const auto& id = state_.particles.id;
    std::sort(order_by_id_.begin(), order_by_id_.end(),
              [&](std::uint32_t a, std::uint32_t b) { return id[a] < id[b]; });
    for (std::size_t k = 1; k < n; ++k)
        if (id[order_by_id_[k]] == id[order_by_id_[k - 1]])
            throw Error("particle id " + std::to_string(id[order_by_id_[k]]) + " appears twice");
    for (std::size_t i = 0; i < n; ++i) state_.box.wrap(state_.particles.x[i], state_.particles.y[i]);
    const ContactHistory h = state_.contacts;
    list_.build(state_.particles, state_.box, order_by_id_);
    import_history(h);
    eval_box_ = state_.box;
    eval_strain_ = state_.strain;
    if (!state_.forces_valid) {
        evaluate_forces(false);
        state_.forces_valid = true;
    } else {
        // Forces come from the state; recompute the pair arrays for observe() without touching
        // the forces or the history (the run-start evaluation leaves a valid state unchanged
        // unless a contact is sliding, so it is not used here).
        const auto f = state_.particles;
        const auto psx = psx_, psy = psy_;
        evaluate_forces(false);
        psx_ = psx;
        psy_ = psy;
        state_.particles.fx = f.fx;
        state_.particles.fy = f.fy;
        state_.particles.torque = f.torque;
    }
    history_dirty_ = true;
}

void Simulation::validate_state() const {
    const Particles& p = state_.particles;
    const std::size_t n = p.size();
    if (n < 2) throw Error("state: needs at least 2 particles, has " + std::to_string(n));
    for (auto* v : {&p.radius, &p.mass, &p.inertia, &p.x, &p.y, &p.vx, &p.vy, &p.omega, &p.fx,
                    &p.fy, &p.torque})
        if (v->size() != n) throw Error("state: particle arrays have inconsistent lengths");
    for (std::size_t i = 0; i < n; ++i) {
        const std::string who = "particle id " + std::to_string(p.id[i]);
        require(std::isfinite(p.radius[i]) && p.radius[i] > 0.0, who + " radius", p.radius[i], "> 0");
        require(std::isfinite(p.mass[i]) && p.mass[i] > 0.0, who + " mass", p.mass[i], "> 0");
        require(std::isfinite(p.inertia[i]) && p.inertia[i] > 0.0, who + " inertia", p.inertia[i], "> 0");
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
    double rmax = 0.0;
    for (double r : state_.particles.radius) rmax = std::max(rmax, r);
    const double w = std::min(b.width_x(), b.width_y());
    require(w > 4.0 * rmax, "box width", w, "more than two contact diameters (4 r_max)");
}

const State& Simulation::state() {
    if (history_dirty_) {
        state_.contacts = export_history();
        history_dirty_ = false;
    }
    return state_;
}

ContactHistory Simulation::export_history() const {
    ContactHistory h;
    const auto& pairs = list_.pairs();
    const auto& id = state_.particles.id;
    for (std::size_t k = 0; k < pairs.size(); ++k)
        if (ptouch_[k]) h.push_back({id[pairs[k].i], id[pairs[k].j], psx_[k], psy_[k]});
    return h;  // pairs are in (lo, hi) order already
}

void Simulation::import_history(const ContactHistory& h) {
    const std::size_t m = list_.size();
    for (auto* v : {&pfx_, &pfy_, &ptq_, &plx_, &ply_, &psx_, &psy_}) v->assign(m, 0.0);
    ptouch_.assign(m, 0);
    pslide_.assign(m, 0);
    const auto& pairs = list_.pairs();
    const auto& id = state_.particles.id;
    std::size_t k = 0;
    for (const ContactRecord& c : h) {  // merge two lists sorted by (lo, hi)
        auto key_less = [&](std::size_t q) {
            return id[pairs[q].i] < c.lo || (id[pairs[q].i] == c.lo && id[pairs[q].j] < c.hi);
        };
        while (k < m && key_less(k)) ++k;
        if (k < m && id[pairs[k].i] == c.lo && id[pairs[k].j] == c.hi) {
            psx_[k] = c.sx;
            psy_[k] = c.sy;
            ptouch_[k] = 1;
        }
        // A record whose pair is not within list range is not touching any more: the next
        // evaluation would delete it anyway.
    }
}

void Simulation::rebuild() {
    const ContactHistory h = export_history();
    list_.build(state_.particles, state_.box, order_by_id_);
    import_history(h);
}

template <class Law>
void Simulation::compute_pairs(const Law& law, bool advance) {
    const Particles& p = state_.particles;
    const Box box = state_.box;
    const double dt = state_.dynamics.dt;
    const double frac = state_.dynamics.max_overlap_fraction;
    const bool consistent = state_.dynamics.kinematics == Kinematics::Consistent;
    // affine velocity gradient L = Ḣ H^{-1} of the last box step (consistent kinematics)
    const Box& hr = state_.box_rate;
    const double g00 = hr.lx / box.lx;
    const double g01 = (hr.xy - g00 * box.xy) / box.ly;
    const double g11 = hr.ly / box.ly;
    const auto& pairs = list_.pairs();
    const std::size_t m = pairs.size();
    std::size_t bad = kNone;
#pragma omp parallel for schedule(static) reduction(min : bad)
    for (std::size_t k = 0; k < m; ++k) {
        const std::uint32_t i = pairs[k].i, j = pairs[k].j;
        double lx = p.x[i] - p.x[j];
        double ly = p.y[i] - p.y[j];
        box.minimum_image(lx, ly);
        const double rsq = lx * lx + ly * ly;
        const double rad = p.radius[i] + p.radius[j];
        if (rsq >= rad * rad) {  // not touching: the spring is deleted
            ptouch_[k] = 0;
            pslide_[k] = 0;
            psx_[k] = 0.0;
            psy_[k] = 0.0;
            continue;
        }
        ContactGeometry g;
        g.lx = lx;
        g.ly = ly;
        g.rsq = rsq;
        g.ri = p.radius[i];
        g.rj = p.radius[j];
        g.meff = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
        g.vrx = p.vx[i] - p.vx[j];
        g.vry = p.vy[i] - p.vy[j];
        if (consistent) {
            g.vrx += g00 * lx + g01 * ly;
            g.vry += g11 * ly;
        }
        g.wsum = p.radius[i] * p.omega[i] + p.radius[j] * p.omega[j];
        const ContactForce f = law.force(g, psx_[k], psy_[k], advance, dt);
        pfx_[k] = f.fx;
        pfy_[k] = f.fy;
        ptq_[k] = f.tq;
        plx_[k] = lx;
        ply_[k] = ly;
        psx_[k] = f.sx;
        psy_[k] = f.sy;
        ptouch_[k] = 1;
        pslide_[k] = f.sliding ? 1 : 0;
        const double delta = rad - std::sqrt(rsq);
        if (!(delta <= frac * std::min(g.ri, g.rj)) || !std::isfinite(f.fx + f.fy + f.tq))
            bad = std::min(bad, k);
    }
    bad_pair_ = bad;
}

void Simulation::gather() {
    Particles& p = state_.particles;
    const auto& pairs = list_.pairs();
    const std::size_t n = p.size();
#pragma omp parallel for schedule(static)
    for (std::size_t q = 0; q < n; ++q) {
        double fx = 0.0, fy = 0.0, tq = 0.0;
        const double rq = p.radius[q];
        for (std::uint32_t e = list_.adj_begin(q); e < list_.adj_end(q); ++e) {
            const std::uint32_t k = list_.adj(e);
            if (!ptouch_[k]) continue;
            if (pairs[k].i == q) {
                fx += pfx_[k];
                fy += pfy_[k];
            } else {
                fx -= pfx_[k];
                fy -= pfy_[k];
            }
            tq += rq * ptq_[k];
        }
        p.fx[q] = fx;
        p.fy[q] = fy;
        p.torque[q] = tq;
    }
}

void Simulation::evaluate_forces(bool advance) {
    std::visit([&](const auto& law) { compute_pairs(law, advance); }, law_);
    gather();
    eval_box_ = state_.box;
    eval_strain_ = state_.strain;
    history_dirty_ = true;
}

std::string Simulation::blowup_message(std::size_t k) const {
    const auto& pr = list_.pairs()[k];
    const Particles& p = state_.particles;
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
    Particles& p = state_.particles;
    const std::size_t n = p.size();
    const double dt = state_.dynamics.dt;
    const Box box = state_.box;
    std::size_t bad_particle = kNone;
    // half kick + drift + wrap
#pragma omp parallel for schedule(static) reduction(min : bad_particle)
    for (std::size_t i = 0; i < n; ++i) {
        const double dtfm = 0.5 * dt / p.mass[i];
        p.vx[i] += dtfm * p.fx[i];
        p.vy[i] += dtfm * p.fy[i];
        p.omega[i] += 0.5 * dt / p.inertia[i] * p.torque[i];
        p.x[i] += dt * p.vx[i];
        p.y[i] += dt * p.vy[i];
        if (!std::isfinite(p.x[i]) || !std::isfinite(p.y[i])) {
            bad_particle = std::min<std::size_t>(bad_particle, i);
            continue;
        }
        box.wrap(p.x[i], p.y[i]);
    }
    if (bad_particle != kNone)
        return {false, "numerical blow-up at step " + std::to_string(state_.step) +
                           ": particle " + std::to_string(p.id[bad_particle]) +
                           " has a non-finite position"};
    if (options_.rebuild_every_step || !list_.still_valid(p, state_.box)) rebuild();
    evaluate_forces(true);
    // second half kick
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
        const double dtfm = 0.5 * dt / p.mass[i];
        p.vx[i] += dtfm * p.fx[i];
        p.vy[i] += dtfm * p.fy[i];
        p.omega[i] += 0.5 * dt / p.inertia[i] * p.torque[i];
    }
    StepStatus status;
    if (bad_pair_ != kNone) status = {false, blowup_message(bad_pair_)};
    deform_box();
    state_.step += 1;
    state_.time += dt;
    return status;
}

StepStatus Simulation::run(std::uint64_t nsteps) {
    for (std::uint64_t s = 0; s < nsteps; ++s) {
        StepStatus st = step();
        if (!st) return st;
    }
    return {};
}

void Simulation::deform_box() {
    const Deformation& d = state_.dynamics.deformation;
    const double dt = state_.dynamics.dt;
    if (d.is_fixed()) {
        state_.box_rate = Box{0.0, 0.0, 0.0};
        return;
    }
    const StressSample sigma = d.any_stress() ? stress_sample() : StressSample{};
    const Box old = state_.box;
    Box nb = deform(old, d, sigma, dt, state_.time + dt);
    Particles& p = state_.particles;
    const std::size_t n = p.size();
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) old.remap(nb, p.x[i], p.y[i]);
    state_.strain += (nb.xy - old.xy) / old.ly;
    state_.box_rate = Box{(nb.lx - old.lx) / dt, (nb.ly - old.ly) / dt, (nb.xy - old.xy) / dt};
    state_.box = nb;
    if (nb.needs_flip()) {
        const Box fb = nb.flipped();
        AxisDrive& xy = state_.dynamics.deformation.xy;
        if (xy.mode == AxisDrive::Mode::Oscillate) xy.ref += fb.xy - nb.xy;
        state_.box = fb;
#pragma omp parallel for schedule(static)
        for (std::size_t i = 0; i < n; ++i) fb.wrap(p.x[i], p.y[i]);
        rebuild();
    }
    check_box();
}

StressSample Simulation::stress_sample() const {
    // The same sums in the same order as observe(), restricted to what the controllers need.
    const Particles& p = state_.particles;
    const auto& pairs = list_.pairs();
    double wxx = 0, wyy = 0, kxx = 0, kyy = 0;
    for (std::uint32_t q : order_by_id_) {
        for (std::uint32_t e = list_.adj_begin(q); e < list_.adj_end(q); ++e) {
            const std::uint32_t k = list_.adj(e);
            if (!ptouch_[k] || pairs[k].i != q) continue;
            wxx += plx_[k] * pfx_[k];
            wyy += ply_[k] * pfy_[k];
        }
        kxx += p.mass[q] * p.vx[q] * p.vx[q];
        kyy += p.mass[q] * p.vy[q] * p.vy[q];
    }
    const double area = eval_box_.area();
    return {(kxx + wxx) / area, (kyy + wyy) / area};
}

Observables Simulation::observe() const {
    const Particles& p = state_.particles;
    const auto& pairs = list_.pairs();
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
            const std::uint32_t k = list_.adj(e);
            if (!ptouch_[k]) continue;
            ++deg[q];
            if (pairs[k].i != q) continue;
            wxx += plx_[k] * pfx_[k];
            wyy += ply_[k] * pfy_[k];
            wxy += plx_[k] * pfy_[k];
            wyx += ply_[k] * pfx_[k];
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
    while (!stack.empty()) {
        const std::uint32_t q = stack.back();
        stack.pop_back();
        for (std::uint32_t e = list_.adj_begin(q); e < list_.adj_end(q); ++e) {
            const std::uint32_t k = list_.adj(e);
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
    const Particles& p = state_.particles;
    const auto& pairs = list_.pairs();
    double u = 0.0;
    for (std::uint32_t q : order_by_id_)
        for (std::uint32_t e = list_.adj_begin(q); e < list_.adj_end(q); ++e) {
            const std::uint32_t k = list_.adj(e);
            if (!ptouch_[k] || pairs[k].i != q) continue;
            const std::uint32_t j = pairs[k].j;
            const double delta = p.radius[q] + p.radius[j] -
                                 std::sqrt(plx_[k] * plx_[k] + ply_[k] * ply_[k]);
            u += std::visit([&](const auto& law) { return law.normal_energy(delta, p.radius[q], p.radius[j]); }, law_);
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
    Particles& p = state_.particles;
    std::fill(p.vx.begin(), p.vx.end(), 0.0);
    std::fill(p.vy.begin(), p.vy.end(), 0.0);
    std::fill(p.omega.begin(), p.omega.end(), 0.0);
}

}  // namespace grainfork
