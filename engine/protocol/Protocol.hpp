#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "engine/Simulation.hpp"

namespace grainfork {

/// What the run loop announces to its observers.
struct Event {
    enum class Kind {
        StageStarted,   ///< a stage has set up its dynamics (not re-sent on resume)
        StageFinished,  ///< the stage's end condition holds
        StrainReached,  ///< first state of the stage whose accumulated strain is >= target
        Every,          ///< a step the observer asked for (Observer::steps_to_next)
    };
    Kind kind;
    std::string stage;
    std::size_t index = 0;       ///< StrainReached: index of the target in the stage's list
    double target_strain = 0.0;  ///< StrainReached: γ_k
};

/// Something that reacts to events: thermo writer, progress display, snapshot writer. Observers
/// may read the simulation (state(), observe()) but do not change its dynamics.
class Observer {
  public:
    virtual ~Observer() = default;
    /// Period of Every events in steps (0: none): by default fired when state.step % every == 0.
    virtual std::uint64_t every() const { return 0; }
    /// Steps from the simulation's current step to the next one whose state this observer wants
    /// to see (an Every event), 0 for none: by default the next multiple of every(). Only the
    /// steps asked for get an Every event. An observer that samples sparsely (log-spaced
    /// times, frames) says so here, and the run loop hands the engine the steps in between as
    /// one run (Simulation::run: the same bits as one step at a time).
    virtual std::uint64_t steps_to_next(const Simulation& sim) const;
    virtual void on_event(const Event& e, Simulation& sim) = 0;
};

/// One stage of a protocol: sets up its dynamics when it starts and says when it is finished.
/// Stages keep no mutable state of their own: what they need across steps lives in the
/// State's ProtocolState, so a snapshot taken mid-stage resumes exactly.
class Stage {
  public:
    virtual ~Stage() = default;
    virtual std::string name() const = 0;
    /// Called once when the stage starts (not on resume).
    virtual void begin(Simulation& sim) const = 0;
    /// Checked at the stage's start and after every run of steps the loop hands the engine.
    virtual bool done(Simulation& sim) const = 0;
    /// How many steps may run from here before the stage must be looked at again: after each of
    /// the first n − 1 of them done() would be false and no strain target would be reached (after
    /// the n-th both are checked as usual). A bound may be too small (a shorter run, the same
    /// bits), never too large (it would move the stage's end or an event). The default, 1,
    /// looks after every step.
    virtual std::uint64_t quiet_steps(const Simulation& sim) const;
    /// Progress in [0, 1] for the ETA display, or a negative number if unknown.
    virtual double progress(const Simulation&) const { return -1.0; }
    /// Strains at which StrainReached fires during this stage (sorted ascending).
    virtual const std::vector<double>& strain_targets() const;
};

using Protocol = std::vector<std::unique_ptr<Stage>>;

struct RunOutcome {
    enum class Kind { Finished, Interrupted, BlowUp } kind = Kind::Finished;
    std::string message;
    std::uint64_t runs = 0;  ///< Simulation::run calls the steps were handed over in
};

/// The longest run of steps run_protocol hands the engine at once for `n` grains: about 1e7
/// particle-steps (a fraction of a second), so that a stop request is seen soon, and at
/// least 16 steps.
std::uint64_t max_steps_per_run(std::size_t n);

/// The run loop, written once: runs `protocol` from where the state's ProtocolState says it
/// stands (a fresh state starts at stage 0), emitting events to the observers in their order.
/// The steps go to the engine in runs that end where the stage (Stage::quiet_steps) or an
/// observer (Observer::steps_to_next) needs to look, at most `max_run` steps long
/// (0: max_steps_per_run(); 1: one step at a time): the states, events and results are those
/// of one step at a time, bit for bit. Returns Interrupted once `*stop` is true (checked
/// between runs). A state that has finished another protocol (e.g. the preparation) must have
/// its ProtocolState reset first.
///
/// StrainReached γ_k fires at the first state of the stage (its start, or the end of a step)
/// whose accumulated strain is >= γ_k; several targets crossed by one step fire in order, each
/// exactly once, and a resumed run does not fire again what fired before its snapshot.
RunOutcome run_protocol(const Protocol& protocol, Simulation& sim,
                        const std::vector<Observer*>& observers,
                        const std::atomic<bool>* stop = nullptr, std::uint64_t max_run = 0);

}  // namespace grainfork
