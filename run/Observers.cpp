#include "run/Observers.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>

#include "engine/Error.hpp"
#include "io/FileError.hpp"
#include "io/TextFile.hpp"

namespace grainfork {

void ThermoObserver::on_event(const Event& e, Simulation& sim) {
    if (e.kind != Event::Kind::Every && e.kind != Event::Kind::StageFinished) return;
    if (e.kind == Event::Kind::StageFinished && skip_ > 0) {
        --skip_;
        return;
    }
    csv_.write(sim.observe(), e.stage, sim.dynamics().deformation.shear_rate());
    if (e.kind == Event::Kind::StageFinished) csv_.flush();
}

namespace {
std::string hms(double s) {
    char buf[32];
    if (s < 0 || !std::isfinite(s)) return "?";
    const long t = static_cast<long>(s + 0.5);
    if (t >= 3600)
        std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
    else
        std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
    return buf;
}
}  // namespace

void ProgressObserver::on_event(const Event& e, Simulation& sim) {
    const auto now = std::chrono::steady_clock::now();
    if (e.kind == Event::Kind::StageStarted) {
        stage_start_ = last_ = now;
        last_step_ = sim.step_count();
        std::fprintf(stderr, "[%s] started at step %llu\n", e.stage.c_str(),
                     static_cast<unsigned long long>(sim.step_count()));
        return;
    }
    if (e.kind == Event::Kind::StageFinished) {
        const Observables o = sim.observe();
        std::fprintf(stderr,
                     "[%s] finished at step %llu: P = %.4g, phi = %.4f, Z = %.3f, strain = %.4g\n",
                     e.stage.c_str(), static_cast<unsigned long long>(sim.step_count()), o.pressure,
                     o.phi, o.z, sim.strain());
        return;
    }
    if (e.kind != Event::Kind::Every) return;
    if (last_ == std::chrono::steady_clock::time_point{}) {
        last_ = stage_start_ = now;
        last_step_ = sim.step_count();
        return;
    }
    const double dt = std::chrono::duration<double>(now - last_).count();
    if (dt < interval_) return;
    steps_per_s_ = static_cast<double>(sim.step_count() - last_step_) / dt;
    last_ = now;
    last_step_ = sim.step_count();
    const auto idx = sim.protocol().stage_index;
    double frac = idx < protocol_.size() ? protocol_[idx]->progress(sim) : -1.0;
    const double elapsed = std::chrono::duration<double>(now - stage_start_).count();
    std::string eta = "?";
    if (frac > 1e-6 && frac <= 1.0) eta = hms(elapsed * (1.0 - frac) / frac);
    if (e.stage == "shear")
        std::fprintf(stderr, "[shear] strain %.4g (%.1f%%)  %.3g steps/s  ETA %s\n", sim.strain(),
                     100.0 * frac, steps_per_s_, eta.c_str());
    else
        std::fprintf(
            stderr, "[%s] t = %.4g%s  %.3g steps/s  ETA %s\n", e.stage.c_str(), sim.time(),
            frac >= 0 ? (" (" + std::to_string(static_cast<int>(100 * frac)) + "%)").c_str() : "",
            steps_per_s_, eta.c_str());
}

EventSample event_sample(const Simulation& sim) {
    const Observables o = sim.observe();
    return {o.step, o.time, o.strain, o.tau, o.ke, o.z, sim.normal_energy(), o.contacts};
}

EventObserver::EventObserver(const std::filesystem::path& file, EventDetectors detectors)
    : file_(file), detectors_(std::move(detectors)) {
    out_ = std::fopen(file.c_str(), "a");
    if (!out_) throw_file_error(file, "cannot open for appending", errno);
}

EventObserver::~EventObserver() {
    if (out_) std::fclose(out_);
}

void EventObserver::on_event(const Event& e, Simulation& sim) {
    if (e.kind != Event::Kind::Every) return;
    for (const CatalogEvent& ev : detectors_.feed(event_sample(sim))) {
        const std::string row = event_row(ev);
        if (std::fputs(row.c_str(), out_) < 0 || std::fflush(out_) != 0)
            throw_file_error(file_, "write failed", errno);
        if (on_confirmed) on_confirmed(ev);
    }
}

void open_events_csv(const std::filesystem::path& file, std::uint64_t rows) {
    std::string text = events_csv_header();
    if (rows > 0) {
        const auto events = parse_events_csv(
            std::filesystem::exists(file) ? read_text(file) : events_csv_header(), file.string());
        if (events.size() < rows)
            throw Error(file.string() + ": holds " + std::to_string(events.size()) +
                        " events, the resume point " + std::to_string(rows) +
                        " (was it edited or removed?)");
        for (std::uint64_t k = 0; k < rows; ++k) text += event_row(events[k]);
    }
    if (!std::filesystem::exists(file) || read_text(file) != text) write_text_atomic(file, text);
}

}  // namespace grainfork
