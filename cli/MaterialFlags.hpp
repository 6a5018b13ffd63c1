#pragma once
#include <CLI/CLI.hpp>
#include <cstdint>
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
/// The shear's threads when a branch pool of `jobs` processes (0: one per core) runs beside it:
/// the cores the pool leaves, at least one. Two OpenMP threads of a shear that share the cores
/// with branch processes wait for each other at every step's barriers (measured on the
/// quickstart test run: 131 CPU-s and 79 s with two threads, 61 CPU-s and 46 s with one).
int shear_threads_beside_pool(std::uint64_t jobs);

}  // namespace grainfork::cli
