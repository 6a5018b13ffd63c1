// Two-disk head-on collisions driven through the real Simulation, against an independent
// solution of the 1D contact equation (MODEL.md §3 restricted to a central collision):
//     m_eff δ'' = −h(δ) (K_N δ + m_eff Γ_N δ'),   δ(0) = 0, δ'(0) = v_0,
// Hertz h = sqrt(δ R), R = r_i r_j/(r_i + r_j); Hooke h = 1 (closed form).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <ostream>
#include <string>

#include "TestPackings.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {
namespace {

const double kRl = 0.5 * Bidisperse{}.d_large();
const double kRs = 0.5 * Bidisperse{}.d_small();
const double kMl = std::numbers::pi * kRl * kRl;
const double kMs = std::numbers::pi * kRs * kRs;
const double kMeff = kMl * kMs / (kMl + kMs);
const double kReff = kRl * kRs / (kRl + kRs);

struct Collision {
    double duration;     ///< time from first touch to separation (δ = 0 crossings)
    double restitution;  ///< e = −(normal relative velocity after)/(before)
};

// ---- reference: RK4 on the 1D equation, tiny fixed step ---------------------------------------

struct Reference1D {
    bool hertz;
    double kn, gn;
    double tsuji_alpha = -1.0;  ///< >= 0: Tsuji damping α sqrt(2 m_eff K_N h), not m_eff Γ_N h
    double accel(double d, double v) const {
        const double h = hertz ? std::sqrt(std::max(d, 0.0) * kReff) : 1.0;
        if (tsuji_alpha >= 0.0)
            return -(h * kn * d + tsuji_alpha * std::sqrt(2.0 * kMeff * kn * h) * v) / kMeff;
        return -h * (kn * d + kMeff * gn * v) / kMeff;
    }
    /// Integrates from touch to the next δ = 0 crossing; the crossing is located by cubic
    /// Hermite interpolation of δ between the last two steps (δ and δ' known at both ends).
    Collision solve(double v0, double h) const {
        double d = 0.0, v = v0, t = 0.0;
        for (std::uint64_t n = 0; n < 2'000'000'000; ++n) {
            const double k1d = v, k1v = accel(d, v);
            const double k2d = v + 0.5 * h * k1v, k2v = accel(d + 0.5 * h * k1d, v + 0.5 * h * k1v);
            const double k3d = v + 0.5 * h * k2v, k3v = accel(d + 0.5 * h * k2d, v + 0.5 * h * k2v);
            const double k4d = v + h * k3v, k4v = accel(d + h * k3d, v + h * k3v);
            const double dn = d + h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d);
            const double vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            if (n > 0 && dn <= 0.0) {
                // Hermite cubic p(s), s in [0, 1]; Newton from the linear guess.
                auto p = [&](double s) {
                    const double s2 = s * s, s3 = s2 * s;
                    return (2 * s3 - 3 * s2 + 1) * d + (s3 - 2 * s2 + s) * h * v +
                           (-2 * s3 + 3 * s2) * dn + (s3 - s2) * h * vn;
                };
                auto dp = [&](double s) {
                    const double s2 = s * s;
                    return (6 * s2 - 6 * s) * d + (3 * s2 - 4 * s + 1) * h * v +
                           (-6 * s2 + 6 * s) * dn + (3 * s2 - 2 * s) * h * vn;
                };
                double s = d / (d - dn);
                for (int it = 0; it < 20; ++it) s -= p(s) / dp(s);
                const double vend = (1 - s) * v + s * vn;  // velocity varies by O(h a) here
                return {t + s * h, -vend / v0};
            }
            d = dn;
            v = vn;
            t += h;
        }
        ADD_FAILURE() << "reference collision did not end";
        return {};
    }
};

// ---- the engine: two disks in a big periodic box ----------------------------------------------

/// Disk 1 (large, left) and disk 2 (small, right) approach head-on along x with relative speed
/// v0; returns the contact duration and restitution measured on the simulated trajectory.
/// Crossings of r = r_1 + r_2 are located by linear interpolation of r between steps: exact in
/// free flight, and within a step the drift is linear in time by construction of Verlet.
Collision simulate(const ContactLawSpec& law, double v0, double dt, double expected_duration) {
    State s;
    s.box = Box{30.0, 30.0, 0.0};
    const double rsum = kRl + kRs;
    const double gap = 7.3 * v0 * dt;  // touch during step 8, not on a step boundary
    s.particles.add(1, kRl, 10.0, 15.0);
    s.particles.add(2, kRs, 10.0 + rsum + gap, 15.0);
    s.particles.vx[0] = v0 * kMs / (kMl + kMs);  // zero total momentum
    s.particles.vx[1] = -v0 * kMl / (kMl + kMs);
    s.dynamics.law = law;
    s.dynamics.dt = dt;
    s.dynamics.max_overlap_fraction = 0.5;
    Simulation sim(std::move(s));
    auto separation = [&] {
        const Particles& q = sim.state().particles;
        double lx = q.x[1] - q.x[0], ly = q.y[1] - q.y[0];
        sim.state().box.minimum_image(lx, ly);
        return std::sqrt(lx * lx + ly * ly);
    };
    double r_prev = separation();
    double t_start = -1.0, t_end = -1.0;
    const auto max_steps = static_cast<std::uint64_t>(3.0 * expected_duration / dt) + 100;
    for (std::uint64_t n = 1; n <= max_steps; ++n) {
        const StepStatus st = sim.step();
        if (!st) {
            ADD_FAILURE() << st.message;
            return {};
        }
        const double r = separation();
        if (t_start < 0.0 && r < rsum)
            t_start = dt * (static_cast<double>(n - 1) + (r_prev - rsum) / (r_prev - r));
        if (t_start >= 0.0 && r >= rsum) {
            t_end = dt * (static_cast<double>(n - 1) + (rsum - r_prev) / (r - r_prev));
            break;
        }
        r_prev = r;
    }
    if (t_end < 0.0) {
        ADD_FAILURE() << "disks did not separate within " << max_steps << " steps";
        return {};
    }
    const Particles& q = sim.state().particles;
    // Head-on along x with l_y = 0 exactly: no tangential motion may appear at all.
    EXPECT_EQ(q.vy[0], 0.0);
    EXPECT_EQ(q.vy[1], 0.0);
    EXPECT_EQ(q.omega[0], 0.0);
    EXPECT_EQ(q.omega[1], 0.0);
    EXPECT_TRUE(sim.state().contacts.empty());
    return {t_end - t_start, -(q.vx[0] - q.vx[1]) / v0};
}

// Number of engine steps per collision. Verlet evaluates the damping force with the half-step
// velocity v(t + Δt/2) (as LAMMPS does), a first-order error: the relative bias in e and t_c is
// O(Γ_N h Δt), i.e. O(1/steps) for the well-resolved collisions here. 4000 steps put it near
// 1e-4; the tolerances below allow for that with a margin of about 3 to 10.
constexpr double kStepsPerCollision = 4000.0;

struct HertzCase {
    double gamma_n, v0;
    double tol_duration, tol_restitution;  // relative
    const char* why;
    double dt = 0.0;  ///< engine step; 0: t_c / kStepsPerCollision
};
void PrintTo(const HertzCase& c, std::ostream* os) {
    *os << c.why << " (gamma_n = " << c.gamma_n << ", v0 = " << c.v0 << ")";
}

std::string hertz_case_name(std::size_t k) {
    const char* names[] = {"elastic", "weak_damping", "strong_damping", "paper_damping"};
    return names[k];
}

class HertzCollision : public ::testing::TestWithParam<HertzCase> {};

TEST_P(HertzCollision, MatchesHighResolutionReference) {
    const HertzCase c = GetParam();
    test::PaperParams p = test::paper_params();
    p.gamma_n = c.gamma_n;
    const Reference1D ref{true, p.kn, p.gamma_n};
    // Reference step t_c/2e5. RK4 is fourth order away from δ = 0 but only low order at the
    // ends (h ∝ sqrt(δ) is not smooth there), so its accuracy is checked, not assumed: halving
    // the step must change the result by less than 1/100 of the tolerance applied below.
    const Collision coarse = ref.solve(c.v0, 1e-3);
    const double href = coarse.duration / 2e5;
    const Collision r1 = ref.solve(c.v0, href);
    const Collision r2 = ref.solve(c.v0, 0.5 * href);
    ASSERT_NEAR(r1.duration, r2.duration, 1e-2 * c.tol_duration * r2.duration)
        << "reference not converged";
    ASSERT_NEAR(r1.restitution, r2.restitution, 1e-2 * c.tol_restitution * r2.restitution)
        << "reference not converged";

    const double dt = c.dt > 0.0 ? c.dt : r2.duration / kStepsPerCollision;
    const Collision sim = simulate(p, c.v0, dt, r2.duration);
    SCOPED_TRACE(c.why);
    EXPECT_NEAR(sim.duration, r2.duration, c.tol_duration * r2.duration);
    EXPECT_NEAR(sim.restitution, r2.restitution, c.tol_restitution * r2.restitution);
    test::report("restitution", sim.restitution);
    test::report("duration_rel_err", sim.duration / r2.duration - 1.0);
    test::report("restitution_rel_err", sim.restitution / r2.restitution - 1.0);
}

INSTANTIATE_TEST_SUITE_P(
    Damping, HertzCollision,
    ::testing::Values(
        // Undamped: e = 1; Verlet is symplectic, so the only error in t_c is the O(Δt²) phase
        // error plus the crossing interpolation: 1e-5 is generous at 4000 steps.
        HertzCase{0.0, 0.05, 1e-5, 1e-6, "elastic Hertz"},
        // Weak damping, e ≈ 0.83: first-order damping bias ~Γ_N h Δt ~ 3e-5 relative.
        HertzCase{1.0, 0.1, 2e-4, 2e-4, "weakly damped Hertz, e ~ 0.83"},
        // Strong damping, e ≈ 0.33.
        HertzCase{10.0, 0.01, 5e-4, 1e-3, "damped Hertz, e ~ 0.33"},
        // Paper damping Γ_N = 99.8 at the paper's Δt = 1.4e-3: overdamped, e ≈ 5e-5, t_c ≈ 100
        // with a long slow separation tail. Here the relevant time is the damping time
        // 1/(Γ_N h) ≈ 1.2 at the largest overlap (δ ≈ 3e-4), not t_c, so the half-step bias is
        // Γ_N h Δt/2 ≈ 6e-4 relative (measured: 1e-4 on t_c, 2e-4 on e).
        HertzCase{99.8, 0.01, 1e-3, 1e-3, "paper damping and step, e ~ 5e-5", 1.4e-3}),
    [](const auto& info) { return hertz_case_name(info.index); });

TEST(HertzCollision, ElasticReferenceMatchesClosedForm) {
    // A check of the test's own reference integrator: for Γ_N = 0 the Hertz contact time is
    // t_c = 2 (δ_max/v0) √π Γ(7/5)/Γ(9/10), δ_max = (5 m_eff v0² / (4 K_N √R))^(2/5).
    const double kn = 2.2, v0 = 0.05;
    const Reference1D ref{true, kn, 0.0};
    const Collision coarse = ref.solve(v0, 1e-3);
    const Collision r = ref.solve(v0, coarse.duration / 2e5);
    const double dmax = std::pow(5.0 * kMeff * v0 * v0 / (4.0 * kn * std::sqrt(kReff)), 0.4);
    const double tc =
        2.0 * dmax / v0 * std::sqrt(std::numbers::pi) * std::tgamma(1.4) / std::tgamma(0.9);
    EXPECT_NEAR(r.duration, tc, 1e-8 * tc);  // RK4 at 2e5 steps: error << 1e-8
    EXPECT_NEAR(r.restitution, 1.0, 1e-8);
}

// ---- Hooke: damped harmonic oscillator, closed form ------------------------------------------
// ω0² = K_N/m_eff, 2ζω0 = Γ_N, ω_d = ω0 sqrt(1 − ζ²); δ(t) = (v0/ω_d) e^(−ζω0 t) sin(ω_d t)
// returns to 0 at t_c = π/ω_d with δ' = −v0 e^(−ζω0 t_c), so e = exp(−πζ/sqrt(1 − ζ²)).

struct HookeCase {
    double gamma_n, v0;
    double tol_duration, tol_restitution;
};
void PrintTo(const HookeCase& c, std::ostream* os) {
    *os << "gamma_n = " << c.gamma_n << ", v0 = " << c.v0;
}

std::string hooke_case_name(std::size_t k) {
    const char* names[] = {"elastic", "zeta_0_2", "zeta_0_6"};
    return names[k];
}

class HookeCollision : public ::testing::TestWithParam<HookeCase> {};

TEST_P(HookeCollision, MatchesDampedOscillator) {
    const HookeCase c = GetParam();
    HookeHistory::Params p;  // the paper's table
    p.gamma_n = c.gamma_n;
    const double w0 = std::sqrt(p.kn / kMeff);
    const double zeta = p.gamma_n / (2.0 * w0);
    ASSERT_LT(zeta, 1.0);
    const double wd = w0 * std::sqrt(1.0 - zeta * zeta);
    const double tc = std::numbers::pi / wd;
    const double e = std::exp(-std::numbers::pi * zeta / std::sqrt(1.0 - zeta * zeta));
    const Collision sim = simulate(p, c.v0, tc / kStepsPerCollision, tc);
    EXPECT_NEAR(sim.duration, tc, c.tol_duration * tc);
    EXPECT_NEAR(sim.restitution, e, c.tol_restitution * e);
    test::report("restitution", sim.restitution);
    test::report("duration_rel_err", sim.duration / tc - 1.0);
    test::report("restitution_rel_err", sim.restitution / e - 1.0);
}

INSTANTIATE_TEST_SUITE_P(
    Damping, HookeCollision,
    ::testing::Values(
        // Undamped: symplectic Verlet, O(Δt²) ~ 1e-7 phase error; the force jumps at touch
        // (K_N δ with δ ≤ v0 Δt) which costs O((Δt/t_c)²) too.
        HookeCase{0.0, 0.1, 1e-5, 1e-6},
        // ζ ≈ 0.2 (e ≈ 0.52) and ζ ≈ 0.6 (e ≈ 0.09): the damping force m Γ_N δ' jumps on at
        // touch and the attractive tail jumps off at separation, plus the half-step velocity
        // bias: O(ζ Δt/t_c) ~ 1e-4 relative.
        HookeCase{1.0, 0.1, 5e-4, 1e-3}, HookeCase{3.0, 0.05, 5e-4, 3e-3}),
    [](const auto& info) { return hooke_case_name(info.index); });

// Hertz with Tsuji damping (engine/laws/HertzTsuji.hpp). The 1D equation
//   m δ'' = −k δ^{3/2} − α sqrt(2 m k) δ^{1/4} δ',   k = K_N sqrt(R),
// is invariant under δ → λ δ, t → λ^{-1/4} t, so the restitution depends on α(e) alone, not on the
// impact velocity (unlike the paper's law, whose damping m Γ_N h makes slow impacts stickier);
// LAMMPS's fit α(e) makes it e to within the fit's accuracy. The engine follows the RK4 reference
// to the Verlet half-step bias (~1e-4, see kStepsPerCollision).
TEST(TsujiCollision, RestitutionIsTheCoefficientWhateverTheImpactVelocity) {
    double worst_fit = 0.0;
    for (double e : {0.2, 0.5, 0.8, 0.95}) {
        HertzTsuji::Params p;
        p.restitution = e;
        const Reference1D ref{true, p.kn, 0.0, HertzTsuji::alpha(e)};
        double e_ref[2];
        int k = 0;
        for (double v0 : {1e-3, 1e-1}) {
            const Collision coarse = ref.solve(v0, 1e-3);
            const Collision r = ref.solve(v0, coarse.duration / 2e5);
            e_ref[k++] = r.restitution;
            const Collision sim = simulate(p, v0, r.duration / kStepsPerCollision, r.duration);
            SCOPED_TRACE("e = " + std::to_string(e) + ", v0 = " + std::to_string(v0));
            EXPECT_NEAR(sim.restitution, r.restitution, 1e-3 * r.restitution);
            EXPECT_NEAR(sim.duration, r.duration, 1e-3 * r.duration);
        }
        // a factor 100 in v0: the same restitution (RK4 with 2e5 steps: ~1e-7)
        EXPECT_NEAR(e_ref[0], e_ref[1], 1e-5) << "e = " << e;
        worst_fit = std::max(worst_fit, std::abs(e_ref[1] - e));
        EXPECT_NEAR(e_ref[1], e, 5e-3) << "α(e) fit";  // measured: within 1.1e-3
    }
    test::report("max_abs_restitution_minus_e", worst_fit);
}

}  // namespace
}  // namespace grainfork
