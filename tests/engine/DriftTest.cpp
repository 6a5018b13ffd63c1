// Phase (A) of a step (engine/Drift.hpp): the AVX2 loop, four grains at a time, against the
// scalar loop that defines it, on grains placed to take every way out of the AVX2 loop's common
// path.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "TestPackings.hpp"
#include "engine/Drift.hpp"
#include "engine/PairForces.hpp"

namespace grainfork {
namespace {

using test::same_bits;
using test::Uniform;

struct Case {
    const char* name;
    bool remap;           // the previous step moved the cell: tilt, L_x and L_y change
    bool theta;           // θ tracked
    bool runaway;         // one grain moves farther than the list allows
    bool nonfinite;       // two grains get an infinite and a NaN force
    bool kicked = false;  // the velocities have the step's half kick already (DriftStep::kicked)
};

/// 1003 grains (250 groups of four and three left) in a tilted cell: most at random, some exactly
/// on or a few ulps either side of the cell's four edges and at rest there, some about to cross
/// an edge (so the wrap moves them by a cell length and the validity test sees a displacement of
/// a cell length before its minimum image).
struct Grains {
    Box box{12.0, 9.5, -3.7};
    Particles p;
    NeighborList list{0.15, NeighborSearch::BruteForce};
    std::vector<double> kick_v, kick_w;
    std::vector<std::uint32_t> orig;
    double dt = 1e-2;

    Grains() {
        Uniform u{0x6A09E667F3BCC909ull};
        const std::size_t n = 1003;
        for (std::size_t k = 0; k < n; ++k) {
            const double sy = u(), sx = u();
            p.add(k, 0.4 + 0.2 * u(), box.lx * sx + box.xy * sy, box.ly * sy);
        }
        // on and around the edges y = 0, y = L_y and the sheared edges x = xy s_y, L_x + xy s_y
        const double ulps[] = {-3, -1, 0, 1, 3};
        std::size_t k = 7;
        for (double e : ulps)
            for (int edge = 0; edge < 4; ++edge, k += 13) {
                const double sy = edge < 2 ? (edge == 0 ? 0.0 : 1.0) : u();
                double y = box.ly * sy;
                double x = box.xy * sy + (edge == 3 ? box.lx : 0.0) + 0.5 * box.lx * (edge < 2);
                double& c = edge < 2 ? y : x;
                for (int s = 0; s < std::abs(e); ++s) c = std::nextafter(c, e > 0 ? 1e9 : -1e9);
                p.x[k] = x;
                p.y[k] = y;
            }
        for (std::size_t q : {200u, 201u, 202u, 203u, 601u}) {  // moving down through y = 0
            p.x[q] = 0.5 * box.lx;
            p.y[q] = 1e-4;
        }
        p.y[604] = 0.5 * box.ly;  // moving right through x = L_x + xy s_y
        p.x[604] = box.lx + 0.5 * box.xy - 1e-4;
        for (std::size_t q = 0; q < n; ++q) box.wrap(p.x[q], p.y[q]);
        std::vector<std::uint32_t> by_id(n);
        std::iota(by_id.begin(), by_id.end(), 0u);
        list.build(p, box, by_id);
        for (std::size_t q = 0; q < n; ++q) {
            const bool at_edge = q >= 7 && q < k && (q - 7) % 13 == 0;
            p.vx[q] = at_edge ? 0.0 : 0.2 * (u() - 0.5);
            p.vy[q] = at_edge ? 0.0 : 0.2 * (u() - 0.5);
            p.omega[q] = u() - 0.5;
            p.fx[q] = at_edge ? 0.0 : u() - 0.5;
            p.fy[q] = at_edge ? 0.0 : u() - 0.5;
            p.torque[q] = u() - 0.5;
            kick_v.push_back(0.5 * dt / p.mass[q]);
            kick_w.push_back(0.5 * dt / p.inertia[q]);
            orig.push_back(static_cast<std::uint32_t>(n - 1 - q));
        }
        // about to cross an edge, within the list's allowance of 0.075
        for (std::size_t q : {200u, 201u, 202u, 203u, 601u, 604u}) {
            p.vx[q] = q == 604 ? 0.5 : 0.0;
            p.vy[q] = q == 604 ? 0.0 : -0.5;
            p.fx[q] = p.fy[q] = 0.0;
        }
    }
};

/// The half kick the drift gives unless DriftStep::kicked (Simulation's gather gives it ahead).
void half_kick(Particles& p, const Grains& g) {
    for (std::size_t q = 0; q < p.size(); ++q) {
        p.vx[q] += g.kick_v[q] * p.fx[q];
        p.vy[q] += g.kick_v[q] * p.fy[q];
        p.omega[q] += g.kick_w[q] * p.torque[q];
    }
}

TEST(Drift, FourLanesEqualTheScalarLoop) {
    if (!avx2_available()) GTEST_SKIP() << "no AVX2 on this CPU: only the scalar loop runs";
    const Case cases[] = {
        {"plain", false, false, false, false},
        {"remap", true, false, false, false},
        {"theta", false, true, false, false},
        {"remap+theta", true, true, false, false},
        {"runaway", false, false, true, false},
        {"remap+runaway", true, false, true, false},
        {"non-finite", false, true, false, true},
        {"all", true, true, true, true},
        {"kicked", false, false, false, false, true},
        {"kicked+remap+theta", true, true, false, false, true},
        {"kicked, all", true, true, true, true, true},
    };
    for (const Case& c : cases) {
        Grains g;
        if (c.theta) g.p.theta.assign(g.p.size(), 0.25);
        if (c.runaway) g.p.vx[517] = 10.0;  // 0.1 in one step
        if (c.nonfinite) {
            g.p.fx[290] = std::numeric_limits<double>::infinity();
            g.p.fy[291] = std::numeric_limits<double>::quiet_NaN();
        }
        // the drift of the same grains that gives the kick itself: a kicked drift must end
        // where it does
        Particles unkicked = g.p;
        if (c.kicked) half_kick(g.p, g);
        DriftStep s;
        s.dt = g.dt;
        s.kicked = c.kicked;
        s.kick_v = g.kick_v.data();
        s.kick_w = g.kick_w.data();
        s.orig = g.orig.data();
        s.moved = c.remap;
        s.box = g.box;
        if (c.remap) {
            s.box = Box{g.box.lx * (1 + 1e-7), g.box.ly * (1 - 1e-7), g.box.xy + 1e-5};
            s.remap.moved = true;
            s.remap.from = g.box;
            s.remap.to = s.box;
            s.remap.map = g.box.remap_to(s.box);
        }
        s.wrap = s.box.wrapper();
        s.list = &g.list;
        s.validity = g.list.validity(s.box);
        ASSERT_TRUE(s.validity.possible);
        Particles a = g.p, b = g.p;
        const DriftResult ra = drift(a, s, 0, a.size(), false);
        const DriftResult rb = drift(b, s, 0, b.size(), true);
        EXPECT_TRUE(test::particles_bitwise_equal(a, b)) << c.name;
        if (c.kicked) {
            DriftStep plain = s;
            plain.kicked = false;
            for (bool wide : {false, true}) {
                Particles u = unkicked;
                const DriftResult ru = drift(u, plain, 0, u.size(), wide);
                EXPECT_TRUE(test::particles_bitwise_equal(a, u)) << c.name << " wide " << wide;
                for (std::size_t q = 0; q < a.theta.size(); ++q)
                    ASSERT_TRUE(same_bits(a.theta[q], u.theta[q])) << c.name << " theta " << q;
                EXPECT_EQ(ru.bad, ra.bad) << c.name;
                EXPECT_EQ(ru.list_ok, ra.list_ok) << c.name;
            }
        }
        for (std::size_t q = 0; q < a.theta.size(); ++q)
            ASSERT_TRUE(same_bits(a.theta[q], b.theta[q])) << c.name << " theta " << q;
        EXPECT_EQ(ra.bad, rb.bad) << c.name;
        EXPECT_EQ(ra.list_ok, rb.list_ok) << c.name;
        // the cases do what they say
        EXPECT_EQ(ra.list_ok, !c.runaway) << c.name;
        EXPECT_EQ(ra.bad, c.nonfinite ? g.orig[291] : static_cast<std::size_t>(-1)) << c.name;
        // the grains that crossed an edge were wrapped
        EXPECT_GT(a.y[200], 0.5 * g.box.ly) << c.name;
        EXPECT_LT(a.x[604], 0.5 * g.box.lx) << c.name;
        // threads' shares that start and end inside groups of four: the same bits and verdicts
        for (bool wide : {false, true}) {
            Particles d = g.p;
            DriftResult all;
            const std::size_t cuts[] = {0, 5, 290, 518, 1001, 1003};
            for (std::size_t k = 0; k + 1 < std::size(cuts); ++k) {
                const DriftResult r = drift(d, s, cuts[k], cuts[k + 1], wide);
                all.bad = std::min(all.bad, r.bad);
                all.list_ok = all.list_ok && r.list_ok;
            }
            EXPECT_TRUE(test::particles_bitwise_equal(a, d)) << c.name << " wide " << wide;
            EXPECT_EQ(all.bad, ra.bad) << c.name << " wide " << wide;
            EXPECT_EQ(all.list_ok, ra.list_ok) << c.name << " wide " << wide;
        }
    }
}

// The AVX2 loop's "clearly inside" test against Box::wrap on the positions Box::Wrap's own test
// uses (on the edges s = 0 and 1 nudged by up to three ulps, and outside the cell), grains at
// rest, in four cells: the same bits.
TEST(Drift, FourLanesWrapLikeWrap) {
    if (!avx2_available()) GTEST_SKIP() << "no AVX2 on this CPU: only the scalar loop runs";
    Uniform uniform{0xBB67AE8584CAA73Bull};
    for (const Box b : {Box{12.0, 9.5, 0.0}, Box{12.0, 9.5, -6.0}, Box{7.25, 30.0, 3.1},
                        Box{101.3, 99.7, 50.6}}) {
        Particles p;
        for (std::uint64_t k = 0; k < 40000; ++k) {
            double sx = (uniform() - 0.5) * 3.0 + 0.5, sy = (uniform() - 0.5) * 3.0 + 0.5;
            if (k % 4 == 0) sx = std::round(sx);
            if (k % 8 == 1) sy = std::round(sy);
            double x = b.lx * sx + b.xy * sy, y = b.ly * sy;
            for (int u = static_cast<int>(uniform() * 6.0) - 3; u != 0; u += u > 0 ? -1 : 1) {
                x = std::nextafter(x, u > 0 ? 1e9 : -1e9);
                if (k % 8 == 1) y = std::nextafter(y, u > 0 ? 1e9 : -1e9);
            }
            p.add(k, 0.5, x, y);
        }
        const std::vector<double> kick(p.size(), 0.0);
        const std::vector<std::uint32_t> orig(p.size(), 0);
        const NeighborList list(0.15, NeighborSearch::BruteForce);
        DriftStep s;
        s.dt = 1e-3;
        s.kick_v = s.kick_w = kick.data();
        s.orig = orig.data();
        s.box = b;
        s.wrap = b.wrapper();
        s.list = &list;
        s.validity.possible = false;  // no list: no validity test
        Particles one = p, four = p;
        drift(one, s, 0, p.size(), false);
        drift(four, s, 0, p.size(), true);
        ASSERT_TRUE(test::particles_bitwise_equal(one, four)) << b.lx << " " << b.xy;
    }
}

}  // namespace
}  // namespace grainfork
