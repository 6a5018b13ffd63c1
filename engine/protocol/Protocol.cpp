#include "engine/protocol/Protocol.hpp"

#include <algorithm>

namespace grainfork {

const std::vector<double>& Stage::strain_targets() const {
    static const std::vector<double> none;
    return none;
}

std::uint64_t Stage::quiet_steps(const Simulation&) const {
    return 1;
}

std::uint64_t Observer::steps_to_next(const Simulation& sim) const {
    const std::uint64_t e = every();
    return e == 0 ? 0 : e - sim.step_count() % e;
}

std::uint64_t max_steps_per_run(std::size_t n) {
    constexpr std::uint64_t kParticleSteps = 10'000'000, kMin = 16;
    return std::max(kMin, kParticleSteps / std::max<std::uint64_t>(1, n));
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
                        const std::vector<Observer*>& observers, const std::atomic<bool>* stop,
                        std::uint64_t max_run) {
    RunOutcome out;
    const std::uint64_t longest = max_run > 0 ? max_run : max_steps_per_run(sim.size());
    std::vector<std::uint64_t> due(observers.size());  // the step of each one's next Every event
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
            if (stop && stop->load())
                return {RunOutcome::Kind::Interrupted, "interrupted", out.runs};
            // the steps up to the first one anybody needs to look at, as one run
            const std::uint64_t step = sim.step_count();
            std::uint64_t n = std::clamp<std::uint64_t>(st.quiet_steps(sim), 1, longest);
            for (std::size_t k = 0; k < observers.size(); ++k) {
                const std::uint64_t d = observers[k]->steps_to_next(sim);
                due[k] = d == 0 ? 0 : step + d;
                if (d > 0) n = std::min(n, d);
            }
            const StepStatus status = sim.run(n);
            ++out.runs;
            if (!status) return {RunOutcome::Kind::BlowUp, status.message, out.runs};
            const std::uint64_t now = sim.step_count();
            for (std::size_t k = 0; k < observers.size(); ++k)
                if (due[k] == now) observers[k]->on_event({Event::Kind::Every, st.name()}, sim);
            fire_strain_events(st, sim, observers);
            // A stop requested during this run leaves the stage unfinished even if its end
            // condition now holds: the state is then exactly the one its observers saw (replay
            // relies on this at a stage's last step), and a resume finishes the stage.
            if (stop && stop->load())
                return {RunOutcome::Kind::Interrupted, "interrupted", out.runs};
        }
        emit(observers, {Event::Kind::StageFinished, st.name()}, sim);
        ProtocolState& ps = sim.protocol();
        ps.stage_index += 1;
        ps.stage.clear();
    }
    return out;
}

}  // namespace grainfork
