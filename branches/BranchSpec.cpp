#include "branches/BranchSpec.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "engine/Error.hpp"
#include "io/Sha256.hpp"
#include "kinds/KindRegistry.hpp"
#include "run/RunConfig.hpp"

namespace grainfork {

namespace {

constexpr const char* kSpecTag = "grainfork.branch.v1\n";

nlohmann::json params_json(const BranchSpec& s) {
    nlohmann::json j = nlohmann::json::object();
    for (const KindParam& p : s.kind->params) {
        const ParamValue& v = s.params.at(p.key);
        if (p.omit_default && v == p.fallback) continue;
        std::visit([&](const auto& x) { j[p.field] = x; }, v);
    }
    return j;
}

ParamValue param_from_json(const KindParam& p, const nlohmann::json& j) {
    if (std::holds_alternative<double>(p.fallback)) return j.get<double>();
    if (std::holds_alternative<std::uint64_t>(p.fallback)) return j.get<std::uint64_t>();
    return j.get<std::string>();
}

}  // namespace

std::string BranchSpec::spec_hash() const {
    nlohmann::json j{{"kind", kind->name}, {"params", params_json(*this)}};
    if (!frames.empty()) j["frames"] = frames;
    return sha256_hex(std::string(kSpecTag) + j.dump());
}

std::string BranchSpec::to_json() const {
    nlohmann::ordered_json j;
    j["kind"] = kind->name;
    j["parent_snapshot"] = parent_snapshot;
    j["parent_hash"] = parent_hash;
    j["params"] = params_json(*this);
    if (!frames.empty()) j["frames"] = frames;
    j["spec_hash"] = spec_hash();
    return j.dump(2) + "\n";
}

BranchSpec BranchSpec::from_json(const std::string& text, const std::string& name) {
    BranchSpec s;
    try {
        const nlohmann::json j = nlohmann::json::parse(text);
        s.kind = &find_kind(j.at("kind").get<std::string>(), name + ": kind");
        s.parent_snapshot = j.at("parent_snapshot").get<std::string>();
        s.parent_hash = j.at("parent_hash").get<std::string>();
        const auto& p = j.at("params");
        for (const KindParam& k : s.kind->params)
            s.params[k.key] = k.omit_default && !p.contains(k.field)
                                  ? k.fallback
                                  : param_from_json(k, p.at(k.field));
        if (j.contains("frames")) s.frames = j.at("frames").get<std::vector<double>>();
        if (j.at("spec_hash").get<std::string>() != s.spec_hash())
            throw Error(name + ": spec_hash does not match the spec's kind and params");
    } catch (const nlohmann::json::exception& e) {
        throw Error(name + ": malformed branch spec: " + e.what());
    }
    s.validate();
    return s;
}

void BranchSpec::validate() const {
    if (!kind) throw Error("branch spec: no kind");
    if (const std::string problem = param_problem(kind->params, params, "branch spec: ");
        !problem.empty())
        throw Error(problem);
    if (parent_hash.size() != 64) throw Error("branch spec: parent_hash must be 64 hex digits");
    for (std::size_t k = 0; k < frames.size(); ++k)
        if (!(std::isfinite(frames[k]) && frames[k] > 0.0 && (k == 0 || frames[k] > frames[k - 1])))
            throw Error("branch spec: frames[" + std::to_string(k) + "] = " +
                        param_text(frames[k]) + ": must be > 0 and greater than the previous time");
}

BranchSpec make_spec(const BranchKind& kind, const RunConfig& c, const std::string& parent_snapshot,
                     const std::string& parent_hash) {
    BranchSpec s;
    s.kind = &kind;
    s.parent_snapshot = parent_snapshot;
    s.parent_hash = parent_hash;
    s.params = params_of(kind, c.branches.params);
    s.frames = c.frame_times(kind);
    return s;
}

std::vector<const BranchKind*> parse_kinds(const std::vector<std::string>& names,
                                           const std::string& field) {
    std::vector<const BranchKind*> out;
    for (const std::string& list : names) {
        std::size_t pos = 0;
        while (pos <= list.size()) {
            const std::size_t end = std::min(list.find(',', pos), list.size());
            const std::string name = list.substr(pos, end - pos);
            if (!name.empty()) {
                const BranchKind* k = &find_kind(name, field);
                if (std::find(out.begin(), out.end(), k) == out.end()) out.push_back(k);
            }
            pos = end + 1;
        }
    }
    return out;
}

}  // namespace grainfork
