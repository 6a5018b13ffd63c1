#pragma once
#include <cstdint>

namespace grainfork {

/// Macroscopic observables (MODEL.md §6), measured on the configuration of the last force
/// evaluation (so stress and strain always belong together). Compressive stress positive:
/// σ_αβ = (1/A)[Σ_i m_i v_iα v_iβ + Σ_contacts l_α F_β], v relative to the affine flow,
/// F the force on the lower-id grain i from j, l = x_i − x_j. Units: stress in E·d̄.
struct Observables {
    std::uint64_t step = 0;
    double time = 0.0;
    double strain = 0.0;  ///< accumulated shear strain of the measured configuration
    double sxx = 0.0, syy = 0.0, sxy = 0.0, syx = 0.0;
    double pressure = 0.0;  ///< P = (σ_xx + σ_yy)/2
    double tau = 0.0;       ///< simple-shear stress τ = −σ_xy (positive when it resists shear)
    double pure_shear = 0.0;    ///< (σ_xx − σ_yy)/2
    double z = 0.0;             ///< coordination number 2 N_c / N
    double z_nonrattler = 0.0;  ///< Z over grains with >= 2 contacts (removed iteratively);
                                ///< NaN from Simulation::observe_mechanics()
    double phi = 0.0;           ///< packing fraction Σ π r² / A
    double ke = 0.0;            ///< kinetic energy, translation (non-affine) + spin
    std::uint64_t contacts = 0, sliding = 0;
    std::uint64_t rattlers = 0;  ///< 0 from Simulation::observe_mechanics()
    double lx = 0.0, ly = 0.0, xy = 0.0;
};

}  // namespace grainfork
