#pragma once
// Exports of the micro-mechanical fields (engine/Micro.hpp) for ParaView, OVITO and scripts:
// VTK XML unstructured grids (+ .pvd collections), extended XYZ, LAMMPS `dump local` contacts,
// and CSV tables. The fields and their formulas: docs/micro.md.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/Micro.hpp"
#include "engine/State.hpp"

namespace grainfork {

/// One frame to export: a state, its fields and, optionally, the motion since a reference state
/// of the same run (per grain of `state`, as NonAffine and d2_min give them).
struct MicroFrame {
    const State* state = nullptr;
    const MicroFields* fields = nullptr;
    const NonAffine* nonaffine = nullptr;        ///< null: no reference
    const std::vector<double>* d2min = nullptr;  ///< with `nonaffine`
};

enum class ExportFormat { Vtu, Xyz, Contacts, Csv };
/// "vtu", "xyz", "contacts", "csv".
std::vector<std::string> export_format_names();
/// The format called `name`; grainfork::Error naming `field`, the value and the allowed names.
ExportFormat export_format(const std::string& name, const std::string& field);
const char* to_string(ExportFormat f);

/// The optional columns: of the grains (id, x, y and radius are always written) and of the
/// contacts (i and j always). `with_reference` adds the grain columns that need a reference
/// (ux, uy, d2min).
std::vector<std::string> grain_field_names(bool with_reference);
std::vector<std::string> contact_field_names();

/// How a column is written: a real with 17 significant digits, or a whole number (a count, or
/// a flag 0 | 1).
enum class ColumnType { Real, Count, Flag };

/// Which optional columns an export writes.
struct FieldSelection {
    std::vector<std::size_t> grain, contact;  ///< indices into the name lists above
};
/// `fields` empty: every column; otherwise each must be a grain or a contact field name (the
/// error names `flag`, the value and the allowed names; a reference column without a reference
/// says so).
FieldSelection select_fields(const std::vector<std::string>& fields, bool with_reference,
                             const std::string& flag);

/// VTK XML UnstructuredGrid (ASCII): the grains as points (in id order) with radius and every
/// grain field as point data, each contact as a line cell between its grains' points with the
/// contact fields as cell data (plus `periodic`: 1 for a contact drawn across the cell, whose
/// minimum image is not the segment between the wrapped positions); time, step, strain and the
/// cell vectors as field data.
std::string format_vtu(const MicroFrame& frame, const FieldSelection& sel);
/// The cell outline: its 4 corners and 4 edges as line cells (a second .vtu next to the grains').
std::string format_cell_vtu(const State& state);
/// A ParaView collection: one DataSet per (time, part, file), files relative to the .pvd.
struct PvdEntry {
    double time;
    int part;
    std::string file;
};
std::string format_pvd(const std::vector<PvdEntry>& entries);
/// One extended-XYZ frame (OVITO): Lattice with the tilt, id, radius, pos, velo, omega and the
/// selected grain fields (ux, uy as `displacement:R:3`).
std::string format_micro_xyz(const MicroFrame& frame, const FieldSelection& sel);
/// One LAMMPS `dump local` block: TIMESTEP, NUMBER OF ENTRIES, the triclinic BOX BOUNDS and one
/// entry per contact (index, i, j and the selected contact fields); OVITO loads it as bonds.
std::string format_dump_local(const MicroFrame& frame, const FieldSelection& sel);
/// CSV tables with a header line: grains in id order, contacts in (i, j) order.
std::string format_grains_csv(const MicroFrame& frame, const FieldSelection& sel);
std::string format_contacts_csv(const MicroFrame& frame, const FieldSelection& sel);

/// The selected optional columns of a frame as the exports write them (the same values; the
/// Python module's Snapshot.micro() reads them here): the grains in the State's storage order,
/// the contacts in the fields' (i, j) order.
struct MicroColumn {
    std::string name;
    ColumnType type;
    std::vector<double> values;
};
struct MicroColumns {
    std::vector<MicroColumn> grains, contacts;
};
MicroColumns micro_columns(const MicroFrame& frame, const FieldSelection& sel);

/// The files an export of `format` to `out` writes: `out` itself, and for vtu also
/// <stem>_cell.vtu (the outline), for csv <stem>_contacts.csv (out holds the grains).
std::vector<std::filesystem::path> export_files(const std::filesystem::path& out,
                                                ExportFormat format);
/// Writes them, each atomically (io/AtomicFile).
void write_micro_export(const std::filesystem::path& out, ExportFormat format,
                        const MicroFrame& frame, const FieldSelection& sel);

/// A sequence of frames of one run in one format (`replay --dump-every K`): xyz and contacts
/// append every frame to `out`; vtu writes <stem>_<step>.vtu and <stem>_<step>_cell.vtu per
/// frame and `out` as the .pvd collection of them (part 0 the grains, 1 the cell, by time);
/// csv writes <stem>_<step>.csv and <stem>_<step>_contacts.csv. The first frame is the
/// reference: every frame has ux, uy (the non-affine displacement cumulated frame to frame
/// since it) and d2min (against the first frame's contacts, with the span's deformation).
class MicroSequenceWriter {
  public:
    MicroSequenceWriter(std::filesystem::path out, ExportFormat format, FieldSelection sel);
    void add(const State& state);
    /// Writes `out` (xyz, contacts, vtu's .pvd); the per-frame files are written by add().
    void finish();

  private:
    std::filesystem::path frame_path(const State& state, const char* ext) const;
    std::filesystem::path out_;
    ExportFormat format_;
    FieldSelection sel_;
    State first_, prev_;
    MicroFields first_fields_;
    NonAffine total_;
    std::size_t frames_ = 0;
    std::string text_;  // xyz, contacts: the whole file
    std::vector<PvdEntry> pvd_;
};

}  // namespace grainfork
