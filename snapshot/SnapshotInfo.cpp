#include "snapshot/SnapshotInfo.hpp"

#include <nlohmann/json.hpp>

#include "engine/protocol/Stages.hpp"

namespace grainfork {

const char* drive_mode_name(AxisDrive::Mode m) {
    switch (m) {
        case AxisDrive::Mode::Fixed:
            return "fixed";
        case AxisDrive::Mode::Rate:
            return "rate";
        case AxisDrive::Mode::Stress:
            return "stress";
        case AxisDrive::Mode::Oscillate:
            return "oscillate";
    }
    return "?";
}

const char* stress_component_name(StressComponent c) {
    switch (c) {
        case StressComponent::XX:
            return "xx";
        case StressComponent::YY:
            return "yy";
        case StressComponent::Pressure:
            return "pressure";
        case StressComponent::Shear:
            return "shear";
    }
    return "?";
}

double snapshot_packing_fraction(const State& s) {
    return s.box.area() > 0.0 ? packing_fraction(s.particles, s.box) : 0.0;
}

namespace {

nlohmann::ordered_json box_json(const Box& b) {
    return {{"lx", b.lx}, {"ly", b.ly}, {"xy", b.xy}};
}

nlohmann::ordered_json drive_json(const AxisDrive& d) {
    return {{"mode", drive_mode_name(d.mode)},
            {"rate", d.rate},
            {"target", d.target},
            {"component", stress_component_name(d.component)},
            {"t_p", d.t_p},
            {"b_ref", d.b_ref},
            {"amplitude", d.amplitude},
            {"period", d.period},
            {"t0", d.t0},
            {"ref", d.ref}};
}

nlohmann::ordered_json info_json(const std::string& file, std::uintmax_t bytes,
                                 const Snapshot& snap, const std::string& hash) {
    const State& s = snap.state;
    const Dynamics& d = s.dynamics;
    const Provenance& p = snap.provenance;
    nlohmann::ordered_json j;
    j["file"] = file;
    j["state_hash"] = hash;
    j["step"] = s.step;
    j["time"] = s.time;
    j["strain"] = s.strain;
    j["n"] = s.particles.size();
    j["n_contacts"] = s.contacts.size();
    j["schema_version"] = snap.schema_version;
    j["file_bytes"] = bytes;
    j["bytes_per_particle"] =
        s.particles.size() ? static_cast<double>(bytes) / static_cast<double>(s.particles.size())
                           : 0.0;
    j["packing_fraction"] = snapshot_packing_fraction(s);
    j["forces_valid"] = s.forces_valid;
    j["seed"] = s.seed;
    j["box"] = box_json(s.box);
    j["box_rate"] = box_json(s.box_rate);
    j["stage"] = {{"name", s.protocol.stage},
                  {"index", s.protocol.stage_index},
                  {"start_step", s.protocol.stage_start_step},
                  {"start_time", s.protocol.stage_start_time},
                  {"start_strain", s.protocol.stage_start_strain},
                  {"next_event", s.protocol.next_event},
                  {"aux", s.protocol.aux}};
    nlohmann::json law = {{"kind", law_name(d.law)}};
    for_each_param(d.law, [&](const ParamInfo& q, double v) { law[q.key] = v; });
    j["dynamics"] = {{"law", law},
                     {"dt", d.dt},
                     {"kinematics", to_string(d.kinematics)},
                     {"max_overlap_fraction", d.max_overlap_fraction},
                     {"deformation",
                      {{"x", drive_json(d.deformation.x)},
                       {"y", drive_json(d.deformation.y)},
                       {"xy", drive_json(d.deformation.xy)}}}};
    j["provenance"] = {{"version", p.version},         {"git_commit", p.git_commit},
                       {"compiler", p.compiler},       {"flags", p.flags},
                       {"created_utc", p.created_utc}, {"parent_hash", p.parent_hash},
                       {"config_hash", p.config_hash}, {"note", p.note}};
    return j;
}

}  // namespace

std::string snapshot_info_json(const std::string& file, std::uintmax_t bytes, const Snapshot& snap,
                               const std::string& hash) {
    return info_json(file, bytes, snap, hash).dump(2);
}

}  // namespace grainfork
