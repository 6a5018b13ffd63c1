#include "branches/BranchSpec.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "engine/Error.hpp"
#include "io/Sha256.hpp"
#include "run/RunConfig.hpp"

namespace grainfork {

namespace {

constexpr const char* kSpecTag = "grainfork.branch.v1\n";

nlohmann::json params_json(const BranchSpec& s) {
    if (is_oscillatory(s.kind)) {
        const auto& o = s.oscillation;
        return {{"amplitude", o.amplitude},
                {"period", o.period},
                {"cycles", o.cycles},
                {"fit_cycles", o.fit_cycles},
                {"dt", o.dt}};
    }
    nlohmann::json j{{"duration", s.relaxation.duration}, {"samples", s.relaxation.samples}};
    // Only when not the default: the content address of every existing relaxation stays the same.
    if (s.relaxation.start != RelaxationStart::NonAffine)
        j["start_velocity"] = to_string(s.relaxation.start);
    return j;
}

}  // namespace

std::string to_string(BranchKind k) {
    switch (k) {
        case BranchKind::OscillatoryShear:
            return "oscillatory-shear";
        case BranchKind::OscillatoryBulk:
            return "oscillatory-bulk";
        case BranchKind::OscillatorySimpleShear:
            return "oscillatory-simple-shear";
        case BranchKind::Relaxation:
            break;
    }
    return "relaxation";
}

BranchKind branch_kind_from_string(const std::string& name, const std::string& field) {
    for (BranchKind k : all_branch_kinds())
        if (to_string(k) == name) return k;
    throw Error(field + " = \"" + name +
                "\": must be one of oscillatory-shear, oscillatory-bulk, "
                "oscillatory-simple-shear, relaxation");
}

const std::vector<BranchKind>& all_branch_kinds() {
    static const std::vector<BranchKind> all{
        BranchKind::OscillatoryShear, BranchKind::OscillatoryBulk,
        BranchKind::OscillatorySimpleShear, BranchKind::Relaxation};
    return all;
}

bool is_oscillatory(BranchKind k) {
    return k != BranchKind::Relaxation;
}

std::string to_string(RelaxationStart s) {
    return s == RelaxationStart::Streaming ? "streaming" : "non-affine";
}

RelaxationStart relaxation_start_from_string(const std::string& name, const std::string& field) {
    if (name == "non-affine") return RelaxationStart::NonAffine;
    if (name == "streaming") return RelaxationStart::Streaming;
    throw Error(field + " = \"" + name + "\": must be \"non-affine\" or \"streaming\"");
}

std::uint64_t whole_steps(double duration, double dt) {
    const double x = duration / dt;
    const double r = std::round(x);
    // a duration that is a whole number of steps up to rounding is not extended by one
    if (std::abs(x - r) <= 1e-9 * std::max(1.0, x)) return static_cast<std::uint64_t>(r);
    return static_cast<std::uint64_t>(std::ceil(x));
}

std::uint64_t OscillationParams::steps() const {
    return whole_steps(static_cast<double>(cycles) * period, dt);
}

std::string BranchSpec::spec_hash() const {
    const nlohmann::json j{{"kind", to_string(kind)}, {"params", params_json(*this)}};
    return sha256_hex(std::string(kSpecTag) + j.dump());
}

std::string BranchSpec::to_json() const {
    nlohmann::ordered_json j;
    j["kind"] = to_string(kind);
    j["parent_snapshot"] = parent_snapshot;
    j["parent_hash"] = parent_hash;
    j["params"] = params_json(*this);
    j["spec_hash"] = spec_hash();
    return j.dump(2) + "\n";
}

BranchSpec BranchSpec::from_json(const std::string& text, const std::string& name) {
    BranchSpec s;
    try {
        const nlohmann::json j = nlohmann::json::parse(text);
        s.kind = branch_kind_from_string(j.at("kind").get<std::string>(), name + ": kind");
        s.parent_snapshot = j.at("parent_snapshot").get<std::string>();
        s.parent_hash = j.at("parent_hash").get<std::string>();
        const auto& p = j.at("params");
        if (is_oscillatory(s.kind)) {
            s.oscillation.amplitude = p.at("amplitude").get<double>();
            s.oscillation.period = p.at("period").get<double>();
            s.oscillation.cycles = p.at("cycles").get<std::uint64_t>();
            s.oscillation.fit_cycles = p.at("fit_cycles").get<std::uint64_t>();
            s.oscillation.dt = p.at("dt").get<double>();
        } else {
            s.relaxation.duration = p.at("duration").get<double>();
            s.relaxation.samples = p.at("samples").get<std::uint64_t>();
            if (p.contains("start_velocity"))
                s.relaxation.start = relaxation_start_from_string(
                    p.at("start_velocity").get<std::string>(), name + ": params.start_velocity");
        }
        if (j.at("spec_hash").get<std::string>() != s.spec_hash())
            throw Error(name + ": spec_hash does not match the spec's kind and params");
    } catch (const nlohmann::json::exception& e) {
        throw Error(name + ": malformed branch spec: " + e.what());
    }
    s.validate();
    return s;
}

void BranchSpec::validate() const {
    if (is_oscillatory(kind)) {
        const auto& o = oscillation;
        require(std::isfinite(o.amplitude) && o.amplitude > 0.0 && o.amplitude <= 0.1,
                "branch amplitude", o.amplitude, "in (0, 0.1]");
        require(std::isfinite(o.period) && o.period > 0.0, "branch period", o.period, "> 0");
        require(o.cycles >= 1 && o.cycles <= 1000000, "branch cycles",
                static_cast<double>(o.cycles), "in [1, 1e6]");
        require(o.fit_cycles >= 1 && o.fit_cycles <= o.cycles, "branch fit_cycles",
                static_cast<double>(o.fit_cycles), "in [1, cycles]");
        require(std::isfinite(o.dt) && o.dt > 0.0 && o.dt <= o.period / 4, "branch dt", o.dt,
                "> 0 and <= period/4");
    } else {
        require(std::isfinite(relaxation.duration) && relaxation.duration > 0.0, "branch duration",
                relaxation.duration, "> 0");
        require(relaxation.samples >= 2 && relaxation.samples <= 1000000, "branch samples",
                static_cast<double>(relaxation.samples), "in [2, 1e6]");
    }
    if (parent_hash.size() != 64) throw Error("branch spec: parent_hash must be 64 hex digits");
}

OscillationParams oscillation_params(const RunConfig& c) {
    const auto& b = c.branches;
    return {b.amplitude, b.period, b.cycles, b.fit_cycles, b.dt_oscillation};
}

RelaxationParams relaxation_params(const RunConfig& c) {
    return {c.branches.relaxation_time, c.branches.relaxation_samples,
            relaxation_start_from_string(c.branches.relaxation_start_velocity,
                                         "branches.relaxation_start_velocity")};
}

BranchSpec make_spec(BranchKind kind, const RunConfig& c, const std::string& parent_snapshot,
                     const std::string& parent_hash) {
    BranchSpec s;
    s.kind = kind;
    s.parent_snapshot = parent_snapshot;
    s.parent_hash = parent_hash;
    s.oscillation = oscillation_params(c);
    s.relaxation = relaxation_params(c);
    return s;
}

std::vector<BranchKind> parse_kinds(const std::vector<std::string>& names,
                                    const std::string& field) {
    std::vector<BranchKind> out;
    for (const std::string& list : names) {
        std::size_t pos = 0;
        while (pos <= list.size()) {
            const std::size_t end = std::min(list.find(',', pos), list.size());
            const std::string name = list.substr(pos, end - pos);
            if (!name.empty()) {
                const BranchKind k = branch_kind_from_string(name, field);
                bool dup = false;
                for (BranchKind q : out) dup = dup || q == k;
                if (!dup) out.push_back(k);
            }
            pos = end + 1;
        }
    }
    return out;
}

}  // namespace grainfork
