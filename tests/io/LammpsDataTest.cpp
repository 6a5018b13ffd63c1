// LAMMPS data files: lossless round trip, LAMMPS's 2D mass convention, clear errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "engine/Error.hpp"
#include "engine/Packing.hpp"
#include "io/LammpsData.hpp"
#include "io/TextFile.hpp"

using namespace grainfork;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {
fs::path tmp(const std::string& name) {
    const fs::path d = fs::temp_directory_path() / ("grainfork_io_" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d / name;
}
std::string error_reading(const std::string& content) {
    const fs::path f = tmp("bad.data");
    write_text_atomic(f, content);
    try {
        read_lammps_data(f);
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}
const char* kHeader =
    "LAMMPS data file\n\n2 atoms\n2 atom types\n\n0 10 xlo xhi\n0 10 ylo yhi\n-0.5 0.5 zlo zhi\n\n";
}  // namespace

TEST(LammpsData, ReadWriteReadIsLossless) {
    State s = random_gas(200, 0.3, 4);
    s.box.xy = 1.2345678901234567;
    for (std::size_t i = 0; i < s.particles.size(); ++i) {  // awkward values: all 17 digits matter
        s.particles.vx[i] = std::sin(1.0 + static_cast<double>(i)) * 1e-3;
        s.particles.vy[i] = std::cos(2.0 + static_cast<double>(i)) * 1e-5;
        s.particles.omega[i] = -1.0 / (3.0 + static_cast<double>(i));
    }
    const fs::path a = tmp("a.data"), b = tmp("b.data");
    write_lammps_data(a, s);
    const State r1 = read_lammps_data(a);
    write_lammps_data(b, r1);
    const State r2 = read_lammps_data(b);
    EXPECT_TRUE(r1.particles == r2.particles);
    EXPECT_TRUE(r1.box == r2.box);
    EXPECT_EQ(read_text(a), read_text(b));
    // and nothing of the original state is lost either (ids are written in order)
    EXPECT_EQ(r1.particles.x, s.particles.x);
    EXPECT_EQ(r1.particles.mass, s.particles.mass);  // density chosen so (4/3)πr³ρ == m exactly
    EXPECT_EQ(r1.particles.omega, s.particles.omega);
    EXPECT_EQ(r1.box, s.box);
}

TEST(LammpsData, MassFollowsLammpsDensityConvention) {
    // A disk of diameter 0.8333 with areal density 1 is written by LAMMPS with ρ = 1.8:
    // m = π r² = (4/3) π r³ ρ  =>  ρ = 3/(4 r) = 1.8 for r = 5/12.
    const fs::path f = tmp("conv.data");
    write_text_atomic(f, std::string(kHeader) +
                             "Atoms # sphere\n\n1 1 0.83333333333333337 1.8 1 1 0\n"
                             "2 1 0.83333333333333337 1.8 5 5 0\n");
    const State s = read_lammps_data(f);
    const double r = 0.83333333333333337 / 2;
    EXPECT_NEAR(s.particles.mass[0], std::numbers::pi * r * r, 1e-14);
    EXPECT_NEAR(s.particles.inertia[0], 0.5 * s.particles.mass[0] * r * r, 1e-16);
}

TEST(LammpsData, TriclinicOriginAndImagesAndVelocities) {
    const fs::path f = tmp("tri.data");
    write_text_atomic(
        f,
        "x\n\n2 atoms\n\n-5 5 xlo xhi\n-4 6 ylo yhi\n-0.5 0.5 zlo zhi\n2.5 0 0 xy xz yz\n\n"
        "Atoms # sphere\n\n1 1 1 1.5 0 0 0 1 0 0\n2 1 1 1.5 1 1 0 0 0 0\n\n"
        "Velocities\n\n2 0.1 0.2 0 0 0 0.3\n");
    const State s = read_lammps_data(f);
    EXPECT_EQ(s.box.lx, 10.0);
    EXPECT_EQ(s.box.ly, 10.0);
    EXPECT_EQ(s.box.xy, 2.5);
    EXPECT_EQ(s.particles.x[0], 5.0 + 10.0);  // origin moved to 0, image flag ix = 1 applied
    EXPECT_EQ(s.particles.y[0], 4.0);
    EXPECT_EQ(s.particles.vx[1], 0.1);
    EXPECT_EQ(s.particles.omega[1], 0.3);
    EXPECT_EQ(s.particles.vx[0], 0.0);
}

TEST(LammpsData, MalformedFilesNameTheProblem) {
    const std::string atoms = "Atoms # sphere\n\n";
    EXPECT_THAT(error_reading("x\n\n0 10 xlo xhi\n0 10 ylo yhi\n\nAtoms\n\n"),
                HasSubstr("missing 'N atoms'"));
    EXPECT_THAT(error_reading(std::string(kHeader) + atoms + "1 1 1 1.5 1 1\n2 1 1 1.5 2 2 0\n"),
                HasSubstr("bad.data:12: Atoms line has 6 columns"));
    EXPECT_THAT(
        error_reading(std::string(kHeader) + atoms + "1 1 nan 1.5 1 1 0\n2 1 1 1.5 2 2 0\n"),
        HasSubstr("diameter is not finite"));
    EXPECT_THAT(error_reading(std::string(kHeader) + atoms + "1 1 -1 1.5 1 1 0\n2 1 1 1.5 2 2 0\n"),
                HasSubstr("diameter -1 must be > 0"));
    EXPECT_THAT(
        error_reading(std::string(kHeader) + atoms + "1 1 1 1.5 1 1 0.5\n2 1 1 1.5 2 2 0\n"),
        HasSubstr("3D content"));
    EXPECT_THAT(error_reading(std::string(kHeader) + atoms + "1 1 1 1.5 1 1 0\n"),
                HasSubstr("header says 2 atoms, Atoms section has 1"));
    EXPECT_THAT(error_reading(std::string(kHeader) + "Velocities\n\n1 0 0 0 0 0 0\n"),
                HasSubstr("missing Atoms section"));
    EXPECT_THAT(error_reading(std::string(kHeader) + atoms +
                              "1 1 1 1.5 1 1 0\n2 1 1 1.5 2 2 0\n\n"
                              "Velocities\n\n1 0 0 0.5 0 0 0\n"),
                HasSubstr("vz, wx, wy must be 0 in 2D"));
    EXPECT_THAT(error_reading(std::string(kHeader) + atoms +
                              "1 1 1 1.5 1 1 0\n2 1 1 1.5 2 2 0\n\nBonds\n\n"),
                HasSubstr("unsupported section 'Bonds'"));
    EXPECT_THAT(error_reading(std::string(kHeader) + atoms + "1 1 1 1.5 1 1 0\n1 1 1 1.5 2 2 0\n"),
                HasSubstr("atom id 1 appears twice"));
    try {
        read_lammps_data(tmp("does-not-exist.data"));
        FAIL();
    } catch (const Error& e) {
        EXPECT_THAT(e.what(), HasSubstr("cannot open"));
    }
}

TEST(LammpsData, RoundTripKeepsTheBoxOrigin) {
    // a packing LAMMPS wrote with its box at xlo = 0.211, ylo = −0.228: read, then written back
    // with the origin the reader returned, the box and every grain are where they were
    const std::string text =
        "LAMMPS data file\n\n3 atoms\n1 atom types\n\n0.211 10.211 xlo xhi\n-0.228 9.772 ylo yhi\n"
        "-0.5 0.5 zlo zhi\n1.5 0 0 xy xz yz\n\nAtoms # sphere\n\n"
        "1 1 1 1.5 0.5 0.3 0\n2 1 1 1.5 3.25 -0.1 0\n3 1 1 1.5 10.0 9.5 0\n";
    BoxOrigin o;
    const State s = parse_lammps_data(text, "in.data", &o);
    EXPECT_EQ(o.xlo, 0.211);
    EXPECT_EQ(o.ylo, -0.228);
    EXPECT_NEAR(s.particles.x[0], 0.5 - 0.211, 1e-15);  // stored from the origin
    const std::string written = format_lammps_data(s, o);
    BoxOrigin o2;
    const State r = parse_lammps_data(written, "out.data", &o2);
    EXPECT_EQ(o2.xlo, o.xlo);
    EXPECT_EQ(o2.ylo, o.ylo);
    // (xlo + L) − xlo is L to an ulp
    EXPECT_NEAR(r.box.lx, s.box.lx, 1e-14);
    EXPECT_NEAR(r.box.ly, s.box.ly, 1e-14);
    EXPECT_EQ(r.box.xy, s.box.xy);
    for (std::size_t k = 0; k < s.particles.size(); ++k) {
        EXPECT_NEAR(r.particles.x[k], s.particles.x[k], 1e-15);
        EXPECT_NEAR(r.particles.y[k], s.particles.y[k], 1e-15);
    }
    // without an origin the writer starts the box at 0, 0, as before
    EXPECT_THAT(format_lammps_data(s), HasSubstr("\n0 10 xlo xhi\n"));
}
