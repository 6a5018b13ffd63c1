#include "run/EventRewind.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>

#include "engine/Error.hpp"
#include "io/Sha256.hpp"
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

namespace {

constexpr const char* kRewindTag = "grainfork.rewind.v1\n";

nlohmann::json targets_json(const RewindTask& t) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& [when, target] : t.targets) {
        nlohmann::json x{{"when", when}};
        if (target.step) x["step"] = *target.step;
        if (target.strain) x["strain"] = *target.strain;
        a.push_back(x);
    }
    return a;
}

fs::path job_dir(const fs::path& dir, const RewindTask& t) {
    return dir / layout::rewind_job_dir(t.event);
}

nlohmann::ordered_json entry_json(const EventSnapshotEntry& e) {
    return {{"event", e.event},           {"when", e.when},   {"step", e.step},
            {"strain", e.strain},         {"time", e.time},   {"file", e.file},
            {"state_hash", e.state_hash}, {"bytes", e.bytes}, {"base", e.base}};
}

}  // namespace

std::string RewindTask::spec_hash() const {
    const nlohmann::json j{{"event", event}, {"targets", targets_json(*this)}};
    return sha256_hex(std::string(kRewindTag) + j.dump());
}

std::string RewindTask::to_json() const {
    nlohmann::ordered_json j;
    j["kind"] = "rewind";
    j["event"] = event;
    j["targets"] = targets_json(*this);
    j["parent_snapshot"] = base_file;
    j["parent_hash"] = base_hash;
    j["spec_hash"] = spec_hash();
    return j.dump(2) + "\n";
}

RewindTask RewindTask::from_json(const std::string& text, const std::string& name) {
    RewindTask t;
    try {
        const nlohmann::json j = nlohmann::json::parse(text);
        if (j.at("kind").get<std::string>() != "rewind")
            throw Error(name + ": kind is not \"rewind\"");
        t.event = j.at("event").get<std::uint64_t>();
        for (const auto& x : j.at("targets")) {
            ReplayTarget target;
            if (x.contains("step")) target.step = x.at("step").get<std::uint64_t>();
            if (x.contains("strain")) target.strain = x.at("strain").get<double>();
            if (target.step.has_value() == target.strain.has_value())
                throw Error(name + ": a target needs exactly one of step and strain");
            t.targets.emplace_back(x.at("when").get<std::string>(), target);
        }
        t.base_file = j.at("parent_snapshot").get<std::string>();
        t.base_hash = j.at("parent_hash").get<std::string>();
        if (j.at("spec_hash").get<std::string>() != t.spec_hash())
            throw Error(name + ": spec_hash does not match its content (damaged)");
    } catch (const nlohmann::json::exception& e) {
        throw Error(name + ": not a rewind spec: " + e.what());
    }
    if (t.targets.empty()) throw Error(name + ": no targets");
    return t;
}

RewindTask plan_rewind(const Manifest& m, const RunConfig::Events& ev, const CatalogEvent& e,
                       const std::string& rule, bool with_after) {
    RewindTask t;
    t.event = e.id;
    t.rule = rule;
    ReplayTarget before;
    if (ev.rewind_before_strain > 0.0)
        before.strain = e.onset.strain - ev.rewind_before_strain;
    else
        before.step = e.onset.step >= m.prepared_step + ev.rewind_before_steps
                          ? e.onset.step - ev.rewind_before_steps
                          : m.prepared_step;
    t.targets.emplace_back("before", before);
    if (with_after) {
        ReplayTarget after;
        after.step = e.end.step + ev.rewind_after_steps;
        t.targets.emplace_back("after", after);
    }
    // the latest base at or before the first target
    std::vector<Base> bases{{m.prepared_step, -std::numeric_limits<double>::infinity(),
                             layout::kPrepared, m.prepared_hash}};
    for (const SnapshotEntry& s : m.snapshots)
        bases.push_back({s.step, s.strain, s.file, s.state_hash});
    for (const KeyframeEntry& k : m.keyframes)
        bases.push_back({k.step, k.strain, k.file, k.state_hash});
    std::stable_sort(bases.begin(), bases.end(),
                     [](const Base& a, const Base& b) { return a.step < b.step; });
    const Base* base = &bases.front();
    for (const Base& b : bases) {
        const bool ok = before.step ? b.step <= *before.step
                                    : b.strain < *before.strain && b.step <= e.onset.step;
        if (ok) base = &b;
    }
    t.base_file = base->file;
    t.base_hash = base->state_hash;
    return t;
}

std::string rewind_problem(const fs::path& dir, const RewindTask& task) {
    const fs::path file = job_dir(dir, task) / "result.json";
    if (!fs::exists(file)) return "no result.json";
    try {
        const nlohmann::json j = nlohmann::json::parse(read_text(file));
        if (j.at("status").get<std::string>() != "ok")
            return "result.json status " + j.at("status").get<std::string>();
        if (j.at("spec_hash").get<std::string>() != task.spec_hash() ||
            j.at("parent_hash").get<std::string>() != task.base_hash)
            return "result.json is of another rewind (spec or base differs)";
        for (const auto& e : j.at("entries")) {
            const fs::path state = dir / e.at("file").get<std::string>();
            if (!fs::exists(state)) return state.string() + " is missing";
            if (state_hash(load_snapshot(state).state) != e.at("state_hash").get<std::string>())
                return state.string() + ": state hash does not match result.json";
        }
    } catch (const std::exception& e) {
        return file.string() + ": " + e.what();
    }
    return "";
}

RewindResult read_rewind_result(const fs::path& dir, const RewindTask& task) {
    const fs::path file = job_dir(dir, task) / "result.json";
    RewindResult r;
    try {
        const nlohmann::json j = nlohmann::json::parse(read_text(file));
        for (const auto& x : j.at("entries"))
            r.entries.push_back(
                {x.at("event").get<std::uint64_t>(), x.at("when").get<std::string>(), "",
                 x.at("step").get<std::uint64_t>(), x.at("strain").get<double>(),
                 x.at("time").get<double>(), x.at("file").get<std::string>(),
                 x.at("state_hash").get<std::string>(), x.at("bytes").get<std::uint64_t>(),
                 x.at("base").get<std::string>()});
        for (const auto& w : j.at("warnings")) r.warnings.push_back(w.get<std::string>());
    } catch (const nlohmann::json::exception& e) {
        throw Error(file.string() + ": " + e.what());
    }
    return r;
}

RewindResult make_rewind(const fs::path& dir, const RewindTask& task, double skin, bool quiet) {
    State s = load_snapshot(dir / task.base_file).state;
    if (state_hash(s) != task.base_hash)
        throw Error((dir / task.base_file).string() +
                    ": state hash does not match the manifest's (cannot rewind from it)");
    if (!quiet)
        std::fprintf(stderr, "grainfork: rewinding event %llu from %s\n",
                     static_cast<unsigned long long>(task.event), task.base_file.c_str());
    ReplayDriver driver(std::move(s), &dir, SimulationOptions{skin});
    fs::create_directories(job_dir(dir, task));
    RewindResult r;
    for (const auto& [when, target] : task.targets) {
        try {
            driver.advance(target);
        } catch (const BlowUp&) {
            throw;
        } catch (const Error& err) {
            r.warnings.push_back("event " + std::to_string(task.event) + " " + when + ": " +
                                 err.what() + "; no snapshot made");
            break;
        }
        const State& st = driver.simulation().state();
        const std::string rel = layout::event_snapshot_file(task.event, when);
        save_snapshot(dir / rel, st, run_provenance(dir, task.base_hash));
        r.entries.push_back({task.event, when, "", st.step, st.strain, st.time, rel, state_hash(st),
                             static_cast<std::uint64_t>(fs::file_size(dir / rel)), task.base_file});
    }
    nlohmann::ordered_json j;
    j["kind"] = "rewind";
    j["status"] = "ok";
    j["parent_hash"] = task.base_hash;
    j["spec_hash"] = task.spec_hash();
    j["entries"] = nlohmann::ordered_json::array();
    for (const EventSnapshotEntry& e : r.entries) j["entries"].push_back(entry_json(e));
    j["warnings"] = r.warnings;
    write_text_atomic(job_dir(dir, task) / "result.json", j.dump(2) + "\n");
    return r;
}

int exec_rewind_job(const fs::path& spec_file) {
    const RewindTask task = RewindTask::from_json(read_text(spec_file), spec_file.string());
    // DIR/events/rewind_<id>/spec.json
    const fs::path dir = fs::absolute(spec_file).parent_path().parent_path().parent_path();
    if (fs::absolute(spec_file).parent_path() !=
        fs::absolute(dir / layout::rewind_job_dir(task.event)))
        throw Error(spec_file.string() + ": not in the run directory's " +
                    layout::rewind_job_dir(task.event));
    try {
        make_rewind(dir, task, SimulationOptions{}.skin, true);
    } catch (const BlowUp& e) {
        std::fprintf(stderr, "grainfork: rewind of event %llu blew up: %s\n",
                     static_cast<unsigned long long>(task.event), e.what());
        return 3;
    }
    return 0;
}

bool is_rewind_spec(const fs::path& spec_file) {
    try {
        const nlohmann::json j = nlohmann::json::parse(read_text(spec_file));
        return j.is_object() && j.value("kind", "") == "rewind";
    } catch (const std::exception&) {
        return false;
    }
}

std::string early_rule(const CatalogEvent& e, const RunConfig::Events& rules) {
    if (e.kind == "peak" && rules.rewind_peak) return "peak";
    if (e.kind == "drop" && rules.rewind_above > 0.0 && e.size > rules.rewind_above) return "above";
    return "";
}

std::vector<EventSnapshotEntry> rewind_events(const fs::path& dir, Manifest& m,
                                              const RunConfig& config,
                                              const std::vector<RewindChoice>& chosen, double skin,
                                              bool quiet, Rewinder* rewinder) {
    const std::vector<CatalogEvent> catalog = read_catalog(dir);
    std::vector<RewindTask> tasks;
    for (const RewindChoice& c : chosen) {
        const auto it = std::find_if(catalog.begin(), catalog.end(),
                                     [&](const CatalogEvent& e) { return e.id == c.event; });
        if (it == catalog.end())
            throw Error(dir.string() + ": event " + std::to_string(c.event) + " not in events.csv");
        tasks.push_back(plan_rewind(m, config.events, *it, c.rule, config.events.rewind_after));
    }
    std::vector<RewindResult> results;
    if (rewinder) {
        results = rewinder->results(tasks);
    } else {
        for (const RewindTask& t : tasks)
            results.push_back(rewind_problem(dir, t).empty() ? read_rewind_result(dir, t)
                                                             : make_rewind(dir, t, skin, quiet));
    }
    std::vector<EventSnapshotEntry> out;
    for (std::size_t k = 0; k < tasks.size(); ++k) {
        for (const std::string& w : results[k].warnings) {
            std::fprintf(stderr, "grainfork: warning: %s\n", w.c_str());
            if (std::find(m.event_warnings.begin(), m.event_warnings.end(), w) ==
                m.event_warnings.end())
                m.event_warnings.push_back(w);
        }
        for (EventSnapshotEntry e : results[k].entries) {
            e.rule = tasks[k].rule;
            const auto l = std::find_if(m.event_snapshots.begin(), m.event_snapshots.end(),
                                        [&](const EventSnapshotEntry& s) {
                                            return s.event == e.event && s.when == e.when;
                                        });
            if (l != m.event_snapshots.end())
                *l = e;
            else
                m.event_snapshots.push_back(e);
            out.push_back(e);
        }
    }
    std::stable_sort(m.event_snapshots.begin(), m.event_snapshots.end(),
                     [](const EventSnapshotEntry& a, const EventSnapshotEntry& b) {
                         return a.event != b.event ? a.event < b.event : a.when > b.when;
                     });
    m.write(dir);
    return out;
}

std::vector<EventSnapshotEntry> rewind_configured(const fs::path& dir, Manifest& m,
                                                  const RunConfig& config, double skin, bool quiet,
                                                  Rewinder* rewinder) {
    if (!config.events.rewinds()) return {};
    const RewindSelection sel = select_rewinds(read_catalog(dir), config.events);
    for (const std::string& w : sel.warnings) {
        std::fprintf(stderr, "grainfork: warning: %s\n", w.c_str());
        if (std::find(m.event_warnings.begin(), m.event_warnings.end(), w) ==
            m.event_warnings.end())
            m.event_warnings.push_back(w);
    }
    if (!sel.warnings.empty()) m.write(dir);
    return rewind_events(dir, m, config, sel.chosen, skin, quiet, rewinder);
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
