// One test body for every law of the registry (engine/ContactLaw.hpp): a law registered there is
// tested here without being named. Properties every law must have (MODEL.md §3):
// - Newton's third law: swapping i and j negates the force and the spring and keeps the torque
//   factor (to rounding: δ r_i r_j is grouped differently);
// - at rest the force is the overlap derivative of normal_energy() (the energy the conservation
//   tests and the virial test rely on);
// - energy is conserved in a head-on collision with damping and friction off;
// - Coulomb: |F_t| <= μ|F_n|, with equality while sliding;
// - the two-lane SSE2 evaluation equals the scalar one bit for bit.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <utility>

#include "TestPackings.hpp"
#include "engine/ContactLaw.hpp"
#include "engine/Error.hpp"
#include "engine/Simulation.hpp"
#include "tests/TypedLaws.hpp"

namespace grainfork {
namespace {

std::uint64_t bits(double v) {
    return std::bit_cast<std::uint64_t>(v);
}

/// a == b up to a few roundings of quantities of size `scale` (the two evaluations group
/// products of radii differently, and a component may be a difference of larger terms).
::testing::AssertionResult close(double a, double b, double scale) {
    if (std::abs(a - b) <= 1e-13 * scale) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << a << " vs " << b;
}

/// xorshift64: reproducible inputs without std:: distributions.
struct Rng {
    std::uint64_t state = 0x2545F4914F6CDD1Dull;
    double uniform(double lo, double hi) {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        return lo + (hi - lo) * static_cast<double>(state >> 11) * 0x1.0p-53;
    }
};

/// A random touching pair (overlap 0.01% to 15% of the contact distance) in motion.
ContactGeometry random_pair(Rng& rng) {
    ContactGeometry g{};
    g.ri = rng.uniform(0.4, 0.6);
    g.rj = rng.uniform(0.4, 0.6);
    const double dist = (g.ri + g.rj) * rng.uniform(0.85, 0.9999);
    const double th = rng.uniform(-3.2, 3.2);
    g.lx = dist * std::cos(th);
    g.ly = dist * std::sin(th);
    g.rsq = g.lx * g.lx + g.ly * g.ly;
    g.meff = rng.uniform(0.1, 0.5);
    g.vrx = rng.uniform(-1e-2, 1e-2);
    g.vry = rng.uniform(-1e-2, 1e-2);
    g.wsum = rng.uniform(-1e-2, 1e-2);
    return g;
}

/// Parameter sets every test runs with: the law's defaults, a slippery variant (μ = 0.05, so
/// many contacts slide) and the preparation's (tangential force off).
template <class L>
std::vector<typename L::Params> parameter_sets() {
    typename L::Params slippery{};
    slippery.mu = 0.05;
    return {typename L::Params{}, slippery,
            std::get<typename L::Params>(without_friction(typename L::Params{}))};
}

/// Case k of the lane tests: lanes random pairs with springs, one in seven of them zero (of
/// either sign), so that sticking and sliding lanes, and lanes that disagree, all occur.
template <int Lanes>
struct LaneCase {
    ContactGeometry g[Lanes];
    double sx[Lanes], sy[Lanes];
    bool advance;  ///< false in one case in three: the evaluation that starts a run
    LaneCase(Rng& rng, int k) : advance(k % 3 != 0) {
        for (int l = 0; l < Lanes; ++l) {
            g[l] = random_pair(rng);
            const bool zero_spring = (k + l) % 7 == 0;
            sx[l] = zero_spring ? 0.0 : rng.uniform(-0.05, 0.05);
            sy[l] = zero_spring ? (k % 2 ? -0.0 : 0.0) : rng.uniform(-0.05, 0.05);
        }
    }
    /// The two pairs as the lanes of one lanes::D2 geometry.
    ContactGeometryT<lanes::D2> two_lanes() const requires(Lanes == 2) {
        using lanes::D2;
        ContactGeometryT<D2> g2;
        g2.lx = D2::of(g[0].lx, g[1].lx);
        g2.ly = D2::of(g[0].ly, g[1].ly);
        g2.rsq = D2::of(g[0].rsq, g[1].rsq);
        g2.ri = D2::of(g[0].ri, g[1].ri);
        g2.rj = D2::of(g[0].rj, g[1].rj);
        g2.meff = D2::of(g[0].meff, g[1].meff);
        g2.vrx = D2::of(g[0].vrx, g[1].vrx);
        g2.vry = D2::of(g[0].vry, g[1].vry);
        g2.wsum = D2::of(g[0].wsum, g[1].wsum);
        return g2;
    }
    lanes::D2 two_lanes(const double (&v)[2]) const { return lanes::D2::of(v[0], v[1]); }
};

template <class L>
class ContactLawTest : public ::testing::Test {};

TYPED_TEST_SUITE(ContactLawTest, test::AllLaws, test::LawName);

TYPED_TEST(ContactLawTest, SwappingThePairNegatesForceAndSpring) {
    using L = TypeParam;
    Rng rng;
    for (const auto& prm : parameter_sets<L>()) {
        const L law(prm);
        for (int k = 0; k < 5000; ++k) {
            const ContactGeometry g = random_pair(rng);
            const double sx = rng.uniform(-0.05, 0.05), sy = rng.uniform(-0.05, 0.05);
            ContactGeometry m = g;  // j's view: l → −l, v_r → −v_r, radii swapped
            m.lx = -g.lx;
            m.ly = -g.ly;
            m.ri = g.rj;
            m.rj = g.ri;
            m.vrx = -g.vrx;
            m.vry = -g.vry;
            const bool advance = k % 3 != 0;
            const ContactForce a = law.force(g, sx, sy, advance, 1e-3);
            const ContactForce b = law.force(m, -sx, -sy, advance, 1e-3);
            const double f = std::hypot(a.fnx, a.fny) + std::hypot(a.ftx, a.fty);
            const double sp = std::hypot(sx, sy) + std::hypot(a.sx, a.sy);
            ASSERT_TRUE(close(a.fx(), -b.fx(), f)) << k;
            ASSERT_TRUE(close(a.fy(), -b.fy(), f)) << k;
            ASSERT_TRUE(close(a.tq, b.tq, f)) << k;
            ASSERT_TRUE(close(a.sx, -b.sx, sp)) << k;
            ASSERT_TRUE(close(a.sy, -b.sy, sp)) << k;
            ASSERT_EQ(bits(a.delta), bits(b.delta)) << k;  // r_i + r_j commutes
        }
    }
}

TYPED_TEST(ContactLawTest, ForceAtRestIsTheDerivativeOfTheNormalEnergy) {
    // F·l̂ = dU/dδ with nothing moving (damping and tangential force vanish). Central difference
    // with step 1e-6 δ: truncation ~1e-12, rounding ~1e-16/1e-6 = 1e-10 relative; 1e-8 allowed.
    using L = TypeParam;
    const L law(typename L::Params{});
    Rng rng;
    for (int k = 0; k < 200; ++k) {
        ContactGeometry g = random_pair(rng);
        g.vrx = g.vry = g.wsum = 0.0;
        const ContactForce f = law.force(g, 0.0, 0.0, false, 1e-3);
        const double r = std::sqrt(g.rsq), delta = g.ri + g.rj - r, e = 1e-6 * delta;
        const double du =
            (law.normal_energy(delta + e, g.ri, g.rj) - law.normal_energy(delta - e, g.ri, g.rj)) /
            (2.0 * e);
        const double fn = (f.fx() * g.lx + f.fy() * g.ly) / r;
        EXPECT_NEAR(fn, du, 1e-8 * du) << k;
        EXPECT_EQ(f.ftx, 0.0);
        EXPECT_EQ(f.fty, 0.0);
        EXPECT_EQ(f.tq, 0.0);
    }
}

TYPED_TEST(ContactLawTest, HeadOnCollisionConservesEnergyWithoutDamping) {
    // Two bidisperse disks through the real Simulation with test::conservative(law). Velocity
    // Verlet conserves a shadow energy: the error of KE + U is O((ω Δt)²) during the contact,
    // and what remains after it comes from the force's kink at δ = 0 falling inside a step.
    // Δt = 2e-4 gives ~5000 (Hooke) to ~30000 (Hertz) steps per contact.
    using L = TypeParam;
    const double rl = 0.5 * Bidisperse{}.d_large(), rs = 0.5 * Bidisperse{}.d_small();
    const double v0 = 0.05;
    State s;
    s.box = Box{30.0, 30.0, 0.0};
    s.particles.add(1, rl, 10.0, 15.0);
    s.particles.add(2, rs, 10.0 + rl + rs + 1e-3, 15.0);
    const double ml = s.particles.mass[0], ms = s.particles.mass[1];
    s.particles.vx[0] = v0 * ms / (ml + ms);
    s.particles.vx[1] = -v0 * ml / (ml + ms);
    s.dynamics.law = test::conservative(typename L::Params{});
    s.dynamics.dt = 2e-4;  // contact time at v0 = 0.05: Hertz ~6 τ, Hooke ~0.9 τ
    Simulation sim(std::move(s));
    const double e0 = sim.observe().ke + sim.normal_energy();
    double worst = 0.0;
    bool touched = false;
    for (int n = 0; n < 100000; ++n) {
        ASSERT_TRUE(sim.step());
        const double e = sim.observe().ke + sim.normal_energy();
        worst = std::max(worst, std::abs(e - e0));
        touched = touched || sim.observe().contacts > 0;
        if (touched && sim.observe().contacts == 0) break;
    }
    ASSERT_TRUE(touched);
    EXPECT_EQ(sim.observe().contacts, 0u) << "still in contact";
    test::report("max_energy_error_over_e0", worst / e0);
    test::report("energy_error_after_over_e0", sim.observe().ke / e0 - 1.0);
    EXPECT_LT(worst, 1e-6 * e0);
    EXPECT_NEAR(sim.observe().ke, e0, 1e-6 * e0);
}

TYPED_TEST(ContactLawTest, TangentialForceNeverExceedsCoulombAndEqualsItWhileSliding) {
    using L = TypeParam;
    Rng rng;
    int sliding = 0;
    for (const auto& prm : parameter_sets<L>()) {
        const L law(prm);
        for (int k = 0; k < 5000; ++k) {
            const ContactGeometry g = random_pair(rng);
            const double sx = rng.uniform(-0.05, 0.05), sy = rng.uniform(-0.05, 0.05);
            const ContactForce f = law.force(g, sx, sy, true, 1e-3);
            const double fn = std::hypot(f.fnx, f.fny), ft = std::hypot(f.ftx, f.fty);
            const double limit = prm.mu * fn;
            ASSERT_LE(ft, limit * (1.0 + 1e-14)) << k;
            if (f.sliding) {
                ++sliding;
                ASSERT_NEAR(ft, limit, 1e-14 * limit) << k;
            }
            // the normal force is along l, the tangential force across it
            ASSERT_NEAR(f.fnx * g.ly - f.fny * g.lx, 0.0, 1e-14 * fn) << k;
            ASSERT_NEAR(f.ftx * g.lx + f.fty * g.ly, 0.0, 1e-12 * (ft + fn)) << k;
        }
    }
    EXPECT_GT(sliding, 1000);
}

TYPED_TEST(ContactLawTest, TwoLanesEqualTheScalarEvaluationBitwise) {
    // The pair loop evaluates two pairs at a time (force<lanes::D2>): sticking and sliding
    // contacts, |s| = 0 while sliding, no advance, K_T = 0, lanes that disagree on the Coulomb
    // branch.
    using L = TypeParam;
    using lanes::D2;
    Rng rng;
    int sliding = 0, sticking = 0;
    for (const auto& prm : parameter_sets<L>()) {
        const L law(prm);
        for (int k = 0; k < 20000; ++k) {
            const LaneCase<2> c(rng, k);
            const auto f2 =
                law.force(c.two_lanes(), c.two_lanes(c.sx), c.two_lanes(c.sy), c.advance, 1e-3);
            for (int l = 0; l < 2; ++l) {
                const ContactForce f = law.force(c.g[l], c.sx[l], c.sy[l], c.advance, 1e-3);
                auto lane = [&](const D2& v) { return l == 0 ? v.lane0() : v.lane1(); };
                ASSERT_EQ(bits(f.fnx), bits(lane(f2.fnx)));
                ASSERT_EQ(bits(f.fny), bits(lane(f2.fny)));
                ASSERT_EQ(bits(f.ftx), bits(lane(f2.ftx)));
                ASSERT_EQ(bits(f.fty), bits(lane(f2.fty)));
                ASSERT_EQ(bits(f.fx()), bits(lane(f2.fx())));
                ASSERT_EQ(bits(f.fy()), bits(lane(f2.fy())));
                ASSERT_EQ(bits(f.tq), bits(lane(f2.tq)));
                ASSERT_EQ(bits(f.sx), bits(lane(f2.sx)));
                ASSERT_EQ(bits(f.sy), bits(lane(f2.sy)));
                ASSERT_EQ(bits(f.delta), bits(lane(f2.delta)));
                ASSERT_EQ(f.sliding, l == 0 ? lanes::lane0(f2.sliding) : lanes::lane1(f2.sliding));
                (f.sliding ? sliding : sticking) += 1;
            }
        }
    }
    EXPECT_GT(sliding, 10000);
    EXPECT_GT(sticking, 10000);
}

TYPED_TEST(ContactLawTest, DeferredCoulombMarksEverySlidingPairAndOtherwiseEqualsExact) {
    // The pair loop evaluates every pair with the Coulomb limit deferred and evaluates the
    // marked ones again exactly (PairForces::compute_with): a sliding pair must be marked, and
    // an unmarked one must carry the exact evaluation's bits — alone and as a lane of two.
    using L = TypeParam;
    using lanes::D2;
    Rng rng;
    int marked = 0, unmarked = 0;
    for (const auto& prm : parameter_sets<L>()) {
        const L law(prm);
        for (int k = 0; k < 20000; ++k) {
            const LaneCase<2> c(rng, k);
            const auto d2 = law.template force<Coulomb::Deferred>(
                c.two_lanes(), c.two_lanes(c.sx), c.two_lanes(c.sy), c.advance, 1e-3);
            for (int l = 0; l < 2; ++l) {
                const ContactForce f = law.force(c.g[l], c.sx[l], c.sy[l], c.advance, 1e-3);
                const ContactForce d = law.template force<Coulomb::Deferred>(
                    c.g[l], c.sx[l], c.sy[l], c.advance, 1e-3);
                auto lane = [&](const D2& v) { return l == 0 ? v.lane0() : v.lane1(); };
                ASSERT_EQ(d.sliding, l == 0 ? lanes::lane0(d2.sliding) : lanes::lane1(d2.sliding));
                ASSERT_TRUE(d.sliding || !f.sliding) << "a sliding pair left unmarked, " << k;
                if (d.sliding) {
                    ++marked;
                    continue;
                }
                ++unmarked;
                for (const auto& [a, b] : {std::pair{f.fnx, d.fnx},
                                           {f.fny, d.fny},
                                           {f.ftx, d.ftx},
                                           {f.fty, d.fty},
                                           {f.tq, d.tq},
                                           {f.sx, d.sx},
                                           {f.sy, d.sy},
                                           {f.delta, d.delta}})
                    ASSERT_EQ(bits(a), bits(b)) << k;
                ASSERT_EQ(bits(f.fx()), bits(lane(d2.fx())));
                ASSERT_EQ(bits(f.tq), bits(lane(d2.tq)));
                ASSERT_EQ(bits(f.sx), bits(lane(d2.sx)));
            }
        }
    }
    EXPECT_GT(marked, 10000);
    EXPECT_GT(unmarked, 10000);
}

#if defined(GRAINFORK_HAVE_D4)
/// The law on four pairs as lanes::D4, each lane's results out as arrays (compiled for AVX2:
/// called only where the CPU has it).
template <class L>
GRAINFORK_AVX2 __attribute__((flatten)) void force4(const L& law, const ContactGeometry* g,
                                                    const double* sx, const double* sy,
                                                    bool advance, ContactForce* out) {
    using lanes::D4;
    double a[9][4], s0[4], s1[4];
    for (int l = 0; l < 4; ++l) {
        const double v[9] = {g[l].lx,   g[l].ly,  g[l].rsq, g[l].ri,  g[l].rj,
                             g[l].meff, g[l].vrx, g[l].vry, g[l].wsum};
        for (int c = 0; c < 9; ++c) a[c][l] = v[c];
        s0[l] = sx[l];
        s1[l] = sy[l];
    }
    ContactGeometryT<D4> g4;
    g4.lx = D4::load(a[0]);
    g4.ly = D4::load(a[1]);
    g4.rsq = D4::load(a[2]);
    g4.ri = D4::load(a[3]);
    g4.rj = D4::load(a[4]);
    g4.meff = D4::load(a[5]);
    g4.vrx = D4::load(a[6]);
    g4.vry = D4::load(a[7]);
    g4.wsum = D4::load(a[8]);
    const auto f = law.force(g4, D4::load(s0), D4::load(s1), advance, 1e-3);
    double r[9][4];
    f.fnx.store(r[0]);
    f.fny.store(r[1]);
    f.ftx.store(r[2]);
    f.fty.store(r[3]);
    f.tq.store(r[4]);
    f.sx.store(r[5]);
    f.sy.store(r[6]);
    f.delta.store(r[7]);
    const unsigned sliding = lanes::bits(f.sliding);
    for (int l = 0; l < 4; ++l) {
        out[l] = ContactForce{r[0][l], r[1][l], r[2][l], r[3][l],
                              r[4][l], r[5][l], r[6][l], ((sliding >> l) & 1u) != 0,
                              r[7][l]};
    }
}

TYPED_TEST(ContactLawTest, FourLanesEqualTheScalarEvaluationBitwise) {
    // The pair loop's AVX2 path (force<lanes::D4>), on the cases of the two-lane test above.
    if (!avx2_available()) GTEST_SKIP() << "no AVX2 on this CPU";
    using L = TypeParam;
    Rng rng;
    int sliding = 0, sticking = 0;
    for (const auto& prm : parameter_sets<L>()) {
        const L law(prm);
        for (int k = 0; k < 10000; ++k) {
            const LaneCase<4> c(rng, k);
            ContactForce f4[4];
            force4(law, c.g, c.sx, c.sy, c.advance, f4);
            for (int l = 0; l < 4; ++l) {
                const ContactForce f = law.force(c.g[l], c.sx[l], c.sy[l], c.advance, 1e-3);
                ASSERT_EQ(bits(f.fnx), bits(f4[l].fnx));
                ASSERT_EQ(bits(f.fny), bits(f4[l].fny));
                ASSERT_EQ(bits(f.ftx), bits(f4[l].ftx));
                ASSERT_EQ(bits(f.fty), bits(f4[l].fty));
                ASSERT_EQ(bits(f.tq), bits(f4[l].tq));
                ASSERT_EQ(bits(f.sx), bits(f4[l].sx));
                ASSERT_EQ(bits(f.sy), bits(f4[l].sy));
                ASSERT_EQ(bits(f.delta), bits(f4[l].delta));
                ASSERT_EQ(f.sliding, f4[l].sliding);
                (f.sliding ? sliding : sticking) += 1;
            }
        }
    }
    EXPECT_GT(sliding, 10000);
    EXPECT_GT(sticking, 10000);
}
#endif

TYPED_TEST(ContactLawTest, ParametersAreValidatedByTheirTable) {
    using L = TypeParam;
    EXPECT_NO_THROW(validate(typename L::Params{}));  // the defaults are allowed
    for (const auto& e : L::params) {
        typename L::Params p{};
        p.*e.field = e.info.min_open ? e.info.min : e.info.min - 1.0;
        try {
            validate(p, "material.");
            ADD_FAILURE() << e.info.key << " below its range accepted";
        } catch (const Error& err) {
            EXPECT_NE(std::string(err.what()).find(std::string("material.") + e.info.key + " = "),
                      std::string::npos)
                << err.what();
        }
        p.*e.field = std::nan("");
        EXPECT_THROW(validate(p), Error) << e.info.key;
    }
}

TEST(ContactLawRegistry, SchemaIdsOfReleasedLawsNeverChange) {
    // Snapshots and state hashes store these numbers: a released law keeps its id and name.
    ContactLawSpec s;
    ASSERT_TRUE(law_spec_for_schema_id(0, s));
    EXPECT_STREQ(law_name(s), "hertz");
    ASSERT_TRUE(law_spec_for_schema_id(1, s));
    EXPECT_STREQ(law_name(s), "hooke");
    ASSERT_TRUE(law_spec_for_schema_id(2, s));
    EXPECT_STREQ(law_name(s), "hertz-tsuji");
    EXPECT_FALSE(law_spec_for_schema_id(9999, s));
    EXPECT_STREQ(law_name(ContactLawSpec{}), "hertz");  // the default is the paper's law
    EXPECT_THROW(law_spec("lj", "material.law"), Error);
}

}  // namespace
}  // namespace grainfork
