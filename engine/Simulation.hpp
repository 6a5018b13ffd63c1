#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "engine/NeighborList.hpp"
#include "engine/Observables.hpp"
#include "engine/State.hpp"

namespace grainfork {

/// Result of advancing the dynamics. A blow-up (NaN, or an overlap beyond
/// Dynamics::max_overlap_fraction of the smaller radius) is reported, not thrown: the caller
/// decides what to do (the CLI stops with a message naming the step and particle ids).
struct StepStatus {
    bool ok = true;
    std::string message;
    explicit operator bool() const { return ok; }
};

struct SimulationOptions {
    double skin = 0.3;  ///< Verlet skin in d̄ (performance only: results do not depend on it)
    NeighborSearch search = NeighborSearch::Cells;
    bool rebuild_every_step = false;  ///< for tests: proves results ignore rebuild timing
};

/// Runs the dynamics of one State: velocity Verlet for translation and spin, then the box
/// deformation of the step with the affine remap of the grains (MODEL.md §4). The force loop
/// computes every pair once into a pair array, then each grain gathers its pairs in partner-id
/// order: no atomics, and results are bitwise independent of thread count, storage order and
/// neighbor-list rebuild schedule. Global sums (stress, energy) run in id order.
///
/// Internally grains are stored in spatial order (re-sorted at every neighbor-list rebuild) so
/// that the pair loop reads nearby memory; state() and particles() present them in the storage
/// order of the State the simulation was constructed from. run() keeps one OpenMP team for all
/// its steps (a handful of barriers per step, no fork/join).
class Simulation {
  public:
    explicit Simulation(State state, SimulationOptions options = {});

    /// The full state, contact history included (synchronised from the pair list on demand,
    /// O(contacts): use the cheap accessors below inside loops).
    const State& state();
    std::uint64_t step_count() const { return state_.step; }
    double time() const { return state_.time; }
    double strain() const { return state_.strain; }
    const Box& box() const { return state_.box; }
    /// The grains in the storage order of the constructing State (synchronised on demand, O(N);
    /// like state(), it refreshes a cache, so do not call it concurrently from several threads).
    const Particles& particles() const;
    const Dynamics& dynamics() const { return state_.dynamics; }
    /// Advances one step.
    StepStatus step();
    /// Advances up to n steps, stopping at the first failed one.
    StepStatus run(std::uint64_t n);

    /// Observables of the configuration of the last force evaluation.
    Observables observe() const;
    /// Stress of the last force evaluation only (cheaper than observe()).
    StressSample stress_sample() const;

    /// Changes the dynamics (a protocol stage boundary). If the contact law changed, forces are
    /// recomputed with the run-start evaluation (history kept, not advanced), as LAMMPS does at
    /// the start of every `run`.
    void set_dynamics(const Dynamics& d);
    /// Zeroes velocities and spins (oscillatory branches start from rest).
    void zero_velocities();
    /// Records protocol progress in the state.
    ProtocolState& protocol() { return state_.protocol; }
    const ProtocolState& protocol() const { return state_.protocol; }

    std::uint64_t neighbor_builds() const { return list_.builds(); }
    std::size_t size() const { return state_.particles.size(); }
    /// Elastic energy stored in normal springs (for conservation checks).
    double normal_energy() const;

  private:
    /// A neighbor-list pair, in the list's order, as the distance pass of the force loop reads
    /// it (16 bytes: most pairs are not touching and need nothing else).
    struct PairData {
        std::uint32_t i, j;  ///< storage indices, id[i] < id[j]
        double rad;          ///< r_i + r_j
    };
    /// The rest of a pair for the contact law. The constants are computed at rebuild with the
    /// very expressions the force loop used to evaluate (so the same bits).
    struct PairState {
        double ri, rj;
        double meff;    ///< m_i m_j / (m_i + m_j)
        double sx, sy;  ///< tangential spring (ContactRecord convention)
    };
    /// A touching pair found by the distance pass, for the force pass.
    struct Touch {
        std::uint32_t k;
        double lx, ly;
    };
    /// What the force loop leaves per pair for the gather and the observables. Pairs not
    /// touching hold exact zeros in fx, fy, tq: adding them to a sum that starts at +0.0 changes
    /// no bit (the running sum is never −0.0), so the gather needs no branch. lx, ly are only
    /// meaningful for touching pairs.
    struct PairForce {
        double fx, fy;  ///< force on i
        double tq;      ///< torque factor: torque on i is r_i tq, on j r_j tq
        double lx, ly;  ///< branch vector x_i − x_j
    };
    /// Per-thread results combined after a barrier (every thread reads all slots and reaches
    /// the same decision). One cache line each: no false sharing. One field per phase, so a fast
    /// thread writing the next phase's field never races a slow one still reading.
    struct alignas(64) ThreadSlot {
        std::size_t bad_particle;  ///< drift: lowest storage index with a non-finite position
        bool list_ok;              ///< drift: no grain moved beyond the skin budget
        std::size_t bad_pair;      ///< force loop: lowest pair index with a blow-up
        bool touch_changed;        ///< force loop: some pair started or stopped touching
    };

    void validate_state() const;
    void sync_particles() const;
    void rebuild();
    void rebuild_with(const ContactHistory& h);
    void import_history(const ContactHistory& h);
    ContactHistory export_history() const;
    void evaluate_forces(bool advance);
    template <class Law>
    std::size_t compute_pairs(const Law& law, bool advance);
    std::size_t compute_pairs_any(bool advance);
    void gather(bool kick);
    std::size_t first_bad_pair_by_key() const;
    void check_box() const;

    mutable State state_;  // particles: export copy, refreshed by sync_particles()
    mutable bool particles_dirty_ = false;
    SimulationOptions options_;
    ContactLaw law_;
    NeighborList list_;
    Particles work_;                          // grains in working (spatial) order
    std::vector<std::uint32_t> orig_;         // working index -> storage index in state_.particles
    std::vector<std::uint32_t> order_by_id_;  // k-th smallest id -> working index
    bool history_dirty_ = false;
    std::vector<PairData> pair_;
    std::vector<PairState> pstate_;
    std::vector<Touch> touch_scratch_;  // per-thread ranges, force loop only
    std::vector<PairForce> pforce_;
    std::vector<std::uint8_t> ptouch_, pslide_;
    // touching pairs in (id_i, id_j) order, for the controller's stress sum: contacts form and
    // break rarely, so this is refreshed only when the touching set changed
    mutable std::vector<std::uint32_t> touching_by_key_;
    mutable bool touching_stale_ = true;
    // The controller's stress inside run(): with `tally_`, the force loop and the gather also
    // write each contact's l_x F_x, l_y F_y and each grain's m v_x², m v_y² (the products the
    // sums add) into these compact arrays, in the writer's own (thread-contiguous) order. The
    // serial sums then read 16 bytes per term instead of pulling the pair records and the
    // velocities into one core's cache, which would make the other core's next writes to them
    // miss (measured: it cost more than the sums themselves on 2 threads).
    struct Tally {
        double xx, yy;
    };
    std::vector<Tally> vir_, kin_;
    bool tally_ = false;
    void refresh_touching() const;
    StressSample stress_tally() const;
    std::vector<ThreadSlot> slots_;
    double rmax_ = 0.0;
    // half-kick factors 0.5 Δt/m and 0.5 Δt/J per grain (working order) for Δt = kick_dt_:
    // the very values the kicks used to divide out every step, without the divisions
    std::vector<double> kick_v_, kick_w_;
    double kick_dt_ = 0.0;
    void update_kick_factors();
    // configuration of the last force evaluation
    Box eval_box_;
    double eval_strain_ = 0.0;
    // first blow-up seen by the last evaluation (pair index), or npos
    std::size_t bad_pair_ = static_cast<std::size_t>(-1);
    std::string blowup_message(std::size_t pair) const;
};

}  // namespace grainfork
