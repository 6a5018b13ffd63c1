#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "engine/Box.hpp"
#include "engine/Constants.hpp"
#include "engine/ContactHistory.hpp"
#include "engine/ContactLaw.hpp"
#include "engine/NeighborList.hpp"
#include "engine/Particles.hpp"
#include "engine/PerThread.hpp"

namespace grainfork {

/// The pair-force phase of a step (HOOMD's ForceCompute): the neighbor list's pairs as flat
/// arrays, the contact law on the touching ones, and the gather that sums each grain's pairs.
/// Every pair is computed once into its slot, then each grain sums its pairs in partner-id order:
/// no atomics, and the sums are bitwise independent of thread count, storage order and
/// neighbor-list rebuild schedule.
///
/// Grain indices are those of the Particles and the NeighborList passed in (the simulation's
/// working order); pair indices are the list's. compute() and gather() are orphaned worksharing:
/// every thread of a team calls them (or one thread outside a parallel region), after
/// fit_team() outside the region.
/// The lanes of the contact law (and of the drift, engine/Drift.hpp: four grains with AVX2,
/// one with SSE2): Sse2 two pairs at a time; Avx2 four; Avx512vl the same four-lane code
/// compiled with AVX-512VL's 32 vector registers (fewer spills, no other instruction changes);
/// Auto the widest the CPU has. Every choice gives the same bits.
enum class LaneWidth { Auto, Sse2, Avx2, Avx512vl };

/// True if this build and CPU can run the AVX2 lanes.
bool avx2_available();
/// True if they can run them with the AVX-512VL registers.
bool avx512vl_available();
/// The width `w` stands for here (Auto: the widest available); grainfork::Error if this CPU
/// (or build) cannot run `w`.
LaneWidth resolve_lanes(LaneWidth w);
/// "auto", "sse2", "avx2", "avx512vl".
const char* lanes_name(LaneWidth w);
/// The width called `name`; grainfork::Error naming `what` and the choices otherwise.
LaneWidth parse_lanes(const std::string& name, const std::string& what);

class PairForces {
  public:
    /// A neighbor-list pair as the distance pass reads it (16 bytes: most pairs are not touching
    /// and need nothing else).
    struct PairData {
        std::uint32_t i, j;  ///< grain indices, id[i] < id[j]
        double rad;          ///< r_i + r_j
    };
    /// What a pair leaves for the gather (24 bytes: the gather reads nothing else). Pairs not
    /// touching hold exact zeros: adding them to a sum that starts at +0.0 changes no bit (the
    /// running sum is never −0.0), so the gather needs no branch.
    struct PairForce {
        double fx, fy;  ///< force on i
        double tq;      ///< torque factor: torque on i is r_i tq, on j r_j tq
    };
    /// The branch vector x_i − x_j a pair's force was evaluated at, for the observables
    /// (meaningful for touching pairs only).
    struct Branch {
        double lx, ly;
    };
    /// What an evaluation needs besides the grains and the law.
    struct Setup {
        Box box;       ///< the cell of the configuration
        Box box_rate;  ///< Ḣ of the last box step (the affine flow in consistent kinematics)
        double dt;
        double max_overlap_fraction;
        bool consistent;  ///< Kinematics::Consistent
        bool advance;     ///< false: the run-start evaluation (springs not advanced)
        /// Also store each contact's l_x F_x (tally_xx) and l_y F_y (tally_yy), the products
        /// the controller's stress sums add, where they are computed (see Simulation::run).
        bool tally_xx, tally_yy;
        /// Observe only: forces and torques of the configuration, while the contact memory
        /// (touching flags and springs) stays exactly as it is. A valid state's evaluation at
        /// load: the configuration after a step's affine remap is not the one its forces and
        /// history were evaluated at, and deciding contacts on it would change the state.
        bool keep_memory = false;
    };

    /// The lane width of compute() (grainfork::Error where it is not available).
    void set_lanes(LaneWidth w) { lanes_ = resolve_lanes(w); }
    /// The width compute() uses (never Auto).
    LaneWidth lanes() const { return lanes_; }
    /// True if compute() runs four pairs at a time (AVX2, with or without AVX-512VL registers).
    bool wide() const { return lanes_ != LaneWidth::Sse2; }

    /// Room for the team of the next parallel region (call outside regions).
    void fit_team() { slots_.fit_team(); }

    /// Fills the pair arrays for `list`, just built on `p`, and carries the springs of `h` over
    /// (a record whose pair is not in the list is not touching any more and is dropped). The
    /// results are zero until the next compute().
    void rebuild(const NeighborList& list, const Particles& p, const ContactHistory& h);
    /// The touching pairs' springs: the canonical contact history, in (lo, hi) order.
    ContactHistory history(const NeighborList& list, const Particles& p) const;

    /// The contact law on every touching pair (orphaned worksharing, ends with a barrier).
    /// Returns the lowest index of a pair that blew up (overlap beyond the allowed fraction of
    /// the smaller radius, or a non-finite force), the same on every thread, or kNone.
    std::size_t compute(const ContactLaw& law, const Particles& p, const Setup& s);

    /// Per grain q (an orphaned `omp for`, static schedule, then team_barrier()): the sum of its
    /// pairs' forces in partner-id order and the torque, handed to finish(q, fx, fy, tq).
    template <class Finish>
    void gather(const NeighborList& list, const Particles& p, Finish&& finish) const;

    std::size_t size() const { return pair_.size(); }
    /// Bytes of the pair arrays (capacities).
    std::size_t memory_bytes() const;
    const PairData& pair(std::size_t k) const { return pair_[k]; }
    bool touching(std::size_t k) const { return ptouch_[k] != 0; }
    bool sliding(std::size_t k) const { return pslide_[k] != 0; }
    const std::uint8_t* sliding_flags() const { return pslide_.data(); }
    const PairForce& force(std::size_t k) const { return pforce_[k]; }
    const Branch& branch(std::size_t k) const { return pbranch_[k]; }
    /// The products of the last compute() with Setup::tally_xx / tally_yy.
    const std::vector<double>& tally_xx() const { return vir_xx_; }
    const std::vector<double>& tally_yy() const { return vir_yy_; }
    /// The touching pairs in (id_i, id_j) order (recomputed only when the set changed).
    const std::vector<std::uint32_t>& touching_by_key(const NeighborList& list) const;
    /// compute()'s blow-up test replayed on its results in (id_i, id_j) order: the first
    /// offending pair, or kNone.
    std::size_t first_bad_by_key(const NeighborList& list, const Particles& p,
                                 double max_overlap_fraction) const;

    /// One touching pair as the contact law saw it: its geometry, the spring it started from
    /// and the law's whole result (normal and tangential force, spring, sliding, overlap).
    struct Evaluation {
        std::uint32_t k;  ///< pair index
        ContactGeometry g;
        double sx, sy;  ///< spring before the evaluation
        ContactForce f;
    };
    /// The contact law again on every pair touching at the last compute(), in (id_i, id_j)
    /// order, one pair at a time, from that evaluation's branch vectors, the grains' velocities
    /// `p` and the pairs' springs. Right after a compute() with `s.advance` false on the same
    /// `p` (the run-start evaluation), every result has the bits compute() stored (the lanes
    /// equal the scalar); it changes nothing. A remembered contact whose grains are apart in
    /// that evaluation (only after a `keep_memory` one) gets zero forces, its spring and its
    /// negative overlap.
    std::vector<Evaluation> evaluate_touching(const ContactLaw& law, const Particles& p,
                                              const Setup& s, const NeighborList& list) const;

  private:
    /// The rest of a pair for the contact law (the radii are read from the grains). meff is
    /// computed at rebuild with the very expression the force loop used to evaluate (so the
    /// same bits).
    struct PairState {
        double meff;    ///< m_i m_j / (m_i + m_j)
        double sx, sy;  ///< tangential spring (ContactRecord convention)
    };
    /// A touching pair found by the distance pass, for the force pass (a chunk's worth on the
    /// stack: see compute_with).
    struct Touch {
        std::uint32_t k;
        double lx, ly;
    };
    /// Per-thread results of compute(), combined after its barrier.
    struct Slot {
        std::size_t bad_pair;  ///< lowest pair index with a blow-up
        bool touch_changed;    ///< some pair started or stopped touching
    };
    /// The affine velocity gradient L = Ḣ H^{-1} of the last box step (consistent kinematics).
    struct AffineFlow {
        double g00, g01, g11;
        bool consistent;
    };
    static AffineFlow affine_flow(const Setup& s);
    /// What a pair's geometry is made of (one pair, or a lane of each): the branch vector, the
    /// grains' radii, velocities and spins, and m_eff.
    template <class V>
    struct PairInputs {
        V lx, ly, ri, rj, meff, vxi, vxj, vyi, vyj, wi, wj;
    };
    /// Pair k's inputs with branch vector (lx, ly).
    PairInputs<double> pair_inputs(std::uint32_t k, double lx, double ly, const Particles& p) const;
    /// What the law needs of a pair (or of lanes of pairs): the one place it is assembled.
    template <class V>
    static ContactGeometryT<V> assemble(const PairInputs<V>& in, const AffineFlow& flow);
    ContactGeometry pair_geometry(std::uint32_t k, double lx, double ly, const Particles& p,
                                  const AffineFlow& flow) const {
        return assemble(pair_inputs(k, lx, ly, p), flow);
    }
    template <bool keep, class Law>
    std::size_t compute_with(const Law& law, const Particles& p, const Setup& s);

    std::vector<PairData> pair_;
    std::vector<PairState> pstate_;
    std::vector<PairForce> pforce_;
    std::vector<Branch> pbranch_;
    std::vector<double> vir_xx_, vir_yy_;
    std::vector<std::uint8_t> ptouch_, pslide_;
    PerThread<Slot> slots_;
    // Contacts form and break rarely, so the (id_i, id_j)-ordered touching pairs the stress sums
    // read are refreshed only when the touching set changed.
    mutable std::vector<std::uint32_t> touching_by_key_;
    mutable bool touching_stale_ = true;
    LaneWidth lanes_ = resolve_lanes(LaneWidth::Auto);
};

template <class Finish>
void PairForces::gather(const NeighborList& list, const Particles& p, Finish&& finish) const {
    // q is the pair's j: subtract. x − y is x + (−y) in IEEE arithmetic, so the signed add is the
    // same bits as the subtraction; the sign comes from a table, not a branch (which the mixed
    // i/j pattern would mispredict).
    static constexpr double kSign[2] = {1.0, -1.0};
    const std::size_t n = p.size();
    const PairForce* const pf = pforce_.data();
#pragma omp for schedule(static) nowait
    for (std::size_t q = 0; q < n; ++q) {
        double fx = 0.0, fy = 0.0, tq = 0.0;
        const double rq = p.radius[q];
        for (std::uint32_t e = list.adj_begin(q); e < list.adj_end(q); ++e) {
            const std::uint32_t a = list.adj(e);
            const PairForce& f = pf[a >> 1];
            const double sg = kSign[a & 1u];
            fx += sg * f.fx;
            fy += sg * f.fy;
            tq += rq * f.tq;
        }
        finish(q, fx, fy, tq);
    }
    team_barrier();
}

}  // namespace grainfork
