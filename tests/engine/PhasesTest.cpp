// The phases of a step, each alone (docs/architecture.md, "The phases of a step"):
// - BoxControl against the closed-form σ_yy feedback step, the tilt rate, the strain and box
//   rate bookkeeping, and a flip (with an oscillating tilt's reference moved along);
// - PairForces and ObservablesCompute on a frictional sheared packing against an O(N²)
//   evaluation written here: every pair by brute force through the law, per-grain sums, stress,
//   contacts, sliding contacts, rattlers, packing fraction, energies.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <utility>
#include <vector>

#include "TestPackings.hpp"
#include "engine/BoxControl.hpp"
#include "engine/ObservablesCompute.hpp"
#include "engine/PairForces.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {
namespace {

// ---- BoxControl ------------------------------------------------------------------------------

State box_state() {
    State s;
    s.box = Box{10.0, 12.0, 1.5};
    s.time = 3.0;
    s.strain = 0.125;
    s.dynamics.dt = 2e-3;
    return s;
}

TEST(BoxControl, StressFeedbackOnLyAndTiltRateAreOneStepOfTheirFormulas) {
    State s = box_state();
    const double target = 1e-4, t_p = 2.0, b_ref = 1e-2, rate = 3e-2, dt = s.dynamics.dt;
    s.dynamics.deformation.y = AxisDrive::stress(target, StressComponent::YY, t_p, b_ref);
    s.dynamics.deformation.xy = AxisDrive::with_rate(rate);
    const StressSample sigma{5e-5, 2.5e-4};  // σ_yy above the target: L_y grows
    const BoxControl::Step st = BoxControl::advance(s, sigma);
    // L_y ← L_y (1 − (Δt/t_p)(σ_t − σ_yy)/B_ref); xy ← xy + γ̇ L_y Δt with the old L_y
    const double ly = 12.0 * (1.0 - (dt / t_p) * (target - 2.5e-4) / b_ref);
    const double xy = 1.5 + rate * 12.0 * dt;
    EXPECT_NEAR(s.box.ly, ly, 1e-15 * ly);
    EXPECT_GT(s.box.ly, 12.0);
    EXPECT_EQ(s.box.lx, 10.0);
    EXPECT_NEAR(s.box.xy, xy, 1e-15);
    EXPECT_NEAR(s.strain, 0.125 + rate * dt, 1e-15);  // γ += Δxy / L_y(old)
    EXPECT_EQ(s.box_rate.lx, 0.0);
    EXPECT_NEAR(s.box_rate.ly, (ly - 12.0) / dt, 1e-9 * std::abs(ly - 12.0) / dt);
    EXPECT_NEAR(s.box_rate.xy, rate * 12.0, 1e-12);
    ASSERT_TRUE(st.moved);
    EXPECT_FALSE(st.flipped);
    EXPECT_EQ(st.from, (Box{10.0, 12.0, 1.5}));
    EXPECT_EQ(st.to, s.box);
    EXPECT_EQ(s.time, 3.0);  // the caller's
    // a grain moves affinely: fractional coordinates are kept
    double x = 4.0, y = 6.0;
    st.remap(x, y);
    EXPECT_NEAR(y / s.box.ly, 0.5, 1e-15);
    EXPECT_NEAR((x - s.box.xy * y / s.box.ly) / s.box.lx, (4.0 - 1.5 * 0.5) / 10.0, 1e-15);
}

TEST(BoxControl, FixedDeformationOnlyZeroesTheBoxRate) {
    State s = box_state();
    s.box_rate = Box{1.0, 2.0, 3.0};
    const BoxControl::Step st = BoxControl::advance(s, StressSample{1.0, 1.0});
    EXPECT_FALSE(st.moved);
    EXPECT_EQ(s.box, (Box{10.0, 12.0, 1.5}));
    EXPECT_EQ(s.box_rate, (Box{0.0, 0.0, 0.0}));
    EXPECT_EQ(s.strain, 0.125);
}

TEST(BoxControl, TheNormalStressesSummedAreTheOnesTheLengthDrivesRead) {
    auto needs = [](AxisDrive x, AxisDrive y) {
        Deformation d;
        d.x = x;
        d.y = y;
        d.xy = AxisDrive::with_rate(1e-4);
        const Deformation::NormalStressNeeds n = d.normal_stress_needs();
        return std::pair{n.xx, n.yy};
    };
    using C = StressComponent;
    const AxisDrive yy = AxisDrive::stress(1e-4, C::YY, 2.0, 1e-2);
    const AxisDrive xx = AxisDrive::stress(1e-4, C::XX, 2.0, 1e-2);
    const AxisDrive p = AxisDrive::stress(1e-4, C::Pressure, 2.0, 1e-2);
    EXPECT_EQ(needs(AxisDrive::fixed(), yy), std::pair(false, true));  // the paper's shear
    EXPECT_EQ(needs(xx, AxisDrive::fixed()), std::pair(true, false));
    EXPECT_EQ(needs(xx, yy), std::pair(true, true));
    EXPECT_EQ(needs(p, p), std::pair(true, true));  // isotropic pressure control
    EXPECT_EQ(needs(AxisDrive::fixed(), p), std::pair(true, true));
    EXPECT_EQ(needs(AxisDrive::with_rate(-1e-3), AxisDrive::fixed()), std::pair(false, false));
}

TEST(BoxControl, FlipReducesTheTiltByLxAndKeepsTheStrainAndTheGrains) {
    State s = box_state();
    s.box.xy = 4.99;
    const double rate = 1.0;  // Δxy = 1 · 12 · 2e-3 = 0.024: past L_x/2 = 5
    s.dynamics.deformation.xy = AxisDrive::with_rate(rate);
    const BoxControl::Step st = BoxControl::advance(s, {});
    ASSERT_TRUE(st.flipped);
    EXPECT_NEAR(st.to.xy, 5.014, 1e-12);
    EXPECT_NEAR(s.box.xy, 5.014 - 10.0, 1e-12);
    EXPECT_EQ(s.box, st.flip_to);
    EXPECT_NEAR(s.strain, 0.125 + rate * s.dynamics.dt, 1e-15);  // the flip changes no strain
    EXPECT_NEAR(s.box_rate.xy, rate * 12.0, 1e-12);
    // the remapped grain is the unflipped one, moved by a lattice vector and inside the cell
    double x = 9.9, y = 11.0, xu = x, yu = y;
    st.remap(x, y);
    st.from.remap(st.to, xu, yu);
    EXPECT_EQ(y, yu);
    const double shift = (xu - x) / 10.0;
    EXPECT_NEAR(shift, std::round(shift), 1e-12);
    const double fx = (x - s.box.xy * y / s.box.ly) / s.box.lx;
    EXPECT_GE(fx, 0.0);
    EXPECT_LT(fx, 1.0);
}

TEST(BoxControl, FlipMovesAnOscillatingTiltsReferenceWithIt) {
    // xy = ref + A L_y sin(2π(t − t0)/T) crosses L_x/2: the flip moves the reference by −L_x, so
    // the tilt keeps following the same oscillation in the flipped cell, one L_x lower.
    State s = box_state();
    const double A = 0.05, T = 0.1, t0 = s.time, ref = 4.9;
    s.box.xy = ref;
    s.dynamics.deformation.xy = AxisDrive::oscillate(ref, A, T, t0);
    int flips = 0;
    for (int k = 0; k < 20; ++k) {
        flips += BoxControl::advance(s, {}).flipped ? 1 : 0;
        s.time += s.dynamics.dt;
        const double want = ref + A * 12.0 * std::sin(2.0 * std::numbers::pi * (s.time - t0) / T);
        EXPECT_NEAR(s.box.xy, want - 10.0 * flips, 1e-12) << k;
        EXPECT_LE(std::abs(s.box.xy), 5.0) << k;
    }
    EXPECT_EQ(flips, 1);
    EXPECT_NEAR(s.dynamics.deformation.xy.ref, ref - 10.0, 1e-12);
}

// ---- PairForces and ObservablesCompute against O(N²) --------------------------------------

/// A dense frictional packing sheared a little (loaded springs, some sliding contacts), with
/// random velocities and spins so that damping and the kinetic stress are exercised.
State frictional_state() {
    test::PackingSpec spec;
    spec.n = 150;
    spec.seed = 5;
    State s = test::shear_to(test::dense_packing(spec), 0.03);
    test::PaperParams p = test::paper_params();
    p.mu = 0.2;
    test::set_law(s, p);
    s.dynamics.dt = 1.4e-3;
    s.dynamics.deformation.xy = AxisDrive::with_rate(0.05);
    Simulation sim(std::move(s));
    EXPECT_TRUE(sim.run(300));
    State out = sim.state();
    std::uint64_t r = 99;
    for (std::size_t k = 0; k < out.particles.size(); ++k) {
        r = r * 6364136223846793005ull + 1442695040888963407ull;
        out.particles.vx[k] += 1e-3 * (static_cast<double>(r >> 11) * 0x1.0p-53 - 0.5);
        out.particles.omega[k] += 1e-2 * (static_cast<double>(r >> 13) * 0x1.0p-51 - 0.5);
    }
    return out;
}

/// The brute-force evaluation: every pair i < j (by storage index) through the law, with the
/// spring from the state's history, as the run-start evaluation (advance = false).
struct BruteForce {
    std::vector<double> fx, fy, tq;
    double wxx = 0, wyy = 0, wxy = 0, wyx = 0, energy = 0;
    std::uint64_t contacts = 0, sliding = 0;
    std::vector<std::vector<std::size_t>> partners;
};

BruteForce brute_force(const State& s, const HertzHistory& law) {
    const Particles& p = s.particles;
    const std::size_t n = p.size();
    std::map<std::pair<std::uint64_t, std::uint64_t>, ContactRecord> hist;
    for (const ContactRecord& c : s.contacts) hist[{c.lo, c.hi}] = c;
    BruteForce b;
    b.fx.assign(n, 0.0);
    b.fy.assign(n, 0.0);
    b.tq.assign(n, 0.0);
    b.partners.resize(n);
    for (std::size_t a = 0; a < n; ++a)
        for (std::size_t c = a + 1; c < n; ++c) {
            const bool a_lo = p.id[a] < p.id[c];
            const std::size_t i = a_lo ? a : c, j = a_lo ? c : a;
            ContactGeometry g{};
            g.lx = p.x[i] - p.x[j];
            g.ly = p.y[i] - p.y[j];
            s.box.minimum_image(g.lx, g.ly);
            g.rsq = g.lx * g.lx + g.ly * g.ly;
            g.ri = p.radius[i];
            g.rj = p.radius[j];
            if (g.rsq >= (g.ri + g.rj) * (g.ri + g.rj)) continue;
            g.meff = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
            g.vrx = p.vx[i] - p.vx[j];
            g.vry = p.vy[i] - p.vy[j];
            g.wsum = g.ri * p.omega[i] + g.rj * p.omega[j];
            const auto it = hist.find({p.id[i], p.id[j]});
            const double sx = it == hist.end() ? 0.0 : it->second.sx;
            const double sy = it == hist.end() ? 0.0 : it->second.sy;
            const ContactForce f = law.force(g, sx, sy, false, s.dynamics.dt);
            b.fx[i] += f.fx();
            b.fy[i] += f.fy();
            b.fx[j] -= f.fx();
            b.fy[j] -= f.fy();
            b.tq[i] += g.ri * f.tq;
            b.tq[j] += g.rj * f.tq;
            b.wxx += g.lx * f.fx();
            b.wyy += g.ly * f.fy();
            b.wxy += g.lx * f.fy();
            b.wyx += g.ly * f.fx();
            b.energy += law.normal_energy(f.delta, g.ri, g.rj);
            ++b.contacts;
            b.sliding += f.sliding ? 1 : 0;
            b.partners[i].push_back(j);
            b.partners[j].push_back(i);
        }
    return b;
}

/// Rattlers by brute force: repeatedly remove every grain with fewer than 2 remaining contacts.
std::pair<std::uint64_t, double> rattlers(const BruteForce& b) {
    const std::size_t n = b.partners.size();
    std::vector<bool> gone(n, false);
    for (bool changed = true; changed;) {
        changed = false;
        for (std::size_t q = 0; q < n; ++q) {
            if (gone[q]) continue;
            std::size_t deg = 0;
            for (std::size_t o : b.partners[q]) deg += gone[o] ? 0 : 1;
            if (deg < 2) gone[q] = changed = true;
        }
    }
    std::uint64_t kept = 0, ends = 0;
    for (std::size_t q = 0; q < n; ++q) {
        if (gone[q]) continue;
        ++kept;
        for (std::size_t o : b.partners[q]) ends += gone[o] ? 0 : 1;
    }
    return {n - kept, kept ? static_cast<double>(ends) / static_cast<double>(kept) : 0.0};
}

// The distance pass four pairs at a time (AVX2) and the contact law four (or with the AVX-512VL
// registers) against two at a time (SSE2), pair by pair: a square lattice of touching grains
// whose first row and column sit at y = ∓0 and x = ∓0 (branch vectors of −0 and +0), pairs
// across every edge of a tilted cell (minimum_image's full path), and contacts that open (their
// springs deleted, or remembered under keep_memory): the same records, flags and verdicts.
TEST(PairForces, LaneWidthsGiveTheSameRecords) {
    if (!avx2_available()) GTEST_SKIP() << "no AVX2 on this CPU: only the SSE2 lanes run";
    const int side = 13;  // 169 grains, 338 pairs
    const Box box{13.0, 13.0, 2.5};
    test::Uniform u{0x510E527FADE682D1ull};
    Particles p;
    for (int r = 0; r < side; ++r)
        for (int c = 0; c < side; ++c) {
            const std::uint64_t id = static_cast<std::uint64_t>(r * side + c);
            const bool exact = r == 0 || c == 0;
            double x = c + 2.5 * r / 13.0 + (exact ? 0.0 : 0.01 * (u() - 0.5));
            double y = r + (exact ? 0.0 : 0.01 * (u() - 0.5));
            if (c == 0 && r == 0) x = 0.0;
            if (c == 0 && id % 2 == 1) x = -0.0;
            if (r == 0 && id % 2 == 1) y = -0.0;
            p.add(id, 0.51, x, y);
            p.vx.back() = u() - 0.5;
            p.vy.back() = u() - 0.5;
            p.omega.back() = u() - 0.5;
        }
    std::vector<std::uint32_t> by_id(p.size());
    for (std::uint32_t k = 0; k < by_id.size(); ++k) by_id[k] = k;
    NeighborList list(0.3, NeighborSearch::BruteForce);
    list.build(p, box, by_id);
    const ContactLaw law = make_law(HertzHistory::Params{});
    std::vector<LaneWidth> widths = {LaneWidth::Sse2, LaneWidth::Avx2};
    if (avx512vl_available()) widths.push_back(LaneWidth::Avx512vl);
    std::vector<PairForces> pairs(widths.size());
    for (std::size_t w = 0; w < widths.size(); ++w) {
        pairs[w].set_lanes(widths[w]);
        pairs[w].fit_team();
        pairs[w].rebuild(list, p, {});
    }
    std::size_t touching = 0, apart = 0;
    for (int round = 0; round < 4; ++round) {
        if (round == 2)  // grain 100 leaves its four partners
            for (double* c : {&p.x[100], &p.y[100]}) *c += 0.1;
        PairForces::Setup setup{box,  Box{0.0, 0.0, 0.0}, 1e-3, 0.5, false, round > 0, true,
                                true, round == 3};
        std::vector<std::size_t> bad;
        for (PairForces& pf : pairs) bad.push_back(pf.compute(law, p, setup));
        for (std::size_t w = 1; w < widths.size(); ++w) {
            EXPECT_EQ(bad[w], bad[0]) << lanes_name(widths[w]);
            for (std::size_t k = 0; k < pairs[0].size(); ++k) {
                const PairForces::PairForce &a = pairs[0].force(k), &b = pairs[w].force(k);
                const PairForces::Branch &la = pairs[0].branch(k), &lb = pairs[w].branch(k);
                for (auto [va, vb] : {std::pair{a.fx, b.fx},
                                      {a.fy, b.fy},
                                      {a.tq, b.tq},
                                      {la.lx, lb.lx},
                                      {la.ly, lb.ly}})
                    ASSERT_TRUE(test::same_bits(va, vb))
                        << lanes_name(widths[w]) << " round " << round << " pair " << k;
                ASSERT_EQ(pairs[0].touching(k), pairs[w].touching(k));
                ASSERT_EQ(pairs[0].sliding(k), pairs[w].sliding(k));
                ASSERT_TRUE(test::same_bits(pairs[0].tally_yy()[k], pairs[w].tally_yy()[k]));
            }
            EXPECT_EQ(pairs[0].history(list, p), pairs[w].history(list, p));
        }
        for (std::size_t k = 0; k < pairs[0].size(); ++k) {
            touching += pairs[0].touching(k);
            apart += round >= 2 && !(pairs[0].force(k).fx != 0.0);
        }
    }
    // the cases were there: −0 before the minimum image (which makes it +0), pairs across the
    // edges, opened contacts
    std::size_t neg_zero = 0, across = 0;
    for (std::size_t k = 0; k < pairs[0].size(); ++k) {
        const auto& d = pairs[0].pair(k);
        const double dx = p.x[d.i] - p.x[d.j], dy = p.y[d.i] - p.y[d.j];
        neg_zero += (dx == 0.0 && std::signbit(dx)) || (dy == 0.0 && std::signbit(dy));
        across += std::abs(p.x[d.i] - p.x[d.j]) > 6.0 || std::abs(p.y[d.i] - p.y[d.j]) > 6.0;
    }
    EXPECT_GT(neg_zero, 0u);
    EXPECT_GT(across, 20u);
    EXPECT_GT(touching, 1000u);
    EXPECT_GT(apart, 0u);
}

TEST(PairForces, TheBlowUpReportedIsTheLowestOffendingPairInEveryLaneWidth) {
    // compute() returns the lowest pair whose overlap exceeds the allowed fraction of the
    // smaller radius or whose force is not finite: checked against a search over the pairs
    // written here, for overlaps alone, a sliding offender (its Coulomb limit is deferred and
    // evaluated again: the test must be the second evaluation's) and a NaN velocity.
    const int side = 12;  // 144 grains on a unit lattice, radius 0.51: every neighbor overlaps
    const Box box{12.0, 12.0, 0.0};
    Particles p;
    for (int r = 0; r < side; ++r)
        for (int c = 0; c < side; ++c) p.add(static_cast<std::uint64_t>(r * side + c), 0.51, c, r);
    std::vector<std::uint32_t> by_id(p.size());
    for (std::uint32_t k = 0; k < by_id.size(); ++k) by_id[k] = k;
    NeighborList list(0.3, NeighborSearch::BruteForce);
    list.build(p, box, by_id);
    const ContactLaw law = make_law(HertzHistory::Params{});
    const double frac = 0.1;  // the lattice's overlap is 0.02, within 0.1 × 0.51
    std::vector<LaneWidth> widths = {LaneWidth::Sse2};
    if (avx2_available()) widths.push_back(LaneWidth::Avx2);
    if (avx512vl_available()) widths.push_back(LaneWidth::Avx512vl);
    // the oracle: the lowest touching pair beyond the limit or with a non-finite velocity
    auto expected = [&](const PairForces& pf) {
        for (std::size_t k = 0; k < pf.size(); ++k) {
            const auto& d = pf.pair(k);
            double lx = p.x[d.i] - p.x[d.j], ly = p.y[d.i] - p.y[d.j];
            box.minimum_image(lx, ly);
            const double r = std::sqrt(lx * lx + ly * ly);
            if (!(r < 1.02)) continue;
            const bool finite = std::isfinite(p.vx[d.i] + p.vx[d.j]);
            if (1.02 - r > frac * 0.51 || !finite) return k;
        }
        return kNone;
    };
    std::size_t reported = 0, sliding_offender = 0;
    for (int round = 0; round < 4; ++round) {
        if (round == 1) p.x[100] -= 0.07;    // overlaps 99 by 0.09
        if (round == 1) p.x[40] -= 0.07;     // and 40 overlaps 39
        if (round == 2) p.omega[40] = 50.0;  // which now slides
        if (round == 3) p.vx[17] = std::nan("");
        for (LaneWidth w : widths) {
            PairForces pf;
            pf.set_lanes(w);
            pf.fit_team();
            pf.rebuild(list, p, {});
            const PairForces::Setup setup{box,  Box{0.0, 0.0, 0.0}, 1e-3, frac, false, true, false,
                                          false};
            const std::size_t bad = pf.compute(law, p, setup);
            EXPECT_EQ(bad, expected(pf)) << lanes_name(w) << " round " << round;
            reported += bad != kNone;
            if (round == 2 && bad != kNone) sliding_offender += pf.sliding(bad);
        }
    }
    EXPECT_EQ(reported, 3 * widths.size());
    EXPECT_EQ(sliding_offender, widths.size()) << "the offender of round 2 should slide";
}

TEST(PairForcesAndObservables, MatchAnOrderNSquaredEvaluation) {
    const State s = frictional_state();
    const Particles& p = s.particles;
    const std::size_t n = p.size();
    const HertzHistory law(std::get<HertzHistory::Params>(s.dynamics.law));
    // the phases alone, on the state's own storage order, outside a parallel region
    std::vector<std::uint32_t> by_id(n);
    for (std::size_t k = 0; k < n; ++k) by_id[k] = static_cast<std::uint32_t>(k);
    std::sort(by_id.begin(), by_id.end(),
              [&](std::uint32_t a, std::uint32_t b) { return p.id[a] < p.id[b]; });
    NeighborList list(0.3, NeighborSearch::Cells);
    list.build(p, s.box, by_id);
    PairForces pairs;
    pairs.fit_team();
    pairs.rebuild(list, p, s.contacts);
    EXPECT_EQ(pairs.history(list, p), s.contacts);  // every record of the state is in range
    const PairForces::Setup setup{s.box, s.box_rate, s.dynamics.dt, 0.5,  false,
                                  false, true,       true,          false};
    ASSERT_EQ(pairs.compute(ContactLaw(law), p, setup), kNone);
    std::vector<double> fx(n), fy(n), tq(n);
    pairs.gather(list, p, [&](std::size_t q, double a, double b, double c) {
        fx[q] = a;
        fy[q] = b;
        tq[q] = c;
    });
    const BruteForce b = brute_force(s, law);
    // Per grain the same terms summed in another order: rounding only.
    double fscale = 0.0;
    for (std::size_t q = 0; q < n; ++q)
        fscale = std::max({fscale, std::abs(b.fx[q]), std::abs(b.fy[q])});
    for (std::size_t q = 0; q < n; ++q) {
        EXPECT_NEAR(fx[q], b.fx[q], 1e-12 * fscale) << q;
        EXPECT_NEAR(fy[q], b.fy[q], 1e-12 * fscale) << q;
        EXPECT_NEAR(tq[q], b.tq[q], 1e-12 * fscale) << q;
    }
    const ObservablesCompute obs(p, pairs, list, by_id, s.box,
                                 ObservablesCompute::grains_area(p, by_id));
    const Observables o = obs.observe();
    const double area = s.box.area();
    double kxx = 0, kyy = 0, kxy = 0, ke = 0, ap = 0;
    for (std::size_t q = 0; q < n; ++q) {
        kxx += p.mass[q] * p.vx[q] * p.vx[q];
        kyy += p.mass[q] * p.vy[q] * p.vy[q];
        kxy += p.mass[q] * p.vx[q] * p.vy[q];
        ke += 0.5 * p.mass[q] * (p.vx[q] * p.vx[q] + p.vy[q] * p.vy[q]) +
              0.5 * p.inertia[q] * p.omega[q] * p.omega[q];
        ap += std::numbers::pi * p.radius[q] * p.radius[q];
    }
    const double sscale = 1e-12 * std::abs(b.wxx + b.wyy) / area;
    EXPECT_NEAR(o.sxx, (kxx + b.wxx) / area, sscale);
    EXPECT_NEAR(o.syy, (kyy + b.wyy) / area, sscale);
    EXPECT_NEAR(o.sxy, (kxy + b.wxy) / area, sscale);
    EXPECT_NEAR(o.syx, (kxy + b.wyx) / area, sscale);
    EXPECT_GT(std::abs(o.sxy - o.syx), 1e3 * sscale);  // friction: an asymmetric stress
    EXPECT_EQ(o.pressure, 0.5 * (o.sxx + o.syy));
    EXPECT_EQ(o.tau, -o.sxy);
    EXPECT_EQ(o.contacts, b.contacts);
    EXPECT_EQ(o.sliding, b.sliding);
    EXPECT_GT(o.sliding, 0u);
    EXPECT_EQ(o.z, 2.0 * static_cast<double>(b.contacts) / static_cast<double>(n));
    const auto [rat, znr] = rattlers(b);
    EXPECT_EQ(o.rattlers, rat);
    EXPECT_GT(o.rattlers, 0u);
    EXPECT_NEAR(o.z_nonrattler, znr, 1e-15);
    EXPECT_NEAR(o.phi, ap / area, 1e-14);
    EXPECT_NEAR(o.ke, ke, 1e-13 * ke);
    EXPECT_NEAR(obs.normal_energy(ContactLaw(law)), b.energy, 1e-12 * b.energy);
    EXPECT_EQ(o.lx, s.box.lx);
    EXPECT_EQ(o.xy, s.box.xy);
    // the controllers' stress is observe()'s bit for bit, also from the stored products
    const StressSample sig = obs.stress();
    EXPECT_EQ(sig.xx, o.sxx);
    EXPECT_EQ(sig.yy, o.syy);
    std::vector<double> kin_xx(n), kin_yy(n);
    for (std::size_t q = 0; q < n; ++q) {
        kin_xx[q] = p.mass[q] * p.vx[q] * p.vx[q];
        kin_yy[q] = p.mass[q] * p.vy[q] * p.vy[q];
    }
    const StressSample tal = obs.stress_from_tally(kin_xx, kin_yy, {true, true});
    EXPECT_EQ(tal.xx, sig.xx);
    EXPECT_EQ(tal.yy, sig.yy);
    EXPECT_TRUE(std::isnan(tal.xy));
    // only what the controller reads is summed: the same bits, the rest NaN
    const StressSample only_yy = obs.stress_from_tally(kin_xx, kin_yy, {false, true});
    EXPECT_EQ(only_yy.yy, sig.yy);
    EXPECT_TRUE(std::isnan(only_yy.xx));
    const StressSample only_xx = obs.stress_from_tally(kin_xx, kin_yy, {true, false});
    EXPECT_EQ(only_xx.xx, sig.xx);
    EXPECT_TRUE(std::isnan(only_xx.yy));
}

}  // namespace
}  // namespace grainfork
