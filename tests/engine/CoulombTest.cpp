// Unit tests of the paper's law, HertzHistory::force (MODEL.md §3): Coulomb threshold, the spring
// rescale while sliding, the projection of the spring when the contact normal rotates, torques.
// Expected values are recomputed here from the formulas of MODEL.md, written out independently.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include "TestPackings.hpp"
#include "engine/ContactLaw.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {
namespace {

// TangentialHistory::may_slide skips the Coulomb test's square root where the test must fail:
// it may never be false where sqrt(ft2) > fn holds. Checked on pairs at and a few ulps either
// side of the limit, across magnitudes from subnormal to overflowing squares, and at random.
TEST(Coulomb, RootlessFilterNeverHidesASlidingContact) {
    test::Uniform u{0x3C6EF372FE94F82Bull};
    const double inf = std::numeric_limits<double>::infinity();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    auto check = [&](double ft2, double fn) {
        const bool slides = std::sqrt(ft2) > fn;
        const bool maybe = TangentialHistory::may_slide(ft2, fn);
        EXPECT_TRUE(maybe || !slides) << ft2 << " " << fn;
        return maybe;
    };
    std::uint64_t random = 0, skipped = 0;
    for (int e = -1074; e <= 1023; e += 7) {
        for (int k = 0; k < 200; ++k) {
            const double fn = std::ldexp(1.0 + u(), e / 2);
            double ft2 = fn * fn;  // at the limit, then nudged by up to ±40 ulps
            const int nudge = static_cast<int>(u() * 81.0) - 40;
            for (int s = 0; s < std::abs(nudge); ++s)
                ft2 = std::nextafter(ft2, nudge > 0 ? inf : 0.0);
            check(ft2, fn);
            const double f = std::sqrt(ft2);  // and the root's own neighbours
            check(std::nextafter(f, inf) * std::nextafter(f, inf), fn);
            check(ft2 * (1.0 - std::ldexp(1.0, -40 + static_cast<int>(u() * 6.0) - 3)), fn);
            ++random;  // a random |F_t|² below 2 (μ|F_n|)²
            skipped += !check(u() * 2.0 * fn * fn, fn);
        }
    }
    for (double fn : {0.0, 1e-320, 1e-160, 1e154, 1e200, inf, nan})
        for (double ft2 : {0.0, 1e-320, 1e-300, 1.0, 1e308, inf, nan}) check(ft2, fn);
    // the root is skipped for the random ones below the limit (half of them, but where fn² is
    // not a normal double)
    EXPECT_GT(skipped, random / 3);
}

// Rounding: every quantity below is a handful of flops from exact inputs, so agreement to a few
// ulp is expected; 1e-13 relative leaves a factor ~500 over ε = 2.2e-16.
constexpr double kRel = 1e-13;

struct Vec {
    double x, y;
};
double dot(Vec a, Vec b) {
    return a.x * b.x + a.y * b.y;
}
double cross(Vec a, Vec b) {
    return a.x * b.y - a.y * b.x;
}
double norm(Vec a) {
    return std::sqrt(dot(a, a));
}

/// A pair with radii 0.55 and 0.45 at distance 0.97 (δ = 0.03) along direction angle `theta`.
ContactGeometry pair_at(double theta, double dist = 0.97) {
    ContactGeometry g{};
    g.ri = 0.55;
    g.rj = 0.45;
    g.lx = dist * std::cos(theta);
    g.ly = dist * std::sin(theta);
    g.rsq = g.lx * g.lx + g.ly * g.ly;
    g.meff = 0.4;
    return g;
}

double hertz_h(const ContactGeometry& g) {
    const double delta = g.ri + g.rj - std::sqrt(g.rsq);
    return std::sqrt(delta * g.ri * g.rj / (g.ri + g.rj));
}

/// Normal force along l̂ (signed, > 0 repulsive): h (K_N δ − m Γ_N (v_r·l)/r); Hertz h by default.
double normal_force(const test::PaperParams& p, const ContactGeometry& g, double h = -1.0) {
    if (h < 0.0) h = hertz_h(g);
    const double r = std::sqrt(g.rsq);
    return h * (p.kn * (g.ri + g.rj - r) - g.meff * p.gamma_n * (g.vrx * g.lx + g.vry * g.ly) / r);
}

TEST(Coulomb, SlidingStartsExactlyAtMuFn) {
    // Constant normal overlap, a constant tangential sliding velocity: the spring grows by u Δt
    // per call, |F_t| = h K_T |s| until it reaches μ|F_n|; from then on it is held there.
    test::PaperParams p = test::paper_params();
    p.gamma_t = 0.0;  // pure spring: |F_t| = h K_T |s| exactly before sliding
    const HertzHistory law(p);
    const double theta = 0.7;
    ContactGeometry g = pair_at(theta);
    const Vec t{-std::sin(theta), std::cos(theta)};  // tangent
    const double speed = 2e-2, dt = 1e-2;            // threshold after ~130 calls
    g.vrx = speed * t.x;
    g.vry = speed * t.y;
    const double h = hertz_h(g);
    const double fn_lim = p.mu * std::abs(normal_force(p, g));
    double sx = 0.0, sy = 0.0;
    int first_slide = -1;
    for (int n = 1; n <= 400; ++n) {
        // the law's own arithmetic for the trial spring (s + u Δt, then tangent projection)
        double ex = sx + g.vrx * dt, ey = sy + g.vry * dt;
        const double proj = (ex * g.lx + ey * g.ly) / g.rsq;
        ex -= proj * g.lx;
        ey -= proj * g.ly;
        const double trial = h * p.kt * std::hypot(ex, ey);
        const ContactForce f = law.force(g, sx, sy, true, dt);
        const Vec ft{f.fx() - normal_force(p, g) * g.lx / std::sqrt(g.rsq),
                     f.fy() - normal_force(p, g) * g.ly / std::sqrt(g.rsq)};
        ASSERT_EQ(f.sliding, trial > fn_lim)
            << "call " << n << ": trial |F_t| = " << trial << ", mu|F_n| = " << fn_lim;
        if (!f.sliding) {
            // sticking: F_t = −h K_T s, opposite to the sliding direction
            EXPECT_NEAR(ft.x, -h * p.kt * f.sx, kRel * trial + 1e-18);
            EXPECT_NEAR(ft.y, -h * p.kt * f.sy, kRel * trial + 1e-18);
            EXPECT_LT(dot(ft, t), 0.0);
        } else {
            if (first_slide < 0) first_slide = n;
            // held exactly on the Coulomb circle, still opposing the motion, and the spring is
            // the one that carries that force (Γ_T = 0: s' = (μ|F_n|/|F_t|) s)
            EXPECT_NEAR(norm(ft), fn_lim, kRel * fn_lim);
            EXPECT_NEAR(dot(ft, t), -fn_lim, kRel * fn_lim);
            EXPECT_NEAR(h * p.kt * std::hypot(f.sx, f.sy), fn_lim, kRel * fn_lim);
        }
        sx = f.sx;
        sy = f.sy;
    }
    // The threshold index from |s_n| = n u Δt: n* = first n with h K_T n u Δt > μ|F_n|.
    const int expected = static_cast<int>(std::floor(fn_lim / (h * p.kt * speed * dt))) + 1;
    ASSERT_GT(first_slide, 10);  // the test is only meaningful if there is a sticking phase
    EXPECT_NEAR(first_slide, expected, 1);  // ±1 for rounding of the accumulated spring
}

TEST(Coulomb, RescaleFormulaWithTangentialDamping) {
    // Random geometries, velocities, spins and springs; whenever the law slides, the spring must
    // be s' = k (s + m Γ_T u/K_T) − m Γ_T u/K_T with k = μ|F_n|/|F_t|, and then the returned
    // force equals −h (K_T s' + m Γ_T u) and lies on the Coulomb circle.
    const test::PaperParams p = test::paper_params();
    const HertzHistory law(p);
    const Philox rng(42, 1);
    int sliding = 0, sticking = 0;
    for (std::uint64_t k = 0; k < 2000; ++k) {
        ContactGeometry g =
            pair_at(test::uniform(rng, k, 0, -3.2, 3.2), test::uniform(rng, k, 1, 0.9, 0.999));
        g.vrx = test::uniform(rng, k, 2, -1e-2, 1e-2);
        g.vry = test::uniform(rng, k, 3, -1e-2, 1e-2);
        g.wsum = test::uniform(rng, k, 4, -1e-2, 1e-2);
        const double s0x = test::uniform(rng, k, 5, -2e-2, 2e-2);
        const double s0y = test::uniform(rng, k, 6, -2e-2, 2e-2);
        const bool advance = k % 2 == 0;
        const double dt = 1e-2;
        // MODEL.md §3, step by step
        const double r = std::sqrt(g.rsq);
        const Vec l{g.lx, g.ly};
        const double vnl = g.vrx * l.x + g.vry * l.y;
        const Vec vt{g.vrx - vnl * l.x / g.rsq, g.vry - vnl * l.y / g.rsq};
        const double w = g.wsum / r;
        const Vec u{vt.x + l.y * w, vt.y - l.x * w};
        Vec s{s0x, s0y};
        if (advance) {
            s = {s.x + u.x * dt, s.y + u.y * dt};
            const double pr = dot(s, l) / g.rsq;
            s = {s.x - pr * l.x, s.y - pr * l.y};
        }
        const double h = hertz_h(g);
        const double mg = g.meff * p.gamma_t;
        Vec ft{-h * (p.kt * s.x + mg * u.x), -h * (p.kt * s.y + mg * u.y)};
        // Rounding bounds. F_t = −h (K_T s + m Γ_T u) may cancel: its relative rounding error
        // is ε·cond, cond = h(K_T|s| + mΓ_T|u|)/|F_t|, and the Coulomb rescale carries that
        // error into the direction of the scaled force and into s' = k(s + c) − c.
        const double terms = h * (p.kt * norm(s) + mg * norm(u));
        const double cond = std::max(1.0, terms / std::max(norm(ft), 1e-300));
        const double fn = normal_force(p, g);
        const double lim = p.mu * std::abs(fn);
        const double ftol = kRel * cond * (std::abs(fn) + terms);
        const double stol = kRel * cond * (norm(s) + mg / p.kt * norm(u));
        const bool slides = norm(ft) > lim;
        if (slides) {
            const double scale = lim / norm(ft);
            const Vec c{mg * u.x / p.kt, mg * u.y / p.kt};
            s = {scale * (s.x + c.x) - c.x, scale * (s.y + c.y) - c.y};
            ft = {scale * ft.x, scale * ft.y};
        }
        const ContactForce f = law.force(g, s0x, s0y, advance, dt);
        ASSERT_EQ(f.sliding, slides) << "case " << k;
        EXPECT_NEAR(f.sx, s.x, stol) << "case " << k;
        EXPECT_NEAR(f.sy, s.y, stol) << "case " << k;
        EXPECT_NEAR(f.fx(), fn * l.x / r + ft.x, ftol) << "case " << k;
        EXPECT_NEAR(f.fy(), fn * l.y / r + ft.y, ftol) << "case " << k;
        if (slides) {
            ++sliding;
            const Vec fl{f.fx() - fn * l.x / r, f.fy() - fn * l.y / r};
            EXPECT_NEAR(norm(fl), lim, ftol) << "case " << k;
            // the returned spring carries exactly the returned force
            EXPECT_NEAR(-h * (p.kt * f.sx + mg * u.x), fl.x, ftol) << "case " << k;
            EXPECT_NEAR(-h * (p.kt * f.sy + mg * u.y), fl.y, ftol) << "case " << k;
        } else {
            ++sticking;
        }
        // torque factor: T_i = r_i tq, T_j = r_j tq, tq = −(l × F_t)/r (MODEL.md §3)
        EXPECT_NEAR(f.tq, -cross(l, ft) / r, ftol) << "case " << k;
    }
    // both branches must have been exercised for the test to mean anything
    EXPECT_GT(sliding, 200);
    EXPECT_GT(sticking, 200);
}

TEST(Coulomb, ZeroSpringSlidingGivesNoTangentialForce) {
    // MODEL.md §3: if |F_t| > μ|F_n| with |s| = 0, F_t = 0. With advance = false (run-start
    // evaluation) and s = 0, a tangential velocity alone makes a damping force that exceeds the
    // limit.
    const test::PaperParams p = test::paper_params();
    const HertzHistory law(p);
    ContactGeometry g = pair_at(0.3);
    g.vrx = -1.0 * std::sin(0.3);
    g.vry = 1.0 * std::cos(0.3);
    const ContactForce f = law.force(g, 0.0, 0.0, false, 1e-3);
    EXPECT_TRUE(f.sliding);
    const double fn = normal_force(p, g);
    const double r = std::sqrt(g.rsq);
    EXPECT_NEAR(f.fx(), fn * g.lx / r, kRel * std::abs(fn));
    EXPECT_NEAR(f.fy(), fn * g.ly / r, kRel * std::abs(fn));
    EXPECT_EQ(f.tq, 0.0);
    EXPECT_EQ(f.sx, 0.0);
    EXPECT_EQ(f.sy, 0.0);
}

TEST(Coulomb, AttractiveDampedNormalForceUsesMagnitude) {
    // Separating fast: the damping term makes F_n attractive; the Coulomb limit uses |F_n|.
    test::PaperParams p = test::paper_params();
    p.gamma_t = 0.0;
    const HertzHistory law(p);
    ContactGeometry g = pair_at(0.0);
    g.vrx = 1.0;  // v_r·l > 0: separating
    ASSERT_LT(normal_force(p, g), 0.0);
    const double lim = p.mu * std::abs(normal_force(p, g));
    const double h = hertz_h(g);
    const double s_big = 2.0 * lim / (h * p.kt);  // spring force twice the limit
    const ContactForce f = law.force(g, 0.0, s_big, false, 1e-3);
    EXPECT_TRUE(f.sliding);
    EXPECT_NEAR(std::abs(f.fy()), lim, kRel * lim);
    EXPECT_NEAR(f.sy, 0.5 * s_big, kRel * s_big);
}

TEST(Coulomb, SpringProjectedWhenNormalRotates) {
    // A spring stored for normal l0, no relative motion (u = 0), normal now rotated by θ: the
    // advanced spring is s − (s·l̂)l̂ (MODEL.md §3; note it shrinks by cos θ, it is not rotated),
    // and the force uses the projected spring. The run-start evaluation neither projects nor
    // increments.
    test::PaperParams p = test::paper_params();
    p.mu = 1e6;  // never slide here
    const HertzHistory law(p);
    const double theta0 = 0.4;
    const Vec s0{-0.01 * std::sin(theta0), 0.01 * std::cos(theta0)};  // tangent to l0
    for (double dtheta : {1e-3, 0.05, 0.3, -0.2}) {
        ContactGeometry g = pair_at(theta0 + dtheta);
        const Vec l{g.lx, g.ly};
        const double r = norm(l);
        const ContactForce f = law.force(g, s0.x, s0.y, true, 1e-3);
        const Vec s{f.sx, f.sy};
        EXPECT_FALSE(f.sliding);
        EXPECT_NEAR(dot(s, l) / r, 0.0, 1e-16) << "spring not in the tangent plane";
        EXPECT_NEAR(norm(s), norm(s0) * std::abs(std::cos(dtheta)), kRel * norm(s0));
        EXPECT_NEAR(cross(l, s) / r, cross(l, s0) / r, kRel * norm(s0));  // tangential part kept
        const double h = hertz_h(g);
        const double fn = normal_force(p, g);
        EXPECT_NEAR(f.fx(), fn * l.x / r - h * p.kt * s.x, kRel * std::abs(fn));
        EXPECT_NEAR(f.fy(), fn * l.y / r - h * p.kt * s.y, kRel * std::abs(fn));

        const ContactForce f0 = law.force(g, s0.x, s0.y, false, 1e-3);
        EXPECT_EQ(f0.sx, s0.x);
        EXPECT_EQ(f0.sy, s0.y);
        EXPECT_NEAR(f0.fx(), fn * l.x / r - h * p.kt * s0.x, kRel * std::abs(fn));
    }
}

TEST(Coulomb, SpinOnlyGivesOpposingTorquesOfSameSign) {
    // Grain i spins counter-clockwise against a non-spinning j, no translation: the friction
    // torque opposes ω_i, and j receives a torque of the same sign (gear-like), T_k = r_k tq.
    test::PaperParams p = test::paper_params();
    const HookeHistory law(test::params_like<HookeHistory>(p));
    ContactGeometry g = pair_at(1.1);
    const double omega_i = 0.02;
    g.wsum = g.ri * omega_i;
    double sx = 0.0, sy = 0.0;
    for (int n = 0; n < 5; ++n) {
        const ContactForce f = law.force(g, sx, sy, true, 1e-2);
        EXPECT_LT(g.ri * f.tq, 0.0);
        // sliding velocity of the contact point u = −(r_i ω_i / r)(ẑ × l) and F_t ∥ −(s + ...):
        // for a spring grown along u, F_t points along ẑ × l
        const Vec zxl{-g.ly, g.lx};
        const double fn = normal_force(p, g, 1.0);  // Hooke: h = 1
        const Vec ft{f.fx() - fn * g.lx / std::sqrt(g.rsq), f.fy() - fn * g.ly / std::sqrt(g.rsq)};
        EXPECT_GT(dot(ft, zxl), 0.0);
        sx = f.sx;
        sy = f.sy;
    }
}

TEST(Coulomb, NoSpringMemoryWithoutTangentialStiffness) {
    // K_T = 0 (preparation: tangential force off) keeps no spring: a later switch to friction
    // must find fresh springs, not the sliding distance accumulated meanwhile.
    test::PaperParams p = test::frictionless_params();
    const HertzHistory law(p);
    ContactGeometry g = pair_at(0.9);
    g.vrx = 0.05;
    g.vry = -0.02;
    g.wsum = 0.03;
    for (bool advance : {true, false}) {
        const ContactForce f = law.force(g, 0.3, -0.2, advance, 1e-2);
        EXPECT_EQ(f.sx, 0.0);
        EXPECT_EQ(f.sy, 0.0);
        EXPECT_EQ(f.tq, 0.0);  // μ = 0: no tangential force at all
        const double fn = normal_force(p, g), r = std::sqrt(g.rsq);
        EXPECT_NEAR(f.fx(), fn * g.lx / r, kRel * std::abs(fn));
        EXPECT_NEAR(f.fy(), fn * g.ly / r, kRel * std::abs(fn));
    }
}

TEST(Coulomb, FrictionSwitchedOnAfterFrictionlessPreparationStartsFromRest) {
    // The protocol's stage boundary (MODEL.md §7): a packing compacted with μ = K_T = 0, brought
    // to rest, then given the frictional law. With fresh springs (s = 0) and no motion (u = 0)
    // every tangential force is exactly zero: no contact slides, no grain has a torque. (Before
    // the K_T = 0 reset, ~90% of the contacts started at the Coulomb limit.)
    test::PackingSpec spec;
    spec.n = 128;
    spec.seed = 61;
    State s = test::dense_packing(spec);
    for (const ContactRecord& c : s.contacts) {
        EXPECT_EQ(c.sx, 0.0);
        EXPECT_EQ(c.sy, 0.0);
    }
    test::zero_motion(s);
    test::set_law(s, test::paper_params());
    Simulation sim(s);
    const Observables o = sim.observe();
    ASSERT_GT(o.contacts, s.particles.size());
    EXPECT_EQ(o.sliding, 0u);
    for (double t : sim.state().particles.torque) EXPECT_EQ(t, 0.0);
}

TEST(Coulomb, HookeAndHertzDifferOnlyByShapeFactor) {
    // Same geometry: every force component of Hertz is h(δ) times that of Hooke when neither
    // slides (the law is the same with h = 1, MODEL.md §3).
    test::PaperParams p = test::paper_params();
    p.mu = 1e6;
    const HertzHistory hz(p);
    const HookeHistory hk(test::params_like<HookeHistory>(p));
    ContactGeometry g = pair_at(2.0);
    g.vrx = 3e-3;
    g.vry = -1e-3;
    g.wsum = 2e-3;
    const ContactForce a = hz.force(g, 1e-3, 2e-3, true, 1e-2);
    const ContactForce b = hk.force(g, 1e-3, 2e-3, true, 1e-2);
    const double h = hertz_h(g);
    EXPECT_NEAR(a.fx(), h * b.fx(), kRel * std::abs(a.fx()));
    EXPECT_NEAR(a.fy(), h * b.fy(), kRel * std::abs(a.fy()));
    EXPECT_NEAR(a.tq, h * b.tq, kRel * std::abs(a.tq));
    EXPECT_EQ(a.sx, b.sx);
    EXPECT_EQ(a.sy, b.sy);
}

}  // namespace
}  // namespace grainfork
