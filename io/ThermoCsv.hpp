#pragma once
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include "engine/Observables.hpp"

namespace grainfork {

/// Thermo table: one row per sample, columns
/// `step,time,strain,P,tau,sxx,syy,sxy,Z,phi,ke` (plus `stage` when `with_stage`), then the
/// extra columns `Z_nr,contacts,sliding,lx,ly,xy,I` (I from the current shear rate and P).
/// Numbers are printed with 17 significant digits so the file reproduces bit for bit.
class ThermoCsv {
  public:
    /// Opens (appends to when `append` and the file exists) `file`; grainfork::Error on failure.
    ThermoCsv(const std::filesystem::path& file, bool with_stage, bool append = false);
    ~ThermoCsv();
    ThermoCsv(const ThermoCsv&) = delete;
    ThermoCsv& operator=(const ThermoCsv&) = delete;

    void write(const Observables& o, const std::string& stage = "", double shear_rate = 0.0);
    void flush();
    /// Rows written by this object (not counting those an appended file held).
    std::uint64_t rows() const { return rows_; }

    static std::string header(bool with_stage);
    static std::string row(const Observables& o, bool with_stage, const std::string& stage,
                           double shear_rate);

  private:
    std::filesystem::path file_;
    std::FILE* f_ = nullptr;
    bool with_stage_;
    std::uint64_t rows_ = 0;
};

}  // namespace grainfork
