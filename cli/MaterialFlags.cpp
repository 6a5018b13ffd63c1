#include "cli/MaterialFlags.hpp"

#include <omp.h>

#include "engine/Error.hpp"

namespace grainfork::cli {

void MaterialFlags::add_to(CLI::App* cmd) {
    cmd->add_option("--law", law,
                    "contact law: hertz (Hertz/history, default) or hooke (Hooke/history)")
        ->check(CLI::IsMember({"hertz", "hooke"}));
    cmd->add_option("--kn", params.kn, "normal stiffness K_N [E] (default 2.2)");
    cmd->add_option("--kt", params.kt, "tangential stiffness K_T [E] (default 1.81)");
    cmd->add_option("--gamma-n", params.gamma_n, "normal damping Γ_N [1/τ] (default 99.8)");
    cmd->add_option("--gamma-t", params.gamma_t, "tangential damping Γ_T [1/τ] (default 94.2)");
    cmd->add_option("--mu", params.mu, "grain-grain friction coefficient μ_g (default 0.7)");
    cmd->add_option("--kinematics", kinematics,
                    "contact kinematics: lammps (default; stored velocities only, as LAMMPS) or "
                    "consistent (adds the affine flow's relative velocity)")
        ->check(CLI::IsMember({"lammps", "consistent"}));
}

void MaterialFlags::apply(Dynamics& d) const {
    d.law.kind = law_kind_from_string(law, "--law");
    d.law.params = params;
    try {
        params.validate();
    } catch (const Error& e) {
        throw Error(std::string("--") + e.what());
    }
    d.kinematics = kinematics_from_string(kinematics, "--kinematics");
}

void add_threads_flag(CLI::App* cmd, int& threads) {
    cmd->add_option(
           "--threads", threads,
           "number of threads (default: all cores; results are bitwise identical for any count)")
        ->check(CLI::PositiveNumber);
}

void apply_threads(int threads) {
    if (threads > 0) omp_set_num_threads(threads);
}

}  // namespace grainfork::cli
