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
        Every,          ///< the global step count is a multiple of the observer's period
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
    /// Period of Every events in steps (0: none). Fired when state.step % every == 0.
    virtual std::uint64_t every() const { return 0; }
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
    /// Checked before every step of the stage, and once at its start.
    virtual bool done(Simulation& sim) const = 0;
    /// Progress in [0, 1] for the ETA display, or a negative number if unknown.
    virtual double progress(const Simulation&) const { return -1.0; }
    /// Strains at which StrainReached fires during this stage (sorted ascending).
    virtual const std::vector<double>& strain_targets() const;
};

using Protocol = std::vector<std::unique_ptr<Stage>>;

struct RunOutcome {
    enum class Kind { Finished, Interrupted, BlowUp } kind = Kind::Finished;
    std::string message;
};

/// The run loop, written once: runs `protocol` from where the state's ProtocolState says it
/// stands (a fresh state starts at stage 0), emitting events to the observers in their order.
/// Returns Interrupted as soon as `*stop` becomes true (between two steps). A state that has
/// finished another protocol (e.g. the preparation) must have its ProtocolState reset first.
///
/// StrainReached γ_k fires at the first state of the stage (its start, or the end of a step)
/// whose accumulated strain is >= γ_k; several targets crossed by one step fire in order, each
/// exactly once, and a resumed run does not fire again what fired before its snapshot.
RunOutcome run_protocol(const Protocol& protocol, Simulation& sim,
                        const std::vector<Observer*>& observers,
                        const std::atomic<bool>* stop = nullptr);

}  // namespace grainfork
