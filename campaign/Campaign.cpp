#include "campaign/Campaign.hpp"

#include <cctype>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "engine/Error.hpp"
#include "io/TextFile.hpp"
#include "run/RunConfig.hpp"
#include "run/TomlReader.hpp"

namespace grainfork {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

namespace {

bool valid_id(const std::string& s) {
    if (s.empty() || s.size() > 64) return false;
    for (char c : s)
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
            return false;
    return s != "." && s != "..";
}

toml::table& subtable(toml::table& root, const char* name) {
    if (!root[name].as_table()) root.insert_or_assign(name, toml::table{});
    return *root[name].as_table();
}

}  // namespace

std::string to_string(TaskKind k) {
    switch (k) {
        case TaskKind::Shear:
            return "shear";
        case TaskKind::Branch:
            return "branches";
        case TaskKind::Ensemble:
            return "ensemble";
        case TaskKind::MuOfI:
            return "mu-of-i";
    }
    return "?";
}

CampaignSpec CampaignSpec::from_file(const fs::path& file) {
    return from_string(read_text(file), file.string(), fs::absolute(file).parent_path());
}

CampaignSpec CampaignSpec::from_string(const std::string& text, const std::string& name,
                                       const fs::path& dir) {
    const TomlReader p{name};
    const toml::table root = p.parse(text);
    p.only_known_keys(root, "", {"campaign", "overrides", "loading", "analysis", "local", "slurm"});
    CampaignSpec c;
    const auto* cam = p.section(root, "campaign", {"name", "base", "seeds", "kinds", "retries"});
    if (!cam) p.fail("missing [campaign] (name, base, seeds)");
    p.get(cam, "campaign", "name", c.name);
    if (!valid_id(c.name))
        p.fail("campaign.name = \"" + c.name + "\": must be 1-64 characters of A-Z a-z 0-9 _ - .");
    std::string base;
    p.get(cam, "campaign", "base", base);
    if (base.empty()) p.fail("campaign.base: missing (the base run config, relative to this file)");
    c.base = dir / base;
    if (!fs::is_regular_file(c.base))
        p.fail("campaign.base = \"" + base + "\": no such file (" + c.base.string() + ")");
    // seeds: a list, or {first, count}
    const toml::node* seeds = cam->get("seeds");
    if (!seeds) p.fail("campaign.seeds: missing (a list [1, 2, 3] or {first = 1, count = 30})");
    if (const toml::array* a = seeds->as_array()) {
        for (const auto& e : *a) {
            auto i = e.as_integer();
            if (!i || i->get() < 0) p.fail("campaign.seeds must hold integers >= 0");
            c.seeds.push_back(static_cast<std::uint64_t>(i->get()));
        }
    } else if (const toml::table* t = seeds->as_table()) {
        p.only_known_keys(*t, "campaign.seeds.", {"first", "count"});
        std::uint64_t first = 1, count = 0;
        p.get(t, "campaign.seeds", "first", first);
        p.get(t, "campaign.seeds", "count", count);
        p.check(count >= 1 && count <= 100000, "campaign.seeds.count", static_cast<double>(count),
                "in [1, 1e5]");
        for (std::uint64_t k = 0; k < count; ++k) c.seeds.push_back(first + k);
    } else {
        p.fail("campaign.seeds must be a list of integers or {first = 1, count = 30}");
    }
    if (c.seeds.empty()) p.fail("campaign.seeds: empty");
    std::set<std::uint64_t> seen_seeds;
    for (auto s : c.seeds)
        if (!seen_seeds.insert(s).second)
            p.fail("campaign.seeds: " + std::to_string(s) + " listed twice");
    c.kinds_given = cam->get("kinds") != nullptr;
    p.get(cam, "campaign", "kinds", c.kinds);
    p.get(cam, "campaign", "retries", c.retries);
    p.check(c.retries <= 100, "campaign.retries", static_cast<double>(c.retries), "in [0, 100]");

    if (const toml::node* o = root.get("overrides")) {
        const toml::table* t = o->as_table();
        if (!t) p.fail("[overrides] must be a table of run-config sections");
        std::ostringstream s;
        s << *t;
        c.overrides_toml = s.str();
    }

    const toml::node* ld = root.get("loading");
    const toml::array* rows = ld ? ld->as_array() : nullptr;
    if (!rows || rows->empty())
        p.fail(
            "missing [[loading]] entries (one per condition: sigma_yy and rate or "
            "inertial_number)");
    std::set<std::string> ids;
    for (std::size_t k = 0; k < rows->size(); ++k) {
        const std::string key = "loading[" + std::to_string(k) + "]";
        const toml::table* t = (*rows)[k].as_table();
        if (!t) p.fail(key + " must be a table ([[loading]])");
        p.only_known_keys(*t, key + ".",
                          {"id", "sigma_yy", "rate", "inertial_number", "paper_inertial_number",
                           "pressure", "n"});
        Loading l;
        l.id = "c" + std::to_string(k + 1);
        p.get(t, key, "id", l.id);
        if (!valid_id(l.id))
            p.fail(key + ".id = \"" + l.id + "\": must be 1-64 characters of A-Z a-z 0-9 _ - .");
        if (!ids.insert(l.id).second) p.fail(key + ".id = \"" + l.id + "\": used twice");
        if (!t->get("sigma_yy")) p.fail(key + ".sigma_yy: missing");
        p.get(t, key, "sigma_yy", l.sigma_yy);
        const bool has_rate = t->get("rate") != nullptr,
                   has_i = t->get("inertial_number") != nullptr,
                   has_paper_i = t->get("paper_inertial_number") != nullptr;
        if (int(has_rate) + int(has_i) + int(has_paper_i) != 1)
            p.fail(key + ": give exactly one of rate, inertial_number and paper_inertial_number");
        p.get(t, key, "rate", l.rate);
        p.get(t, key, "inertial_number", l.inertial_number);
        p.get(t, key, "paper_inertial_number", l.paper_inertial_number);
        l.pressure = l.sigma_yy;
        p.get(t, key, "pressure", l.pressure);
        p.get(t, key, "n", l.n);
        p.check(std::isfinite(l.sigma_yy) && l.sigma_yy > 0, key + ".sigma_yy", l.sigma_yy, "> 0");
        const auto positive = [&](const char* name, double v) {
            p.check(std::isfinite(v) && v > 0, key + "." + name, v, "> 0");
        };
        if (has_rate) positive("rate", l.rate);
        if (has_i) positive("inertial_number", l.inertial_number);
        if (has_paper_i) positive("paper_inertial_number", l.paper_inertial_number);
        p.check(std::isfinite(l.pressure) && l.pressure > 0, key + ".pressure", l.pressure, "> 0");
        if (t->get("n"))  // the run config checks the range again, naming the loading
            p.check(l.n >= 4 && l.n <= 100000000, key + ".n", static_cast<double>(l.n),
                    "in [4, 1e8]");
        c.loading.push_back(l);
    }

    const auto* an = p.section(root, "analysis", {"ensembles", "mu_of_i"});
    if (an) {
        for (auto [key, out] :
             {std::pair{"ensembles", &c.ensembles}, std::pair{"mu_of_i", &c.mu_of_i}})
            if (const toml::node* n = an->get(key)) {
                auto b = n->as_boolean();
                if (!b) p.fail(std::string("analysis.") + key + " must be true or false");
                *out = b->get();
            }
    }
    const auto* lo = p.section(root, "local", {"jobs"});
    p.get(lo, "local", "jobs", c.local.jobs);
    p.check(c.local.jobs <= 4096, "local.jobs", static_cast<double>(c.local.jobs),
            "in [0, 4096] (0: the core count)");
    const auto* sl = p.section(root, "slurm",
                               {"partition", "account", "time_limit", "shear_time_limit",
                                "cpus_per_task", "signal_seconds", "extra"});
    p.get(sl, "slurm", "partition", c.slurm.partition);
    p.get(sl, "slurm", "account", c.slurm.account);
    p.get(sl, "slurm", "time_limit", c.slurm.time_limit);
    p.get(sl, "slurm", "shear_time_limit", c.slurm.shear_time_limit);
    p.get(sl, "slurm", "cpus_per_task", c.slurm.cpus_per_task);
    p.get(sl, "slurm", "signal_seconds", c.slurm.signal_seconds);
    p.get(sl, "slurm", "extra", c.slurm.extra);
    p.check(c.slurm.cpus_per_task >= 1 && c.slurm.cpus_per_task <= 1024, "slurm.cpus_per_task",
            static_cast<double>(c.slurm.cpus_per_task), "in [1, 1024]");
    if (c.slurm.time_limit.empty())
        p.fail("slurm.time_limit: empty (sbatch --time format, e.g. \"02:00:00\")");
    return c;
}

CampaignPlan CampaignPlan::expand(const CampaignSpec& spec) {
    CampaignPlan plan;
    plan.name = spec.name;
    plan.conditions = spec.loading;
    plan.ensembles = spec.ensembles;
    plan.mu_of_i = spec.mu_of_i;
    const TomlReader base_reader{spec.base.string()};
    toml::table base = base_reader.parse(read_text(spec.base));
    if (!spec.overrides_toml.empty())
        merge_tables(base,
                     TomlReader{spec.base.string() + " [overrides]"}.parse(spec.overrides_toml));
    bool first = true;
    for (const auto& l : spec.loading)
        for (std::uint64_t seed : spec.seeds) {
            CampaignRun r;
            r.id = l.id + "_s" + std::to_string(seed);
            r.condition = l.id;
            r.seed = seed;
            toml::table t = base;
            toml::table& shear = subtable(t, "shear");
            for (const char* k : {"rate", "inertial_number", "paper_inertial_number"})
                shear.erase(k);
            shear.insert_or_assign("sigma_yy", l.sigma_yy);
            if (l.rate > 0)
                shear.insert_or_assign("rate", l.rate);
            else if (l.inertial_number > 0)
                shear.insert_or_assign("inertial_number", l.inertial_number);
            else
                shear.insert_or_assign("paper_inertial_number", l.paper_inertial_number);
            subtable(t, "preparation").insert_or_assign("pressure", l.pressure);
            subtable(t, "system").insert_or_assign("seed", static_cast<std::int64_t>(seed));
            if (l.n > 0)
                subtable(t, "system").insert_or_assign("n", static_cast<std::int64_t>(l.n));
            if (spec.kinds_given) {
                toml::array kinds;
                for (const auto& k : spec.kinds) kinds.push_back(k);
                subtable(t, "branches").insert_or_assign("kinds", kinds);
            }
            std::ostringstream text;
            text << t;
            const RunConfig c = RunConfig::from_string(
                text.str(), spec.base.string() + " with [overrides] and loading '" + l.id +
                                "', seed " + std::to_string(seed));
            if (first) {
                plan.kinds = c.branches.kinds;
                plan.snapshots_per_run = c.snapshot_strains.size();
                for (double g : c.snapshot_strains)
                    for (const std::string& k : c.branches.kinds)
                        plan.branch_jobs_per_run += c.branches.runs_at(k, g) ? 1 : 0;
                first = false;
            }
            r.config_toml = c.to_toml();
            plan.runs.push_back(std::move(r));
        }
    return plan;
}

std::string CampaignPlan::to_json() const {
    json j;
    j["format"] = "grainfork-campaign-plan";
    j["format_version"] = 1;
    j["name"] = name;
    j["kinds"] = kinds;
    j["snapshots_per_run"] = snapshots_per_run;
    j["branch_jobs_per_run"] = branch_jobs_per_run;
    j["ensembles"] = ensembles;
    j["mu_of_i"] = mu_of_i;
    j["conditions"] = json::array();
    for (const auto& c : conditions) {
        json cj = {{"id", c.id},
                   {"sigma_yy", c.sigma_yy},
                   {"rate", c.rate},
                   {"inertial_number", c.inertial_number},
                   {"pressure", c.pressure}};
        // only when given, so that the plan of an existing campaign is unchanged (the driver
        // compares plan.json to refuse a directory of another campaign)
        if (c.paper_inertial_number > 0) cj["paper_inertial_number"] = c.paper_inertial_number;
        if (c.n > 0) cj["n"] = c.n;
        j["conditions"].push_back(std::move(cj));
    }
    j["runs"] = json::array();
    for (const auto& r : runs)
        j["runs"].push_back({{"id", r.id},
                             {"condition", r.condition},
                             {"seed", r.seed},
                             {"config", r.config_toml}});
    return j.dump(2) + "\n";
}

CampaignPlan CampaignPlan::from_json(const std::string& text, const std::string& name) {
    try {
        const json j = json::parse(text);
        if (j.at("format") != "grainfork-campaign-plan" || j.at("format_version") != 1)
            throw Error(name + ": not a grainfork campaign plan (format_version 1)");
        CampaignPlan p;
        p.name = j.at("name").get<std::string>();
        p.kinds = j.at("kinds").get<std::vector<std::string>>();
        p.snapshots_per_run = j.at("snapshots_per_run").get<std::size_t>();
        p.branch_jobs_per_run = j.at("branch_jobs_per_run").get<std::size_t>();
        p.ensembles = j.at("ensembles").get<bool>();
        p.mu_of_i = j.at("mu_of_i").get<bool>();
        for (const auto& c : j.at("conditions"))
            p.conditions.push_back(
                {c.at("id").get<std::string>(), c.at("sigma_yy").get<double>(),
                 c.at("rate").get<double>(), c.at("inertial_number").get<double>(),
                 c.value("paper_inertial_number", 0.0), c.at("pressure").get<double>(),
                 c.value("n", std::uint64_t{0})});
        for (const auto& r : j.at("runs"))
            p.runs.push_back({r.at("id").get<std::string>(), r.at("condition").get<std::string>(),
                              r.at("seed").get<std::uint64_t>(),
                              r.at("config").get<std::string>()});
        return p;
    } catch (const nlohmann::json::exception& e) {
        throw Error(name + ": damaged campaign plan: " + e.what());
    }
}

std::string CampaignPlan::difference(const CampaignPlan& expanded) const {
    const CampaignPlan& stored = *this;
    if (stored.runs.size() != expanded.runs.size())
        return std::to_string(stored.runs.size()) + " runs in the directory, " +
               std::to_string(expanded.runs.size()) + " from the file";
    for (std::size_t k = 0; k < stored.runs.size(); ++k) {
        const CampaignRun &a = stored.runs[k], &b = expanded.runs[k];
        if (a.id != b.id || a.condition != b.condition || a.seed != b.seed)
            return "run " + a.id + " in the directory, " + b.id + " from the file";
        const auto diff = RunConfig::from_string(a.config_toml, "plan.json run " + a.id)
                              .differences(RunConfig::from_string(b.config_toml, b.id));
        if (!diff.empty())
            return "run " + a.id + ": " + diff.front().key + " = " + diff.front().mine +
                   " in the directory, " + diff.front().theirs + " from the file" +
                   (diff.size() > 1 ? " (and " + std::to_string(diff.size() - 1) + " more)" : "");
    }
    CampaignPlan a = stored, b = expanded;
    a.runs.clear();
    b.runs.clear();
    if (a.to_json() == b.to_json()) return "";
    return "the loading conditions, kinds or analysis differ (plan.json)";
}

CampaignPlan CampaignPlan::read(const fs::path& dir) {
    const fs::path f = dir / campaign_layout::kPlan;
    if (!fs::exists(f))
        throw Error(dir.string() + ": not a campaign directory (no " + campaign_layout::kPlan +
                    ")");
    return from_json(read_text(f), f.string());
}

const CampaignRun& CampaignPlan::run(const std::string& id) const {
    for (const auto& r : runs)
        if (r.id == id) return r;
    throw Error("campaign " + name + ": no run '" + id + "'");
}

std::vector<const CampaignRun*> CampaignPlan::runs_of(const std::string& condition) const {
    std::vector<const CampaignRun*> v;
    for (const auto& r : runs)
        if (r.condition == condition) v.push_back(&r);
    return v;
}

std::vector<TaskUnit> CampaignPlan::units() const {
    std::vector<TaskUnit> u;
    const bool branches = branch_jobs_per_run > 0;
    std::map<std::string, std::string>
        last_of_run;  // run id → its last unit (what analysis waits for)
    for (const auto& r : runs) {
        u.push_back({"shear/" + r.id, TaskKind::Shear, r.id, 1, {}, false});
        last_of_run[r.id] = u.back().id;
        if (branches) {
            u.push_back({"branches/" + r.id,
                         TaskKind::Branch,
                         r.id,
                         branch_jobs_per_run,
                         {"shear/" + r.id},
                         true});
            last_of_run[r.id] = u.back().id;
        }
    }
    std::vector<std::string> ensemble_ids;
    if (ensembles)
        for (const auto& c : conditions) {
            TaskUnit e{"ensemble/" + c.id, TaskKind::Ensemble, c.id, 1, {}, false};
            for (const CampaignRun* r : runs_of(c.id)) e.deps.push_back(last_of_run[r->id]);
            ensemble_ids.push_back(e.id);
            u.push_back(std::move(e));
        }
    if (mu_of_i) {
        TaskUnit m{"mu-of-i", TaskKind::MuOfI, "", 1, {}, false};
        if (ensembles)
            m.deps = ensemble_ids;
        else
            for (const auto& r : runs) m.deps.push_back(last_of_run[r.id]);
        u.push_back(std::move(m));
    }
    return u;
}

}  // namespace grainfork
