#include "io/MicroExport.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "engine/Error.hpp"
#include "io/TextFile.hpp"

namespace grainfork {

namespace {

/// A column: its name, how it is written, and its value for grain q (storage index) or contact c.
struct GrainColumn {
    const char* name;
    ColumnType type;
    bool needs_reference;
    double (*get)(const MicroFrame&, std::size_t q);
    bool integer() const { return type != ColumnType::Real; }
};
struct ContactColumn {
    const char* name;
    ColumnType type;
    double (*get)(const ContactField&);
    bool integer() const { return type != ColumnType::Real; }
};

const GrainField& g(const MicroFrame& f, std::size_t q) {
    return f.fields->grains[q];
}
const Particles& p(const MicroFrame& f) {
    return f.state->particles;
}

constexpr ColumnType kReal = ColumnType::Real, kCount = ColumnType::Count, kFlag = ColumnType::Flag;

// The optional grain columns, in output order (docs/micro.md defines each).
const GrainColumn kGrainColumns[] = {
    {"vx", kReal, false, [](const MicroFrame& f, std::size_t q) { return p(f).vx[q]; }},
    {"vy", kReal, false, [](const MicroFrame& f, std::size_t q) { return p(f).vy[q]; }},
    {"omega", kReal, false, [](const MicroFrame& f, std::size_t q) { return p(f).omega[q]; }},
    {"theta", kReal, false,
     [](const MicroFrame& f, std::size_t q) {
         return p(f).tracks_theta() ? p(f).theta[q] : std::numeric_limits<double>::quiet_NaN();
     }},
    {"z", kCount, false,
     [](const MicroFrame& f, std::size_t q) { return static_cast<double>(g(f, q).z); }},
    {"rattler", kFlag, false,
     [](const MicroFrame& f, std::size_t q) { return g(f, q).rattler ? 1.0 : 0.0; }},
    {"stress_xx", kReal, false, [](const MicroFrame& f, std::size_t q) { return g(f, q).wxx; }},
    {"stress_xy", kReal, false, [](const MicroFrame& f, std::size_t q) { return g(f, q).wxy; }},
    {"stress_yx", kReal, false, [](const MicroFrame& f, std::size_t q) { return g(f, q).wyx; }},
    {"stress_yy", kReal, false, [](const MicroFrame& f, std::size_t q) { return g(f, q).wyy; }},
    {"kinetic", kReal, false, [](const MicroFrame& f, std::size_t q) { return g(f, q).kinetic; }},
    {"spin", kReal, false, [](const MicroFrame& f, std::size_t q) { return g(f, q).spin; }},
    {"ux", kReal, true, [](const MicroFrame& f, std::size_t q) { return f.nonaffine->ux[q]; }},
    {"uy", kReal, true, [](const MicroFrame& f, std::size_t q) { return f.nonaffine->uy[q]; }},
    {"d2min", kReal, true, [](const MicroFrame& f, std::size_t q) { return (*f.d2min)[q]; }},
};

const ContactColumn kContactColumns[] = {
    {"lx", kReal, [](const ContactField& c) { return c.lx; }},
    {"ly", kReal, [](const ContactField& c) { return c.ly; }},
    {"overlap", kReal, [](const ContactField& c) { return c.overlap; }},
    {"fnx", kReal, [](const ContactField& c) { return c.fnx; }},
    {"fny", kReal, [](const ContactField& c) { return c.fny; }},
    {"ftx", kReal, [](const ContactField& c) { return c.ftx; }},
    {"fty", kReal, [](const ContactField& c) { return c.fty; }},
    {"fn", kReal, [](const ContactField& c) { return c.fn; }},
    {"ft", kReal, [](const ContactField& c) { return c.ft; }},
    {"sx", kReal, [](const ContactField& c) { return c.sx; }},
    {"sy", kReal, [](const ContactField& c) { return c.sy; }},
    {"sliding", kFlag, [](const ContactField& c) { return c.sliding ? 1.0 : 0.0; }},
};

/// %.17g (round trip exact; "nan" for NaN), or an integer.
void put(std::string& out, double v, bool integer) {
    char buf[40];
    if (integer)
        std::snprintf(buf, sizeof buf, "%.0f", v);
    else
        std::snprintf(buf, sizeof buf, "%.17g", v);
    out += buf;
}

std::string num(double v) {
    std::string s;
    put(s, v, false);
    return s;
}

/// Storage indices of the grains in id order.
std::vector<std::size_t> by_id(const Particles& ps) {
    std::vector<std::size_t> order(ps.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return ps.id[a] < ps.id[b]; });
    return order;
}

std::string join(const std::vector<std::string>& names) {
    std::string s;
    for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
    return s;
}

void require_frame(const MicroFrame& f) {
    if (!f.state || !f.fields || f.fields->grains.size() != f.state->particles.size())
        throw std::logic_error("MicroFrame: state and fields do not belong together");
    if (f.nonaffine && !f.d2min) throw std::logic_error("MicroFrame: nonaffine without d2min");
}

}  // namespace

std::vector<std::string> export_format_names() {
    return {"vtu", "xyz", "contacts", "csv"};
}

const char* to_string(ExportFormat f) {
    switch (f) {
        case ExportFormat::Vtu:
            return "vtu";
        case ExportFormat::Xyz:
            return "xyz";
        case ExportFormat::Contacts:
            return "contacts";
        case ExportFormat::Csv:
            return "csv";
    }
    return "?";
}

ExportFormat export_format(const std::string& name, const std::string& field) {
    for (ExportFormat f :
         {ExportFormat::Vtu, ExportFormat::Xyz, ExportFormat::Contacts, ExportFormat::Csv})
        if (name == to_string(f)) return f;
    throw Error(field + " = \"" + name +
                "\": unknown format; allowed: " + join(export_format_names()));
}

std::vector<std::string> grain_field_names(bool with_reference) {
    std::vector<std::string> out;
    for (const GrainColumn& c : kGrainColumns)
        if (with_reference || !c.needs_reference) out.push_back(c.name);
    return out;
}

std::vector<std::string> contact_field_names() {
    std::vector<std::string> out;
    for (const ContactColumn& c : kContactColumns) out.push_back(c.name);
    return out;
}

FieldSelection select_fields(const std::vector<std::string>& fields, bool with_reference,
                             const std::string& flag) {
    FieldSelection sel;
    const std::size_t ng = std::size(kGrainColumns), nc = std::size(kContactColumns);
    if (fields.empty()) {
        for (std::size_t k = 0; k < ng; ++k)
            if (with_reference || !kGrainColumns[k].needs_reference) sel.grain.push_back(k);
        for (std::size_t k = 0; k < nc; ++k) sel.contact.push_back(k);
        return sel;
    }
    for (const std::string& name : fields) {
        bool found = false;
        for (std::size_t k = 0; k < ng && !found; ++k)
            if (name == kGrainColumns[k].name) {
                if (kGrainColumns[k].needs_reference && !with_reference)
                    throw Error(flag + ": field \"" + name + "\" needs a reference state (--ref)");
                sel.grain.push_back(k);
                found = true;
            }
        for (std::size_t k = 0; k < nc && !found; ++k)
            if (name == kContactColumns[k].name) {
                sel.contact.push_back(k);
                found = true;
            }
        if (!found) {
            std::vector<std::string> all = grain_field_names(true);
            for (const std::string& c : contact_field_names()) all.push_back(c);
            throw Error(flag + ": unknown field \"" + name + "\"; allowed: " + join(all));
        }
    }
    return sel;
}

std::string format_vtu(const MicroFrame& f, const FieldSelection& sel) {
    require_frame(f);
    const State& s = *f.state;
    const Particles& ps = s.particles;
    const std::vector<ContactField>& cs = f.fields->contacts;
    const std::vector<std::size_t> order = by_id(ps);
    std::vector<std::size_t> rank(ps.size());
    for (std::size_t k = 0; k < order.size(); ++k) rank[order[k]] = k;
    std::string out;
    out +=
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" "
        "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n";
    out += "<FieldData>\n";
    auto field = [&](const char* name, const std::vector<double>& v) {
        out += "<DataArray type=\"Float64\" Name=\"" + std::string(name) + "\" NumberOfTuples=\"" +
               std::to_string(v.size()) + "\" format=\"ascii\">";
        for (double x : v) out += " " + num(x);
        out += " </DataArray>\n";
    };
    field("TimeValue", {s.time});
    field("step", {static_cast<double>(s.step)});
    field("strain", {s.strain});
    field("cell", {s.box.lx, 0.0, s.box.xy, s.box.ly});  // a = (lx, 0), b = (xy, ly)
    out += "</FieldData>\n";
    out += "<Piece NumberOfPoints=\"" + std::to_string(ps.size()) + "\" NumberOfCells=\"" +
           std::to_string(cs.size()) + "\">\n<PointData Scalars=\"radius\">\n";
    auto point_array = [&](const char* name, bool integer, auto&& value) {
        out += std::string("<DataArray type=\"") + (integer ? "Int64" : "Float64") + "\" Name=\"" +
               name + "\" format=\"ascii\">\n";
        for (std::size_t q : order) {
            put(out, value(q), integer);
            out += '\n';
        }
        out += "</DataArray>\n";
    };
    point_array("id", true, [&](std::size_t q) { return static_cast<double>(ps.id[q]); });
    point_array("radius", false, [&](std::size_t q) { return ps.radius[q]; });
    for (std::size_t k : sel.grain)
        point_array(kGrainColumns[k].name, kGrainColumns[k].integer(),
                    [&](std::size_t q) { return kGrainColumns[k].get(f, q); });
    out += "</PointData>\n<CellData>\n";
    auto cell_array = [&](const char* name, bool integer, auto&& value) {
        out += std::string("<DataArray type=\"") + (integer ? "Int64" : "Float64") + "\" Name=\"" +
               name + "\" format=\"ascii\">\n";
        for (const ContactField& c : cs) {
            put(out, value(c), integer);
            out += '\n';
        }
        out += "</DataArray>\n";
    };
    cell_array("i", true, [](const ContactField& c) { return static_cast<double>(c.i); });
    cell_array("j", true, [](const ContactField& c) { return static_cast<double>(c.j); });
    for (std::size_t k : sel.contact)
        cell_array(kContactColumns[k].name, kContactColumns[k].integer(), kContactColumns[k].get);
    cell_array("periodic", true, [&](const ContactField& c) {
        const double dx = ps.x[c.a] - ps.x[c.b], dy = ps.y[c.a] - ps.y[c.b];
        return dx == c.lx && dy == c.ly ? 0.0 : 1.0;
    });
    out +=
        "</CellData>\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" "
        "format=\"ascii\">\n";
    for (std::size_t q : order) out += num(ps.x[q]) + " " + num(ps.y[q]) + " 0\n";
    out +=
        "</DataArray>\n</Points>\n<Cells>\n"
        "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
    for (const ContactField& c : cs)
        out += std::to_string(rank[c.a]) + " " + std::to_string(rank[c.b]) + "\n";
    out += "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
    for (std::size_t k = 0; k < cs.size(); ++k) out += std::to_string(2 * (k + 1)) + "\n";
    out += "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
    for (std::size_t k = 0; k < cs.size(); ++k) out += "3\n";  // VTK_LINE
    out += "</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
    return out;
}

std::string format_cell_vtu(const State& s) {
    const Box& b = s.box;
    std::string out =
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" "
        "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n"
        "<Piece NumberOfPoints=\"4\" NumberOfCells=\"4\">\n<Points>\n"
        "<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n";
    out += "0 0 0\n" + num(b.lx) + " 0 0\n" + num(b.lx + b.xy) + " " + num(b.ly) + " 0\n" +
           num(b.xy) + " " + num(b.ly) + " 0\n";
    // the four edges as line cells (VTK_LINE, which every reader knows)
    out +=
        "</DataArray>\n</Points>\n<Cells>\n"
        "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">0 1 1 2 2 3 3 0"
        "</DataArray>\n"
        "<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">2 4 6 8</DataArray>\n"
        "<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">3 3 3 3</DataArray>\n"
        "</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
    return out;
}

std::string format_pvd(const std::vector<PvdEntry>& entries) {
    std::string out =
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n<Collection>\n";
    for (const PvdEntry& e : entries)
        out += "<DataSet timestep=\"" + num(e.time) + "\" part=\"" + std::to_string(e.part) +
               "\" file=\"" + e.file + "\"/>\n";
    out += "</Collection>\n</VTKFile>\n";
    return out;
}

std::string format_micro_xyz(const MicroFrame& f, const FieldSelection& sel) {
    require_frame(f);
    const State& s = *f.state;
    const Particles& ps = s.particles;
    // the grain fields as OVITO properties: velocity and displacement as 3-vectors
    std::string props = "id:I:1:radius:R:1:pos:R:3";
    // theta as OVITO's Orientation, the quaternion (0, 0, sin θ/2, cos θ/2) of a rotation by θ
    // about z, X Y Z W (none for a state that does not track it)
    bool velo = false, disp = false, orientation = false;
    std::vector<std::size_t> scalars;
    for (std::size_t k : sel.grain) {
        const std::string n = kGrainColumns[k].name;
        if (n == "vx" || n == "vy")
            velo = true;
        else if (n == "ux" || n == "uy")
            disp = true;
        else if (n == "theta")
            orientation = ps.tracks_theta();
        else
            scalars.push_back(k);
    }
    if (orientation) props += ":Orientation:R:4";
    if (velo) props += ":velo:R:3";
    if (disp) props += ":displacement:R:3";
    for (std::size_t k : scalars)
        props += std::string(":") + kGrainColumns[k].name +
                 (kGrainColumns[k].integer() ? ":I:1" : ":R:1");
    std::string out = std::to_string(ps.size()) + "\nLattice=\"" + num(s.box.lx) + " 0 0 " +
                      num(s.box.xy) + " " + num(s.box.ly) +
                      " 0 0 0 1\" Origin=\"0 0 -0.5\" Properties=" + props +
                      " pbc=\"T T F\" Time=" + num(s.time) + " Step=" + std::to_string(s.step) +
                      " Strain=" + num(s.strain) + "\n";
    for (std::size_t q : by_id(ps)) {
        out += std::to_string(ps.id[q]) + " " + num(ps.radius[q]) + " " + num(ps.x[q]) + " " +
               num(ps.y[q]) + " 0";
        if (orientation)
            out +=
                " 0 0 " + num(std::sin(0.5 * ps.theta[q])) + " " + num(std::cos(0.5 * ps.theta[q]));
        if (velo) out += " " + num(ps.vx[q]) + " " + num(ps.vy[q]) + " 0";
        if (disp) out += " " + num(f.nonaffine->ux[q]) + " " + num(f.nonaffine->uy[q]) + " 0";
        for (std::size_t k : scalars) {
            out += ' ';
            put(out, kGrainColumns[k].get(f, q), kGrainColumns[k].integer());
        }
        out += '\n';
    }
    return out;
}

std::string format_dump_local(const MicroFrame& f, const FieldSelection& sel) {
    require_frame(f);
    const State& s = *f.state;
    const std::vector<ContactField>& cs = f.fields->contacts;
    const Box& b = s.box;
    std::string out = "ITEM: TIMESTEP\n" + std::to_string(s.step) + "\nITEM: NUMBER OF ENTRIES\n" +
                      std::to_string(cs.size()) + "\nITEM: BOX BOUNDS xy xz yz pp pp pp\n" +
                      num(std::min(0.0, b.xy)) + " " + num(b.lx + std::max(0.0, b.xy)) + " " +
                      num(b.xy) + "\n0 " + num(b.ly) + " 0\n-0.5 0.5 0\nITEM: ENTRIES index i j";
    for (std::size_t k : sel.contact) out += std::string(" ") + kContactColumns[k].name;
    out += '\n';
    for (std::size_t n = 0; n < cs.size(); ++n) {
        const ContactField& c = cs[n];
        out += std::to_string(n + 1) + " " + std::to_string(c.i) + " " + std::to_string(c.j);
        for (std::size_t k : sel.contact) {
            out += ' ';
            put(out, kContactColumns[k].get(c), kContactColumns[k].integer());
        }
        out += '\n';
    }
    return out;
}

std::string format_grains_csv(const MicroFrame& f, const FieldSelection& sel) {
    require_frame(f);
    const Particles& ps = f.state->particles;
    std::string out = "id,x,y,radius";
    for (std::size_t k : sel.grain) out += std::string(",") + kGrainColumns[k].name;
    out += '\n';
    for (std::size_t q : by_id(ps)) {
        out += std::to_string(ps.id[q]) + "," + num(ps.x[q]) + "," + num(ps.y[q]) + "," +
               num(ps.radius[q]);
        for (std::size_t k : sel.grain) {
            out += ',';
            put(out, kGrainColumns[k].get(f, q), kGrainColumns[k].integer());
        }
        out += '\n';
    }
    return out;
}

std::string format_contacts_csv(const MicroFrame& f, const FieldSelection& sel) {
    require_frame(f);
    std::string out = "i,j";
    for (std::size_t k : sel.contact) out += std::string(",") + kContactColumns[k].name;
    out += '\n';
    for (const ContactField& c : f.fields->contacts) {
        out += std::to_string(c.i) + "," + std::to_string(c.j);
        for (std::size_t k : sel.contact) {
            out += ',';
            put(out, kContactColumns[k].get(c), kContactColumns[k].integer());
        }
        out += '\n';
    }
    return out;
}

MicroColumns micro_columns(const MicroFrame& f, const FieldSelection& sel) {
    require_frame(f);
    MicroColumns out;
    const std::size_t n = f.state->particles.size();
    for (std::size_t k : sel.grain) {
        MicroColumn c{kGrainColumns[k].name, kGrainColumns[k].type, std::vector<double>(n)};
        for (std::size_t q = 0; q < n; ++q) c.values[q] = kGrainColumns[k].get(f, q);
        out.grains.push_back(std::move(c));
    }
    const std::vector<ContactField>& cs = f.fields->contacts;
    for (std::size_t k : sel.contact) {
        MicroColumn c{kContactColumns[k].name, kContactColumns[k].type, {}};
        c.values.reserve(cs.size());
        for (const ContactField& x : cs) c.values.push_back(kContactColumns[k].get(x));
        out.contacts.push_back(std::move(c));
    }
    return out;
}

std::vector<std::filesystem::path> export_files(const std::filesystem::path& out,
                                                ExportFormat format) {
    auto sibling = [&](const std::string& suffix) {
        std::filesystem::path p = out;
        p.replace_filename(out.stem().string() + suffix);
        return p;
    };
    switch (format) {
        case ExportFormat::Vtu:
            return {out, sibling("_cell.vtu")};
        case ExportFormat::Csv:
            return {out, sibling("_contacts.csv")};
        default:
            return {out};
    }
}

void write_micro_export(const std::filesystem::path& out, ExportFormat format,
                        const MicroFrame& frame, const FieldSelection& sel) {
    const std::vector<std::filesystem::path> files = export_files(out, format);
    switch (format) {
        case ExportFormat::Vtu:
            write_text_atomic(files[0], format_vtu(frame, sel));
            write_text_atomic(files[1], format_cell_vtu(*frame.state));
            break;
        case ExportFormat::Xyz:
            write_text_atomic(files[0], format_micro_xyz(frame, sel));
            break;
        case ExportFormat::Contacts:
            write_text_atomic(files[0], format_dump_local(frame, sel));
            break;
        case ExportFormat::Csv:
            write_text_atomic(files[0], format_grains_csv(frame, sel));
            write_text_atomic(files[1], format_contacts_csv(frame, sel));
            break;
    }
}

MicroSequenceWriter::MicroSequenceWriter(std::filesystem::path out, ExportFormat format,
                                         FieldSelection sel)
    : out_(std::move(out)), format_(format), sel_(std::move(sel)) {}

std::filesystem::path MicroSequenceWriter::frame_path(const State& state, const char* ext) const {
    std::filesystem::path p = out_;
    p.replace_filename(out_.stem().string() + "_" + std::to_string(state.step) + ext);
    return p;
}

void MicroSequenceWriter::add(const State& state) {
    const MicroFields fields = micro_fields(state);
    if (frames_ == 0) {
        first_ = state;
        first_fields_ = fields;
        total_ = nonaffine_displacement(state, state);
    } else {
        total_ = continue_nonaffine(total_, prev_, state);
    }
    prev_ = state;
    const std::vector<double> d2 = d2_min(first_, state, total_, first_fields_.contacts);
    const MicroFrame frame{&state, &fields, &total_, &d2};
    ++frames_;
    switch (format_) {
        case ExportFormat::Xyz:
            text_ += format_micro_xyz(frame, sel_);
            break;
        case ExportFormat::Contacts:
            text_ += format_dump_local(frame, sel_);
            break;
        case ExportFormat::Vtu: {
            const auto grains = frame_path(state, ".vtu"), cell = frame_path(state, "_cell.vtu");
            write_text_atomic(grains, format_vtu(frame, sel_));
            write_text_atomic(cell, format_cell_vtu(state));
            pvd_.push_back({state.time, 0, grains.filename().string()});
            pvd_.push_back({state.time, 1, cell.filename().string()});
            break;
        }
        case ExportFormat::Csv:
            write_text_atomic(frame_path(state, ".csv"), format_grains_csv(frame, sel_));
            write_text_atomic(frame_path(state, "_contacts.csv"), format_contacts_csv(frame, sel_));
            break;
    }
}

void MicroSequenceWriter::finish() {
    if (format_ == ExportFormat::Vtu)
        write_text_atomic(out_, format_pvd(pvd_));
    else if (format_ != ExportFormat::Csv)
        write_text_atomic(out_, text_);
}

}  // namespace grainfork
