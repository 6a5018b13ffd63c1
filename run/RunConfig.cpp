#include "run/RunConfig.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>
#include <variant>

#include "engine/Error.hpp"
#include "engine/Units.hpp"
#include "io/TextFile.hpp"
#include "run/TomlReader.hpp"

namespace grainfork {

namespace {

bool pos(double v) {
    return std::isfinite(v) && v > 0.0;
}
bool nonneg(double v) {
    return std::isfinite(v) && v >= 0.0;
}

std::string num(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    std::string s = buf;
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // keep TOML floats floats
    return s;
}

/// [material]: `law` picks the law, then only that law's parameter keys are read (a key of
/// another law is named as such); ranges are checked with the other keys.
void read_material(const TomlReader& p, const toml::table& root, RunConfig::Material& m) {
    const std::set<std::string> general{"law", "kinematics", "max_overlap_fraction"};
    std::set<std::string> keys = general;
    Laws::for_each([&](auto law) {
        for (const auto& e : decltype(law)::type::params) keys.insert(e.info.key);
    });
    const auto* mat = p.section(root, "material", keys);
    std::string name = law_name(m.law);
    p.get(mat, "material", "law", name);
    try {
        m.law = law_spec(name, "material.law");
    } catch (const Error& e) {
        p.fail(e.what());
    }
    std::set<std::string> own;
    std::string list;
    for_each_param(m.law, [&](const ParamInfo& q, double& v) {
        p.get(mat, "material", q.key, v);
        own.insert(q.key);
        list += (list.empty() ? "" : ", ") + std::string(q.key);
    });
    if (mat)
        for (const auto& [k, v] : *mat) {
            const std::string key(k.str());
            if (!general.count(key) && !own.count(key))
                p.fail("material." + key + " is not a parameter of law \"" + name +
                       "\" (its parameters: " + list + ")");
        }
    p.get(mat, "material", "kinematics", m.kinematics);
    p.get(mat, "material", "max_overlap_fraction", m.max_overlap_fraction);
}

/// The shortest decimal that reads back as v ("2.2", not "2.2000000000000002").
std::string shortest(double v) {
    char buf[64];
    for (int digits = 1; digits <= 17; ++digits) {
        std::snprintf(buf, sizeof buf, "%.*g", digits, v);
        if (std::strtod(buf, nullptr) == v) break;
    }
    return buf;
}

const std::set<std::string> kEventKeys{
    "every",         "drop_absolute",       "drop_relative",
    "peak_fraction", "ke_factor",           "ke_window",
    "z_levels",      "rewind_peak",         "rewind_largest",
    "rewind_above",  "rewind_before_steps", "rewind_before_strain",
    "rewind_after",  "rewind_after_steps",  "keyframe_every",
    "kinds"};

void read_events(const TomlReader& p, const toml::table& root, RunConfig::Events& e) {
    const auto* t = p.section(root, "events", kEventKeys);
    const std::string s = "events";
    p.get(t, s, "every", e.detect.every);
    p.get(t, s, "drop_absolute", e.detect.drop_absolute);
    p.get(t, s, "drop_relative", e.detect.drop_relative);
    p.get(t, s, "peak_fraction", e.detect.peak_fraction);
    p.get(t, s, "ke_factor", e.detect.ke_factor);
    p.get(t, s, "ke_window", e.detect.ke_window);
    p.get(t, s, "z_levels", e.detect.z_levels);
    p.get(t, s, "rewind_peak", e.rewind_peak);
    p.get(t, s, "rewind_largest", e.rewind_largest);
    p.get(t, s, "rewind_above", e.rewind_above);
    p.get(t, s, "rewind_before_steps", e.rewind_before_steps);
    p.get(t, s, "rewind_before_strain", e.rewind_before_strain);
    p.get(t, s, "rewind_after", e.rewind_after);
    p.get(t, s, "rewind_after_steps", e.rewind_after_steps);
    p.get(t, s, "keyframe_every", e.keyframe_every);
    p.get(t, s, "kinds", e.kinds);
}

void check_events(const TomlReader& p, const RunConfig::Events& e, double gamma_max) {
    const EventParams& d = e.detect;
    const auto count = [](std::uint64_t v) { return static_cast<double>(v); };
    p.check(d.every <= 1000000000, "events.every", count(d.every), "in [0, 1e9] (0: off)");
    p.check(nonneg(d.drop_absolute), "events.drop_absolute", d.drop_absolute, ">= 0 (0: off)");
    p.check(d.drop_relative >= 0.0 && d.drop_relative < 1.0, "events.drop_relative",
            d.drop_relative, "in [0, 1) (0: off)");
    if (d.every > 0 && d.drop_absolute == 0.0 && d.drop_relative == 0.0)
        p.fail("events.drop_absolute = 0 and events.drop_relative = 0: one must be > 0");
    p.check(d.peak_fraction > 0.0 && d.peak_fraction < 1.0, "events.peak_fraction", d.peak_fraction,
            "in (0, 1)");
    p.check(d.ke_factor == 0.0 || (d.ke_factor > 1.0 && d.ke_factor <= 1e12), "events.ke_factor",
            d.ke_factor, "0 (off) or in (1, 1e12]");
    p.check(d.ke_window >= 3 && d.ke_window <= 100001, "events.ke_window", count(d.ke_window),
            "in [3, 100001] samples");
    for (std::size_t k = 0; k < d.z_levels.size(); ++k) {
        const std::string key = "events.z_levels[" + std::to_string(k) + "]";
        p.check(d.z_levels[k] > 0.0 && d.z_levels[k] <= 12.0, key, d.z_levels[k], "in (0, 12]");
        if (k > 0)
            p.check(d.z_levels[k] > d.z_levels[k - 1], key, d.z_levels[k],
                    "greater than the previous level");
    }
    p.check(e.rewind_largest <= 100000, "events.rewind_largest", count(e.rewind_largest),
            "in [0, 100000] (0: none)");
    p.check(nonneg(e.rewind_above), "events.rewind_above", e.rewind_above, ">= 0 (0: none)");
    p.check(e.rewind_before_steps <= 1000000000000ULL, "events.rewind_before_steps",
            count(e.rewind_before_steps), "in [0, 1e12]");
    p.check(nonneg(e.rewind_before_strain) && e.rewind_before_strain < gamma_max,
            "events.rewind_before_strain", e.rewind_before_strain,
            "in [0, shear.gamma_max) (0: use rewind_before_steps)");
    p.check(e.rewind_after_steps <= 1000000000000ULL, "events.rewind_after_steps",
            count(e.rewind_after_steps), "in [0, 1e12]");
    p.check(e.keyframe_every <= 1000000000000ULL, "events.keyframe_every", count(e.keyframe_every),
            "in [0, 1e12] (0: none)");
    for (std::size_t k = 0; k < e.kinds.size(); ++k) {
        const std::string key = "events.kinds[" + std::to_string(k) + "]";
        try {
            find_kind(e.kinds[k], key);
        } catch (const Error& err) {
            p.fail(err.what());
        }
        for (std::size_t j = 0; j < k; ++j)
            if (e.kinds[j] == e.kinds[k]) p.fail(key + " = \"" + e.kinds[k] + "\": listed twice");
    }
    if (e.rewinds() && !e.enabled())
        p.fail(
            "events.rewind_peak/rewind_largest/rewind_above select events, but events.every = 0 "
            "switches the detectors off: set events.every >= 1");
}

void write_events(std::ostream& o, const RunConfig::Events& e) {
    const EventParams& d = e.detect;
    o << "[events]\nevery = " << d.every << "\ndrop_absolute = " << num(d.drop_absolute)
      << "\ndrop_relative = " << num(d.drop_relative)
      << "\npeak_fraction = " << num(d.peak_fraction) << "\nke_factor = " << num(d.ke_factor)
      << "\nke_window = " << d.ke_window << "\nz_levels = [";
    for (std::size_t k = 0; k < d.z_levels.size(); ++k) o << (k ? ", " : "") << num(d.z_levels[k]);
    o << "]\nrewind_peak = " << (e.rewind_peak ? "true" : "false")
      << "\nrewind_largest = " << e.rewind_largest << "\nrewind_above = " << num(e.rewind_above)
      << "\nrewind_before_steps = " << e.rewind_before_steps
      << "\nrewind_before_strain = " << num(e.rewind_before_strain)
      << "\nrewind_after = " << (e.rewind_after ? "true" : "false")
      << "\nrewind_after_steps = " << e.rewind_after_steps
      << "\nkeyframe_every = " << e.keyframe_every << "\nkinds = [";
    for (std::size_t k = 0; k < e.kinds.size(); ++k)
        o << (k ? ", " : "") << '"' << e.kinds[k] << '"';
    o << "]\n\n";
}

/// [branches] frames and frame_kinds: positive increasing times, known kinds listed once, and
/// (unless the list is the default, which a shorter branch skips) every time reached by the
/// longest kind of frame_kinds.
void check_frames(const TomlReader& p, const RunConfig& c) {
    const auto& br = c.branches;
    for (std::size_t k = 0; k < br.frames.size(); ++k) {
        const std::string key = "branches.frames[" + std::to_string(k) + "]";
        p.check(pos(br.frames[k]) && br.frames[k] <= 1e12, key, br.frames[k], "in (0, 1e12] t_N");
        if (k > 0)
            p.check(br.frames[k] > br.frames[k - 1], key, br.frames[k],
                    "greater than the previous time");
    }
    const BranchKind* longest = nullptr;
    double duration = 0.0;
    for (std::size_t k = 0; k < br.frame_kinds.size(); ++k) {
        const std::string key = "branches.frame_kinds[" + std::to_string(k) + "]";
        const BranchKind* kind = nullptr;
        try {
            kind = &find_kind(br.frame_kinds[k], key);
        } catch (const Error& e) {
            p.fail(e.what());
        }
        for (std::size_t j = 0; j < k; ++j)
            if (br.frame_kinds[j] == br.frame_kinds[k])
                p.fail(key + " = \"" + br.frame_kinds[k] + "\": listed twice");
        const double d = kind->duration(params_of(*kind, br.params));
        if (!longest || d > duration) {
            longest = kind;
            duration = d;
        }
    }
    if (!longest || br.frames == RunConfig::Branches::default_frames()) return;
    const double t_n = c.t_N();
    for (std::size_t k = 0; k < br.frames.size(); ++k)
        if (br.frames[k] * t_n > duration)
            p.fail("branches.frames[" + std::to_string(k) + "] = " + num(br.frames[k]) + " t_N (" +
                   num(br.frames[k] * t_n) +
                   " tau): beyond every kind of branches.frame_kinds (the longest, " +
                   longest->name + ", lasts " + num(duration) + " tau = " + num(duration / t_n) +
                   " t_N); only the default frames are skipped by a shorter branch");
}

}  // namespace

RunConfig RunConfig::from_file(const std::filesystem::path& file) {
    return from_string(read_text(file), file.string());
}

RunConfig RunConfig::from_string(const std::string& text, const std::string& name) {
    const TomlReader p{name};
    const toml::table root = p.parse(text);
    const std::set<std::string> sections{"system",    "material", "preparation", "shear",
                                         "snapshots", "branches", "output",      "units",
                                         "events",    "micro"};
    for (const auto& [k, v] : root)
        if (!sections.count(std::string(k.str())))
            p.fail("unknown section or key '" + std::string(k.str()) +
                   "' (known: system, material, preparation, shear, snapshots, branches, output, "
                   "units, events, micro)");
    RunConfig c;
    read_material(p, root, c.material);
    const auto* sys = p.section(root, "system", {"n", "seed", "size_ratio"});
    p.get(sys, "system", "n", c.system.n);
    p.get(sys, "system", "seed", c.system.seed);
    p.get(sys, "system", "size_ratio", c.system.size_ratio);
    auto& pr = c.preparation;
    const auto* prep = p.section(
        root, "preparation",
        {"dt", "phi_initial", "phi_compact", "compaction_rate", "relax_time", "pressure",
         "tolerance", "ke_per_grain", "check_every", "min_time", "max_time", "t_p", "b_ref"});
    p.get(prep, "preparation", "dt", pr.dt);
    p.get(prep, "preparation", "phi_initial", pr.phi_initial);
    p.get(prep, "preparation", "phi_compact", pr.phi_compact);
    p.get(prep, "preparation", "compaction_rate", pr.compaction_rate);
    p.get(prep, "preparation", "relax_time", pr.relax_time);
    p.get(prep, "preparation", "pressure", pr.pressure);
    p.get(prep, "preparation", "tolerance", pr.tolerance);
    p.get(prep, "preparation", "ke_per_grain", pr.ke_per_grain);
    p.get(prep, "preparation", "check_every", pr.check_every);
    p.get(prep, "preparation", "min_time", pr.min_time);
    p.get(prep, "preparation", "max_time", pr.max_time);
    p.get(prep, "preparation", "t_p", pr.t_p);
    p.get(prep, "preparation", "b_ref", pr.b_ref);
    auto& sh = c.shear;
    const auto* shr = p.section(root, "shear",
                                {"dt", "rate", "inertial_number", "paper_inertial_number",
                                 "sigma_yy", "gamma_max", "t_p", "b_ref"});
    const bool has_rate = shr && shr->get("rate"), has_i = shr && shr->get("inertial_number"),
               has_paper_i = shr && shr->get("paper_inertial_number");
    if (int(has_rate) + int(has_i) + int(has_paper_i) > 1)
        p.fail(
            "give one of shear.rate, shear.inertial_number and shear.paper_inertial_number, not "
            "several");
    p.get(shr, "shear", "dt", sh.dt);
    p.get(shr, "shear", "rate", sh.rate);
    p.get(shr, "shear", "inertial_number", sh.inertial_number);
    p.get(shr, "shear", "paper_inertial_number", sh.paper_inertial_number);
    p.get(shr, "shear", "sigma_yy", sh.sigma_yy);
    p.get(shr, "shear", "gamma_max", sh.gamma_max);
    p.get(shr, "shear", "t_p", sh.t_p);
    p.get(shr, "shear", "b_ref", sh.b_ref);
    const auto* snp = p.section(root, "snapshots", {"strains"});
    p.get(snp, "snapshots", "strains", c.snapshot_strains);
    auto& br = c.branches;
    std::set<std::string> branch_keys{"kinds",  "jobs",        "retries", "timeout_seconds",
                                      "frames", "frame_kinds", "at"};
    for (const KindParam& k : kind_params()) branch_keys.insert(k.key);
    const auto* brs = p.section(root, "branches", branch_keys);
    p.get(brs, "branches", "kinds", br.kinds);
    for (const KindParam& k : kind_params())
        std::visit([&](auto& v) { p.get(brs, "branches", k.key.c_str(), v); }, br.params[k.key]);
    p.get(brs, "branches", "jobs", br.jobs);
    p.get(brs, "branches", "retries", br.retries);
    p.get(brs, "branches", "timeout_seconds", br.timeout_seconds);
    p.get(brs, "branches", "frames", br.frames);
    p.get(brs, "branches", "frame_kinds", br.frame_kinds);
    if (const toml::node* n = brs ? brs->get("at") : nullptr) {
        const toml::table* at = n->as_table();
        if (!at) p.fail("[branches.at] must be a table of kind = [snapshot strains]");
        std::set<std::string> names;
        for (const BranchKind* k : branch_kinds()) names.insert(k->name);
        p.only_known_keys(*at, "branches.at.", names);
        for (const auto& [k, v] : *at) {
            const std::string kind(k.str());
            p.get(at, "branches.at", kind.c_str(), br.at[kind]);
        }
    }
    const auto* out =
        p.section(root, "output", {"thermo_every", "checkpoint_every", "checkpoint_minutes"});
    p.get(out, "output", "thermo_every", c.output.thermo_every);
    p.get(out, "output", "checkpoint_every", c.output.checkpoint_every);
    p.get(out, "output", "checkpoint_minutes", c.output.checkpoint_minutes);
    read_events(p, root, c.events);
    if (const auto* mic = p.section(root, "micro", {"relaxation_strain", "figures"})) {
        if (mic->get("relaxation_strain")) {
            double g = 0.0;
            p.get(mic, "micro", "relaxation_strain", g);
            c.micro.relaxation_strain = g;
        }
        p.get(mic, "micro", "figures", c.micro.figures);
    }
    // [units] is derived (to_toml writes it for the reader): its keys are type-checked and their
    // values ignored, so that a resolved file with other [material] settings merged over it
    // (campaign overrides, --set) stays valid; the values are always recomputed.
    {
        const auto* un =
            p.section(root, "units", {"time_unit", "t_N", "t_N_mass", "mixture_mean_mass"});
        std::string unit;
        double ignored = 0.0;
        p.get(un, "units", "time_unit", unit);
        for (const char* key : {"t_N", "t_N_mass", "mixture_mean_mass"})
            p.get(un, "units", key, ignored);
    }

    // validation: every key, its value and the allowed range
    p.check(c.system.n >= 4 && c.system.n <= 100000000, "system.n", static_cast<double>(c.system.n),
            "in [4, 1e8]");
    p.check(c.system.size_ratio >= 1.0 && c.system.size_ratio <= 10.0, "system.size_ratio",
            c.system.size_ratio, "in [1, 10]");
    if (c.material.kinematics != "lammps" && c.material.kinematics != "consistent")
        p.fail("material.kinematics = \"" + c.material.kinematics +
               "\": must be \"lammps\" or \"consistent\"");
    for_each_param(c.material.law, [&](const ParamInfo& q, double v) {
        p.check(in_range(q, v), std::string("material.") + q.key, v, range_text(q));
    });
    p.check(c.material.max_overlap_fraction > 0 && c.material.max_overlap_fraction <= 1,
            "material.max_overlap_fraction", c.material.max_overlap_fraction, "in (0, 1]");
    p.check(pos(pr.dt), "preparation.dt", pr.dt, "> 0");
    p.check(pr.phi_initial > 0 && pr.phi_initial < 0.5, "preparation.phi_initial", pr.phi_initial,
            "in (0, 0.5)");
    p.check(pr.phi_compact > pr.phi_initial && pr.phi_compact < 0.95, "preparation.phi_compact",
            pr.phi_compact, "in (phi_initial, 0.95)");
    p.check(pos(pr.compaction_rate), "preparation.compaction_rate", pr.compaction_rate, "> 0");
    p.check(nonneg(pr.relax_time), "preparation.relax_time", pr.relax_time, ">= 0");
    p.check(pos(pr.pressure), "preparation.pressure", pr.pressure, "> 0");
    p.check(pr.tolerance > 0 && pr.tolerance < 1, "preparation.tolerance", pr.tolerance,
            "in (0, 1)");
    p.check(pos(pr.ke_per_grain), "preparation.ke_per_grain", pr.ke_per_grain, "> 0");
    p.check(pr.check_every >= 1, "preparation.check_every", static_cast<double>(pr.check_every),
            ">= 1");
    p.check(nonneg(pr.min_time), "preparation.min_time", pr.min_time, ">= 0");
    p.check(pos(pr.max_time) && pr.max_time >= pr.min_time, "preparation.max_time", pr.max_time,
            "> 0 and >= min_time");
    p.check(pos(pr.t_p), "preparation.t_p", pr.t_p, "> 0");
    p.check(pos(pr.b_ref), "preparation.b_ref", pr.b_ref, "> 0");
    p.check(pos(sh.dt), "shear.dt", sh.dt, "> 0");
    p.check(pos(sh.sigma_yy), "shear.sigma_yy", sh.sigma_yy, "> 0");
    if (has_i) {
        p.check(pos(sh.inertial_number), "shear.inertial_number", sh.inertial_number, "> 0");
        sh.rate = units::rate_from_inertial_number(sh.inertial_number, sh.sigma_yy);
    } else if (has_paper_i) {
        p.check(pos(sh.paper_inertial_number), "shear.paper_inertial_number",
                sh.paper_inertial_number, "> 0");
        sh.rate = units::rate_from_paper_inertial_number(sh.paper_inertial_number, sh.sigma_yy);
    } else {
        p.check(pos(sh.rate), "shear.rate", sh.rate, "> 0");
    }
    if (!has_i) sh.inertial_number = 0.0;
    if (!has_paper_i) sh.paper_inertial_number = 0.0;
    p.check(pos(sh.gamma_max) && sh.gamma_max <= 100, "shear.gamma_max", sh.gamma_max,
            "in (0, 100]");
    p.check(pos(sh.t_p), "shear.t_p", sh.t_p, "> 0");
    p.check(pos(sh.b_ref), "shear.b_ref", sh.b_ref, "> 0");
    for (std::size_t k = 0; k < c.snapshot_strains.size(); ++k) {
        const double g = c.snapshot_strains[k];
        const std::string key = "snapshots.strains[" + std::to_string(k) + "]";
        p.check(nonneg(g) && g <= sh.gamma_max, key, g, "in [0, shear.gamma_max]");
        if (k > 0)
            p.check(g > c.snapshot_strains[k - 1], key, g, "greater than the previous strain");
    }
    {
        std::set<std::string> seen;
        for (std::size_t k = 0; k < br.kinds.size(); ++k) {
            const std::string key = "branches.kinds[" + std::to_string(k) + "]";
            try {
                find_kind(br.kinds[k], key);
            } catch (const Error& e) {
                p.fail(e.what());
            }
            if (!seen.insert(br.kinds[k]).second)
                p.fail(key + " = \"" + br.kinds[k] + "\": listed twice");
        }
    }
    for (const auto& [kind, strains] : br.at)
        for (std::size_t k = 0; k < strains.size(); ++k) {
            const std::string key = "branches.at." + kind + "[" + std::to_string(k) + "]";
            bool known = false;
            for (double g : c.snapshot_strains) known = known || g == strains[k];
            if (!known)
                p.fail(key + " = " + num(strains[k]) +
                       ": not one of snapshots.strains (a test runs from a saved snapshot)");
        }
    if (const std::string problem = param_problem(kind_params(), br.params, "branches.");
        !problem.empty())
        p.fail(problem);
    p.check(br.jobs <= 4096, "branches.jobs", static_cast<double>(br.jobs),
            "in [0, 4096] (0: the core count)");
    p.check(br.retries <= 100, "branches.retries", static_cast<double>(br.retries), "in [0, 100]");
    p.check(nonneg(br.timeout_seconds), "branches.timeout_seconds", br.timeout_seconds,
            ">= 0 (0: no limit)");
    check_frames(p, c);
    if (c.micro.relaxation_strain &&
        std::find(c.snapshot_strains.begin(), c.snapshot_strains.end(),
                  *c.micro.relaxation_strain) == c.snapshot_strains.end())
        p.fail("micro.relaxation_strain = " + num(*c.micro.relaxation_strain) +
               ": not one of snapshots.strains (the frames are those of a snapshot's relaxation)");
    p.check(c.output.thermo_every >= 1, "output.thermo_every",
            static_cast<double>(c.output.thermo_every), ">= 1");
    p.check(nonneg(c.output.checkpoint_minutes) && c.output.checkpoint_minutes <= 1e6,
            "output.checkpoint_minutes", c.output.checkpoint_minutes, "in [0, 1e6] (0: none)");
    check_events(p, c.events, c.shear.gamma_max);
    return c;
}

std::string RunConfig::to_toml() const {
    std::ostringstream o;
    o << "# grainfork run configuration, resolved: every default filled in.\n\n"
      << "[system]\nn = " << system.n << "\nseed = " << system.seed
      << "\nsize_ratio = " << num(system.size_ratio) << "\n\n"
      << "[material]\nlaw = \"" << law_name(material.law) << '"';
    for_each_param(material.law, [&](const ParamInfo& q, double v) {
        o << "\n" << q.key << " = " << num(v);
    });
    o << "\nkinematics = \"" << material.kinematics
      << "\"\nmax_overlap_fraction = " << num(material.max_overlap_fraction) << "\n\n";
    const auto& p = preparation;
    o << "[preparation]\ndt = " << num(p.dt) << "\nphi_initial = " << num(p.phi_initial)
      << "\nphi_compact = " << num(p.phi_compact)
      << "\ncompaction_rate = " << num(p.compaction_rate) << "\nrelax_time = " << num(p.relax_time)
      << "\npressure = " << num(p.pressure) << "\ntolerance = " << num(p.tolerance)
      << "\nke_per_grain = " << num(p.ke_per_grain) << "\ncheck_every = " << p.check_every
      << "\nmin_time = " << num(p.min_time) << "\nmax_time = " << num(p.max_time)
      << "\nt_p = " << num(p.t_p) << "\nb_ref = " << num(p.b_ref) << "\n\n";
    o << "[shear]\ndt = " << num(shear.dt) << "\nrate = " << num(shear.rate);
    if (shear.inertial_number > 0) o << "  # from inertial_number = " << num(shear.inertial_number);
    if (shear.paper_inertial_number > 0)
        o << "  # from paper_inertial_number = " << num(shear.paper_inertial_number);
    o << "\nsigma_yy = " << num(shear.sigma_yy) << "\ngamma_max = " << num(shear.gamma_max)
      << "\nt_p = " << num(shear.t_p) << "\nb_ref = " << num(shear.b_ref) << "\n\n";
    o << "[snapshots]\nstrains = [";
    for (std::size_t k = 0; k < snapshot_strains.size(); ++k)
        o << (k ? ", " : "") << num(snapshot_strains[k]);
    o << "]\n\n";
    const auto& b = branches;
    o << "[branches]\nkinds = [";
    for (std::size_t k = 0; k < b.kinds.size(); ++k)
        o << (k ? ", " : "") << '"' << b.kinds[k] << '"';
    o << "]";
    for (const KindParam& k : kind_params())
        o << "\n" << k.key << " = " << param_toml(b.params.at(k.key));
    o << "\njobs = " << b.jobs << "\nretries = " << b.retries
      << "\ntimeout_seconds = " << num(b.timeout_seconds) << "\nframes = [";
    for (std::size_t k = 0; k < b.frames.size(); ++k) o << (k ? ", " : "") << num(b.frames[k]);
    o << "]  # t_N\nframe_kinds = [";
    for (std::size_t k = 0; k < b.frame_kinds.size(); ++k)
        o << (k ? ", " : "") << '"' << b.frame_kinds[k] << '"';
    o << "]\n\n";
    if (!b.at.empty()) {
        o << "[branches.at]\n";
        for (const auto& [kind, strains] : b.at) {
            o << '"' << kind << "\" = [";
            for (std::size_t k = 0; k < strains.size(); ++k)
                o << (k ? ", " : "") << num(strains[k]);
            o << "]\n";
        }
        o << "\n";
    }
    o << "[output]\nthermo_every = " << output.thermo_every
      << "\ncheckpoint_every = " << output.checkpoint_every
      << "\ncheckpoint_minutes = " << num(output.checkpoint_minutes) << "\n\n";
    write_events(o, events);
    o << "[micro]\n";
    if (micro.relaxation_strain)
        o << "relaxation_strain = " << num(*micro.relaxation_strain) << "\n";
    else
        o << "# relaxation_strain not set: the largest snapshot strain whose relaxation saved "
             "frames\n";
    o << "figures = " << (micro.figures ? "true" : "false") << "\n\n";
    o << "[units]  # derived, for the reader (ignored when read back: recomputed from [material])\n"
      << "time_unit = \"tau\"  # every time above is in tau = d*sqrt(rho/E)\n"
      << "t_N = " << num(t_N())
      << "  # the paper's time unit 2*pi*sqrt(m/(d*K_N)), in tau, with m = t_N_mass\n"
      << "t_N_mass = " << num(units::kPaperMeanMass) << "  # the paper's mean grain mass, pi/4\n"
      << "mixture_mean_mass = " << num(units::mixture_mean_mass(system.size_ratio))
      << "  # the bidisperse mixture's mean mass\n";
    return o.str();
}

std::vector<RunConfig::Difference> RunConfig::differences(const RunConfig& other) const {
    // "section.key" → value, in file order, from the resolved TOML (one key per line)
    const auto keys = [](const std::string& toml) {
        std::vector<std::pair<std::string, std::string>> out;
        std::istringstream in(toml);
        std::string line, section;
        while (std::getline(in, line)) {
            if (!line.empty() && line.front() == '[') {
                section = line.substr(1, line.find(']') - 1);
                continue;
            }
            const std::size_t eq = line.find(" = ");
            if (eq == std::string::npos || line.front() == '#') continue;
            std::string value = line.substr(eq + 3);
            value = value.substr(0, value.find("  #"));
            out.emplace_back(section + "." + line.substr(0, eq), value);
        }
        return out;
    };
    const auto mine = keys(to_toml()), theirs = keys(other.to_toml());
    const std::map<std::string, std::string> mine_map(mine.begin(), mine.end()),
        theirs_map(theirs.begin(), theirs.end());
    std::vector<Difference> d;
    for (const auto& [k, v] : mine) {
        const auto it = theirs_map.find(k);
        if (it == theirs_map.end() || it->second != v)
            d.push_back({k, v, it == theirs_map.end() ? "(absent)" : it->second});
    }
    for (const auto& [k, v] : theirs)
        if (!mine_map.count(k)) d.push_back({k, "(absent)", v});
    return d;
}

std::vector<double> RunConfig::default_strains() {
    std::vector<double> g = default_snapshot_strains();
    for (double named : {7.5e-5, 1.5e-3, 0.15})
        g.insert(std::lower_bound(g.begin(), g.end(), named), named);
    return g;
}

RunConfig RunConfig::with_settings(const std::vector<std::string>& settings,
                                   const std::string& origin) const {
    const TomlReader p{origin};
    toml::table root = p.parse(to_toml());
    for (const std::string& s : settings) {
        const std::size_t eq = s.find('=');
        const std::size_t dot = s.find('.');
        if (eq == std::string::npos || dot == std::string::npos || dot == 0 || dot + 1 >= eq)
            p.fail("'" + s + "': expected section.key=value (e.g. branches.relaxation_time=5700)");
        const std::string section = s.substr(0, dot), key = s.substr(dot + 1, eq - dot - 1);
        merge_tables(root, p.parse("[" + section + "]\n" + key + " = " + s.substr(eq + 1) + "\n"));
    }
    std::ostringstream text;
    text << root;
    return from_string(text.str(), origin);
}

bool RunConfig::Branches::runs_at(const std::string& kind, double target_strain) const {
    const auto it = at.find(kind);
    if (it == at.end()) return true;
    for (double g : it->second)
        if (g == target_strain) return true;
    return false;
}

double RunConfig::t_N() const {
    return units::normal_contact_period(
        Laws::visit(material.law, [](auto, const auto& q) { return q.kn; }));
}

std::vector<double> RunConfig::frame_times(const BranchKind& kind) const {
    const auto& listed = branches.frame_kinds;
    if (std::find(listed.begin(), listed.end(), kind.name) == listed.end()) return {};
    std::vector<double> t;
    const double t_n = t_N();
    for (double f : branches.frames) t.push_back(f * t_n);
    return t;
}

ContactLawSpec RunConfig::preparation_law() const {
    return without_friction(material.law);
}

std::string contact_laws_markdown() {
    std::ostringstream o;
    Laws::for_each([&](auto law) {
        using L = typename decltype(law)::type;
        const typename L::Params defaults{};
        o << "\n### `law = \"" << L::name << "\"`\n\n"
          << L::summary << ".\n\n"
          << "| key | symbol | default | allowed | unit | meaning |\n"
          << "| --- | --- | --- | --- | --- | --- |\n";
        for (const auto& e : L::params)
            o << "| `" << e.info.key << "` | " << e.info.symbol << " | "
              << shortest(defaults.*e.field) << " | " << range_text(e.info) << " | " << e.info.unit
              << " | " << e.info.help << " |\n";
    });
    return o.str();
}

Kinematics RunConfig::kinematics() const {
    return kinematics_from_string(material.kinematics, "material.kinematics");
}

Protocol RunConfig::preparation_protocol() const {
    Protocol p;
    auto comp = std::make_unique<CompactionStage>();
    comp->law = preparation_law();
    comp->kinematics = kinematics();
    comp->dt = preparation.dt;
    comp->rate = preparation.compaction_rate;
    comp->phi_target = preparation.phi_compact;
    p.push_back(std::move(comp));
    auto relax = std::make_unique<RelaxationStage>();
    relax->law = preparation_law();
    relax->kinematics = kinematics();
    relax->dt = preparation.dt;
    relax->duration = preparation.relax_time;
    p.push_back(std::move(relax));
    auto press = std::make_unique<PressureStage>();
    press->law = preparation_law();
    press->kinematics = kinematics();
    press->dt = preparation.dt;
    press->pressure = preparation.pressure;
    press->t_p = preparation.t_p;
    press->b_ref = preparation.b_ref;
    press->tolerance = preparation.tolerance;
    press->ke_per_grain = preparation.ke_per_grain;
    press->check_every = preparation.check_every;
    press->min_time = preparation.min_time;
    press->max_time = preparation.max_time;
    p.push_back(std::move(press));
    return p;
}

Protocol RunConfig::shear_protocol() const {
    Protocol p;
    auto s = std::make_unique<ShearStage>();
    s->law = material_law();
    s->kinematics = kinematics();
    s->dt = shear.dt;
    s->rate = shear.rate;
    s->sigma_yy = shear.sigma_yy;
    s->t_p = shear.t_p;
    s->b_ref = shear.b_ref;
    s->gamma_max = shear.gamma_max;
    s->snapshot_strains = snapshot_strains;
    p.push_back(std::move(s));
    return p;
}

}  // namespace grainfork
