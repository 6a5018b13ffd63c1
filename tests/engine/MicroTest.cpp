// Micro-mechanical fields (engine/Micro.hpp): the per-grain virial shares add up to the
// macroscopic stress, the per-contact forces are the law's and add up to the grains' forces, the
// rattler flags follow Z_nr's rule; the non-affine displacement vanishes for affine motion across
// a flip and the boundary and returns a known displacement; D²_min is zero for affine motion and
// positive around a rearrangement.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "TestPackings.hpp"
#include "engine/Error.hpp"
#include "engine/Micro.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {
namespace {

/// A frictional packing sheared at constant volume with the paper's law (Δt = 2e-3 for its
/// damping), so that contacts slide and grains move: every term of the fields is exercised.
const State& sheared() {
    static const State s = [] {
        test::PackingSpec spec;
        spec.n = 180;
        spec.seed = 77;
        State st = test::shear_to(test::dense_packing(spec), 0.1);
        test::set_law(st, test::paper_params());
        st.dynamics.dt = 2e-3;
        st.dynamics.deformation.xy = AxisDrive::with_rate(1e-2);
        Simulation sim(st);
        const StepStatus ok = sim.run(3000);
        if (!ok) throw std::runtime_error(ok.message);
        return sim.state();
    }();
    return s;
}

TEST(Micro, GrainStressesSumToTheMacroscopicStress) {
    const State& s = sheared();
    const MicroFields m = micro_fields(s);
    const Observables o = Simulation(s).observe();
    ASSERT_GT(o.ke, 0.0);
    double wxx = 0, wxy = 0, wyx = 0, wyy = 0;
    for (const GrainField& g : m.grains) {
        wxx += g.wxx;
        wxy += g.wxy;
        wyx += g.wyx;
        wyy += g.wyy;
    }
    const double a = s.box.area();
    // round-off of sums of ~1e3 terms in another order: ~1e-14 of the largest component
    const double scale = std::max({std::abs(o.sxx), std::abs(o.syy), std::abs(o.sxy)});
    const double tol = 1e-12 * scale;
    EXPECT_NEAR(wxx / a, o.sxx, tol);
    EXPECT_NEAR(wyy / a, o.syy, tol);
    EXPECT_NEAR(wxy / a, o.sxy, tol);
    EXPECT_NEAR(wyx / a, o.syx, tol);
    EXPECT_GT(std::abs(o.sxy), 1e3 * tol);  // the shear stress is resolved
    test::report("max_rel_err", std::max({std::abs(wxx / a - o.sxx), std::abs(wyy / a - o.syy),
                                          std::abs(wxy / a - o.sxy), std::abs(wyx / a - o.syx)}) /
                                    scale);
}

TEST(Micro, ContactsAreTheLawsAndAddUpToTheGrainForces) {
    const State& s = sheared();
    const MicroFields m = micro_fields(s);
    // a valid state keeps the forces of its last step (one configuration earlier): evaluated
    // afresh, from the same springs, they are the run-start evaluation micro_fields describes
    State fresh = s;
    fresh.forces_valid = false;
    Simulation sim(fresh);
    const Observables o = sim.observe();
    const Particles& p = sim.particles();
    ASSERT_EQ(m.contacts.size(), o.contacts);
    std::vector<double> fx(p.size(), 0.0), fy(p.size(), 0.0);
    std::uint64_t law_sliding = 0, sliding = 0, near_limit = 0;
    const double mu = test::paper_params().mu;
    for (std::size_t k = 0; k < m.contacts.size(); ++k) {
        const ContactField& c = m.contacts[k];
        ASSERT_LT(c.i, c.j);
        if (k > 0) {
            const ContactField& prev = m.contacts[k - 1];
            ASSERT_TRUE(prev.i < c.i || (prev.i == c.i && prev.j < c.j));
        }
        ASSERT_EQ(p.id[c.a], c.i);
        ASSERT_EQ(p.id[c.b], c.j);
        // the branch vector, overlap and the normal force along it
        double lx = p.x[c.a] - p.x[c.b], ly = p.y[c.a] - p.y[c.b];
        s.box.minimum_image(lx, ly);
        EXPECT_EQ(c.lx, lx);
        EXPECT_EQ(c.ly, ly);
        const double r = std::sqrt(lx * lx + ly * ly);
        EXPECT_NEAR(c.overlap, p.radius[c.a] + p.radius[c.b] - r, 1e-15);
        EXPECT_GT(c.overlap, 0.0);
        EXPECT_NEAR(c.fnx * ly - c.fny * lx, 0.0, 1e-14 * c.fn * r);
        EXPECT_LE(c.ft, mu * c.fn * (1.0 + 1e-12));
        fx[c.a] += c.fnx + c.ftx;
        fy[c.a] += c.fny + c.fty;
        fx[c.b] -= c.fnx + c.ftx;
        fy[c.b] -= c.fny + c.fty;
        // sliding: at the Coulomb limit to round-off, and no contact that is not sliding is
        // that close to it (a spring-less contact over the limit gets F_t = 0 instead)
        if (c.ft > 0.0) {
            EXPECT_EQ(c.sliding, c.ft >= (1.0 - 1e-12) * mu * c.fn) << c.i << " " << c.j;
        }
        if (c.sliding && c.ft > 0.0) {
            EXPECT_NEAR(c.ft, mu * c.fn, 1e-12 * mu * c.fn);
        }
        sliding += c.sliding ? 1 : 0;
        near_limit += c.ft >= 0.99 * mu * c.fn ? 1 : 0;
    }
    law_sliding = o.sliding;
    double fscale = 0.0, err = 0.0;
    for (std::size_t q = 0; q < p.size(); ++q) {
        fscale = std::max({fscale, std::abs(p.fx[q]), std::abs(p.fy[q])});
        err = std::max({err, std::abs(fx[q] - p.fx[q]), std::abs(fy[q] - p.fy[q])});
    }
    EXPECT_LE(err, 1e-12 * fscale);   // the gather's sums in another order
    EXPECT_EQ(sliding, law_sliding);  // the thermo's count
    EXPECT_GT(sliding, 0u);
    test::report("contacts", static_cast<double>(m.contacts.size()));
    test::report("sliding_law_flag", static_cast<double>(law_sliding));
    test::report("sliding", static_cast<double>(sliding));
    test::report("above_0.99_of_limit", static_cast<double>(near_limit));
    test::report("force_err_over_max", err / fscale);
}

TEST(Micro, CoordinationAndRattlersFollowTheMacroscopicRule) {
    const State& s = sheared();
    const MicroFields m = micro_fields(s);
    const Observables o = Simulation(s).observe();
    std::uint64_t z = 0, rattlers = 0, kept = 0;
    for (const GrainField& g : m.grains) {
        z += g.z;
        rattlers += g.rattler ? 1 : 0;
        if (g.z < 2) {
            EXPECT_TRUE(g.rattler);
        }
    }
    EXPECT_EQ(z, 2 * o.contacts);
    EXPECT_EQ(rattlers, o.rattlers);
    // Z_nr from the flags: contacts between two non-rattlers, twice, per non-rattler
    std::uint64_t ends = 0;
    for (const ContactField& c : m.contacts)
        if (!m.grains[c.a].rattler && !m.grains[c.b].rattler) ends += 2;
    kept = m.grains.size() - rattlers;
    EXPECT_EQ(static_cast<double>(ends) / static_cast<double>(kept), o.z_nonrattler);
    test::report("rattlers", static_cast<double>(rattlers));
}

TEST(Micro, EnergiesAndIndependenceOfStorageOrder) {
    const State& s = sheared();
    const MicroFields m = micro_fields(s);
    double e = 0.0;
    for (const GrainField& g : m.grains) e += g.kinetic + g.spin;
    const Observables o = Simulation(s).observe();
    EXPECT_NEAR(e, o.ke, 1e-13 * o.ke);
    State shuffled = s;
    shuffled.particles.permute(test::random_permutation(s.particles.size(), 5));
    const MicroFields b = micro_fields(shuffled);
    ASSERT_EQ(b.contacts.size(), m.contacts.size());
    for (std::size_t k = 0; k < m.contacts.size(); ++k) {
        const ContactField &x = m.contacts[k], &y = b.contacts[k];
        ASSERT_EQ(x.i, y.i);
        ASSERT_EQ(x.j, y.j);
        for (auto [u, v] : {std::pair{x.fnx, y.fnx}, std::pair{x.fty, y.fty},
                            std::pair{x.overlap, y.overlap}, std::pair{x.sx, y.sx}})
            ASSERT_TRUE(test::same_bits(u, v));
    }
    const auto idx = test::index_by_id(s.particles);
    for (std::size_t q = 0; q < shuffled.particles.size(); ++q) {
        const GrainField &x = m.grains[idx[shuffled.particles.id[q]]], &y = b.grains[q];
        ASSERT_EQ(x.z, y.z);
        ASSERT_EQ(x.rattler, y.rattler);
        ASSERT_TRUE(test::same_bits(x.wxy, y.wxy));
        ASSERT_TRUE(test::same_bits(x.wyy, y.wyy));
    }
}

/// `s` deformed affinely as the engine does it, in 80 steps: the tilt grows by 0.01 L_x and
/// L_y by 1e-4 relative per step, the grains move with the cell (Box::remap), the cell flips
/// past |xy| > L_x/2 and the grains are wrapped into it.
State deformed(State s, std::size_t* wrapped = nullptr) {
    for (int step = 0; step < 80; ++step) {
        Box to = s.box;
        to.xy += 0.01 * s.box.lx;
        to.ly *= 1.0 + 1e-4;
        Particles& p = s.particles;
        for (std::size_t k = 0; k < p.size(); ++k) s.box.remap(to, p.x[k], p.y[k]);
        s.strain += (to.xy - s.box.xy) / s.box.ly;
        s.box = to;
        if (s.box.needs_flip()) s.box = s.box.flipped();
        for (std::size_t k = 0; k < p.size(); ++k) {
            const double x = p.x[k], y = p.y[k];
            s.box.wrap(p.x[k], p.y[k]);
            if (wrapped && (x != p.x[k] || y != p.y[k])) ++*wrapped;
        }
    }
    return s;
}

State gas() {
    return random_gas(150, 0.45, 12);
}

TEST(NonAffine, VanishesForAffineMotionAcrossAFlipAndTheBoundary) {
    const State a = gas();
    std::size_t wrapped = 0;
    const State b = deformed(a, &wrapped);
    ASSERT_LT(b.box.xy, 0.0);  // flipped: the tilt went past L_x/2 (0.8 L_x in all)
    ASSERT_GT(wrapped, 10u);
    const NonAffine u = nonaffine_displacement(a, b);
    double worst = 0.0;
    for (std::size_t k = 0; k < u.ux.size(); ++k)
        worst = std::max({worst, std::abs(u.ux[k]), std::abs(u.uy[k])});
    // ~80 remaps of coordinates ~L = 20: round-off ~80 · 2e-16 · 20 ≈ 3e-13
    EXPECT_LT(worst, 1e-11);
    EXPECT_NEAR(u.f01, 0.8 * a.box.lx / a.box.ly, 1e-3);
    test::report("max_abs_u", worst);
}

TEST(NonAffine, OneGrainMovedByAKnownVectorGivesThatVector) {
    const State a = gas();
    State b = deformed(a);
    const std::size_t moved = 17;
    // a displacement that takes the grain across the cell's edge
    const double ex = 0.37 * b.box.lx, ey = -0.41 * b.box.ly;
    b.particles.x[moved] += ex;
    b.particles.y[moved] += ey;
    b.box.wrap(b.particles.x[moved], b.particles.y[moved]);
    const NonAffine u = nonaffine_displacement(a, b);
    for (std::size_t k = 0; k < u.ux.size(); ++k) {
        EXPECT_NEAR(u.ux[k], k == moved ? ex : 0.0, 1e-11) << k;
        EXPECT_NEAR(u.uy[k], k == moved ? ey : 0.0, 1e-11) << k;
    }
}

TEST(NonAffine, CumulativeAlongFramesAddsTheSteps) {
    const State a = gas();
    State b = deformed(a);
    b.particles.x[3] += 0.25;
    b.box.wrap(b.particles.x[3], b.particles.y[3]);
    State c = deformed(b);
    c.particles.y[3] += 0.3;
    c.box.wrap(c.particles.x[3], c.particles.y[3]);
    c.particles.permute(test::random_permutation(c.particles.size(), 2));  // order may change
    const std::vector<NonAffine> cum = cumulative_nonaffine({a, b, c});
    ASSERT_EQ(cum.size(), 3u);
    EXPECT_EQ(cum[0].ux[3], 0.0);
    const auto idx = test::index_by_id(c.particles);
    const std::size_t k = idx[a.particles.id[3]];
    EXPECT_NEAR(cum[2].ux[k], 0.25, 1e-11);
    EXPECT_NEAR(cum[2].uy[k], 0.3, 1e-11);
    EXPECT_NEAR(cum[2].f01, nonaffine_displacement(a, c).f01, 1e-12);
}

TEST(NonAffine, OtherGrainsAreRefused) {
    const State a = gas();
    State b = a;
    b.particles.id[4] = 100000;
    EXPECT_THROW(nonaffine_displacement(a, b), Error);
    EXPECT_THROW(nonaffine_displacement(a, random_gas(20, 0.5, 1)), Error);
}

TEST(D2Min, ZeroForAffineMotionPositiveForARearrangement) {
    test::PackingSpec spec;
    spec.n = 120;
    spec.seed = 4;
    const State a = test::dense_packing(spec);
    const MicroFields ma = micro_fields(a);
    ASSERT_GT(ma.contacts.size(), a.particles.size());
    const State b = deformed(a);
    const std::vector<double> affine = d2_min(a, b, nonaffine_displacement(a, b), ma.contacts);
    std::size_t defined = 0;
    for (double v : affine)
        if (!std::isnan(v)) {
            ++defined;
            EXPECT_LT(v, 1e-20);  // (round-off ~1e-12 d̄)², summed over a few neighbours
        }
    EXPECT_GT(defined, a.particles.size() / 2);
    // a grain with 3 contacts or more moved by 0.05 d̄: it and its contacts get D² > 0, the
    // others not (with 2 neighbours J fits any motion exactly, so D² = 0 there)
    std::size_t q = 0;
    while (ma.grains[q].z < 3) ++q;
    State c = b;
    c.particles.x[q] += 0.05;
    c.box.wrap(c.particles.x[q], c.particles.y[q]);
    const std::vector<double> d2 = d2_min(a, c, nonaffine_displacement(a, c), ma.contacts);
    std::vector<bool> near(a.particles.size(), false);
    near[q] = true;
    for (const ContactField& f : ma.contacts)
        if (f.a == q || f.b == q) near[f.a] = near[f.b] = true;
    EXPECT_GT(d2[q], 1e-4);  // its neighbours all moved by −0.05 relative to it
    for (std::size_t k = 0; k < d2.size(); ++k) {
        if (std::isnan(d2[k])) continue;
        if (near[k] && ma.grains[k].z >= 3) {
            EXPECT_GT(d2[k], 1e-8) << k;
        } else if (!near[k]) {
            EXPECT_LT(d2[k], 1e-20) << k;
        }
    }
}

}  // namespace
}  // namespace grainfork
