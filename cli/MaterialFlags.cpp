#include "cli/MaterialFlags.hpp"

#include <omp.h>

#include <algorithm>
#include <set>
#include <vector>

#include "engine/Error.hpp"

namespace grainfork::cli {

namespace {
std::string flag_of(const std::string& key) {
    std::string f = "--" + key;
    std::replace(f.begin(), f.end(), '_', '-');
    return f;
}

std::string number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}
}  // namespace

void MaterialFlags::add_to(CLI::App* cmd) {
    const std::vector<std::string> names = law_names();
    std::string laws;
    for (const std::string& n : names) laws += (laws.empty() ? "" : ", ") + n;
    cmd->add_option("--law", law,
                    "contact law: " + laws +
                        " (default hertz, the paper's; `grainfork laws` lists each law's "
                        "parameters with units and ranges)")
        ->check(CLI::IsMember(names));
    // One flag per parameter key: its help, its default(s), and the laws that have it when not
    // all do.
    struct Doc {
        std::string key, help;
        std::vector<std::string> laws, defaults;
    };
    std::vector<Doc> docs;  // registry order
    Laws::for_each([&](auto l) {
        using L = typename decltype(l)::type;
        const typename L::Params defaults{};
        for (const auto& e : L::params) {
            auto it = std::find_if(docs.begin(), docs.end(),
                                   [&](const Doc& d) { return d.key == e.info.key; });
            if (it == docs.end()) {
                docs.push_back(
                    {e.info.key, std::string(e.info.help) + " " + e.info.symbol, {}, {}});
                it = docs.end() - 1;
            }
            it->laws.push_back(L::name);
            it->defaults.push_back(number(defaults.*e.field));
        }
    });
    for (const Doc& d : docs) {
        std::string text = d.help + " (";
        if (d.laws.size() < names.size()) {
            for (const std::string& n : d.laws) text += n + ", ";
            text += "only; ";
        }
        if (std::all_of(d.defaults.begin(), d.defaults.end(),
                        [&](const std::string& v) { return v == d.defaults[0]; }))
            text += "default " + d.defaults[0] + ")";
        else {
            text += "default";
            for (std::size_t k = 0; k < d.laws.size(); ++k)
                text += (k ? ", " : " ") + d.laws[k] + " " + d.defaults[k];
            text += ")";
        }
        params_[d.key].option = cmd->add_option(flag_of(d.key), params_[d.key].value, text);
    }
    cmd->add_option("--kinematics", kinematics,
                    "contact kinematics: lammps (default; stored velocities only, as LAMMPS) or "
                    "consistent (adds the affine flow's relative velocity)")
        ->check(CLI::IsMember({"lammps", "consistent"}));
}

void MaterialFlags::apply(Dynamics& d) const {
    ContactLawSpec spec = law_spec(law, "--law");
    std::set<std::string> keys;
    std::string own;
    for_each_param(spec, [&](const ParamInfo& q, double& v) {
        keys.insert(q.key);
        own += (own.empty() ? "" : ", ") + flag_of(q.key);
        const Flag& f = params_.at(q.key);
        if (f.option->count() == 0) return;
        v = f.value;
        require(in_range(q, v), flag_of(q.key), v, range_text(q));
    });
    for (const auto& [key, f] : params_)
        if (f.option->count() > 0 && !keys.count(key))
            throw Error(flag_of(key) + " is not a parameter of --law " + law +
                        " (its flags: " + own + ")");
    d.law = spec;
    d.kinematics = kinematics_from_string(kinematics, "--kinematics");
}

void add_threads_flag(CLI::App* cmd, int& threads) {
    cmd->add_option(
           "--threads", threads,
           "number of threads (default: all cores; results are bitwise identical for any count)")
        ->check(CLI::PositiveNumber);
}

void apply_threads(int threads) {
    if (threads > 0) omp_set_num_threads(threads);
}

int shear_threads_beside_pool(std::uint64_t jobs) {
    const int cores = std::max(1, omp_get_num_procs());
    const std::uint64_t pool = jobs > 0 ? jobs : static_cast<std::uint64_t>(cores);
    return pool >= static_cast<std::uint64_t>(cores) ? 1 : cores - static_cast<int>(pool);
}

}  // namespace grainfork::cli
