// grainfork md: plain dynamics of a LAMMPS data file (fixed box, or simple shear at a rate,
// optionally at constant σ_yy). Also the grainfork side of the LAMMPS validation
// (scripts/validate_lammps.py) and speed comparison (bench/compare_lammps.py).
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <numeric>

#include "cli/Command.hpp"
#include "cli/MaterialFlags.hpp"
#include "engine/Constants.hpp"
#include "engine/Error.hpp"
#include "engine/Simulation.hpp"
#include "io/LammpsData.hpp"
#include "io/ThermoCsv.hpp"
#include "snapshot/StateHash.hpp"

namespace grainfork::cli {

namespace {

struct MdOptions {
    std::string data;
    std::uint64_t steps = 0;
    double dt = 1.4e-3;
    int threads = 0;
    MaterialFlags material;
    double shear_rate = 0.0;
    double sigma_yy = 0.0;  // 0: L_y fixed
    double t_p = 2.0;
    double b_ref = 1e-2;
    std::string thermo;
    std::uint64_t every = 100;
    std::string write_data;
    std::string xyz;
    std::string dump;
    bool hash = false;
    double skin = kDefaultSkin;
    std::string lanes = "auto";
};

/// Per-particle table of the final state, one grain per line in id order, every double with
/// 17 significant digits (exact): id x y vx vy omega fx fy torque. Forces and torques are
/// those of the last force evaluation (the run-start one for --steps 0).
void write_dump(const std::string& file, const State& s) {
    const Particles& p = s.particles;
    std::vector<std::size_t> order(p.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return p.id[a] < p.id[b]; });
    std::FILE* f = std::fopen(file.c_str(), "w");
    if (!f) throw Error(file + ": cannot write dump file");
    std::fprintf(
        f,
        "# grainfork md dump: step %llu time %.17g strain %.17g lx %.17g ly %.17g xy %.17g\n"
        "# id x y vx vy omega fx fy torque\n",
        static_cast<unsigned long long>(s.step), s.time, s.strain, s.box.lx, s.box.ly, s.box.xy);
    for (std::size_t i : order)
        std::fprintf(f, "%llu %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                     static_cast<unsigned long long>(p.id[i]), p.x[i], p.y[i], p.vx[i], p.vy[i],
                     p.omega[i], p.fx[i], p.fy[i], p.torque[i]);
    if (std::fclose(f) != 0) throw Error(file + ": cannot write dump file");
}

void run_md(const MdOptions& o) {
    apply_threads(o.threads);
    State s = read_lammps_data(o.data);
    o.material.apply(s.dynamics);
    require(o.dt > 0.0, "--dt", o.dt, "> 0");
    s.dynamics.dt = o.dt;
    if (o.shear_rate != 0.0) s.dynamics.deformation.xy = AxisDrive::with_rate(o.shear_rate);
    if (o.sigma_yy != 0.0) {
        require(o.sigma_yy > 0.0, "--sigma-yy", o.sigma_yy, "> 0 (or 0: L_y fixed)");
        require(o.t_p > 0.0, "--t-p", o.t_p, "> 0");
        require(o.b_ref > 0.0, "--b-ref", o.b_ref, "> 0");
        s.dynamics.deformation.y =
            AxisDrive::stress(o.sigma_yy, StressComponent::YY, o.t_p, o.b_ref);
    }
    if (o.every == 0) throw Error("--every = 0: must be >= 1");
    SimulationOptions so;
    so.skin = o.skin;
    so.lanes = parse_lanes(o.lanes, "--lanes");
    Simulation sim(std::move(s), so);
    const std::uint64_t builds0 = sim.neighbor_builds();
    double loop_seconds = 0.0;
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
        const auto t0 = std::chrono::steady_clock::now();
        const StepStatus st = sim.run(chunk);
        loop_seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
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
    if (!o.dump.empty()) write_dump(o.dump, sim.state());
    const Observables ob = sim.observe();
    std::printf("step %llu time %.9g strain %.9g P %.9g tau %.9g Z %.6g phi %.6g ke %.9g\n",
                static_cast<unsigned long long>(ob.step), ob.time, ob.strain, ob.pressure, ob.tau,
                ob.z, ob.phi, ob.ke);
    // The stepping loop only (reading the file and the run-start evaluation excluded, like
    // LAMMPS's "Loop time"); neighbor builds inside that loop.
    const double steps = static_cast<double>(o.steps);
    std::printf("loop %.6f s steps %llu threads %d particle-steps/s %.6g neighbor-builds %llu\n",
                loop_seconds, static_cast<unsigned long long>(o.steps), omp_get_max_threads(),
                loop_seconds > 0.0 ? steps * static_cast<double>(sim.size()) / loop_seconds : 0.0,
                static_cast<unsigned long long>(sim.neighbor_builds() - builds0));
    const Simulation::Memory mem = sim.memory();
    std::printf("engine-bytes %zu state %zu grains %zu list %zu pairs %zu per-grain %.1f\n",
                mem.total(), mem.state, mem.grains, mem.list, mem.pairs,
                static_cast<double>(mem.total()) / static_cast<double>(sim.size()));
    if (o.hash) std::printf("state_hash %s\n", state_hash(sim.state()).c_str());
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
    cmd->add_option(
        "--shear-rate", o->shear_rate,
        "simple shear rate γ̇ [1/τ]: the tilt grows by γ̇·L_y·Δt per step (default 0: fixed box)");
    cmd->add_option("--sigma-yy", o->sigma_yy,
                    "hold σ_yy at S by stress control of L_y, each step "
                    "L_y ← L_y·(1 − (Δt/t_p)(S − σ_yy)/b_ref) (default 0: L_y fixed)");
    cmd->add_option("--t-p", o->t_p, "time constant t_p of the σ_yy controller [τ] (default 2)");
    cmd->add_option("--b-ref", o->b_ref,
                    "reference modulus b_ref of the σ_yy controller (default 1e-2)");
    cmd->add_option("--thermo", o->thermo,
                    "thermo CSV file: step,time,strain,P,tau,sxx,syy,sxy,Z,phi,ke,...");
    cmd->add_option("--every", o->every,
                    "thermo (and XYZ) sampling interval in steps (default 100)");
    cmd->add_option("--write-data", o->write_data, "write the final state as a LAMMPS data file");
    cmd->add_option("--xyz", o->xyz, "write extended-XYZ frames (OVITO) at every sample");
    cmd->add_option(
        "--dump", o->dump,
        "write the final per-particle state (id x y vx vy omega fx fy torque, id order, "
        "17 digits)");
    cmd->add_flag("--hash", o->hash, "print the final state hash (bitwise comparison of runs)");
    cmd->add_option("--skin", o->skin, "neighbor-list skin [d̄] (performance only)")
        ->capture_default_str();
    cmd->add_option(
        "--lanes", o->lanes,
        "lanes of the contact law and the drift: auto (the widest the CPU has), sse2, avx2, or "
        "avx512vl (avx2's lanes with the AVX-512VL registers); performance only: the same bits");
    cmd->callback([o] { run_md(*o); });
}

}  // namespace grainfork::cli
