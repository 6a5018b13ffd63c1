// grainfork_bench_branch: branch launch overhead — process start + snapshot load until the first
// step — for a dense sheared packing of N grains (target: < 20 ms at N = 1e4).
//
// Prepares a packing (quick frictionless compression to P ≈ 1e-4, then a short frictional shear
// so the snapshot carries tangential history), saves it, and launches `grainfork branch-exec` on
// an oscillatory-shear job of one 8-step cycle through the real LocalPoolExecutor, one at a time.
// Each child reports in provenance.json the time from its spawn (CLOCK_MONOTONIC, taken by the
// executor just before posix_spawn) to the moment its first step begins, with the parts: exec +
// dynamic loading + CLI up to the job body, snapshot load (read, zstd, Cap'n Proto, hash
// re-check), the parent-hash check and the setup (start state, neighbor list, forces at rest).
// The same loop on `grainfork --version` gives the bare process start, and on /bin/true the
// platform's floor (process creation, exec and exit with nothing to load), for comparison.
// Then an oscillatory test of the paper's length in this process against its steps alone, and
// the pool: --pool-jobs such tests through the local pool, one per core at a time (as
// `grainfork run` and `campaign` run branch processes), their summed particle-steps per second
// against the machine's ceiling for the same grains: one plain 1-thread `grainfork md` per core
// started together, measured before and after the pool (their mean).
//
//   grainfork_bench_branch [--n 10000] [--repeats 20] [--pool-jobs 8] [--binary PATH]
//                          [--json FILE] [--keep]
#include <omp.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "branches/BranchRunner.hpp"
#include "branches/LocalPoolExecutor.hpp"
#include "engine/Packing.hpp"
#include "engine/Simulation.hpp"
#include "io/LammpsData.hpp"
#include "io/TextFile.hpp"
#include "kinds/KindRegistry.hpp"
#include "run/RunConfig.hpp"
#include "snapshot/Snapshot.hpp"

namespace gf = grainfork;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

void check(const gf::StepStatus& st, const char* what) {
    if (!st) {
        std::fprintf(stderr, "grainfork_bench_branch: %s: %s\n", what, st.message.c_str());
        std::exit(3);
    }
}

/// Dense packing near P = 1e-4 with tangential history (fidelity irrelevant for a launch test).
gf::State prepare(std::size_t n) {
    gf::State s = gf::random_gas(n, 0.40, 7);
    gf::HertzHistory::Params frictionless;
    frictionless.kt = 0.0;
    frictionless.mu = 0.0;
    s.dynamics.law = frictionless;
    s.dynamics.dt = 0.02;
    auto compress = [](gf::Dynamics d, double rate) {
        d.deformation = gf::Deformation{};
        d.deformation.x = gf::AxisDrive::with_rate(-rate);
        d.deformation.y = gf::AxisDrive::with_rate(-rate);
        return d;
    };
    s.dynamics = compress(s.dynamics, 0.02);
    const auto nfast = static_cast<std::uint64_t>(
        std::ceil(std::log(0.80 / 0.40) / (-2.0 * std::log1p(-0.02 * s.dynamics.dt))));
    gf::Simulation sim(std::move(s));
    check(sim.run(nfast), "compression");
    sim.set_dynamics(compress(sim.state().dynamics, 0.002));
    for (int k = 0; k < 300 && sim.stress_sample().pressure() < 1e-4; ++k)
        check(sim.run(10), "compression");
    gf::Dynamics d = sim.state().dynamics;
    d.deformation = gf::Deformation{};
    sim.set_dynamics(d);
    check(sim.run(200), "relaxation");
    // frictional simple shear at σ_yy control, paper law and Δt: the snapshot a branch starts from
    d.law = gf::HertzHistory::Params{};
    d.dt = 1.4e-3;
    d.deformation = gf::Deformation{};
    d.deformation.y = gf::AxisDrive::stress(1e-4, gf::StressComponent::YY, 1.0, 1e-2);
    d.deformation.xy = gf::AxisDrive::with_rate(2.625e-5);
    sim.set_dynamics(d);
    check(sim.run(300), "shear");
    return sim.state();
}

struct Stats {
    double min = 0, median = 0, p90 = 0, max = 0;
};

Stats stats(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    if (v.empty()) return {};
    auto at = [&](double q) {
        return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
    };
    return {v.front(), at(0.5), at(0.9), v.back()};
}

nlohmann::json to_json(const Stats& s) {
    return {{"min_ms", 1e3 * s.min},
            {"median_ms", 1e3 * s.median},
            {"p90_ms", 1e3 * s.p90},
            {"max_ms", 1e3 * s.max}};
}

/// `count` job directories DIR/<prefix><k>/ with `spec`, as branch-exec jobs.
std::vector<gf::ExecJob> branch_jobs(const fs::path& dir, const std::string& prefix,
                                     const gf::BranchSpec& spec, int count) {
    std::vector<gf::ExecJob> jobs;
    for (int k = 0; k < count; ++k) {
        const fs::path jd = dir / (prefix + std::to_string(k));
        fs::create_directories(jd);
        gf::write_text_atomic(jd / "spec.json", spec.to_json());
        gf::ExecJob j;
        j.id = static_cast<std::uint64_t>(k);
        j.args = {(jd / "spec.json").string()};
        j.log_file = jd / "stderr.log";
        jobs.push_back(j);
    }
    return jobs;
}

/// Runs `jobs` through `exec` (as many at a time as it allows) and returns the wall time from
/// the first submission to the last end.
double run_all(gf::LocalPoolExecutor& exec, const std::vector<gf::ExecJob>& jobs) {
    const auto t0 = Clock::now();
    for (const auto& j : jobs) exec.submit(j);
    for (std::size_t ended = 0; ended < jobs.size();) {
        for (const gf::ExecResult& r : exec.poll(std::chrono::milliseconds(1000))) {
            if (!r.ok()) {
                std::fprintf(stderr, "grainfork_bench_branch: job failed: %s\n",
                             r.describe().c_str());
                std::exit(1);
            }
            ++ended;
        }
    }
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// The machine's ceiling for plain stepping of `data`: `cores` 1-thread `grainfork md` runs of
/// `steps` steps started together, their summed particle-steps per second (md's loop line).
double ceiling_rate(const std::string& binary, const fs::path& data, std::uint64_t steps,
                    unsigned cores, const fs::path& dir) {
    const std::string s = std::to_string(steps);
    gf::LocalPoolExecutor exec(gf::LocalPoolOptions{
        {binary, "md", "--data", data.string(), "--steps", s, "--every", s, "--threads", "1"},
        cores,
        1});
    std::vector<gf::ExecJob> jobs;
    for (unsigned k = 0; k < cores; ++k) {
        gf::ExecJob j;
        j.id = k;
        j.log_file = dir / ("ceiling" + std::to_string(k) + ".log");
        jobs.push_back(j);
    }
    run_all(exec, jobs);
    double sum = 0.0;
    for (const auto& j : jobs) {
        const std::string log = gf::read_text(j.log_file);
        const auto at = log.find("particle-steps/s ");
        if (at == std::string::npos) {
            std::fprintf(stderr, "grainfork_bench_branch: no rate in %s\n", j.log_file.c_str());
            std::exit(1);
        }
        sum += std::stod(log.substr(at + 17));
    }
    return sum;
}

/// Runs `exec` jobs one at a time and returns their wall times measured by the executor.
std::vector<double> run_serial(gf::LocalPoolExecutor& exec, const std::vector<gf::ExecJob>& jobs) {
    std::vector<double> wall;
    for (const auto& j : jobs) {
        exec.submit(j);
        for (;;) {
            auto done = exec.poll(std::chrono::milliseconds(1000));
            if (done.empty()) continue;
            if (!done[0].ok() && done[0].kind != gf::ExecResult::Kind::Exited) {
                std::fprintf(stderr, "grainfork_bench_branch: job failed: %s\n",
                             done[0].describe().c_str());
                std::exit(1);
            }
            wall.push_back(done[0].wall_seconds);
            break;
        }
    }
    return wall;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"branch launch overhead: process start + snapshot load until the first step"};
    std::size_t n = 10000;
    int repeats = 20;
    std::string binary = std::string(GRAINFORK_BINARY_DIR) + "/cli/grainfork", json_out;
    app.add_option("--n", n, "grains");
    app.add_option("--repeats", repeats, "launches measured");
    int pool_jobs = 8;
    app.add_option("--pool-jobs", pool_jobs, "paper-length oscillatory tests run by the pool")
        ->check(CLI::PositiveNumber);
    app.add_option("--binary", binary, "the grainfork executable");
    app.add_option("--json", json_out, "also write the results as JSON");
    bool keep = false;
    app.add_flag("--keep", keep, "keep the temporary directory (snapshot and job directories)");
    CLI11_PARSE(app, argc, argv);

    const fs::path dir =
        fs::temp_directory_path() / ("grainfork-bench-branch-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    std::fprintf(stderr, "preparing N = %zu ...\n", n);
    const auto t0 = Clock::now();
    const gf::State state = prepare(n);
    const double prep_s = std::chrono::duration<double>(Clock::now() - t0).count();
    const fs::path snap = dir / "parent.gfsnap";
    gf::Provenance prov = gf::current_provenance();
    gf::save_snapshot(snap, state, prov);
    const std::string hash = gf::state_hash(state);
    std::fprintf(stderr, "prepared in %.1f s: %zu contacts, snapshot %.2f MB\n", prep_s,
                 state.contacts.size(), static_cast<double>(fs::file_size(snap)) / 1e6);

    // in-process parts, for reference
    const auto l0 = Clock::now();
    const gf::Snapshot loaded = gf::load_snapshot(snap);
    const auto l1 = Clock::now();
    const std::string h2 = gf::state_hash(loaded.state);
    const auto l2 = Clock::now();
    (void)h2;

    gf::BranchSpec spec =
        gf::make_spec(gf::find_kind("oscillatory-shear", "bench"),
                      gf::RunConfig::from_string("", "(defaults)"), snap.string(), hash);
    spec.params["cycles"] = std::uint64_t{1};  // one short cycle: only the launch matters here
    spec.params["fit_cycles"] = std::uint64_t{1};
    spec.params["period"] = 8 * gf::real_param(spec.params, "dt_oscillation");
    // the first launch warms the page cache; not counted
    const std::vector<gf::ExecJob> jobs = branch_jobs(dir, "job", spec, repeats + 1);
    gf::LocalPoolExecutor exec(gf::LocalPoolOptions{{binary, "branch-exec"}, 1, 1});
    run_serial(exec, jobs);
    std::vector<double> launch, startup, load, hash_check, setup;
    for (int k = 1; k <= repeats; ++k) {
        const fs::path jd = dir / ("job" + std::to_string(k));
        const auto p = nlohmann::json::parse(gf::read_text(jd / "provenance.json"));
        launch.push_back(p.at("launch_seconds").get<double>());
        load.push_back(p.at("load_seconds").get<double>());
        hash_check.push_back(p.at("hash_check_seconds").get<double>());
        setup.push_back(p.at("setup_seconds").get<double>());
        startup.push_back(launch.back() - load.back() - hash_check.back() - setup.back());
    }
    // bare process start: `grainfork --version`, spawn to exit
    gf::LocalPoolExecutor bare(gf::LocalPoolOptions{{binary, "--version"}, 1, 1});
    std::vector<gf::ExecJob> vjobs;
    for (int k = 0; k < repeats + 1; ++k) {
        gf::ExecJob j;
        j.id = static_cast<std::uint64_t>(k);
        j.args = {"--version"};
        j.log_file = dir / "version.log";
        vjobs.push_back(j);
    }
    std::vector<double> version = run_serial(bare, vjobs);
    version.erase(version.begin());
    // the platform's floor: spawn to exit of /bin/true through the same executor
    gf::LocalPoolExecutor floor_exec(gf::LocalPoolOptions{{"/bin/true"}, 1, 1});
    std::vector<double> floor = run_serial(floor_exec, vjobs);
    floor.erase(floor.begin());

    // an oscillatory test of the paper's length ([branches] defaults), in this process: the
    // whole branch (run_branch: start state, stage, recorder, summary) against the same number
    // of plain steps of its start state (the box still: the stepping alone); one thread, as
    // the pool runs every branch process
    omp_set_num_threads(1);
    gf::BranchSpec paper =
        gf::make_spec(gf::find_kind("oscillatory-shear", "bench"),
                      gf::RunConfig::from_string("", "(defaults)"), snap.string(), hash);
    const auto b0 = Clock::now();
    const gf::BranchOutput full = gf::run_branch(state, paper);
    const double branch_s = std::chrono::duration<double>(Clock::now() - b0).count();
    if (!full.ok) {
        std::fprintf(stderr, "grainfork_bench_branch: paper-length branch: %s\n",
                     full.message.c_str());
        return 3;
    }
    const std::uint64_t branch_steps = full.final_state.step - state.step;
    gf::State plain = gf::branch_start_state(state, paper);
    plain.dynamics.dt = gf::real_param(paper.params, "dt_oscillation");
    gf::Simulation stepping(std::move(plain));
    const auto s0 = Clock::now();
    check(stepping.run(branch_steps), "stepping");
    const double stepping_s = std::chrono::duration<double>(Clock::now() - s0).count();

    // the pool against the ceiling
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    const fs::path data = dir / "parent.data";
    gf::write_lammps_data(data, state);
    const double ceiling_before = ceiling_rate(binary, data, branch_steps, cores, dir);
    const std::vector<gf::ExecJob> pjobs = branch_jobs(dir, "pool", paper, pool_jobs);
    gf::LocalPoolExecutor pool(gf::LocalPoolOptions{{binary, "branch-exec"}, cores, 1});
    const double pool_s = run_all(pool, pjobs);
    double pool_steps = 0.0;
    for (const auto& j : pjobs) {
        const auto r =
            nlohmann::json::parse(gf::read_text(fs::path(j.args[0]).parent_path() / "result.json"));
        pool_steps += r.at("summary").at("steps").get<double>();
    }
    const double pool_rate = pool_steps * static_cast<double>(n) / pool_s;
    const double ceiling_after = ceiling_rate(binary, data, branch_steps, cores, dir);
    const double ceiling = 0.5 * (ceiling_before + ceiling_after);

    const Stats ls = stats(launch);
    nlohmann::json out{
        {"pool",
         {{"jobs", pool_jobs},
          {"at_a_time", cores},
          {"steps_per_job", branch_steps},
          {"wall_seconds", pool_s},
          {"particle_steps_per_second", pool_rate},
          {"ceiling_particle_steps_per_second", ceiling},
          {"ceiling_before_after", {ceiling_before, ceiling_after}},
          {"pool_over_ceiling", pool_rate / ceiling},
          {"target_ratio", 0.9}}},
        {"paper_oscillation",
         {{"steps", branch_steps},
          {"branch_seconds", branch_s},
          {"stepping_seconds", stepping_s},
          {"branch_over_stepping", branch_s / stepping_s},
          {"target_ratio", 1.2}}},
        {"n", n},
        {"contacts", state.contacts.size()},
        {"snapshot_bytes", fs::file_size(snap)},
        {"repeats", repeats},
        {"launch_to_first_step", to_json(ls)},
        {"process_start_to_job_body", to_json(stats(startup))},
        {"snapshot_load", to_json(stats(load))},
        {"parent_hash_check", to_json(stats(hash_check))},
        {"setup_until_first_step", to_json(stats(setup))},
        {"bare_process_version_flag", to_json(stats(version))},
        {"bin_true_spawn_to_exit", to_json(stats(floor))},
        {"in_process_load_ms", 1e3 * std::chrono::duration<double>(l1 - l0).count()},
        {"in_process_state_hash_ms", 1e3 * std::chrono::duration<double>(l2 - l1).count()},
        {"target_ms", 20.0}};
    std::printf("%s\n", out.dump(2).c_str());
    std::fprintf(stderr,
                 "launch overhead (spawn -> first step), N = %zu: median %.1f ms, min %.1f ms, p90 "
                 "%.1f ms (target < 20 ms)\n",
                 n, 1e3 * ls.median, 1e3 * ls.min, 1e3 * ls.p90);
    std::fprintf(stderr,
                 "oscillatory test of the paper's length (%llu steps): %.3f s, %.2fx the %.3f s "
                 "of its steps alone (target <= 1.2x)\n",
                 static_cast<unsigned long long>(branch_steps), branch_s, branch_s / stepping_s,
                 stepping_s);
    std::fprintf(stderr,
                 "pool: %d paper-length tests, %u at a time, %.3g particle-steps/s = %.2fx the "
                 "ceiling of %u plain 1-thread processes (%.3g; target >= 0.9x)\n",
                 pool_jobs, cores, pool_rate, pool_rate / ceiling, cores, ceiling);
    if (!json_out.empty()) gf::write_text_atomic(json_out, out.dump(2) + "\n");
    std::error_code ec;
    if (keep)
        std::fprintf(stderr, "kept %s\n", dir.c_str());
    else
        fs::remove_all(dir, ec);
    return 0;
}
