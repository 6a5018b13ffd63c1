#include "run/EventRewind.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "engine/Error.hpp"
#include "io/TextFile.hpp"
#include "run/Pipeline.hpp"
#include "run/Replay.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

namespace fs = std::filesystem;

namespace {

std::string g6(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

/// The drops of the catalog, largest first (ties: the earlier event first).
std::vector<const CatalogEvent*> drops_by_size(const std::vector<CatalogEvent>& catalog) {
    std::vector<const CatalogEvent*> d;
    for (const CatalogEvent& e : catalog)
        if (e.kind == "drop") d.push_back(&e);
    std::stable_sort(d.begin(), d.end(), [](const CatalogEvent* a, const CatalogEvent* b) {
        return a->size > b->size;
    });
    return d;
}

const CatalogEvent* peak_of(const std::vector<CatalogEvent>& catalog) {
    for (const CatalogEvent& e : catalog)
        if (e.kind == "peak") return &e;
    return nullptr;
}

/// A state a rewind can replay from.
struct Base {
    std::uint64_t step = 0;
    double strain = 0.0;
    std::string file, state_hash;
};

}  // namespace

RewindSelection select_rewinds(const std::vector<CatalogEvent>& catalog,
                               const RunConfig::Events& rules) {
    RewindSelection out;
    std::vector<std::pair<std::uint64_t, std::string>> picks;
    if (rules.rewind_peak) {
        if (const CatalogEvent* p = peak_of(catalog))
            picks.emplace_back(p->id, "peak");
        else
            out.warnings.push_back(
                "events.rewind_peak = true selects no event: the catalog holds no confirmed peak");
    }
    const auto drops = drops_by_size(catalog);
    if (rules.rewind_largest > 0) {
        for (std::size_t k = 0; k < drops.size() && k < rules.rewind_largest; ++k)
            picks.emplace_back(drops[k]->id, "largest");
        if (drops.empty())
            out.warnings.push_back(
                "events.rewind_largest = " + std::to_string(rules.rewind_largest) +
                " selects no event: the catalog holds no drop");
    }
    if (rules.rewind_above > 0.0) {
        bool any = false;
        for (const CatalogEvent* d : drops)
            if (d->size > rules.rewind_above) {
                picks.emplace_back(d->id, "above");
                any = true;
            }
        if (!any)
            out.warnings.push_back(
                "events.rewind_above = " + g6(rules.rewind_above) + " selects no event: " +
                (drops.empty() ? std::string("the catalog holds no drop")
                               : "the largest drop is " + g6(drops.front()->size)));
    }
    std::stable_sort(picks.begin(), picks.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [id, rule] : picks)
        if (!out.chosen.empty() && out.chosen.back().event == id)
            out.chosen.back().rule += "+" + rule;
        else
            out.chosen.push_back({id, rule});
    return out;
}

std::vector<std::uint64_t> select_events(const std::vector<CatalogEvent>& catalog,
                                         const std::string& selector) {
    const std::string what = "--at-event " + selector;
    // a plain decimal number (no sign, nothing after it)
    const auto count = [](const std::string& text) -> std::optional<std::uint64_t> {
        if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
            return std::nullopt;
        try {
            return std::stoull(text);
        } catch (const std::exception&) {
            return std::nullopt;  // out of range
        }
    };
    if (selector == "peak") {
        const CatalogEvent* p = peak_of(catalog);
        if (!p) throw Error(what + ": the catalog holds no confirmed peak");
        return {p->id};
    }
    if (selector.rfind("largest:", 0) == 0) {
        const auto n = count(selector.substr(8));
        if (!n || *n == 0) throw Error(what + ": N must be an integer >= 1 (largest:N)");
        const auto drops = drops_by_size(catalog);
        if (drops.empty()) throw Error(what + ": the catalog holds no drop");
        std::vector<std::uint64_t> ids;
        for (std::size_t k = 0; k < drops.size() && k < *n; ++k) ids.push_back(drops[k]->id);
        std::sort(ids.begin(), ids.end());
        return ids;
    }
    const auto id = count(selector);
    if (!id) throw Error(what + ": expected an event id, peak or largest:N");
    for (const CatalogEvent& e : catalog)
        if (e.id == *id) return {*id};
    throw Error(what + ": no event with this id (the catalog holds " +
                std::to_string(catalog.size()) + " events)");
}

std::string read_events_csv(const fs::path& dir) {
    const fs::path file = dir / layout::kEventsCsv;
    if (!fs::exists(file))
        throw Error(dir.string() + ": no events.csv (the run's [events] every = 0: no detectors)");
    return read_text(file);
}

std::vector<CatalogEvent> read_catalog(const fs::path& dir) {
    return parse_events_csv(read_events_csv(dir), (dir / layout::kEventsCsv).string());
}

std::vector<EventSnapshotEntry> rewind_events(const fs::path& dir, Manifest& m,
                                              const RunConfig& config,
                                              const std::vector<RewindChoice>& chosen, double skin,
                                              bool quiet) {
    const RunConfig::Events& ev = config.events;
    const std::vector<CatalogEvent> catalog = read_catalog(dir);
    std::vector<Base> bases{{m.prepared_step, -std::numeric_limits<double>::infinity(),
                             layout::kPrepared, m.prepared_hash}};
    for (const SnapshotEntry& s : m.snapshots)
        bases.push_back({s.step, s.strain, s.file, s.state_hash});
    for (const KeyframeEntry& k : m.keyframes)
        bases.push_back({k.step, k.strain, k.file, k.state_hash});
    std::stable_sort(bases.begin(), bases.end(),
                     [](const Base& a, const Base& b) { return a.step < b.step; });

    std::vector<EventSnapshotEntry> out;
    for (const RewindChoice& c : chosen) {
        const auto it = std::find_if(catalog.begin(), catalog.end(),
                                     [&](const CatalogEvent& e) { return e.id == c.event; });
        if (it == catalog.end())
            throw Error(dir.string() + ": event " + std::to_string(c.event) + " not in events.csv");
        const CatalogEvent& e = *it;
        // the targets: before the onset (clamped to the shear's start), optionally after the end
        ReplayTarget before;
        if (ev.rewind_before_strain > 0.0)
            before.strain = e.onset.strain - ev.rewind_before_strain;
        else
            before.step = e.onset.step >= m.prepared_step + ev.rewind_before_steps
                              ? e.onset.step - ev.rewind_before_steps
                              : m.prepared_step;
        std::vector<std::pair<std::string, ReplayTarget>> targets{{"before", before}};
        if (ev.rewind_after) {
            ReplayTarget after;
            after.step = e.end.step + ev.rewind_after_steps;
            targets.emplace_back("after", after);
        }
        // already made (a rerun after a kill): kept if its file is intact
        const auto listed = [&](const std::string& when) {
            return std::find_if(
                m.event_snapshots.begin(), m.event_snapshots.end(),
                [&](const EventSnapshotEntry& s) { return s.event == e.id && s.when == when; });
        };
        bool all_listed = true;
        for (const auto& [when, t] : targets) {
            auto l = listed(when);
            all_listed = all_listed && l != m.event_snapshots.end() && fs::exists(dir / l->file) &&
                         state_hash(load_snapshot(dir / l->file).state) == l->state_hash;
        }
        if (all_listed) {
            for (const auto& [when, t] : targets) out.push_back(*listed(when));
            continue;
        }
        // the latest base at or before the first target
        const Base* base = &bases.front();
        for (const Base& b : bases) {
            const bool ok = before.step ? b.step <= *before.step
                                        : b.strain < *before.strain && b.step <= e.onset.step;
            if (ok) base = &b;
        }
        State s = load_snapshot(dir / base->file).state;
        if (state_hash(s) != base->state_hash)
            throw Error((dir / base->file).string() +
                        ": state hash does not match the manifest's (cannot rewind from it)");
        if (!quiet)
            std::fprintf(stderr, "grainfork: rewinding event %llu (%s) from %s\n",
                         static_cast<unsigned long long>(e.id), c.rule.c_str(), base->file.c_str());
        ReplayDriver driver(std::move(s), &dir, SimulationOptions{skin});
        fs::create_directories(dir / layout::kEvents);
        for (const auto& [when, t] : targets) {
            try {
                driver.advance(t);
            } catch (const BlowUp&) {
                throw;
            } catch (const Error& err) {
                const std::string w = "event " + std::to_string(e.id) + " " + when + ": " +
                                      err.what() + "; no snapshot made";
                std::fprintf(stderr, "grainfork: warning: %s\n", w.c_str());
                if (std::find(m.event_warnings.begin(), m.event_warnings.end(), w) ==
                    m.event_warnings.end())
                    m.event_warnings.push_back(w);
                m.write(dir);
                break;
            }
            const State& st = driver.simulation().state();
            const std::string rel = layout::event_snapshot_file(e.id, when);
            save_snapshot(dir / rel, st, run_provenance(dir, base->state_hash));
            EventSnapshotEntry entry{
                e.id,      when,           c.rule,
                st.step,   st.strain,      st.time,
                rel,       state_hash(st), static_cast<std::uint64_t>(fs::file_size(dir / rel)),
                base->file};
            auto l = listed(when);
            if (l != m.event_snapshots.end())
                *l = entry;
            else
                m.event_snapshots.push_back(entry);
            std::stable_sort(m.event_snapshots.begin(), m.event_snapshots.end(),
                             [](const EventSnapshotEntry& a, const EventSnapshotEntry& b) {
                                 return a.event != b.event ? a.event < b.event : a.when > b.when;
                             });
            m.write(dir);
            out.push_back(entry);
        }
    }
    return out;
}

std::vector<EventSnapshotEntry> rewind_configured(const fs::path& dir, Manifest& m,
                                                  const RunConfig& config, double skin,
                                                  bool quiet) {
    if (!config.events.rewinds()) return {};
    const RewindSelection sel = select_rewinds(read_catalog(dir), config.events);
    for (const std::string& w : sel.warnings) {
        std::fprintf(stderr, "grainfork: warning: %s\n", w.c_str());
        if (std::find(m.event_warnings.begin(), m.event_warnings.end(), w) ==
            m.event_warnings.end())
            m.event_warnings.push_back(w);
    }
    if (!sel.warnings.empty()) m.write(dir);
    return rewind_events(dir, m, config, sel.chosen, skin, quiet);
}

std::vector<EventSnapshotEntry> event_states(const fs::path& dir, const RunConfig& config,
                                             const std::string& selector, double skin, bool quiet) {
    const std::vector<std::uint64_t> ids = select_events(read_catalog(dir), selector);
    Manifest m = Manifest::read(dir);
    if (m.shear_status != "complete")
        throw Error(dir.string() + ": --at-event " + selector +
                    ": the shear is not complete (the catalog may still change)");
    const auto before = [&](std::uint64_t id) {
        for (const EventSnapshotEntry& e : m.event_snapshots)
            if (e.event == id && e.when == "before") return true;
        return false;
    };
    std::vector<RewindChoice> missing;
    for (std::uint64_t id : ids)
        if (!before(id)) missing.push_back({id, "at-event"});
    if (!missing.empty()) {
        const RunLock lock(dir);
        m = Manifest::read(dir);  // as the lock found it
        RunConfig only_before = config;
        only_before.events.rewind_after = false;
        rewind_events(dir, m, only_before, missing, skin, quiet);
    }
    std::vector<EventSnapshotEntry> out;
    for (std::uint64_t id : ids)
        for (const EventSnapshotEntry& e : m.event_snapshots)
            if (e.event == id && e.when == "before") out.push_back(e);
    return out;
}

}  // namespace grainfork
