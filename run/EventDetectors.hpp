#pragma once
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

namespace grainfork {

/// Parameters of the plastic-event detectors (`[events]`, docs/config.md). Pure values: the
/// run configuration validates them (RunConfig), the detectors only read them.
struct EventParams {
    /// Steps between two samples of the observables (0: detectors off).
    std::uint64_t every = 0;
    /// A stress drop is catalogued if its size Δτ = τ_onset − τ_end exceeds both thresholds
    /// (0 switches one off): `drop_absolute` in E·d̄, `drop_relative` as a fraction of τ_onset.
    double drop_absolute = 0.0;
    double drop_relative = 0.01;
    /// The transient's τ peak is confirmed once τ <= (1 − peak_fraction)·τ_peak.
    double peak_fraction = 0.05;
    /// A kinetic-energy burst: ke > ke_factor × the median of the last `ke_window` samples
    /// (0: no burst detector). The burst ends at the first sample back at or below.
    double ke_factor = 0.0;
    std::uint64_t ke_window = 51;
    /// Z levels whose crossings are catalogued (up or down, between two samples).
    std::vector<double> z_levels;
    bool operator==(const EventParams&) const = default;
};

/// What the detectors see at one sample (from Observables, plus the elastic energy).
struct EventSample {
    std::uint64_t step = 0;
    double time = 0.0;
    double strain = 0.0;
    double tau = 0.0;     ///< −σ_xy, E·d̄
    double ke = 0.0;      ///< kinetic energy (non-affine translation + spin)
    double z = 0.0;       ///< coordination number
    double energy = 0.0;  ///< elastic energy stored in the normal springs
    std::uint64_t contacts = 0;
    bool operator==(const EventSample&) const = default;
};

/// One line of DIR/events.csv. For a drop: onset = the last sample before τ starts falling,
/// end = the last falling sample; size = τ_onset − τ_end; energy = elastic energy released
/// (onset − end); contacts_lost = contacts(onset) − contacts(end). For the peak: onset = the
/// maximum, end = the sample that confirmed it; size = τ_peak − τ_end. For a ke burst: onset =
/// the first sample above the threshold, end = the first back below; value = the highest ke,
/// size = value / median at onset. For a Z crossing: onset and end the two samples around it,
/// value = the level, size = Z_end − Z_onset (its sign: the direction).
struct CatalogEvent {
    std::uint64_t id = 0;  ///< 1, 2, … in the order the events are confirmed
    std::string kind;      ///< drop | peak | ke_burst | z_crossing
    EventSample onset, end;
    double size = 0.0;
    double value = 0.0;
    double duration() const { return end.time - onset.time; }
    double energy_released() const { return onset.energy - end.energy; }
    std::int64_t contacts_lost() const {
        return static_cast<std::int64_t>(onset.contacts) - static_cast<std::int64_t>(end.contacts);
    }
    bool operator==(const CatalogEvent&) const = default;
};

/// The header of events.csv (docs/run-directory.md) and one row ("%.17g": doubles read back
/// bitwise); parse_event_row is its inverse (grainfork::Error naming `where` if malformed).
std::string events_csv_header();
std::string event_row(const CatalogEvent& e);
CatalogEvent parse_event_row(const std::string& line, const std::string& where);
/// Every row of an events.csv text (without its header).
std::vector<CatalogEvent> parse_events_csv(const std::string& text, const std::string& where);

/// The detectors, fed one sample at a time in step order: stress drops, the transient's τ peak,
/// kinetic-energy bursts, Z crossings. No I/O, no clock: the same samples give the same events.
/// Their whole state round-trips through state_json()/from_state_json(), which is how a
/// checkpoint carries it (the run stores it next to each resume point in manifest.json).
class EventDetectors {
  public:
    explicit EventDetectors(EventParams params);
    /// Feeds the sample; returns the events it completes (in the order drop, peak, ke burst,
    /// Z crossings), numbered on from the previous ones.
    std::vector<CatalogEvent> feed(const EventSample& s);
    /// Events confirmed so far (how many rows events.csv holds).
    std::uint64_t confirmed() const { return next_id_ - 1; }
    const EventParams& params() const { return params_; }

    std::string state_json() const;
    /// The detectors in the state `json` (from state_json()); grainfork::Error naming `where`.
    static EventDetectors from_state_json(EventParams params, const std::string& json,
                                          const std::string& where);
    /// Same parameters and the same state (what state_json() holds; fields of an inactive
    /// detector are not part of it).
    bool operator==(const EventDetectors& o) const {
        return params_ == o.params_ && state_json() == o.state_json();
    }

  private:
    CatalogEvent make(const char* kind, const EventSample& onset, const EventSample& end,
                      double size, double value);
    bool drop_counts(double tau_onset, double size) const;

    EventParams params_;
    std::uint64_t next_id_ = 1;
    bool have_prev_ = false;
    EventSample prev_;
    // drop
    bool in_drop_ = false;
    EventSample drop_onset_;
    // peak
    bool peak_done_ = false;
    bool have_peak_ = false;
    EventSample peak_;
    // ke burst
    std::deque<double> ke_window_;
    bool in_burst_ = false;
    EventSample burst_onset_;
    double burst_median_ = 0.0, burst_max_ = 0.0;
};

}  // namespace grainfork
