#include "engine/protocol/Protocol.hpp"

namespace grainfork {

const std::vector<double>& Stage::strain_targets() const {
    static const std::vector<double> none;
    return none;
}

namespace {

void emit(const std::vector<Observer*>& obs, const Event& e, Simulation& sim) {
    for (Observer* o : obs) o->on_event(e, sim);
}

void fire_strain_events(const Stage& st, Simulation& sim, const std::vector<Observer*>& obs) {
    const auto& targets = st.strain_targets();
    ProtocolState& ps = sim.protocol();
    while (ps.next_event < targets.size() && sim.strain() >= targets[ps.next_event]) {
        const std::size_t k = ps.next_event;
        ps.next_event += 1;  // advanced first, so a snapshot taken by an observer resumes after it
        emit(obs, {Event::Kind::StrainReached, st.name(), k, targets[k]}, sim);
    }
}

}  // namespace

RunOutcome run_protocol(const Protocol& protocol, Simulation& sim,
                        const std::vector<Observer*>& observers, const std::atomic<bool>* stop) {
    while (sim.protocol().stage_index < protocol.size()) {
        const Stage& st = *protocol[sim.protocol().stage_index];
        if (sim.protocol().stage != st.name()) {  // fresh start (not a resume)
            ProtocolState& ps = sim.protocol();
            ps.stage = st.name();
            ps.stage_start_step = sim.step_count();
            ps.stage_start_time = sim.time();
            ps.stage_start_strain = sim.strain();
            ps.next_event = 0;
            ps.aux = 0.0;
            st.begin(sim);
            emit(observers, {Event::Kind::StageStarted, st.name()}, sim);
            fire_strain_events(st, sim, observers);
        }
        while (!st.done(sim)) {
            if (stop && stop->load()) return {RunOutcome::Kind::Interrupted, "interrupted"};
            const StepStatus status = sim.step();
            if (!status) return {RunOutcome::Kind::BlowUp, status.message};
            const std::uint64_t step = sim.step_count();
            for (Observer* o : observers)
                if (o->every() > 0 && step % o->every() == 0)
                    o->on_event({Event::Kind::Every, st.name()}, sim);
            fire_strain_events(st, sim, observers);
            // A stop requested during this step leaves the stage unfinished even if its end
            // condition now holds: the state is then exactly the one its observers saw (replay
            // relies on this at a stage's last step), and a resume finishes the stage.
            if (stop && stop->load()) return {RunOutcome::Kind::Interrupted, "interrupted"};
        }
        emit(observers, {Event::Kind::StageFinished, st.name()}, sim);
        ProtocolState& ps = sim.protocol();
        ps.stage_index += 1;
        ps.stage.clear();
    }
    return {};
}

}  // namespace grainfork
