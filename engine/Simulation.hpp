#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "engine/Constants.hpp"
#include "engine/NeighborList.hpp"
#include "engine/Observables.hpp"
#include "engine/ObservablesCompute.hpp"
#include "engine/PairForces.hpp"
#include "engine/PerThread.hpp"
#include "engine/State.hpp"

namespace grainfork {

struct MicroFields;  // engine/Micro.hpp
MicroFields micro_fields(const State& state);

/// Result of advancing the dynamics. A blow-up (NaN, or an overlap beyond
/// Dynamics::max_overlap_fraction of the smaller radius) is reported, not thrown: the caller
/// decides what to do (the CLI stops with a message naming the step and particle ids).
struct StepStatus {
    bool ok = true;
    std::string message;
    explicit operator bool() const { return ok; }
};

struct SimulationOptions {
    double skin =
        kDefaultSkin;  ///< Verlet skin in d̄ (performance only: results do not depend on it)
    NeighborSearch search = NeighborSearch::Cells;
    bool rebuild_every_step = false;  ///< for tests: proves results ignore rebuild timing
    /// The lane width of the contact law and the drift (performance only: every width gives the
    /// same bits).
    LaneWidth lanes = LaneWidth::Auto;
};

/// Runs the dynamics of one State: velocity Verlet for translation and spin, then the box
/// deformation of the step with the affine remap of the grains (MODEL.md §4). It composes the
/// phases of a step (docs/architecture.md): the drift, the pair forces (PairForces: every pair
/// computed once, each grain gathers its pairs in partner-id order, no atomics), the second
/// half kick fused with the gather, the box control (BoxControl) and the observables
/// (ObservablesCompute, global sums in id order). Results are bitwise independent of thread
/// count, storage order and neighbor-list rebuild schedule.
///
/// Internally grains are stored in spatial order (re-sorted at every neighbor-list rebuild) so
/// that the pair loop reads nearby memory; state() and particles() present them in the storage
/// order of the State the simulation was constructed from. run() keeps one OpenMP team for all
/// its steps (a handful of barriers per step, no fork/join).
class Simulation {
  public:
    explicit Simulation(State state, SimulationOptions options = {});

    /// The full state, contact history included (made from the working copy and the pair list
    /// on demand, O(N + contacts): use the cheap accessors below inside loops). The reference
    /// stays valid, but its grains and contacts are freed by the next run(): copy what must
    /// outlive it.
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
    /// Advances up to n steps, stopping at the first failed one. Throws Error if the box
    /// control moves the cell out of its valid range (check_box); the simulation is then left
    /// in that step, its box the invalid one and its velocities possibly with the next step's
    /// first half kick already given (Kick): go back to a snapshot.
    StepStatus run(std::uint64_t n);

    /// Observables of the configuration of the last force evaluation.
    Observables observe() const;
    /// observe() without the rattler analysis (rattlers = 0, z_nonrattler = NaN; every other
    /// field the same bits), for what samples every step: about half the cost.
    Observables observe_mechanics() const;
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

    /// True if the contact law runs four pairs at a time (AVX2; SimulationOptions::lanes).
    bool wide_lanes() const { return pairs_.wide(); }
    std::uint64_t neighbor_builds() const { return list_.builds(); }
    std::size_t size() const { return work_.size(); }
    /// What the engine holds, in bytes (vector capacities): the state's export copy of the
    /// grains and contact history (made by state() or particles(), freed by the next run()),
    /// the working copy of the grains and the per-grain factors, the neighbor list, the pair
    /// arrays.
    struct Memory {
        std::size_t state = 0, grains = 0, list = 0, pairs = 0;
        std::size_t total() const { return state + grains + list + pairs; }
    };
    Memory memory() const;
    /// Elastic energy stored in normal springs (for conservation checks).
    double normal_energy() const;

  private:
    friend MicroFields micro_fields(const State& state);

    /// Per-thread results of the drift loop, combined after its barrier.
    struct DriftSlot {
        std::size_t bad_particle;  ///< lowest storage index with a non-finite position
        bool list_ok;              ///< no grain moved beyond the skin budget
    };

    void validate_state() const;
    void check_box() const;
    void sync_particles() const;
    /// Frees the export copy of the grains and the contact history (state(), particles()):
    /// while the simulation runs, the grains live in the working copy and the pair arrays only.
    void release_export();
    void rebuild();
    void rebuild_with(const ContactHistory& h);
    void update_kick_factors();
    PairForces::Setup pair_setup(bool advance, bool keep_memory = false) const;
    void evaluate_forces(bool advance, bool keep_memory = false);
    /// What a gather does after the forces: nothing (an evaluation), the step's second half
    /// kick (with the controller's kinetic tallies), or that and the next step's first half
    /// kick, which that step's drift then skips (the same operations on the same values, so
    /// the same bits; the velocities in memory are then the next step's half-step ones).
    /// Every kind but SecondAndNextFirst stores the grains' forces: the kicked drift does not
    /// read them, so a run stores them at its last step only, and a run that stops after such
    /// a gather (a non-finite position in the drift, a box error) gathers them again from the
    /// pair records, the same sums in the same order (Kick::None).
    enum class Kick { None, Second, SecondAndNextFirst };
    void gather(Kick kick);
    template <Kick K>
    void gather_with();
    ObservablesCompute observables() const;
    std::string blowup_message(std::size_t pair) const;

    // particles, contacts: the export copy, made by sync_particles() and state() on demand
    // and freed by run() (release_export)
    mutable State state_;
    mutable bool particles_dirty_ = false;
    SimulationOptions options_;
    ContactLaw law_;
    NeighborList list_;
    PairForces pairs_;
    Particles work_;                          // grains in working (spatial) order
    std::vector<std::uint32_t> orig_;         // working index -> storage index in state_.particles
    std::vector<std::uint32_t> order_by_id_;  // k-th smallest id -> working index
    double grains_area_ = 0.0;                // Σ π r² in id order (the radii never change)
    bool history_dirty_ = false;
    PerThread<DriftSlot> drift_slots_;
    double rmax_ = 0.0;
    // half-kick factors 0.5 Δt/m and 0.5 Δt/J per grain (working order) for Δt = kick_dt_:
    // the very values the kicks used to divide out every step, without the divisions
    std::vector<double> kick_v_, kick_w_;
    double kick_dt_ = 0.0;
    // The controller's stress inside run(): with `tally_`, the force loop and the gather also
    // write each contact's l_x F_x, l_y F_y (PairForces::tally) and each grain's m v_x², m v_y²
    // (kin_) — the products the sums add — in the writer's own (thread-contiguous) order. The
    // serial sums then read 16 bytes per term instead of pulling the pair records and the
    // velocities into one core's cache, which would make the other core's next writes to them
    // miss (measured: it cost more than the sums themselves on 2 threads).
    std::vector<double> kin_xx_, kin_yy_;
    Deformation::NormalStressNeeds tally_;  // none: no tally
    // configuration of the last force evaluation
    Box eval_box_;
    double eval_strain_ = 0.0;
};

}  // namespace grainfork
