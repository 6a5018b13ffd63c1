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
    const Particles& particles() const { return state_.particles; }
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
    void validate_state() const;
    void rebuild();
    void import_history(const ContactHistory& h);
    ContactHistory export_history() const;
    void evaluate_forces(bool advance);
    template <class Law>
    void compute_pairs(const Law& law, bool advance);
    void gather();
    void deform_box();
    void check_box() const;

    State state_;
    SimulationOptions options_;
    ContactLaw law_;
    NeighborList list_;
    std::vector<std::uint32_t> order_by_id_;
    bool history_dirty_ = false;
    // per pair, aligned with list_.pairs()
    std::vector<double> pfx_, pfy_, ptq_, plx_, ply_, psx_, psy_;
    std::vector<std::uint8_t> ptouch_, pslide_;
    // configuration of the last force evaluation
    Box eval_box_;
    double eval_strain_ = 0.0;
    // first blow-up seen by the last evaluation (pair index), or npos
    std::size_t bad_pair_ = static_cast<std::size_t>(-1);
    std::string blowup_message(std::size_t pair) const;
};

}  // namespace grainfork
