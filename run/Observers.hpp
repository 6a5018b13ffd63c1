#pragma once
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "engine/protocol/Protocol.hpp"
#include "io/ThermoCsv.hpp"
#include "run/EventDetectors.hpp"

namespace grainfork {

/// Writes a thermo row (with the stage column) every `every` steps and when a stage finishes,
/// except for the first `skip_stage_ends` stage ends (a resumed run whose file already holds
/// them).
class ThermoObserver final : public Observer {
  public:
    ThermoObserver(ThermoCsv& csv, std::uint64_t every, std::uint64_t skip_stage_ends = 0)
        : csv_(csv), every_(every), skip_(skip_stage_ends) {}
    std::uint64_t every() const override { return every_; }
    void on_event(const Event& e, Simulation& sim) override;

  private:
    ThermoCsv& csv_;
    std::uint64_t every_;
    std::uint64_t skip_;
};

/// Progress on stderr, at most once per `interval` of wall time: stage, strain or time,
/// steps/s and ETA (from the stage's progress fraction).
class ProgressObserver final : public Observer {
  public:
    ProgressObserver(const Protocol& protocol, double interval_seconds = 2.0)
        : protocol_(protocol), interval_(interval_seconds) {}
    std::uint64_t every() const override { return 500; }
    void on_event(const Event& e, Simulation& sim) override;

  private:
    const Protocol& protocol_;
    double interval_;
    std::chrono::steady_clock::time_point last_{}, stage_start_{};
    std::uint64_t last_step_ = 0;
    double steps_per_s_ = 0.0;
};

/// Calls `action` at every StrainReached event (the snapshot writer), or every `period` steps
/// (the checkpoint writer) when constructed with a period.
class CallbackObserver final : public Observer {
  public:
    using Action = std::function<void(const Event&, Simulation&)>;
    CallbackObserver(Event::Kind kind, Action action, std::uint64_t period = 0)
        : kind_(kind), action_(std::move(action)), period_(period) {}
    std::uint64_t every() const override { return period_; }
    void on_event(const Event& e, Simulation& sim) override {
        if (e.kind == kind_) action_(e, sim);
    }

  private:
    Event::Kind kind_;
    Action action_;
    std::uint64_t period_;
};

/// Calls `action` at the first multiple of kEvery steps after each `interval_seconds` of wall
/// time since it last acted (it returns true), construction or restart(): the wall-clock
/// checkpoints (0: never). It looks at the clock every kEvery steps, not every step, so that
/// the steps in between run as one (run_protocol). Wall time decides only when a resume point
/// is written, never a result.
class WallClockObserver final : public Observer {
  public:
    using Action = std::function<bool(const Event&, Simulation&)>;
    WallClockObserver(double interval_seconds, Action action)
        : interval_(interval_seconds), action_(std::move(action)) {}
    bool enabled() const { return interval_ > 0.0; }
    void restart() { last_ = std::chrono::steady_clock::now(); }
    static constexpr std::uint64_t kEvery = 100;
    std::uint64_t every() const override { return enabled() ? kEvery : 0; }
    void on_event(const Event& e, Simulation& sim) override {
        if (e.kind != Event::Kind::Every) return;
        const auto now = std::chrono::steady_clock::now();
        if (std::chrono::duration<double>(now - last_).count() < interval_) return;
        if (action_(e, sim)) last_ = now;
    }

  private:
    double interval_;
    Action action_;
    std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

/// Feeds the event detectors every `events.every` steps with the observables (and the elastic
/// energy) and appends each event they confirm to events.csv (one write and flush per line; a
/// resumed run first cuts the file back to the events of its resume point: open_events_csv).
class EventObserver final : public Observer {
  public:
    EventObserver(const std::filesystem::path& file, EventDetectors detectors);
    ~EventObserver() override;
    EventObserver(const EventObserver&) = delete;
    EventObserver& operator=(const EventObserver&) = delete;
    std::uint64_t every() const override { return detectors_.params().every; }
    void on_event(const Event& e, Simulation& sim) override;
    /// The detectors' state (stored with each resume point).
    std::string state() const { return detectors_.state_json(); }
    /// Called with each event once its row is in the file.
    std::function<void(const CatalogEvent&)> on_confirmed;

  private:
    std::filesystem::path file_;
    EventDetectors detectors_;
    std::FILE* out_ = nullptr;
};

/// The sample the detectors see of the simulation's last force evaluation.
EventSample event_sample(const Simulation& sim);

/// Makes `file` hold the header and the first `rows` events of its current content (none if
/// `rows` is 0), atomically; grainfork::Error if it holds fewer.
void open_events_csv(const std::filesystem::path& file, std::uint64_t rows);

}  // namespace grainfork
