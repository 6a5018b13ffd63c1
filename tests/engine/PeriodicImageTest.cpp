// Periodic images (MODEL.md §5): shifting grains by lattice vectors of the (tilted) cell, or
// describing the same lattice by the flipped cell, changes no force.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "TestPackings.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {
namespace {

// Tolerance of the force comparisons. A lattice shift moves a coordinate by up to ~5 L ≈ 60 and
// back (wrap), so a position can change by a few ulp of 60, ~1e-14. Forces respond with
// |dF/dl| ≲ K_N·1.5·h ≈ 0.3 while the forces themselves are ~1e-3…1e-2, so the change is
// ≲ 1e-11 of the largest force (measured: ≤ 1.4e-12). 1e-10 leaves a factor 10 over the
// estimate and catches any wrong image (which would change a force by O(1) of itself).
constexpr double kTol = 1e-10;

State frictional_state(double strain, std::uint64_t seed) {
    test::PackingSpec spec;
    spec.n = 144;
    spec.seed = seed;
    State s = test::dense_packing(spec);
    if (strain > 0.0) s = test::shear_to(std::move(s), strain);
    // friction on, and 300 steps of it to load the tangential springs: the comparisons cover
    // tangential forces (spring and damping) and torques too
    test::set_law(s, test::paper_params());
    s.dynamics.dt = 5e-3;
    Simulation sim(std::move(s));
    if (!sim.run(300)) throw std::runtime_error("frictional_state failed");
    State out = sim.state();
    out.forces_valid = false;
    return out;
}

double max_abs(const std::vector<double>& v) {
    double m = 0.0;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
}

void expect_forces_close(const State& a, const State& b, double tol) {
    const Particles& pa = a.particles;
    const Particles& pb = b.particles;
    ASSERT_EQ(pa.size(), pb.size());
    const auto ib = test::index_by_id(pb);
    const double fscale = std::max(max_abs(pa.fx), max_abs(pa.fy));
    const double tscale = max_abs(pa.torque);
    ASSERT_GT(fscale, 0.0);
    ASSERT_GT(tscale, 0.0) << "no torques: the tangential part is not being tested";
    int bad = 0;
    double worst = 0.0;
    for (std::size_t k = 0; k < pa.size() && bad < 10; ++k) {
        const std::size_t q = ib[pa.id[k]];
        worst = std::max({worst, std::abs(pa.fx[k] - pb.fx[q]) / fscale,
                          std::abs(pa.fy[k] - pb.fy[q]) / fscale,
                          std::abs(pa.torque[k] - pb.torque[q]) / tscale});
        const bool ok = std::abs(pa.fx[k] - pb.fx[q]) <= tol * fscale &&
                        std::abs(pa.fy[k] - pb.fy[q]) <= tol * fscale &&
                        std::abs(pa.torque[k] - pb.torque[q]) <= tol * tscale;
        if (!ok) {
            ++bad;
            ADD_FAILURE() << "id " << pa.id[k] << ": F = (" << pa.fx[k] << ", " << pa.fy[k]
                          << "), T = " << pa.torque[k] << " vs F = (" << pb.fx[q] << ", "
                          << pb.fy[q] << "), T = " << pb.torque[q];
        }
    }
    test::report("max_force_change_over_max_force", worst);
    ASSERT_EQ(a.contacts.size(), b.contacts.size());
    for (std::size_t k = 0; k < a.contacts.size(); ++k) {
        EXPECT_EQ(a.contacts[k].lo, b.contacts[k].lo);
        EXPECT_EQ(a.contacts[k].hi, b.contacts[k].hi);
    }
}

std::string tilt_case_name(std::size_t k) {
    const char* names[] = {"square", "tilted", "flipped"};
    return names[k];
}

class LatticeShift : public ::testing::TestWithParam<double> {};

TEST_P(LatticeShift, ForcesUnchanged) {
    const double strain = GetParam();
    const State s = frictional_state(strain, 21);
    Simulation ref(s);
    State shifted = s;
    const Box& b = shifted.box;
    const Philox rng(3, 0x6c61u);
    Particles& p = shifted.particles;
    for (std::size_t k = 0; k < p.size(); ++k) {
        // x += n a + m b with a = (lx, 0), b = (xy, ly), n, m in {−3, …, 3}
        const double n = std::floor(test::uniform(rng, p.id[k], 0, -3.0, 4.0));
        const double m = std::floor(test::uniform(rng, p.id[k], 1, -3.0, 4.0));
        p.x[k] += n * b.lx + m * b.xy;
        p.y[k] += m * b.ly;
    }
    shifted.forces_valid = false;
    Simulation moved(std::move(shifted));  // wraps into the primary cell
    if (strain > 0.0) {
        EXPECT_NE(ref.state().box.xy, 0.0);
    }
    expect_forces_close(ref.state(), moved.state(), kTol);
    // a rigid translation of everything by an arbitrary vector is not a lattice shift but must
    // not change forces either
    State translated = s;
    for (std::size_t k = 0; k < translated.particles.size(); ++k) {
        translated.particles.x[k] += 0.37 * b.lx;
        translated.particles.y[k] += 0.61 * b.ly;
    }
    translated.forces_valid = false;
    Simulation trans(std::move(translated));
    expect_forces_close(ref.state(), trans.state(), kTol);
}

// 0: square cell; 0.3: tilted cell; 0.7: the engine flipped the cell at strain 0.5, so the
// packing now lives in a cell of negative tilt.
INSTANTIATE_TEST_SUITE_P(Tilt, LatticeShift, ::testing::Values(0.0, 0.3, 0.7),
                         [](const auto& info) { return tilt_case_name(info.index); });

/// The packing remapped affinely to a cell with tilt exactly +L_x/2 (the largest allowed).
State at_half_tilt() {
    State s = frictional_state(0.47, 22);
    Box to = s.box;
    to.xy = 0.5 * to.lx;
    for (std::size_t k = 0; k < s.particles.size(); ++k)
        s.box.remap(to, s.particles.x[k], s.particles.y[k]);
    s.box = to;
    s.forces_valid = false;
    return s;
}

TEST(Flip, FlippedCellGivesSameForces) {
    const State a = at_half_tilt();
    State b = a;
    b.box = a.box.flipped();  // tilt −L_x/2: the same lattice
    ASSERT_EQ(b.box.xy, -0.5 * b.box.lx);
    Simulation sa(a), sb(b);
    expect_forces_close(sa.state(), sb.state(), kTol);
}

TEST(Flip, RunThroughFlipMatchesRunWithoutFlip) {
    // Shear from tilt +L_x/2: the first step's deformation pushes |xy| past L_x/2 and the engine
    // flips the cell. The same shear from the flipped description (tilt −L_x/2) never flips.
    // Both trajectories must agree. After 300 steps (0.42 τ) rounding differences ~1e-15 have
    // not grown noticeably (collision times here are ~10 τ), so positions agree to 1e-11 and
    // forces to kTol.
    State a = at_half_tilt();
    State b = a;
    b.box = a.box.flipped();
    for (State* s : {&a, &b}) {
        s->dynamics.dt = 1.4e-3;
        s->dynamics.deformation.xy = AxisDrive::with_rate(0.05);
    }
    Simulation sa(std::move(a)), sb(std::move(b));
    ASSERT_TRUE(sa.run(300));
    ASSERT_TRUE(sb.run(300));
    const State& ra = sa.state();
    const State& rb = sb.state();
    EXPECT_LT(ra.box.xy, 0.0) << "run A should have flipped";
    EXPECT_NEAR(ra.box.xy, rb.box.xy, 1e-12 * ra.box.lx);
    EXPECT_NEAR(ra.strain, rb.strain, 1e-12);
    const auto ib = test::index_by_id(rb.particles);
    for (std::size_t k = 0; k < ra.particles.size(); ++k) {
        const std::size_t q = ib[ra.particles.id[k]];
        double dx = ra.particles.x[k] - rb.particles.x[q];
        double dy = ra.particles.y[k] - rb.particles.y[q];
        rb.box.minimum_image(dx, dy);
        EXPECT_LT(std::hypot(dx, dy), 1e-11) << "id " << ra.particles.id[k];
    }
    expect_forces_close(ra, rb, kTol);
    EXPECT_GT(ra.contacts.size(), ra.particles.size());
}

}  // namespace
}  // namespace grainfork

namespace grainfork {
namespace {

// Box::minimum_image rounds with round_half_away instead of the libm call; it must be std::round
// bit for bit (sign of zero, halves, huge values, NaN), or results would change.
TEST(RoundHalfAway, BitwiseEqualsStdRound) {
    std::vector<double> v = {0.0,
                             -0.0,
                             0.5,
                             -0.5,
                             1.5,
                             -1.5,
                             2.5,
                             -2.5,
                             0.49999999999999994,
                             -0.49999999999999994,
                             4503599627370495.5,
                             -4503599627370495.5,
                             4503599627370496.0,
                             9007199254740993.0,
                             1e300,
                             -1e300,
                             5e-324,
                             -5e-324,
                             -0.3,
                             0.3,
                             std::numeric_limits<double>::infinity(),
                             -std::numeric_limits<double>::infinity()};
    std::uint64_t s = 88172645463325252ull;  // xorshift64: raw bit patterns of every magnitude
    for (int k = 0; k < 200000; ++k) {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        v.push_back(std::bit_cast<double>(s));
        v.push_back(static_cast<double>(static_cast<std::int64_t>(s % 4001) - 2000) * 0.25);
    }
    for (double x : v)
        ASSERT_EQ(std::bit_cast<std::uint64_t>(round_half_away(x)),
                  std::bit_cast<std::uint64_t>(std::round(x)))
            << x;
    EXPECT_TRUE(std::isnan(round_half_away(std::numeric_limits<double>::quiet_NaN())));
}

using test::Uniform;

// Box::minimum_image skips the divisions when |d| < L/4; it must give the bits of the plain
// formula d −= round(d/L)·L everywhere, signed zeros and the L/4 and L/2 borders included.
TEST(MinimumImage, FastPathBitwiseEqualsPlainFormula) {
    auto plain = [](const Box& b, double& dx, double& dy) {
        const double ny = std::round(dy / b.ly);
        dy -= ny * b.ly;
        dx -= ny * b.xy;
        dx -= std::round(dx / b.lx) * b.lx;
    };
    Uniform uniform{0x9E3779B97F4A7C15ull};
    for (const Box b : {Box{12.0, 9.5, 0.0}, Box{12.0, 9.5, -6.0}, Box{7.25, 30.0, 3.1}}) {
        std::vector<double> special = {0.0, -0.0, 0.25, -0.25, 0.5, -0.5, 1e-300, -1e-300};
        for (int k = 0; k < 400000; ++k) {
            double dx, dy;
            if (k < 64) {  // borders and signed zeros, in units of the cell lengths
                dx = special[k % 8] * b.lx;
                dy = special[(k / 8) % 8] * b.ly;
                if (k % 3 == 0) dx = std::nextafter(dx, 1e9);
                if (k % 5 == 0) dy = std::nextafter(dy, -1e9);
            } else {
                dx = (uniform() - 0.5) * 2.2 * b.lx;
                dy = (uniform() - 0.5) * 2.2 * b.ly;
            }
            double ax = dx, ay = dy, px = dx, py = dy;
            b.minimum_image(ax, ay);
            plain(b, px, py);
            ASSERT_EQ(std::bit_cast<std::uint64_t>(ax), std::bit_cast<std::uint64_t>(px))
                << dx << " " << dy;
            ASSERT_EQ(std::bit_cast<std::uint64_t>(ay), std::bit_cast<std::uint64_t>(py))
                << dx << " " << dy;
        }
    }
}

// Box::Wrap recognises positions well inside the cell without wrap()'s divisions; it must give
// wrap()'s bits everywhere: inside, outside by up to a cell, and within a few ulps of every
// edge (where its margin sends the position to wrap() itself), tilted cells included.
TEST(Wrap, FastPathBitwiseEqualsWrap) {
    Uniform uniform{0xD1B54A32D192ED03ull};
    std::uint64_t fast = 0;
    for (const Box b : {Box{12.0, 9.5, 0.0}, Box{12.0, 9.5, -6.0}, Box{7.25, 30.0, 3.1},
                        Box{101.3, 99.7, 50.6}}) {
        const Box::Wrap wrap = b.wrapper();
        for (int k = 0; k < 400000; ++k) {
            double sx = (uniform() - 0.5) * 3.0 + 0.5, sy = (uniform() - 0.5) * 3.0 + 0.5;
            if (k % 4 == 0) sx = std::round(sx);  // on an edge s_x = 0 or 1, then nudged
            if (k % 8 == 1) sy = std::round(sy);
            double x = b.lx * sx + b.xy * sy, y = b.ly * sy;
            for (int u = static_cast<int>(uniform() * 6.0) - 3; u != 0; u += u > 0 ? -1 : 1) {
                x = std::nextafter(x, u > 0 ? 1e9 : -1e9);
                if (k % 8 == 1) y = std::nextafter(y, u > 0 ? 1e9 : -1e9);
            }
            double ax = x, ay = y, px = x, py = y;
            wrap(ax, ay);
            b.wrap(px, py);
            fast += ax == x && ay == y;
            ASSERT_EQ(std::bit_cast<std::uint64_t>(ax), std::bit_cast<std::uint64_t>(px))
                << x << " " << y;
            ASSERT_EQ(std::bit_cast<std::uint64_t>(ay), std::bit_cast<std::uint64_t>(py))
                << x << " " << y;
        }
    }
    EXPECT_GT(fast, 100000u);  // the inside positions were there (left as they are)
}

// Box::Remap takes the two cells' ratios once; a point moves with the bits of the formula
// written out per point (x += Δxy s_y + (L_x'/L_x − 1)(x − xy s_y), y += (L_y'/L_y − 1) y).
TEST(Remap, PreparedMapBitwiseEqualsFormulaPerPoint) {
    auto plain = [](const Box& from, const Box& to, double& x, double& y) {
        const double sy = y / from.ly;
        const double xr = x - from.xy * sy;
        x += (to.xy - from.xy) * sy;
        if (to.lx != from.lx) x += (to.lx / from.lx - 1.0) * xr;
        if (to.ly != from.ly) y += (to.ly / from.ly - 1.0) * y;
    };
    Uniform uniform{0x2545F4914F6CDD1Dull};
    const Box from{12.0, 9.5, -2.0};
    for (const Box to : {Box{12.0, 9.5, -1.999}, Box{12.0, 9.5000001, -2.0},
                         Box{12.0000003, 9.4999, -2.0001}, from}) {
        const Box::Remap map = from.remap_to(to);
        for (int k = 0; k < 100000; ++k) {
            const double x0 = (uniform() - 0.2) * 1.4 * from.lx, y0 = uniform() * from.ly;
            double ax = x0, ay = y0, px = x0, py = y0;
            map(ax, ay);
            plain(from, to, px, py);
            ASSERT_EQ(std::bit_cast<std::uint64_t>(ax), std::bit_cast<std::uint64_t>(px));
            ASSERT_EQ(std::bit_cast<std::uint64_t>(ay), std::bit_cast<std::uint64_t>(py));
        }
    }
}

}  // namespace
}  // namespace grainfork
