#pragma once
#include <cstdint>
#include <utility>
#include <vector>

#include "engine/Box.hpp"
#include "engine/ContactLaw.hpp"
#include "engine/Deformation.hpp"
#include "engine/NeighborList.hpp"
#include "engine/Observables.hpp"
#include "engine/PairForces.hpp"
#include "engine/Particles.hpp"

namespace grainfork {

/// The rattler rule of Z_nr (MODEL.md §6): grains with fewer than 2 contacts are removed, then
/// again among the remaining ones until none is left with fewer than 2. `contacts` are pairs of
/// grain indices in [0, n); the result is 1 for a rattler. observe() and the per-grain fields
/// (engine/Micro.hpp) both use it.
std::vector<std::uint8_t> rattlers(
    std::size_t n, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& contacts);

/// The observables phase (HOOMD's Compute): stress, coordination, rattlers, packing fraction and
/// energies of the configuration of the last force evaluation, from the grains and the pair
/// results (MODEL.md §6). Every global sum runs in a fixed order (grains by id, contacts by
/// (id_i, id_j)), so the values are bitwise independent of thread count and storage order.
/// A view: it holds references and computes on demand.
class ObservablesCompute {
  public:
    /// `order_by_id[k]` is the index in `p` of the k-th smallest id; `box` is the evaluated cell;
    /// `grains_area` is grains_area(p, order_by_id) (the radii do not change: taken once).
    ObservablesCompute(const Particles& p, const PairForces& pairs, const NeighborList& list,
                       const std::vector<std::uint32_t>& order_by_id, const Box& box,
                       double grains_area)
        : p_(p),
          pairs_(pairs),
          list_(list),
          order_by_id_(order_by_id),
          box_(box),
          grains_area_(grains_area) {}

    /// Σ π r² over the grains in id order: the packing fraction's numerator.
    static double grains_area(const Particles& p, const std::vector<std::uint32_t>& order_by_id);

    /// Everything but step, time and strain (the caller's). Without `rattlers`, the rattler
    /// analysis is skipped: rattlers = 0 and z_nonrattler = NaN, every other field the same bits.
    Observables observe(bool rattlers = true) const;
    /// σ_xx, σ_yy and σ_xy, the controllers' input: the same sums in the same order as observe().
    StressSample stress() const;
    /// σ_xx and σ_yy of stress() from the products the force loop (PairForces::tally_xx,
    /// tally_yy) and the gather (`kin_xx`, `kin_yy`: m v_x², m v_y² per grain) stored during a
    /// step: the same products added in the same order, so the same bits. Only the components
    /// in `need` are summed; the others are NaN (xy is always NaN).
    StressSample stress_from_tally(const std::vector<double>& kin_xx,
                                   const std::vector<double>& kin_yy,
                                   Deformation::NormalStressNeeds need) const;
    /// Elastic energy stored in the normal springs (for conservation checks).
    double normal_energy(const ContactLaw& law) const;

  private:
    const Particles& p_;
    const PairForces& pairs_;
    const NeighborList& list_;
    const std::vector<std::uint32_t>& order_by_id_;
    const Box& box_;
    double grains_area_;
};

}  // namespace grainfork
