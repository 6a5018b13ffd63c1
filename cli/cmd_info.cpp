// grainfork info SNAP [--json]: what a snapshot holds, and its state hash.
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>

#include "cli/Command.hpp"
#include "io/AtomicFile.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork::cli {

namespace {

const char* mode_name(AxisDrive::Mode m) {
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

const char* component_name(StressComponent c) {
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

double packing_fraction(const State& s) {
    double a = 0.0;
    for (double r : s.particles.radius) a += std::numbers::pi * r * r;
    return s.box.area() > 0.0 ? a / s.box.area() : 0.0;
}

nlohmann::ordered_json box_json(const Box& b) {
    return {{"lx", b.lx}, {"ly", b.ly}, {"xy", b.xy}};
}

nlohmann::ordered_json drive_json(const AxisDrive& d) {
    return {{"mode", mode_name(d.mode)},
            {"rate", d.rate},
            {"target", d.target},
            {"component", component_name(d.component)},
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
    j["packing_fraction"] = packing_fraction(s);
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

std::string describe_drive(const AxisDrive& d) {
    char buf[256];
    switch (d.mode) {
        case AxisDrive::Mode::Fixed:
            return "fixed";
        case AxisDrive::Mode::Rate:
            std::snprintf(buf, sizeof buf, "rate %.10g", d.rate);
            break;
        case AxisDrive::Mode::Stress:
            std::snprintf(buf, sizeof buf, "stress %.10g on %s, t_p %.10g, B_ref %.10g", d.target,
                          component_name(d.component), d.t_p, d.b_ref);
            break;
        case AxisDrive::Mode::Oscillate:
            std::snprintf(buf, sizeof buf,
                          "oscillate ref %.10g, amplitude %.10g, period %.10g, t0 %.10g", d.ref,
                          d.amplitude, d.period, d.t0);
            break;
    }
    return buf;
}

void print_human(const std::string& file, std::uintmax_t bytes, const Snapshot& snap,
                 const std::string& hash) {
    const State& s = snap.state;
    const Dynamics& d = s.dynamics;
    const Provenance& p = snap.provenance;
    const double n = static_cast<double>(s.particles.size());
    std::printf(
        "snapshot     %s (%ju bytes%s, schema v%u)\n", file.c_str(), bytes,
        n > 0 ? (", " + std::to_string(static_cast<int>(bytes / n + 0.5)) + " B/grain").c_str()
              : "",
        snap.schema_version);
    std::printf("state hash   %s\n", hash.c_str());
    std::printf("grains       %zu, contacts %zu, packing fraction %.6f\n", s.particles.size(),
                s.contacts.size(), packing_fraction(s));
    std::printf("step         %" PRIu64 ", time %.10g τ, strain %.10g\n", s.step, s.time, s.strain);
    std::printf("box          lx %.10g, ly %.10g, xy %.10g (rate %.6g, %.6g, %.6g)\n", s.box.lx,
                s.box.ly, s.box.xy, s.box_rate.lx, s.box_rate.ly, s.box_rate.xy);
    const ProtocolState& q = s.protocol;
    if (q.stage.empty())
        std::printf("stage        (none)\n");
    else
        std::printf("stage        %s (#%u) since step %" PRIu64
                    ", t %.10g, strain %.10g; next event %u; aux %.10g\n",
                    q.stage.c_str(), q.stage_index, q.stage_start_step, q.stage_start_time,
                    q.stage_start_strain, q.next_event, q.aux);
    std::string law;
    for_each_param(d.law, [&](const ParamInfo& q, double v) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%s %s %.10g", law.empty() ? ":" : ",", q.key, v);
        law += buf;
    });
    std::printf("contact law  %s%s\n", law_name(d.law), law.c_str());
    std::printf(
        "dynamics     dt %.10g, kinematics %s, max overlap fraction %.6g, forces %s, seed %" PRIu64
        "\n",
        d.dt, to_string(d.kinematics).c_str(), d.max_overlap_fraction,
        s.forces_valid ? "valid" : "not valid", s.seed);
    std::printf("deformation  x: %s\n             y: %s\n             xy: %s\n",
                describe_drive(d.deformation.x).c_str(), describe_drive(d.deformation.y).c_str(),
                describe_drive(d.deformation.xy).c_str());
    std::printf("written by   grainfork %s (%s), %s, flags %s\n", p.version.c_str(),
                p.git_commit.c_str(), p.compiler.c_str(), p.flags.c_str());
    std::printf("created      %s\n", p.created_utc.empty() ? "?" : p.created_utc.c_str());
    std::printf("parent       %s\n", p.parent_hash.empty() ? "(none)" : p.parent_hash.c_str());
    std::printf("config hash  %s\n", p.config_hash.empty() ? "(none)" : p.config_hash.c_str());
    if (!p.note.empty()) std::printf("note         %s\n", p.note.c_str());
}

}  // namespace

void register_info(CLI::App& app) {
    struct Opt {
        std::string file;
        bool json = false;
    };
    auto o = std::make_shared<Opt>();
    CLI::App* cmd = app.add_subcommand(
        "info",
        "summary of a snapshot: state hash, grains, step, time, strain, box, contacts, "
        "stage, dynamics, provenance");
    cmd->add_option("SNAP", o->file, "snapshot file (.gfsnap)")->required();
    cmd->add_flag("--json", o->json, "print one JSON object instead of the summary");
    cmd->callback([o] {
        const std::vector<std::uint8_t> bytes = read_file_bytes(o->file);
        const Snapshot snap = decode_snapshot(bytes, o->file);
        const std::string hash = state_hash(snap.state);
        if (o->json)
            std::printf("%s\n", info_json(o->file, bytes.size(), snap, hash).dump(2).c_str());
        else
            print_human(o->file, bytes.size(), snap, hash);
        set_exit(kOk);
    });
}

}  // namespace grainfork::cli
