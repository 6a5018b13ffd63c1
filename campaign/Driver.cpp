#include "campaign/Driver.hpp"

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "campaign/Tasks.hpp"
#include "engine/Error.hpp"
#include "io/Sha256.hpp"
#include "io/TextFile.hpp"

namespace grainfork {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

namespace {

/// The driver's view of one item.
struct Item {
    enum class State { Pending, Alive, Done, Failed, Blocked } state = State::Pending;
    int attempts = 0;  ///< submissions in this run of the driver
    int sub = -1;      ///< its current submission (index into subs) while Alive
    std::string detail;
};

struct Ledger {
    std::vector<TaskUnit> units;
    std::map<std::string, std::size_t> index;  ///< unit id → position
    std::vector<std::vector<Item>> items;      ///< per unit
    std::vector<Submission> subs;
    std::string written;  ///< the submissions.json last written
};

std::vector<Submission> read_submissions(const fs::path& dir, const std::string& backend) {
    std::vector<Submission> v;
    const fs::path f = dir / campaign_layout::kState;
    if (!fs::exists(f)) return v;
    try {
        const json j = json::parse(read_text(f));
        if (j.value("backend", "") != backend)
            return v;  // another backend's jobs: not ours to track
        for (const auto& s : j.at("submissions"))
            v.push_back({s.at("unit").get<std::string>(),
                         s.at("items").get<std::vector<std::size_t>>(),
                         s.at("handle").get<std::string>(), s.at("attempt").get<int>(),
                         s.at("after").get<std::vector<std::string>>()});
    } catch (const std::exception& e) {
        throw Error(f.string() + ": damaged (" + e.what() +
                    "); remove it if no job of this campaign "
                    "is queued any more");
    }
    return v;
}

/// Records the submissions that still have items alive, so a later driver adopts them (and
/// --status can show them); rewritten only when that changes.
void write_submissions(const fs::path& dir, const std::string& backend, Ledger& l) {
    json subs = json::array();
    for (std::size_t s = 0; s < l.subs.size(); ++s) {
        const Submission& sub = l.subs[s];
        std::vector<std::size_t> alive;
        const auto& items = l.items[l.index.at(sub.unit)];
        for (std::size_t i : sub.items)
            if (items[i].state == Item::State::Alive && items[i].sub == static_cast<int>(s))
                alive.push_back(i);
        if (alive.empty()) continue;
        subs.push_back({{"unit", sub.unit},
                        {"items", alive},
                        {"handle", sub.handle},
                        {"attempt", sub.attempt},
                        {"after", sub.after}});
    }
    const std::string text = json{{"backend", backend}, {"submissions", subs}}.dump(2) + "\n";
    if (text == l.written) return;
    write_text_atomic(dir / campaign_layout::kState, text);
    l.written = text;
}

bool ended(Item::State s) {
    return s == Item::State::Done || s == Item::State::Failed || s == Item::State::Blocked;
}

}  // namespace

std::string write_campaign_results(const fs::path& dir) {
    const CampaignPlan plan = CampaignPlan::read(dir);
    json items = json::object();
    std::string all;
    bool complete = true;
    for (const auto& u : plan.units()) {
        const std::vector<TaskVerdict> vs = task_verdicts(dir, plan, u);
        for (std::size_t i = 0; i < vs.size(); ++i) {
            const std::string label = item_label(u, i);
            if (vs[i].state == TaskVerdict::State::Done) {
                items[label] = vs[i].digest;
                all += label + " " + vs[i].digest + "\n";
            } else {
                items[label] = nullptr;
                complete = false;
            }
        }
    }
    const std::string digest = complete ? sha256_hex(all) : "";
    json j;
    j["format"] = "grainfork-campaign-results";
    j["format_version"] = 1;
    j["campaign"] = plan.name;
    j["complete"] = complete;
    j["campaign_sha256"] = complete ? json(digest) : json(nullptr);
    j["items"] = items;
    write_text_atomic(dir / campaign_layout::kResults, j.dump(2) + "\n");
    return digest;
}

int drive_campaign(const fs::path& dir, CampaignBackend& backend, const DriverOptions& o) {
    const CampaignPlan plan = CampaignPlan::read(dir);
    Ledger l;
    l.units = plan.units();
    std::size_t total = 0, done = 0;
    for (std::size_t u = 0; u < l.units.size(); ++u) {
        l.index[l.units[u].id] = u;
        l.items.emplace_back(l.units[u].items);
        total += l.units[u].items;
    }
    auto say = [&](const std::string& label, const std::string& what) {
        if (!o.quiet || what.rfind("FAILED", 0) == 0)
            std::fprintf(o.log, "grainfork: campaign [%zu/%zu] %s: %s\n", done, total,
                         label.c_str(), what.c_str());
        std::fflush(o.log);
    };
    // what the files already hold; a unit waiting on items that run again (failed or missing
    // ones) runs again too: an analysis must be made from its inputs' final results
    for (std::size_t u = 0; u < l.units.size(); ++u) {
        bool inputs_rerun = false;
        for (const auto& d : l.units[u].deps)
            for (const Item& it : l.items[l.index.at(d)])
                inputs_rerun |= it.state != Item::State::Done;
        const auto vs = task_verdicts(dir, plan, l.units[u]);
        for (std::size_t i = 0; i < vs.size(); ++i)
            if (vs[i].state == TaskVerdict::State::Done && !inputs_rerun) {
                l.items[u][i].state = Item::State::Done;
                ++done;
            }
    }
    // submissions of an earlier driver that are still queued or running
    {
        const std::vector<Submission> old = backend.jobs_outlive_driver()
                                                ? read_submissions(dir, backend.name())
                                                : std::vector<Submission>{};
        std::vector<Submission> candidates;
        for (const auto& s : old) {
            const auto it = l.index.find(s.unit);
            if (it == l.index.end()) continue;
            Submission keep = s;
            keep.array = l.units[it->second].is_array();
            keep.items.clear();
            keep.tainted = true;  // which of its items failed earlier is not known: wait per item
            for (std::size_t i : s.items)
                if (i < l.items[it->second].size() &&
                    l.items[it->second][i].state == Item::State::Pending)
                    keep.items.push_back(i);
            if (!keep.items.empty()) candidates.push_back(keep);
        }
        const std::vector<EndedItem> gone =
            candidates.empty() ? std::vector<EndedItem>{}
                               : backend.poll(candidates, std::chrono::milliseconds(0));
        std::set<std::pair<std::string, std::size_t>> gone_set;
        for (const auto& g : gone) gone_set.insert({g.handle, g.item});
        for (const auto& s : candidates) {
            l.subs.push_back(s);
            for (std::size_t i : s.items) {
                if (gone_set.count({s.handle, i})) continue;
                Item& it = l.items[l.index.at(s.unit)][i];
                it.state = Item::State::Alive;
                it.sub = static_cast<int>(l.subs.size() - 1);
                it.attempts = 1;
            }
        }
        std::size_t adopted = 0;
        for (const auto& us : l.items)
            for (const auto& it : us) adopted += it.state == Item::State::Alive;
        if (adopted)
            say("(earlier submissions)",
                std::to_string(adopted) + " items still queued or running; following them");
    }
    std::fprintf(o.log, "grainfork: campaign %s: %zu tasks, %zu already done; executor %s\n",
                 plan.name.c_str(), total, done, backend.name().c_str());

    for (;;) {
        if (o.stop && o.stop->load()) {
            backend.stop();
            write_submissions(dir, backend.name(), l);
            std::fprintf(o.log,
                         "grainfork: campaign interrupted; run the same command again to resume\n");
            return 4;
        }
        // 1. items whose dependencies failed: blocked (branches of a failed shear) — or, for
        //    queued items whose dependency ended without a result, withdrawn to resubmit later
        for (std::size_t u = 0; u < l.units.size(); ++u) {
            const TaskUnit& unit = l.units[u];
            bool dep_failed = false;
            for (const auto& d : unit.deps)
                for (const Item& it : l.items[l.index.at(d)])
                    dep_failed |=
                        it.state == Item::State::Failed || it.state == Item::State::Blocked;
            if (unit.needs_deps_ok && dep_failed)
                for (std::size_t i = 0; i < l.items[u].size(); ++i)
                    if (l.items[u][i].state == Item::State::Pending) {
                        l.items[u][i].state = Item::State::Blocked;
                        l.items[u][i].detail = "a task it needs failed";
                        say(item_label(unit, i), "not run: a task it needs failed");
                    }
        }
        // 2. submit what is ready, dependencies first (units are in dependency order)
        for (std::size_t u = 0; u < l.units.size(); ++u) {
            const TaskUnit& unit = l.units[u];
            std::vector<std::size_t> ready;
            for (std::size_t i = 0; i < l.items[u].size(); ++i)
                if (l.items[u][i].state == Item::State::Pending) ready.push_back(i);
            if (ready.empty()) continue;
            bool ok = true;
            std::set<std::string> after;
            for (const auto& d : unit.deps) {
                const auto& dep_items = l.items[l.index.at(d)];
                for (std::size_t i = 0; i < dep_items.size(); ++i) {
                    const Item& it = dep_items[i];
                    if (ended(it.state)) continue;
                    if (it.state != Item::State::Alive || !backend.holds_dependencies()) {
                        ok = false;
                        continue;
                    }
                    const Submission& dep = l.subs[static_cast<std::size_t>(it.sub)];
                    after.insert(dep.tainted ? dep.handle + "_" + std::to_string(i) : dep.handle);
                }
            }
            if (!ok) continue;
            int attempt = 0;
            for (std::size_t i : ready) attempt = std::max(attempt, l.items[u][i].attempts + 1);
            Submission s{unit.id,        ready, "", attempt, {after.begin(), after.end()},
                         unit.is_array()};
            s.handle = backend.submit(unit, ready, s.after, attempt);
            l.subs.push_back(s);
            for (std::size_t i : ready) {
                Item& it = l.items[u][i];
                it.state = Item::State::Alive;
                it.sub = static_cast<int>(l.subs.size() - 1);
                ++it.attempts;
            }
            say(unit.id, "submitted " + std::to_string(ready.size()) + " item" +
                             (ready.size() == 1 ? "" : "s") + " (" + s.handle +
                             (attempt > 1 ? ", attempt " + std::to_string(attempt) : "") + ")");
        }
        write_submissions(dir, backend.name(), l);
        // 3. finished?
        std::vector<Submission> alive;
        for (std::size_t s = 0; s < l.subs.size(); ++s) {
            Submission a = l.subs[s];
            a.items.clear();
            for (std::size_t i : l.subs[s].items) {
                const Item& it = l.items[l.index.at(a.unit)][i];
                if (it.state == Item::State::Alive && it.sub == static_cast<int>(s))
                    a.items.push_back(i);
            }
            if (!a.items.empty()) alive.push_back(a);
        }
        bool pending = false;
        for (const auto& us : l.items)
            for (const auto& it : us) pending |= it.state == Item::State::Pending;
        if (alive.empty() && !pending) break;
        if (alive.empty())
            throw Error(
                "campaign driver: items are pending but none can be submitted (internal error)");
        if (!o.wait) {
            std::fprintf(o.log,
                         "grainfork: campaign submitted; follow it with --status, or run the same "
                         "command again to wait for it\n");
            return 0;
        }
        // 4. what ended: the files say whether it left a result
        const std::vector<EndedItem> gone = backend.poll(alive, o.poll_interval);
        std::map<std::string, std::vector<TaskVerdict>> verdicts;  // per unit, read once per round
        std::set<std::string> failed_handles;
        for (const EndedItem& g : gone) {
            int s = -1;
            for (std::size_t k = 0; k < l.subs.size(); ++k)
                if (l.subs[k].handle == g.handle) s = static_cast<int>(k);
            if (s < 0) continue;
            const std::size_t u = l.index.at(l.subs[static_cast<std::size_t>(s)].unit);
            Item& it = l.items[u][g.item];
            if (it.state != Item::State::Alive || it.sub != s) continue;
            const TaskUnit& unit = l.units[u];
            auto vit = verdicts.find(unit.id);
            if (vit == verdicts.end())
                vit = verdicts.emplace(unit.id, task_verdicts(dir, plan, unit)).first;
            const TaskVerdict& v = vit->second[g.item];
            it.sub = -1;
            const std::string label = item_label(unit, g.item);
            if (v.state == TaskVerdict::State::Done) {
                it.state = Item::State::Done;
                ++done;
                say(label, "done");
                continue;
            }
            // whoever waits on the whole array, or on this item, must be withdrawn
            l.subs[static_cast<std::size_t>(s)].tainted = true;
            failed_handles.insert(g.handle);
            failed_handles.insert(g.handle + "_" + std::to_string(g.item));
            if (v.state == TaskVerdict::State::Failed) {
                it.state = Item::State::Failed;
                it.detail = v.detail;
                say(label, "FAILED: " + v.detail + " (" + g.how + "; see " +
                               (dir / campaign_layout::kLogs).string() + ")");
            } else if (it.attempts <= static_cast<int>(o.retries)) {
                it.state = Item::State::Pending;
                say(label, "ended without a result (" + g.how + "); resubmitting");
            } else {
                it.state = Item::State::Failed;
                it.detail = "ended without a result after " + std::to_string(it.attempts) +
                            " attempts (last: " + g.how + ")";
                say(label, "FAILED: " + it.detail);
            }
        }
        // 5. queued items waiting on an attempt that failed would never start: withdraw them,
        //    and, in turn, whatever waits on what was withdrawn
        for (bool again = !failed_handles.empty() && backend.holds_dependencies(); again;) {
            again = false;
            for (std::size_t s = 0; s < l.subs.size(); ++s) {
                const Submission& sub = l.subs[s];
                if (std::none_of(sub.after.begin(), sub.after.end(),
                                 [&](const std::string& h) { return failed_handles.count(h) > 0; }))
                    continue;
                std::vector<std::size_t> withdraw;
                auto& items = l.items[l.index.at(sub.unit)];
                for (std::size_t i : sub.items)
                    if (items[i].state == Item::State::Alive && items[i].sub == static_cast<int>(s))
                        withdraw.push_back(i);
                if (withdraw.empty()) continue;
                backend.cancel(sub, withdraw);
                for (std::size_t i : withdraw) {
                    items[i].state = Item::State::Pending;
                    items[i].sub = -1;
                    --items[i].attempts;  // it never ran
                    failed_handles.insert(sub.handle + "_" + std::to_string(i));
                }
                failed_handles.insert(sub.handle);
                again = true;
                say(sub.unit, "withdrawn from the queue (" + sub.handle +
                                  "): a task it waits for is resubmitted");
            }
        }
    }
    write_submissions(dir, backend.name(), l);
    const std::string digest = write_campaign_results(dir);
    std::size_t failed = 0, blocked = 0;
    for (std::size_t u = 0; u < l.units.size(); ++u)
        for (std::size_t i = 0; i < l.items[u].size(); ++i) {
            const Item& it = l.items[u][i];
            failed += it.state == Item::State::Failed;
            blocked += it.state == Item::State::Blocked;
            if (it.state == Item::State::Failed)
                std::fprintf(o.log, "grainfork: campaign: FAILED %s: %s\n",
                             item_label(l.units[u], i).c_str(), it.detail.c_str());
        }
    std::fprintf(o.log, "grainfork: campaign %s: %zu/%zu tasks done, %zu failed, %zu not run%s%s\n",
                 plan.name.c_str(), done, total, failed, blocked,
                 digest.empty() ? "" : "; campaign_sha256 ", digest.c_str());
    return failed + blocked == 0 ? 0 : 1;
}

int print_campaign_status(const fs::path& dir, std::FILE* out) {
    const CampaignPlan plan = CampaignPlan::read(dir);
    std::map<std::pair<std::string, std::size_t>, std::string> queued;  // (unit, item) → handle
    {
        const fs::path f = dir / campaign_layout::kState;
        if (fs::exists(f)) {
            const json j = json::parse(read_text(f));
            for (const auto& s : j.at("submissions"))
                for (std::size_t i : s.at("items").get<std::vector<std::size_t>>())
                    queued[{s.at("unit").get<std::string>(), i}] =
                        j.value("backend", "") + " " + s.at("handle").get<std::string>();
        }
    }
    std::size_t all = 0, all_done = 0;
    std::vector<std::string> failures;
    std::fprintf(out, "%-28s %6s %6s %6s %6s %8s\n", "task", "items", "done", "failed", "queued",
                 "missing");
    for (const auto& u : plan.units()) {
        const auto vs = task_verdicts(dir, plan, u);
        std::size_t d = 0, f = 0, q = 0, m = 0;
        for (std::size_t i = 0; i < vs.size(); ++i) {
            if (vs[i].state == TaskVerdict::State::Done)
                ++d;
            else if (vs[i].state == TaskVerdict::State::Failed) {
                ++f;
                failures.push_back(item_label(u, i) + ": " + vs[i].detail);
            } else if (queued.count({u.id, i}))
                ++q;
            else
                ++m;
        }
        all += vs.size();
        all_done += d;
        std::fprintf(out, "%-28s %6zu %6zu %6zu %6zu %8zu\n", u.id.c_str(), vs.size(), d, f, q, m);
    }
    for (const auto& f : failures) std::fprintf(out, "FAILED %s\n", f.c_str());
    std::fprintf(out, "%zu/%zu tasks done\n", all_done, all);
    if (all_done == all) {
        const std::string digest = write_campaign_results(dir);
        std::fprintf(out, "campaign_sha256 %s\n", digest.c_str());
    }
    return all_done == all ? 0 : 1;
}

}  // namespace grainfork
