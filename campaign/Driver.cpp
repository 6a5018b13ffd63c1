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

using ItemState = CampaignDriver::Item::State;

CampaignDriver::CampaignDriver(fs::path dir, CampaignBackend& backend, DriverOptions options)
    : dir_(std::move(dir)),
      backend_(backend),
      options_(options),
      plan_(CampaignPlan::read(dir_)),
      units_(plan_.units()) {
    for (std::size_t u = 0; u < units_.size(); ++u) {
        index_[units_[u].id] = u;
        items_.emplace_back(units_[u].items);
        total_ += units_[u].items;
    }
}

void CampaignDriver::say(const std::string& label, const std::string& what) const {
    if (!options_.quiet || what.rfind("FAILED", 0) == 0)
        std::fprintf(options_.log, "grainfork: campaign [%zu/%zu] %s: %s\n", done_, total_,
                     label.c_str(), what.c_str());
    std::fflush(options_.log);
}

bool CampaignDriver::any_dependency(const TaskUnit& unit, bool (*pred)(const Item&)) const {
    for (const auto& d : unit.deps)
        for (const Item& it : items_[index_.at(d)])
            if (pred(it)) return true;
    return false;
}

std::vector<std::size_t> CampaignDriver::alive_items(std::size_t s) const {
    std::vector<std::size_t> out;
    const auto& items = items_[index_.at(subs_[s].unit)];
    for (std::size_t i : subs_[s].items)
        if (items[i].state == ItemState::Alive && items[i].sub == static_cast<int>(s))
            out.push_back(i);
    return out;
}

void CampaignDriver::mark_done_from_files() {
    for (std::size_t u = 0; u < units_.size(); ++u) {
        const bool inputs_rerun =
            any_dependency(units_[u], [](const Item& it) { return it.state != ItemState::Done; });
        const auto vs = task_verdicts(dir_, plan_, units_[u]);
        for (std::size_t i = 0; i < vs.size(); ++i)
            if (vs[i].state == TaskVerdict::State::Done && !inputs_rerun) {
                items_[u][i].state = ItemState::Done;
                ++done_;
            }
    }
}

std::size_t CampaignDriver::adopt_earlier_submissions() {
    if (!backend_.jobs_outlive_driver()) return 0;
    std::vector<Submission> candidates;
    for (const auto& s : read_submissions(dir_, backend_.name())) {
        const auto it = index_.find(s.unit);
        if (it == index_.end()) continue;
        Submission keep = s;
        keep.array = units_[it->second].is_array();
        keep.items.clear();
        keep.tainted = true;  // which of its items failed earlier is not known: wait per item
        for (std::size_t i : s.items)
            if (i < items_[it->second].size() && items_[it->second][i].state == ItemState::Pending)
                keep.items.push_back(i);
        if (!keep.items.empty()) candidates.push_back(keep);
    }
    if (candidates.empty()) return 0;
    std::set<std::pair<std::string, std::size_t>> gone;
    for (const auto& g : backend_.poll(candidates, std::chrono::milliseconds(0)))
        gone.insert({g.handle, g.item});
    std::size_t adopted = 0;
    for (const auto& s : candidates) {
        subs_.push_back(s);
        for (std::size_t i : s.items) {
            if (gone.count({s.handle, i})) continue;
            Item& it = items_[index_.at(s.unit)][i];
            it.state = ItemState::Alive;
            it.sub = static_cast<int>(subs_.size() - 1);
            it.attempts = 1;
            ++adopted;
        }
    }
    if (adopted)
        say("(earlier submissions)",
            std::to_string(adopted) + " items still queued or running; following them");
    return adopted;
}

void CampaignDriver::block_items_of_failed_dependencies() {
    for (std::size_t u = 0; u < units_.size(); ++u) {
        const TaskUnit& unit = units_[u];
        if (!unit.needs_deps_ok || !any_dependency(unit, [](const Item& it) {
                return it.state == ItemState::Failed || it.state == ItemState::Blocked;
            }))
            continue;
        for (std::size_t i = 0; i < items_[u].size(); ++i)
            if (items_[u][i].state == ItemState::Pending) {
                items_[u][i].state = ItemState::Blocked;
                items_[u][i].detail = "a task it needs failed";
                say(item_label(unit, i), "not run: a task it needs failed");
            }
    }
}

void CampaignDriver::submit_ready() {
    for (std::size_t u = 0; u < units_.size(); ++u) {  // units are in dependency order
        const TaskUnit& unit = units_[u];
        std::vector<std::size_t> ready;
        for (std::size_t i = 0; i < items_[u].size(); ++i)
            if (items_[u][i].state == ItemState::Pending) ready.push_back(i);
        if (ready.empty()) continue;
        bool ok = true;
        std::set<std::string> after;
        for (const auto& d : unit.deps) {
            const auto& dep_items = items_[index_.at(d)];
            for (std::size_t i = 0; i < dep_items.size(); ++i) {
                const Item& it = dep_items[i];
                if (it.ended()) continue;
                if (it.state != ItemState::Alive || !backend_.holds_dependencies()) {
                    ok = false;
                    continue;
                }
                const Submission& dep = subs_[static_cast<std::size_t>(it.sub)];
                after.insert(dep.tainted ? dep.handle + "_" + std::to_string(i) : dep.handle);
            }
        }
        if (!ok) continue;
        int attempt = 0;
        for (std::size_t i : ready) attempt = std::max(attempt, items_[u][i].attempts + 1);
        Submission s{unit.id, ready, "", attempt, {after.begin(), after.end()}, unit.is_array()};
        s.handle = backend_.submit(unit, ready, s.after, attempt);
        subs_.push_back(s);
        for (std::size_t i : ready) {
            Item& it = items_[u][i];
            it.state = ItemState::Alive;
            it.sub = static_cast<int>(subs_.size() - 1);
            ++it.attempts;
        }
        say(unit.id, "submitted " + std::to_string(ready.size()) + " item" +
                         (ready.size() == 1 ? "" : "s") + " (" + s.handle +
                         (attempt > 1 ? ", attempt " + std::to_string(attempt) : "") + ")");
    }
}

std::vector<Submission> CampaignDriver::alive_submissions() const {
    std::vector<Submission> alive;
    for (std::size_t s = 0; s < subs_.size(); ++s) {
        Submission a = subs_[s];
        a.items = alive_items(s);
        if (!a.items.empty()) alive.push_back(a);
    }
    return alive;
}

bool CampaignDriver::any_pending() const {
    for (const auto& us : items_)
        for (const auto& it : us)
            if (it.state == ItemState::Pending) return true;
    return false;
}

std::set<std::string> CampaignDriver::record_ended(const std::vector<EndedItem>& gone) {
    std::map<std::string, std::vector<TaskVerdict>> verdicts;  // per unit, read once per round
    std::set<std::string> failed;
    for (const EndedItem& g : gone) {
        int s = -1;
        for (std::size_t k = 0; k < subs_.size(); ++k)
            if (subs_[k].handle == g.handle) s = static_cast<int>(k);
        if (s < 0) continue;
        const std::size_t u = index_.at(subs_[static_cast<std::size_t>(s)].unit);
        Item& it = items_[u][g.item];
        if (it.state != ItemState::Alive || it.sub != s) continue;
        const TaskUnit& unit = units_[u];
        auto vit = verdicts.find(unit.id);
        if (vit == verdicts.end())
            vit = verdicts.emplace(unit.id, task_verdicts(dir_, plan_, unit)).first;
        const TaskVerdict& v = vit->second[g.item];
        it.sub = -1;
        const std::string label = item_label(unit, g.item);
        if (v.state == TaskVerdict::State::Done) {
            it.state = ItemState::Done;
            ++done_;
            say(label, "done");
            continue;
        }
        // whoever waits on the whole array, or on this item, must be withdrawn
        subs_[static_cast<std::size_t>(s)].tainted = true;
        failed.insert(g.handle);
        failed.insert(g.handle + "_" + std::to_string(g.item));
        if (v.state == TaskVerdict::State::Failed) {
            it.state = ItemState::Failed;
            it.detail = v.detail;
            say(label, "FAILED: " + v.detail + " (" + g.how + "; see " +
                           (dir_ / campaign_layout::kLogs).string() + ")");
        } else if (it.attempts <= static_cast<int>(options_.retries)) {
            it.state = ItemState::Pending;
            say(label, "ended without a result (" + g.how + "); resubmitting");
        } else {
            it.state = ItemState::Failed;
            it.detail = "ended without a result after " + std::to_string(it.attempts) +
                        " attempts (last: " + g.how + ")";
            say(label, "FAILED: " + it.detail);
        }
    }
    return failed;
}

void CampaignDriver::withdraw_dependents(std::set<std::string> failed) {
    for (bool again = !failed.empty() && backend_.holds_dependencies(); again;) {
        again = false;
        for (std::size_t s = 0; s < subs_.size(); ++s) {
            const Submission& sub = subs_[s];
            if (std::none_of(sub.after.begin(), sub.after.end(),
                             [&](const std::string& h) { return failed.count(h) > 0; }))
                continue;
            const std::vector<std::size_t> withdraw = alive_items(s);
            if (withdraw.empty()) continue;
            backend_.cancel(sub, withdraw);
            auto& items = items_[index_.at(sub.unit)];
            for (std::size_t i : withdraw) {
                items[i].state = ItemState::Pending;
                items[i].sub = -1;
                --items[i].attempts;  // it never ran
                failed.insert(sub.handle + "_" + std::to_string(i));
            }
            failed.insert(sub.handle);
            again = true;
            say(sub.unit, "withdrawn from the queue (" + sub.handle +
                              "): a task it waits for is resubmitted");
        }
    }
}

void CampaignDriver::write_submissions() {
    json subs = json::array();
    for (std::size_t s = 0; s < subs_.size(); ++s) {
        const std::vector<std::size_t> alive = alive_items(s);
        if (alive.empty()) continue;
        const Submission& sub = subs_[s];
        subs.push_back({{"unit", sub.unit},
                        {"items", alive},
                        {"handle", sub.handle},
                        {"attempt", sub.attempt},
                        {"after", sub.after}});
    }
    const std::string text =
        json{{"backend", backend_.name()}, {"submissions", subs}}.dump(2) + "\n";
    if (text == written_) return;
    write_text_atomic(dir_ / campaign_layout::kState, text);
    written_ = text;
}

int CampaignDriver::stop() {
    backend_.stop();
    write_submissions();
    std::fprintf(options_.log,
                 "grainfork: campaign interrupted; run the same command again to resume\n");
    return 4;
}

int CampaignDriver::finish() {
    write_submissions();
    const std::string digest = write_campaign_results(dir_);
    std::size_t failed = 0, blocked = 0;
    for (std::size_t u = 0; u < units_.size(); ++u)
        for (std::size_t i = 0; i < items_[u].size(); ++i) {
            const Item& it = items_[u][i];
            failed += it.state == ItemState::Failed;
            blocked += it.state == ItemState::Blocked;
            if (it.state == ItemState::Failed)
                std::fprintf(options_.log, "grainfork: campaign: FAILED %s: %s\n",
                             item_label(units_[u], i).c_str(), it.detail.c_str());
        }
    std::fprintf(options_.log,
                 "grainfork: campaign %s: %zu/%zu tasks done, %zu failed, %zu not run%s%s\n",
                 plan_.name.c_str(), done_, total_, failed, blocked,
                 digest.empty() ? "" : "; campaign_sha256 ", digest.c_str());
    return failed + blocked == 0 ? 0 : 1;
}

int drive_campaign(const fs::path& dir, CampaignBackend& backend, const DriverOptions& o) {
    CampaignDriver d(dir, backend, o);
    d.mark_done_from_files();
    d.adopt_earlier_submissions();
    std::fprintf(o.log, "grainfork: campaign %s: %zu tasks, %zu already done; executor %s\n",
                 d.plan().name.c_str(), d.total(), d.done(), backend.name().c_str());
    for (;;) {
        if (o.stop && o.stop->load()) return d.stop();
        d.block_items_of_failed_dependencies();
        d.submit_ready();
        d.write_submissions();
        const std::vector<Submission> alive = d.alive_submissions();
        if (alive.empty() && !d.any_pending()) break;
        if (alive.empty())
            throw Error(
                "campaign driver: items are pending but none can be submitted (internal error)");
        if (!o.wait) {
            std::fprintf(o.log,
                         "grainfork: campaign submitted; follow it with --status, or run the same "
                         "command again to wait for it\n");
            return 0;
        }
        d.withdraw_dependents(d.record_ended(backend.poll(alive, o.poll_interval)));
    }
    return d.finish();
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
