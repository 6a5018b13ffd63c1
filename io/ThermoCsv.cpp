#include "io/ThermoCsv.hpp"

#include <cerrno>
#include <cmath>

#include "engine/Units.hpp"
#include "io/FileError.hpp"

namespace grainfork {

ThermoCsv::ThermoCsv(const std::filesystem::path& file, bool with_stage, bool append)
    : file_(file), with_stage_(with_stage) {
    const bool exists = append && std::filesystem::exists(file);
    f_ = std::fopen(file.c_str(), exists ? "a" : "w");
    if (!f_) throw_file_error(file, "cannot open thermo file", errno);
    if (!exists) std::fputs(header(with_stage).c_str(), f_);
}

ThermoCsv::~ThermoCsv() {
    if (f_) std::fclose(f_);
}

std::string ThermoCsv::header(bool with_stage) {
    return std::string("step,time,strain,P,tau,sxx,syy,sxy,Z,phi,ke") +
           (with_stage ? ",stage" : "") + ",Z_nr,contacts,sliding,lx,ly,xy,I\n";
}

std::string ThermoCsv::row(const Observables& o, bool with_stage, const std::string& stage,
                           double shear_rate) {
    const double inertial = units::inertial_number(shear_rate, o.pressure);
    char buf[1024];
    int n = std::snprintf(buf, sizeof buf,
                          "%llu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g",
                          static_cast<unsigned long long>(o.step), o.time, o.strain, o.pressure,
                          o.tau, o.sxx, o.syy, o.sxy, o.z, o.phi, o.ke);
    std::string s(buf, static_cast<std::size_t>(n));
    if (with_stage) s += "," + stage;
    n = std::snprintf(buf, sizeof buf, ",%.17g,%llu,%llu,%.17g,%.17g,%.17g,%.17g\n", o.z_nonrattler,
                      static_cast<unsigned long long>(o.contacts),
                      static_cast<unsigned long long>(o.sliding), o.lx, o.ly, o.xy, inertial);
    s.append(buf, static_cast<std::size_t>(n));
    return s;
}

void ThermoCsv::write(const Observables& o, const std::string& stage, double shear_rate) {
    const std::string r = row(o, with_stage_, stage, shear_rate);
    if (std::fputs(r.c_str(), f_) < 0) throw_file_error(file_, "write failed", errno);
    ++rows_;
}

void ThermoCsv::flush() {
    if (std::fflush(f_) != 0) throw_file_error(file_, "write failed", errno);
}

}  // namespace grainfork
