#pragma once
#include <cmath>
#include <numbers>

namespace grainfork::units {

/// Units and the paper's conventions (docs/analysis.md, "Units and conventions").
///
/// grainfork reads the paper's parameter table as plain numbers in reduced units d̄ = ρ = E = 1,
/// time τ = d̄·sqrt(ρ/E) (MODEL.md §1). The paper states its table in units of the normal
/// contact period t_N = 2π·sqrt(m̄/(d̄·K_N)); these functions convert between the two readings
/// and give the paper's inertial-number labels. Pure functions, no state.

/// The paper's mean grain mass m̄ = ρ·π·d̄²/4 = 0.785 (its Table 1, "average grain mass"): the
/// mass of a disk of the mean diameter. t_N is defined with this mass so that times over t_N
/// compare directly with the paper's figures. (The bidisperse mixture's true mean mass is larger,
/// see mixture_mean_mass: 0.807 for d_L/d_S = 1.4.)
inline constexpr double kPaperMeanMass = std::numbers::pi / 4.0;

/// Mean mass of the bidisperse mixture of MODEL.md §2 (half the grains of each size, density ρ,
/// (d_L + d_S)/2 = 1): ρ·(π/4)·(d_L² + d_S²)/2.
inline double mixture_mean_mass(double size_ratio, double density = 1.0) {
    const double ds = 2.0 / (1.0 + size_ratio), dl = size_ratio * ds;
    return density * std::numbers::pi / 4.0 * 0.5 * (dl * dl + ds * ds);
}

/// t_N = 2π·sqrt(m/(d·K_N)), the paper's normal oscillation time of a grain (in τ when m, d and
/// K_N are reduced). For the paper's K_N = 2.2 and m̄ = π/4: t_N = 3.754 τ. It is the paper's
/// reference time, not the period of a particular Hertz contact (that depends on the overlap).
inline double normal_contact_period(double kn, double mass = kPaperMeanMass,
                                    double diameter = 1.0) {
    return 2.0 * std::numbers::pi * std::sqrt(mass / (diameter * kn));
}

/// Damping ratio of a Hertz/history contact (MODEL.md §3) linearised about a static overlap δ:
/// the normal force h(δ)·(K_N·δ − m_eff·Γ_N·δ̇), h = sqrt(δ·r_eff), has stiffness
/// dF/dδ = (3/2)·K_N·h and damping coefficient m_eff·Γ_N·h, so
///     ζ_N = m_eff·Γ_N·h / (2·sqrt((3/2)·K_N·h·m_eff)) = (Γ_N/2)·sqrt(m_eff·h/((3/2)·K_N)).
/// ζ grows as δ^(1/4): the same Γ_N is more strongly damped at larger overlaps. r_eff =
/// r_i r_j/(r_i + r_j). ζ > 1 is overdamped (no oscillation).
inline double hertz_normal_damping_ratio(double gamma_n, double kn, double m_eff, double r_eff,
                                         double overlap) {
    const double h = std::sqrt(overlap * r_eff);
    return 0.5 * gamma_n * std::sqrt(m_eff * h / (1.5 * kn));
}

/// The tangential counterpart: spring h·K_T, damping h·m_eff·Γ_T (below the Coulomb limit),
///     ζ_T = (Γ_T/2)·sqrt(m_eff·h/K_T).
inline double hertz_tangential_damping_ratio(double gamma_t, double kt, double m_eff, double r_eff,
                                             double overlap) {
    const double h = std::sqrt(overlap * r_eff);
    return 0.5 * gamma_t * std::sqrt(m_eff * h / kt);
}

/// The inertial number I = |γ̇|·d̄·sqrt(ρ/P) of a measured pressure P (MODEL.md §1), 0 for
/// P <= 0: thermo's I column and observe()["I"] of the Python module.
inline double inertial_number(double shear_rate, double pressure) {
    return pressure > 0.0 ? std::abs(shear_rate) / std::sqrt(pressure) : 0.0;
}

/// The factor between the paper's inertial-number labels and I = γ̇·d̄·sqrt(ρ/σ_yy) for its listed
/// rates: every row of its loading table (Table 2, with the three 10× typos of the σ_yy = 1e-4
/// column corrected from its text and captions) has label/(γ̇·sqrt(1/σ_yy)) = 1.9181 at
/// σ_yy = 1.014e-4 and 1.9166 at σ_yy = 1.8e-4; 1.917 is their mean (each column within 0.06%).
/// The paper does not say where the factor comes from; grainfork reports the formula's I and
/// offers the labels as a convention (`[shear] paper_inertial_number`).
inline constexpr double kPaperInertialNumberFactor = 1.917;

/// γ̇ = I·sqrt(σ/ρ)/d̄ for an inertial number I = γ̇·d̄·sqrt(ρ/σ) (MODEL.md §1).
inline double rate_from_inertial_number(double inertial_number, double sigma, double density = 1.0,
                                        double diameter = 1.0) {
    return inertial_number * std::sqrt(sigma / density) / diameter;
}

/// γ̇ for one of the paper's I labels: rate_from_inertial_number(label / 1.917, σ_yy).
inline double rate_from_paper_inertial_number(double label, double sigma_yy, double density = 1.0,
                                              double diameter = 1.0) {
    return rate_from_inertial_number(label / kPaperInertialNumberFactor, sigma_yy, density,
                                     diameter);
}

}  // namespace grainfork::units
