#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "run/EventDetectors.hpp"
#include "run/RunConfig.hpp"
#include "run/RunDirectory.hpp"

namespace grainfork {

/// An event chosen for a rewind and the rules that chose it ("peak", "largest", "above",
/// joined by '+'; "cli" for `branch --at-event`).
struct RewindChoice {
    std::uint64_t event = 0;
    std::string rule;
};

struct RewindSelection {
    std::vector<RewindChoice> chosen;   ///< by event id
    std::vector<std::string> warnings;  ///< one per rule that selected no event
};

/// The events the `[events]` rewind rules select from the catalog: the peak (rewind_peak),
/// the rewind_largest largest drops (ties: the earlier), every drop with size > rewind_above.
RewindSelection select_rewinds(const std::vector<CatalogEvent>& catalog,
                               const RunConfig::Events& rules);

/// The events a `--at-event` selector names: an id, "peak" or "largest:N" (grainfork::Error
/// naming the selector if malformed or if it selects nothing).
std::vector<std::uint64_t> select_events(const std::vector<CatalogEvent>& catalog,
                                         const std::string& selector);

/// The text of DIR/events.csv (grainfork::Error if the run has none): what `events DIR --csv`
/// prints and Python's Run.events() reads.
std::string read_events_csv(const std::filesystem::path& dir);
/// DIR/events.csv parsed (grainfork::Error if the run has none).
std::vector<CatalogEvent> read_catalog(const std::filesystem::path& dir);

/// Makes the rewound states of the chosen events, or finds them in the manifest (a file whose
/// state hash matches is kept, so a rerun after a kill only makes what is missing): the state
/// `rewind_before_steps` steps (or `rewind_before_strain`) before the onset, clamped to the
/// start of the shear, and with `rewind_after` the one `rewind_after_steps` after the end,
/// each replayed from the latest earlier state of prepared.gfsnap, the snapshots and the
/// keyframes. Each is written to events/ and listed in `m` (written after each). Returns the
/// entries of the chosen events, in order.
std::vector<EventSnapshotEntry> rewind_events(const std::filesystem::path& dir, Manifest& m,
                                              const RunConfig& config,
                                              const std::vector<RewindChoice>& chosen, double skin,
                                              bool quiet);

/// The rewinds of the configured rules once the shear is complete: select_rewinds over the
/// catalog, its warnings on stderr and in the manifest (`event_warnings`), rewind_events.
std::vector<EventSnapshotEntry> rewind_configured(const std::filesystem::path& dir, Manifest& m,
                                                  const RunConfig& config, double skin, bool quiet);

/// The "before" states of the events `selector` names (select_events), made where the manifest
/// lists none (rule "at-event"; under the run's lock): what `branch DIR --at-event` runs from.
std::vector<EventSnapshotEntry> event_states(const std::filesystem::path& dir,
                                             const RunConfig& config, const std::string& selector,
                                             double skin, bool quiet);

}  // namespace grainfork
