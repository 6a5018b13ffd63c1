// grainfork info SNAP [--json]: what a snapshot holds, and its state hash.
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "cli/Command.hpp"
#include "io/AtomicFile.hpp"
#include "snapshot/Snapshot.hpp"
#include "snapshot/SnapshotInfo.hpp"

namespace grainfork::cli {

namespace {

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
                          stress_component_name(d.component), d.t_p, d.b_ref);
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
                s.contacts.size(), snapshot_packing_fraction(s));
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
            std::printf("%s\n", snapshot_info_json(o->file, bytes.size(), snap, hash).c_str());
        else
            print_human(o->file, bytes.size(), snap, hash);
        set_exit(kOk);
    });
}

}  // namespace grainfork::cli
