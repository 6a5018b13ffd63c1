#pragma once
#include <filesystem>
#include <string>

#include "engine/State.hpp"

namespace grainfork {

/// LAMMPS data files, `atom_style sphere`, 2D (MODEL.md and the LAMMPS `read_data` format):
/// header with atoms, types, xlo xhi, ylo yhi, zlo zhi, optional `xy xz yz`; an `Atoms`
/// section with columns `id type diameter density x y z [ix iy iz]`; an optional `Velocities`
/// section `id vx vy vz wx wy wz`.
///
/// LAMMPS gives the mass through the density column as m = (4/3)πr³ρ even in 2D; both the
/// reader and the writer use that convention (a disk of areal density 1 and diameter 0.8333
/// is written with ρ = 1.8). Grains are stored with the box origin moved to (0, 0) and image
/// flags applied. The writer uses 17 significant digits and picks ρ so that the reader gets
/// the mass back bit for bit: read → write → read is lossless.
///
/// Errors (missing section or column, NaN, 3D content, non-positive size) throw
/// grainfork::Error naming the file and line.
///
/// The origin the grains were moved from, (xlo, ylo), is given back through `origin`; written
/// with it, a file keeps its box where it was (positions to round-off of the shift).
struct BoxOrigin {
    double xlo = 0.0, ylo = 0.0;
};
State read_lammps_data(const std::filesystem::path& file, BoxOrigin* origin = nullptr);
/// The same from the file's text, `file` naming it in messages.
State parse_lammps_data(const std::string& text, const std::string& file,
                        BoxOrigin* origin = nullptr);

/// Writes particles and box of `state` (types: 1 for the largest radius, 2 for the next, ...),
/// the box starting at `origin` and the grains shifted with it.
void write_lammps_data(const std::filesystem::path& file, const State& state,
                       BoxOrigin origin = {});
/// The text write_lammps_data writes.
std::string format_lammps_data(const State& state, BoxOrigin origin = {});

/// Extended XYZ frame for OVITO (appended to `out`): id, radius, position (z = 0), velocity,
/// spin, with the cell as Lattice and time, step and strain in the comment line.
void append_xyz_frame(std::string& out, const State& state);

}  // namespace grainfork
