// grainfork export SNAP [--ref SNAP0] --format vtu|xyz|contacts|csv --out FILE: the
// micro-mechanical fields of a snapshot for ParaView, OVITO and scripts (docs/micro.md).
#include <cstdio>
#include <memory>
#include <optional>

#include "analysis/Plot.hpp"
#include "cli/Command.hpp"
#include "engine/Micro.hpp"
#include "io/MicroExport.hpp"
#include "run/MicroTables.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork::cli {

namespace {

struct ExportOpts {
    std::string snap, ref, format, out;
    std::vector<std::string> fields;
};

void run_export(const ExportOpts& o) {
    const ExportFormat format = export_format(o.format, "--format");
    const bool with_ref = !o.ref.empty();
    const FieldSelection sel = select_fields(o.fields, with_ref, "--fields");
    const State state = load_snapshot(o.snap).state;
    const MicroFields fields = micro_fields(state);
    MicroFrame frame{&state, &fields};
    MicroMotion motion;
    if (with_ref) {
        motion = micro_motion(load_snapshot(o.ref).state, state, "--ref " + o.ref, o.snap);
        frame.nonaffine = &motion.u;
        frame.d2min = &motion.d2min;
    }
    write_micro_export(o.out, format, frame, sel);
    for (const auto& f : export_files(o.out, format)) std::printf("%s\n", f.c_str());
    std::printf("%zu grains, %zu contacts, format %s\n", state.particles.size(),
                fields.contacts.size(), to_string(format));
}

}  // namespace

void plot_micro(const std::filesystem::path& dir, bool quiet) {
    const std::string relaxation = write_micro_tables(dir);
    if (!quiet) std::fprintf(stderr, "grainfork: %s\n", relaxation.c_str());
    analysis::plot(dir, quiet, true);
}

void register_export(CLI::App& app) {
    auto o = std::make_shared<ExportOpts>();
    CLI::App* cmd = app.add_subcommand(
        "export",
        "per-grain and per-contact fields of a snapshot (forces, Z_i, rattlers, grain stress, "
        "energies; with --ref the non-affine displacement and D2_min) for ParaView (vtu), "
        "OVITO (xyz, contacts) or scripts (csv); docs/micro.md");
    cmd->add_option("SNAP", o->snap, "snapshot file (.gfsnap)")->required();
    cmd->add_option("--ref", o->ref,
                    "reference snapshot of the same run: adds ux, uy (non-affine displacement "
                    "since it) and d2min");
    cmd->add_option("--format", o->format, "vtu | xyz | contacts | csv")->required();
    cmd->add_option("--out", o->out,
                    "file to write (vtu: also <stem>_cell.vtu, the cell outline; csv: the grains, "
                    "and <stem>_contacts.csv)")
        ->required();
    cmd->add_option("--fields", o->fields,
                    "only these optional fields (comma-separated; default all)")
        ->delimiter(',');
    cmd->callback([o] { run_export(*o); });
}

}  // namespace grainfork::cli
