#include "io/LammpsData.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <vector>

#include "engine/Error.hpp"
#include "io/TextFile.hpp"

namespace grainfork {

namespace {

double volume_factor(double r) {
    return 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

/// Density written for mass m, chosen so that volume_factor(r) * ρ reproduces m exactly.
double density_for_mass(double m, double r) {
    const double c = volume_factor(r);
    double rho = m / c;
    for (int k = 0; k < 4 && c * rho != m; ++k)
        rho = std::nextafter(rho, c * rho < m ? INFINITY : -INFINITY);
    return rho;
}

std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> out;
    std::istringstream ss(line);
    std::string w;
    while (ss >> w) out.push_back(w);
    return out;
}

std::string strip_comment(const std::string& s) {
    const auto pos = s.find('#');
    return pos == std::string::npos ? s : s.substr(0, pos);
}

struct Reader {
    std::string file;
    std::size_t lineno = 0;
    [[noreturn]] void fail(const std::string& what) const {
        throw Error(file + ":" + std::to_string(lineno) + ": " + what);
    }
    double num(const std::string& w, const char* what) const {
        double v = 0;
        const char* b = w.data();
        const char* e = b + w.size();
        auto r = std::from_chars(b, e, v);
        if (r.ec != std::errc() || r.ptr != e)
            fail(std::string("bad number '") + w + "' for " + what);
        if (!std::isfinite(v)) fail(std::string(what) + " is not finite ('" + w + "')");
        return v;
    }
    std::int64_t integer(const std::string& w, const char* what) const {
        std::int64_t v = 0;
        auto r = std::from_chars(w.data(), w.data() + w.size(), v);
        if (r.ec != std::errc() || r.ptr != w.data() + w.size())
            fail(std::string("bad integer '") + w + "' for " + what);
        return v;
    }
};

}  // namespace

State read_lammps_data(const std::filesystem::path& file, BoxOrigin* origin) {
    return parse_lammps_data(read_text(file), file.string(), origin);
}

State parse_lammps_data(const std::string& text, const std::string& file, BoxOrigin* origin) {
    std::istringstream in(text);
    Reader rd{file};
    std::string line;
    std::int64_t natoms = -1;
    double xlo = 0, xhi = 0, ylo = 0, yhi = 0, xy = 0;
    bool have_x = false, have_y = false;
    // header: everything before the first section keyword
    std::getline(in, line);  // first line is a free comment
    rd.lineno = 1;
    std::string section;
    while (std::getline(in, line)) {
        ++rd.lineno;
        const auto w = split(strip_comment(line));
        if (w.empty()) continue;
        if (w.size() == 2 && w[1] == "atoms") {
            natoms = rd.integer(w[0], "atoms");
        } else if (w.size() >= 3 && w[1] == "atom" && w[2] == "types") {
        } else if (w.size() == 4 && w[2] == "xlo" && w[3] == "xhi") {
            xlo = rd.num(w[0], "xlo");
            xhi = rd.num(w[1], "xhi");
            have_x = true;
        } else if (w.size() == 4 && w[2] == "ylo" && w[3] == "yhi") {
            ylo = rd.num(w[0], "ylo");
            yhi = rd.num(w[1], "yhi");
            have_y = true;
        } else if (w.size() == 4 && w[2] == "zlo" && w[3] == "zhi") {
        } else if (w.size() == 6 && w[3] == "xy") {
            xy = rd.num(w[0], "xy");
            if (rd.num(w[1], "xz") != 0.0 || rd.num(w[2], "yz") != 0.0)
                rd.fail("xz and yz tilts must be 0 in a 2D data file");
        } else if (std::isalpha(static_cast<unsigned char>(w[0][0]))) {
            section = w[0];
            break;
        } else if (w.size() >= 2 && (w[1] == "bonds" || w[1] == "angles" || w[1] == "dihedrals" ||
                                     w[1] == "impropers")) {
            if (rd.integer(w[0], w[1].c_str()) != 0) rd.fail("bonded topology is not supported");
        } else if (w.size() >= 3 && w[2] == "types") {
        } else {
            rd.fail("unrecognised header line '" + line + "'");
        }
    }
    if (natoms < 0) rd.fail("missing 'N atoms' header line");
    if (natoms < 2) rd.fail("needs at least 2 atoms, has " + std::to_string(natoms));
    if (!have_x || !have_y) rd.fail("missing 'xlo xhi' or 'ylo yhi' header line");
    State s;
    s.box = Box{xhi - xlo, yhi - ylo, xy};
    if (origin) *origin = BoxOrigin{xlo, ylo};
    require(s.box.lx > 0.0, file + ": box lx", s.box.lx, "> 0");
    require(s.box.ly > 0.0, file + ": box ly", s.box.ly, "> 0");

    struct Atom {
        double r, rho, x, y;
        std::int64_t line;
    };
    std::map<std::int64_t, Atom> atoms;
    std::map<std::int64_t, std::array<double, 3>> vel;  // vx, vy, wz
    bool saw_atoms = false;
    while (!section.empty()) {
        const std::string current = section;
        section.clear();
        if (current != "Atoms" && current != "Velocities")
            rd.fail("unsupported section '" + current + "' (only Atoms and Velocities are read)");
        if (current == "Atoms") saw_atoms = true;
        while (std::getline(in, line)) {
            ++rd.lineno;
            const auto w = split(strip_comment(line));
            if (w.empty()) continue;
            if (std::isalpha(static_cast<unsigned char>(w[0][0]))) {
                section = w[0];
                break;
            }
            if (current == "Atoms") {
                if (w.size() != 7 && w.size() != 10)
                    rd.fail("Atoms line has " + std::to_string(w.size()) +
                            " columns; atom_style sphere needs 'id type diameter density x y z "
                            "[ix iy iz]'");
                const std::int64_t id = rd.integer(w[0], "atom id");
                if (id <= 0) rd.fail("atom id must be positive");
                rd.integer(w[1], "atom type");
                const double d = rd.num(w[2], "diameter");
                const double rho = rd.num(w[3], "density");
                if (d <= 0.0) rd.fail("atom " + w[0] + ": diameter " + w[2] + " must be > 0");
                if (rho <= 0.0) rd.fail("atom " + w[0] + ": density " + w[3] + " must be > 0");
                double x = rd.num(w[4], "x") - xlo;
                double y = rd.num(w[5], "y") - ylo;
                if (rd.num(w[6], "z") != 0.0)
                    rd.fail("atom " + w[0] + ": z = " + w[6] + " (3D content; must be 0)");
                if (w.size() == 10) {
                    const auto ix = rd.integer(w[7], "ix"), iy = rd.integer(w[8], "iy");
                    if (ix != 0 || iy != 0) {
                        x += static_cast<double>(ix) * s.box.lx + static_cast<double>(iy) * xy;
                        y += static_cast<double>(iy) * s.box.ly;
                    }
                }
                if (!atoms
                         .emplace(id,
                                  Atom{0.5 * d, rho, x, y, static_cast<std::int64_t>(rd.lineno)})
                         .second)
                    rd.fail("atom id " + w[0] + " appears twice");
            } else {
                if (w.size() != 7)
                    rd.fail("Velocities line has " + std::to_string(w.size()) +
                            " columns; needs 'id vx vy vz wx wy wz'");
                const std::int64_t id = rd.integer(w[0], "atom id");
                const double vz = rd.num(w[3], "vz"), wx = rd.num(w[4], "wx"),
                             wy = rd.num(w[5], "wy");
                if (vz != 0.0 || wx != 0.0 || wy != 0.0)
                    rd.fail("atom " + w[0] + ": vz, wx, wy must be 0 in 2D");
                vel[id] = {rd.num(w[1], "vx"), rd.num(w[2], "vy"), rd.num(w[6], "wz")};
            }
        }
    }
    if (!saw_atoms) rd.fail("missing Atoms section");
    if (static_cast<std::int64_t>(atoms.size()) != natoms)
        rd.fail("header says " + std::to_string(natoms) + " atoms, Atoms section has " +
                std::to_string(atoms.size()));
    for (const auto& [id, v] : vel)
        if (!atoms.count(id))
            rd.fail("Velocities lists atom " + std::to_string(id) + " not in Atoms");
    for (const auto& [id, a] : atoms) {
        const double m = volume_factor(a.r) * a.rho;
        Particles& p = s.particles;
        p.id.push_back(static_cast<std::uint64_t>(id));
        p.radius.push_back(a.r);
        p.mass.push_back(m);
        p.inertia.push_back(0.5 * m * a.r * a.r);
        p.x.push_back(a.x);
        p.y.push_back(a.y);
        const auto it = vel.find(id);
        const std::array<double, 3> v =
            it == vel.end() ? std::array<double, 3>{0, 0, 0} : it->second;
        p.vx.push_back(v[0]);
        p.vy.push_back(v[1]);
        p.omega.push_back(v[2]);
        p.fx.push_back(0.0);
        p.fy.push_back(0.0);
        p.torque.push_back(0.0);
        p.theta.push_back(0.0);  // the rotation angle, counted from the import
    }
    return s;
}

void write_lammps_data(const std::filesystem::path& file, const State& state, BoxOrigin origin) {
    write_text_atomic(file, format_lammps_data(state, origin));
}

std::string format_lammps_data(const State& state, BoxOrigin origin) {
    const Particles& p = state.particles;
    std::set<double, std::greater<>> radii(p.radius.begin(), p.radius.end());
    std::map<double, int> type_of;
    int t = 0;
    for (double r : radii) type_of[r] = ++t;
    std::string out;
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "LAMMPS data file written by grainfork, step %llu, time %.17g, strain %.17g\n\n"
                  "%zu atoms\n%d atom types\n\n%.17g %.17g xlo xhi\n%.17g %.17g ylo yhi\n"
                  "-0.5 0.5 zlo zhi\n%.17g 0 0 xy xz yz\n\nAtoms # sphere\n\n",
                  static_cast<unsigned long long>(state.step), state.time, state.strain, p.size(),
                  t, origin.xlo, origin.xlo + state.box.lx, origin.ylo, origin.ylo + state.box.ly,
                  state.box.xy);
    out += buf;
    // ids in increasing order, as LAMMPS writes them
    std::vector<std::size_t> order(p.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return p.id[a] < p.id[b]; });
    for (std::size_t i : order) {
        std::snprintf(buf, sizeof buf, "%llu %d %.17g %.17g %.17g %.17g 0 0 0 0\n",
                      static_cast<unsigned long long>(p.id[i]), type_of[p.radius[i]],
                      2.0 * p.radius[i], density_for_mass(p.mass[i], p.radius[i]),
                      p.x[i] + origin.xlo, p.y[i] + origin.ylo);
        out += buf;
    }
    out += "\nVelocities\n\n";
    for (std::size_t i : order) {
        std::snprintf(buf, sizeof buf, "%llu %.17g %.17g 0 0 0 %.17g\n",
                      static_cast<unsigned long long>(p.id[i]), p.vx[i], p.vy[i], p.omega[i]);
        out += buf;
    }
    return out;
}

void append_xyz_frame(std::string& out, const State& state) {
    const Particles& p = state.particles;
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%zu\nLattice=\"%.17g 0 0 %.17g %.17g 0 0 0 1\" Origin=\"0 0 -0.5\" "
                  "Properties=id:I:1:radius:R:1:pos:R:3:velo:R:3:omega:R:1 pbc=\"T T F\" "
                  "Time=%.17g Step=%llu Strain=%.17g\n",
                  p.size(), state.box.lx, state.box.xy, state.box.ly, state.time,
                  static_cast<unsigned long long>(state.step), state.strain);
    out += buf;
    for (std::size_t i = 0; i < p.size(); ++i) {
        std::snprintf(buf, sizeof buf, "%llu %.9g %.17g %.17g 0 %.9g %.9g 0 %.9g\n",
                      static_cast<unsigned long long>(p.id[i]), p.radius[i], p.x[i], p.y[i],
                      p.vx[i], p.vy[i], p.omega[i]);
        out += buf;
    }
}

}  // namespace grainfork
