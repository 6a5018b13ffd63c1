#include "engine/ObservablesCompute.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace grainfork {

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

/// The sums walk the contacts in (id_i, id_j) order and the grains in id order, neither of
/// which is storage order, so their loads are scattered (and on several threads half of them
/// were written by another core): the loads this many terms ahead are requested early, which
/// keeps enough of them in flight that the additions, not the loads, set the pace.
constexpr std::size_t kAhead = 32;
/// The controller's sums of stored products (stress_from_tally, every step): kAhead while the
/// arrays they read (`bytes`) fit the core's L2 (about 1 MiB); further ahead where the loads
/// come from L3 or memory, or from the other threads' cores (against kAhead: one thread 1.06x at
/// N = 1e5 and 1.09x at 1e6, 0.99x at 1e4; two threads at 1e4 1.01-1.04x; 512 ahead: 1.04x at
/// 1e5).
std::size_t ahead(std::size_t bytes) {
    return bytes > (std::size_t{1} << 20) || omp_get_num_threads() > 1 ? 256 : kAhead;
}
}  // namespace

StressSample ObservablesCompute::stress() const {
    const Particles& p = p_;
    const std::vector<std::uint32_t>& touching = pairs_.touching_by_key(list_);
    double wxx = 0, wyy = 0, wxy = 0, kxx = 0, kyy = 0, kxy = 0;
    interleaved(
        touching.size(), order_by_id_.size(),
        [&](std::size_t t) {
            const PairForces::PairForce& f = pairs_.force(touching[t]);
            const PairForces::Branch& l = pairs_.branch(touching[t]);
            wxx += l.lx * f.fx;
            wyy += l.ly * f.fy;
            wxy += l.lx * f.fy;
        },
        [&](std::size_t t) {
            const std::uint32_t q = order_by_id_[t];
            kxx += p.mass[q] * p.vx[q] * p.vx[q];
            kyy += p.mass[q] * p.vy[q] * p.vy[q];
            kxy += p.mass[q] * p.vx[q] * p.vy[q];
        });
    const double area = box_.area();
    return {(kxx + wxx) / area, (kyy + wyy) / area, (kxy + wxy) / area};
}

StressSample ObservablesCompute::stress_from_tally(const std::vector<double>& kin_xx,
                                                   const std::vector<double>& kin_yy,
                                                   Deformation::NormalStressNeeds need) const {
    const std::vector<std::uint32_t>& touching = pairs_.touching_by_key(list_);
    const std::uint32_t* const key = touching.data();
    const std::uint32_t* const grain = order_by_id_.data();
    const std::size_t nc = touching.size(), n = order_by_id_.size();
    // σ_αα = (Σ_grains m v_α² + Σ_contacts l_α F_α) / area, each sum in its fixed order
    auto component = [&](const std::vector<double>& contact, const std::vector<double>& kinetic) {
        const double* const c = contact.data();
        const double* const k = kinetic.data();
        const std::size_t far = ahead(sizeof(double) * (contact.size() + kinetic.size()));
        double w = 0, kin = 0;
        interleaved(
            nc, n,
            [&](std::size_t t) {
                if (t + far < nc) __builtin_prefetch(c + key[t + far]);
                w += c[key[t]];
            },
            [&](std::size_t t) {
                if (t + far < n) __builtin_prefetch(k + grain[t + far]);
                kin += k[grain[t]];
            });
        return (kin + w) / box_.area();
    };
    const double nan = std::numeric_limits<double>::quiet_NaN();
    StressSample s{nan, nan, nan};
    if (need.xx) s.xx = component(pairs_.tally_xx(), kin_xx);
    if (need.yy) s.yy = component(pairs_.tally_yy(), kin_yy);
    return s;
}

double ObservablesCompute::grains_area(const Particles& p,
                                       const std::vector<std::uint32_t>& order_by_id) {
    double a = 0.0;
    for (std::uint32_t q : order_by_id) a += std::numbers::pi * p.radius[q] * p.radius[q];
    return a;
}

Observables ObservablesCompute::observe(bool with_rattlers) const {
    const Particles& p = p_;
    const std::size_t n = p.size();
    Observables o;
    double wxx = 0, wyy = 0, wxy = 0, wyx = 0, kxx = 0, kyy = 0, kxy = 0, ke = 0;
    std::uint64_t ns = 0;
    // the contacts in (id_i, id_j) order and the grains in id order: the fixed order of every
    // global sum (the sums stress() and stress_from_tally() take, in the same order)
    const std::vector<std::uint32_t>& touching = pairs_.touching_by_key(list_);
    const std::size_t nc = touching.size();
    // (prefetched: this runs at every step of an oscillatory test, its recorder)
    interleaved(
        nc, n,
        [&](std::size_t t) {
            if (t + kAhead < nc) {
                const std::uint32_t ka = touching[t + kAhead];
                __builtin_prefetch(&pairs_.force(ka));
                __builtin_prefetch(&pairs_.branch(ka));
                __builtin_prefetch(pairs_.sliding_flags() + ka);
            }
            const std::uint32_t k = touching[t];
            const PairForces::PairForce& f = pairs_.force(k);
            const PairForces::Branch& l = pairs_.branch(k);
            wxx += l.lx * f.fx;
            wyy += l.ly * f.fy;
            wxy += l.lx * f.fy;
            wyx += l.ly * f.fx;
            ns += pairs_.sliding(k) ? 1 : 0;
        },
        [&](std::size_t t) {
            if (t + kAhead < n) {
                const std::uint32_t qa = order_by_id_[t + kAhead];
                for (const double* a :
                     {p.mass.data(), p.vx.data(), p.vy.data(), p.inertia.data(), p.omega.data()})
                    __builtin_prefetch(a + qa);
            }
            const std::uint32_t q = order_by_id_[t];
            const double m = p.mass[q];
            kxx += m * p.vx[q] * p.vx[q];
            kyy += m * p.vy[q] * p.vy[q];
            kxy += m * p.vx[q] * p.vy[q];
            ke += 0.5 * (m * (p.vx[q] * p.vx[q] + p.vy[q] * p.vy[q]) +
                         p.inertia[q] * p.omega[q] * p.omega[q]);
        });
    const double area = box_.area();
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
    o.phi = grains_area_ / area;
    o.ke = ke;
    o.lx = box_.lx;
    o.ly = box_.ly;
    o.xy = box_.xy;
    if (!with_rattlers) {
        o.z_nonrattler = std::numeric_limits<double>::quiet_NaN();
        return o;
    }
    std::vector<std::pair<std::uint32_t, std::uint32_t>> contacts;
    contacts.reserve(nc);
    for (std::uint32_t k : touching) contacts.emplace_back(pairs_.pair(k).i, pairs_.pair(k).j);
    const std::vector<std::uint8_t> removed = rattlers(n, contacts);
    std::uint64_t kept = 0, kept_contacts2 = 0;
    for (std::uint32_t q = 0; q < n; ++q) kept += removed[q] ? 0 : 1;
    for (const auto& [a, b] : contacts) kept_contacts2 += (removed[a] || removed[b]) ? 0 : 2;
    o.rattlers = n - kept;
    o.z_nonrattler = kept ? static_cast<double>(kept_contacts2) / static_cast<double>(kept) : 0.0;
    return o;
}

std::vector<std::uint8_t> rattlers(
    std::size_t n, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& contacts) {
    std::vector<std::uint32_t> deg(n, 0), first(n + 1, 0), other(2 * contacts.size());
    for (const auto& [a, b] : contacts) {
        ++deg[a];
        ++deg[b];
    }
    for (std::size_t q = 0; q < n; ++q) first[q + 1] = first[q] + deg[q];
    std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
    for (const auto& [a, b] : contacts) {
        other[fill[a]++] = b;
        other[fill[b]++] = a;
    }
    // remove grains with fewer than 2 contacts, repeatedly (the order of removal does not change
    // the fixed point)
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
        for (std::uint32_t e = first[q]; e < first[q + 1]; ++e) {
            const std::uint32_t o = other[e];
            if (removed[o]) continue;
            if (--deg[o] < 2) {
                removed[o] = 1;
                stack.push_back(o);
            }
        }
    }
    return removed;
}

double ObservablesCompute::normal_energy(const ContactLaw& law) const {
    const Particles& p = p_;
    double u = 0.0;
    for (std::uint32_t k : list_.key_order()) {  // (id_i, id_j) order
        if (!pairs_.touching(k)) continue;
        const std::uint32_t i = pairs_.pair(k).i, j = pairs_.pair(k).j;
        const PairForces::Branch& l = pairs_.branch(k);
        const double delta = p.radius[i] + p.radius[j] - std::sqrt(l.lx * l.lx + l.ly * l.ly);
        u += std::visit(
            [&](const auto& l) { return l.normal_energy(delta, p.radius[i], p.radius[j]); }, law);
    }
    return u;
}

}  // namespace grainfork
