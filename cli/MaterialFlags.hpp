#pragma once
#include <CLI/CLI.hpp>
#include <map>
#include <string>

#include "engine/State.hpp"

namespace grainfork::cli {

/// The contact-law and kinematics flags shared by `md`, `import` and `replay`, derived from the
/// law registry (engine/ContactLaw.hpp): --law NAME, one flag per law parameter
/// (--kn --kt --gamma-n ...: the config key with '-' for '_'), --kinematics lammps|consistent.
/// A parameter not given takes the law's default (the paper's, MODEL.md §3).
struct MaterialFlags {
    std::string law = "hertz";
    std::string kinematics = "lammps";

    void add_to(CLI::App* cmd);
    /// Applies the flags to `d` (validated: grainfork::Error names the flag).
    void apply(Dynamics& d) const;

  private:
    struct Flag {
        double value = 0.0;
        CLI::Option* option = nullptr;
    };
    std::map<std::string, Flag> params_;  // by config key
};

/// --threads T: the OpenMP thread count (default: all cores). Results do not depend on it.
void add_threads_flag(CLI::App* cmd, int& threads);
void apply_threads(int threads);

}  // namespace grainfork::cli
