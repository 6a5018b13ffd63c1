#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "run/EventDetectors.hpp"
#include "run/Replay.hpp"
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

/// One rewind: the states to make of one event and the state they are replayed from. A job of
/// its own (DIR/events/rewind_<id>/, layout::rewind_job_dir): spec.json, result.json, the
/// states in events/. Content-addressed like a branch job: (base hash, spec hash).
struct RewindTask {
    std::uint64_t event = 0;
    std::string rule;  ///< the rules that chose it (the manifest's; not part of the spec)
    /// "before" (then, with rewind_after, "after") and where each is.
    std::vector<std::pair<std::string, ReplayTarget>> targets;
    std::string base_file;  ///< relative to the run directory
    std::string base_hash;
    /// Lowercase hex SHA-256 of "grainfork.rewind.v1\n" + the sorted-key JSON of {"event",
    /// "targets"}: what the states are, not where they come from (base_hash is the parent).
    std::string spec_hash() const;
    /// spec.json: {"kind": "rewind", "event", "targets": [{"when", "step"|"strain"}],
    /// "parent_snapshot", "parent_hash", "spec_hash"}.
    std::string to_json() const;
    /// Parses spec.json (grainfork::Error naming `name`; a spec_hash that does not match counts
    /// as damage).
    static RewindTask from_json(const std::string& text, const std::string& name);
};

/// What a rewind made: its states (rule left empty) and its warnings (a target it could not
/// reach, e.g. beyond the end of the shear: no state is made for it or after it).
struct RewindResult {
    std::vector<EventSnapshotEntry> entries;
    std::vector<std::string> warnings;
};

/// The rewind of `e`: the state `rewind_before_steps` steps (or `rewind_before_strain`) before
/// the onset, clamped to the start of the shear, and with `with_after` the one
/// `rewind_after_steps` after the end, both replayed from the latest earlier state of
/// prepared.gfsnap, the snapshots and the keyframes `m` lists.
RewindTask plan_rewind(const Manifest& m, const RunConfig::Events& rules, const CatalogEvent& e,
                       const std::string& rule, bool with_after);

/// "" if the rewind's job directory holds its valid result (result.json of this spec and base,
/// every state it lists readable with the state hash it records), else what is missing.
std::string rewind_problem(const std::filesystem::path& dir, const RewindTask& task);
/// The result.json of a valid result (rewind_problem empty).
RewindResult read_rewind_result(const std::filesystem::path& dir, const RewindTask& task);
/// Replays the rewind and writes its states, then result.json (atomically, in that order: the
/// result marks the job done). grainfork::BlowUp propagates.
RewindResult make_rewind(const std::filesystem::path& dir, const RewindTask& task, double skin,
                         bool quiet);
/// `grainfork branch-exec DIR/events/rewind_<id>/spec.json`: the body of a rewind process in
/// the branch pool (make_rewind). Returns the exit code: 0, 3 for a blow-up (message on
/// stderr); grainfork::Error propagates (exit 2).
int exec_rewind_job(const std::filesystem::path& spec_file);
/// True if `spec_file` is a rewind's spec.json ("kind": "rewind"), false for anything else
/// (a branch spec, or one that does not parse: exec_branch_job says what is wrong).
bool is_rewind_spec(const std::filesystem::path& spec_file);

/// Makes rewinds elsewhere (`grainfork run`: in the branch pool, branches/RunBranches).
class Rewinder {
  public:
    virtual ~Rewinder() = default;
    /// Starts the rewind and returns at once (a task queued again is not run twice).
    virtual void queue(const RewindTask& task) = 0;
    /// Queues those not queued yet, waits for all and returns their results, in order.
    /// grainfork::Error for one that failed (its failure.json says why) or was cancelled.
    virtual std::vector<RewindResult> results(const std::vector<RewindTask>& tasks) = 0;
};

/// Makes the rewound states of the chosen events (with the rewinder, or in this process), or
/// finds them made (a job whose result is valid is not run again, so a rerun after a kill only
/// makes what is missing), lists them in `m` (written) with their rules, and the warnings in
/// `event_warnings` and on stderr. Returns the entries of the chosen events, in order.
std::vector<EventSnapshotEntry> rewind_events(const std::filesystem::path& dir, Manifest& m,
                                              const RunConfig& config,
                                              const std::vector<RewindChoice>& chosen, double skin,
                                              bool quiet, Rewinder* rewinder = nullptr);

/// Whether the rewind rules select `e` as soon as it is confirmed (the peak, a drop above
/// rewind_above), before the shear is complete: the rule that does, or "".
std::string early_rule(const CatalogEvent& e, const RunConfig::Events& rules);

/// The rewinds of the configured rules once the shear is complete: select_rewinds over the
/// catalog, its warnings on stderr and in the manifest (`event_warnings`), rewind_events.
std::vector<EventSnapshotEntry> rewind_configured(const std::filesystem::path& dir, Manifest& m,
                                                  const RunConfig& config, double skin, bool quiet,
                                                  Rewinder* rewinder = nullptr);

/// The "before" states of the events `selector` names (select_events), made where the manifest
/// lists none (rule "at-event"; under the run's lock): what `branch DIR --at-event` runs from.
std::vector<EventSnapshotEntry> event_states(const std::filesystem::path& dir,
                                             const RunConfig& config, const std::string& selector,
                                             double skin, bool quiet);

}  // namespace grainfork
