// grainfork md: plain dynamics of a LAMMPS data file (fixed box, or simple shear at a rate).
#include <cstdio>
#include <memory>

#include "cli/Command.hpp"
#include "cli/MaterialFlags.hpp"
#include "engine/Error.hpp"
#include "engine/Simulation.hpp"
#include "io/LammpsData.hpp"
#include "io/ThermoCsv.hpp"

namespace grainfork::cli {

namespace {

struct MdOptions {
    std::string data;
    std::uint64_t steps = 0;
    double dt = 1.4e-3;
    int threads = 0;
    MaterialFlags material;
    double shear_rate = 0.0;
    std::string thermo;
    std::uint64_t every = 100;
    std::string write_data;
    std::string xyz;
    double skin = 0.3;
};

void run_md(const MdOptions& o) {
    apply_threads(o.threads);
    State s = read_lammps_data(o.data);
    o.material.apply(s.dynamics);
    require(o.dt > 0.0, "--dt", o.dt, "> 0");
    s.dynamics.dt = o.dt;
    if (o.shear_rate != 0.0) s.dynamics.deformation.xy = AxisDrive::with_rate(o.shear_rate);
    if (o.every == 0) throw Error("--every = 0: must be >= 1");
    Simulation sim(std::move(s), SimulationOptions{o.skin});
    std::unique_ptr<ThermoCsv> thermo;
    if (!o.thermo.empty()) thermo = std::make_unique<ThermoCsv>(o.thermo, false);
    std::string frames;
    auto sample = [&] {
        if (thermo) thermo->write(sim.observe(), "", o.shear_rate);
        if (!o.xyz.empty()) append_xyz_frame(frames, sim.state());
    };
    sample();
    for (std::uint64_t done = 0; done < o.steps;) {
        const std::uint64_t chunk = std::min(o.every, o.steps - done);
        const StepStatus st = sim.run(chunk);
        if (!st) throw BlowUp(st.message);
        done += chunk;
        sample();
    }
    if (thermo) thermo->flush();
    if (!o.xyz.empty()) {
        std::FILE* f = std::fopen(o.xyz.c_str(), "w");
        if (!f || std::fwrite(frames.data(), 1, frames.size(), f) != frames.size())
            throw Error(o.xyz + ": cannot write XYZ file");
        std::fclose(f);
    }
    if (!o.write_data.empty()) write_lammps_data(o.write_data, sim.state());
    const Observables ob = sim.observe();
    std::printf("step %llu time %.9g strain %.9g P %.9g tau %.9g Z %.6g phi %.6g ke %.9g\n",
                static_cast<unsigned long long>(ob.step), ob.time, ob.strain, ob.pressure, ob.tau,
                ob.z, ob.phi, ob.ke);
}

}  // namespace

void register_md(CLI::App& app) {
    auto o = std::make_shared<MdOptions>();
    CLI::App* cmd = app.add_subcommand(
        "md", "plain dynamics from a LAMMPS data file: fixed box, or simple shear at a rate");
    cmd->add_option("--data", o->data, "LAMMPS data file (atom_style sphere, 2D)")
        ->required()
        ->check(CLI::ExistingFile);
    cmd->add_option("--steps", o->steps, "number of steps")->required();
    cmd->add_option("--dt", o->dt, "time step Δt [τ] (default 1.4e-3)");
    add_threads_flag(cmd, o->threads);
    o->material.add_to(cmd);
    cmd->add_option("--shear-rate", o->shear_rate,
                    "simple shear rate γ̇ [1/τ]: the tilt grows by γ̇·L_y·Δt per step (default 0: fixed box)");
    cmd->add_option("--thermo", o->thermo,
                    "thermo CSV file: step,time,strain,P,tau,sxx,syy,sxy,Z,phi,ke,...");
    cmd->add_option("--every", o->every, "thermo (and XYZ) sampling interval in steps (default 100)");
    cmd->add_option("--write-data", o->write_data, "write the final state as a LAMMPS data file");
    cmd->add_option("--xyz", o->xyz, "write extended-XYZ frames (OVITO) at every sample");
    cmd->add_option("--skin", o->skin, "neighbor-list skin [d̄] (performance only; default 0.3)");
    cmd->callback([o] { run_md(*o); });
}

}  // namespace grainfork::cli
