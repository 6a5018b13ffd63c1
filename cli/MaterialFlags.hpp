#pragma once
#include <CLI/CLI.hpp>
#include <string>

#include "engine/State.hpp"

namespace grainfork::cli {

/// The contact-law and kinematics flags shared by `md` and `import`:
/// --law hertz|hooke --kn --kt --gamma-n --gamma-t --mu --kinematics lammps|consistent.
/// Defaults are the paper's (MODEL.md §3).
struct MaterialFlags {
    std::string law = "hertz";
    ContactParams params;
    std::string kinematics = "lammps";

    void add_to(CLI::App* cmd);
    /// Applies the flags to `d` (validated: grainfork::Error names the flag).
    void apply(Dynamics& d) const;
};

/// --threads T: the OpenMP thread count (default: all cores). Results do not depend on it.
void add_threads_flag(CLI::App* cmd, int& threads);
void apply_threads(int threads);

}  // namespace grainfork::cli
