// grainfork_bench: engine throughput on dense sheared packings (particle-steps per second).
//
// For each N: a quick, low-fidelity preparation (random gas at φ = 0.45, frictionless affine
// compression with a coarse Δt to a jammed φ = 0.85), then the measured workload, the paper's
// simple shear: Hertz/history with the paper table (K_N = 2.2, K_T = 1.81, Γ_N = 99.8,
// Γ_T = 94.2, μ = 0.7), Δt = 1.4e-3, γ̇ = 2.625e-5, σ_yy held by stress control of L_y (t_p = 2,
// B_ref = 1e-2, as the LAMMPS reference deck /work/shared/bench/lammps/in.shear). The σ_yy
// target is the packing's own σ_yy after preparation, so the controller starts in balance and
// the packing stays dense; throughput depends on the contact network, not on the stress value. The
// same warmed-up state is run on 1 thread and on all threads; the two final states must be bitwise
// identical (checked and reported).
//
//   grainfork_bench [--sizes 1000,10000,100000] [--steps 0] [--threads 0] [--max-seconds 120]
//                   [--json FILE]
//
// --steps 0 (default) picks about 2e7 particle-steps per measurement (200 … 20000 steps). The
// all-threads run goes first and may stop early at --max-seconds; the 1-thread run then does
// the same number of steps, so the two final states can be compared bit for bit.
#include <omp.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "engine/Packing.hpp"
#include "engine/Simulation.hpp"
#include "grainfork/BuildInfo.hpp"

namespace gf = grainfork;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string read_first_line(const std::string& path) {
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);
    return line;
}

std::string cpu_model() {
    std::ifstream in("/proc/cpuinfo");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("model name", 0) == 0) {
            const auto colon = line.find(':');
            return colon == std::string::npos ? line : line.substr(colon + 2);
        }
    return "unknown";
}

void check(const gf::StepStatus& st, const char* what) {
    if (!st) {
        std::cerr << "grainfork_bench: " << what << ": " << st.message << "\n";
        std::exit(3);
    }
}

struct Prepared {
    gf::State state;
    double seconds = 0.0;
    std::uint64_t steps = 0;
};

/// A jammed packing (φ = 0.85), prepared for speed: no friction, reduced normal damping
/// Γ_N = 10 and a coarse Δt = 0.04. With the paper's Γ_N = 99.8 overlaps relax viscously in
/// m_eff Γ_N/K_N ≈ 18 τ, so any fast compression leaves overlaps of ~10% of a diameter; with
/// Γ_N = 10 that time is ~2 τ, close to the elastic one. Fast affine compression to φ = 0.80
/// (below jamming), five times slower to φ = 0.85, relaxation at fixed volume (~10 relaxation
/// times). Fidelity does not matter for a throughput benchmark.
Prepared prepare(std::size_t n, std::uint64_t seed) {
    const auto t0 = Clock::now();
    Prepared out;
    gf::State s = gf::random_gas(n, 0.45, seed);
    gf::HertzHistory::Params prep;
    prep.kt = 0.0;
    prep.mu = 0.0;
    prep.gamma_n = 10.0;
    s.dynamics.law = prep;
    s.dynamics.dt = 0.04;
    gf::Simulation sim(std::move(s));
    auto compress = [&](double phi_from, double phi_to, double rate) {
        gf::Dynamics d = sim.state().dynamics;
        d.deformation = gf::Deformation{};
        d.deformation.x = gf::AxisDrive::with_rate(-rate);
        d.deformation.y = gf::AxisDrive::with_rate(-rate);
        sim.set_dynamics(d);
        const auto steps = static_cast<std::uint64_t>(
            std::ceil(std::log(phi_to / phi_from) / (-2.0 * std::log1p(-rate * d.dt))));
        check(sim.run(steps), "compression");
        out.steps += steps;
    };
    compress(0.45, 0.80, 1e-2);  // 1/τ: overlaps grow ~rate·d̄ per τ and relax in ~2 τ
    compress(0.80, 0.85, 2e-3);
    gf::Dynamics d = sim.state().dynamics;
    d.deformation = gf::Deformation{};
    sim.set_dynamics(d);
    check(sim.run(500), "relaxation");
    out.steps += 500;
    sim.zero_velocities();
    out.state = sim.state();
    out.seconds = seconds_since(t0);
    return out;
}

gf::Dynamics shear_dynamics(double sigma_yy) {
    gf::Dynamics d;
    d.law = gf::HertzHistory::Params{};  // paper table
    d.dt = 1.4e-3;
    d.deformation.xy = gf::AxisDrive::with_rate(2.625e-5);
    d.deformation.y = gf::AxisDrive::stress(sigma_yy, gf::StressComponent::YY, 2.0, 1e-2);
    return d;
}

struct Measurement {
    int threads = 0;
    std::uint64_t steps = 0;
    double seconds = 0.0;
    double rate = 0.0;  // particle-steps per second
    std::uint64_t rebuilds = 0;
    gf::Observables end;
    gf::State state;
};

/// Runs up to `steps` steps, in chunks of 1% so that a wall-time cap can stop it early (a
/// multi-thread run on an oversubscribed machine can be 10-50x slower than expected).
Measurement measure(const gf::State& start, std::uint64_t steps, int threads, double max_seconds,
                    const gf::SimulationOptions& options) {
    omp_set_num_threads(threads);
    Measurement m;
    m.threads = threads;
    gf::Simulation sim(start, options);  // forces valid: construction does not alter the state
    const std::uint64_t builds0 = sim.neighbor_builds();
    const std::uint64_t chunk = std::max<std::uint64_t>(1, steps / 100);
    const auto t0 = Clock::now();
    while (m.steps < steps && (m.steps == 0 || seconds_since(t0) < max_seconds)) {
        const std::uint64_t k = std::min(chunk, steps - m.steps);
        check(sim.run(k), "shear");
        m.steps += k;
    }
    m.seconds = seconds_since(t0);
    m.rate = static_cast<double>(sim.size()) * static_cast<double>(m.steps) / m.seconds;
    m.rebuilds = sim.neighbor_builds() - builds0;
    m.end = sim.observe();
    m.state = sim.state();
    return m;
}

/// A against B on `threads` threads, in alternating chunks of 1% of `steps` (so that a shared
/// machine's slow and fast phases fall on both alike): the rates of each and whether the states
/// agree. With `b_single_steps` B runs each chunk one step per run() (as a loop handing the
/// engine one step at a time), A as one run.
struct Versus {
    double rate_a = 0.0, rate_b = 0.0;
    std::uint64_t rebuilds_a = 0, rebuilds_b = 0;
    bool identical = false;
};
Versus versus(const gf::State& start, std::uint64_t steps, const gf::SimulationOptions& a,
              const gf::SimulationOptions& b, int threads, bool b_single_steps) {
    omp_set_num_threads(threads);
    gf::Simulation sa(start, a), sb(start, b);
    const std::uint64_t ba = sa.neighbor_builds(), bb = sb.neighbor_builds();
    const std::uint64_t chunk = std::max<std::uint64_t>(1, steps / 100);
    double ta = 0.0, tb = 0.0;
    for (std::uint64_t done = 0; done < steps;) {
        const std::uint64_t k = std::min(chunk, steps - done);
        auto t0 = Clock::now();
        check(sa.run(k), "shear A");
        ta += seconds_since(t0);
        t0 = Clock::now();
        if (b_single_steps)
            for (std::uint64_t u = 0; u < k; ++u) check(sb.step(), "shear B");
        else
            check(sb.run(k), "shear B");
        tb += seconds_since(t0);
        done += k;
    }
    const double ps = static_cast<double>(sa.size()) * static_cast<double>(steps);
    return {ps / ta, ps / tb, sa.neighbor_builds() - ba, sb.neighbor_builds() - bb,
            sa.state() == sb.state()};
}

std::vector<std::size_t> parse_sizes(const std::string& text) {
    std::vector<std::size_t> out;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) {
        if (item.empty()) continue;
        const double v = std::stod(item);  // accepts 1e5
        if (!(v >= 2.0) || v != std::floor(v))
            throw CLI::ValidationError("--sizes", "each size must be an integer >= 2: " + item);
        out.push_back(static_cast<std::size_t>(v));
    }
    if (out.empty()) throw CLI::ValidationError("--sizes", "empty list");
    return out;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{
        "grainfork engine throughput benchmark (dense sheared packings, paper parameters)"};
    std::string sizes_text = "1000,10000,100000";
    std::uint64_t steps_flag = 0, warmup = 200, seed = 4928459;
    int max_threads = 0;
    double max_seconds = 120.0;
    std::string json_path;
    app.add_option("--sizes", sizes_text, "comma-separated particle counts (1e5 style allowed)");
    app.add_option("--steps", steps_flag, "measured steps per run (0: ~2e7 particle-steps)");
    app.add_option("--warmup", warmup, "untimed shear steps before measuring");
    app.add_option("--threads", max_threads, "thread count of the parallel run (0: all cores)");
    app.add_option("--seed", seed, "packing seed");
    app.add_option("--max-seconds", max_seconds, "wall-time cap of one measurement");
    app.add_option("--json", json_path, "write results as JSON to this file");
    std::string lanes = "auto";
    app.add_option("--lanes", lanes,
                   "contact-law lanes: auto, sse2, avx2 or avx512vl (the same bits)")
        ->check(CLI::IsMember({"auto", "sse2", "avx2", "avx512vl"}));
    double skin = gf::SimulationOptions{}.skin;
    app.add_option("--skin", skin, "neighbor-list skin [d̄] (the same bits)");
    std::string versus_lanes;
    double versus_skin = 0.0;
    app.add_option("--versus-lanes", versus_lanes,
                   "also run B with these lanes beside A (--lanes/--skin) on 1 thread, "
                   "alternating chunks: the robust A/B ratio on a shared machine")
        ->check(CLI::IsMember({"auto", "sse2", "avx2", "avx512vl"}));
    app.add_option("--versus-skin", versus_skin, "B's skin for --versus-* (0: A's)");
    bool versus_single = false;
    app.add_flag("--versus-single-steps", versus_single,
                 "also run B, the same simulation stepped one step per run(), beside A");
    int versus_threads = 1;
    app.add_option("--versus-threads", versus_threads, "threads of A and B in --versus-*")
        ->check(CLI::Range(1, 1024));
    CLI11_PARSE(app, argc, argv);
    const auto lane_width = [](const std::string& l) { return gf::parse_lanes(l, "--lanes"); };
    gf::SimulationOptions options;
    options.skin = skin;
    options.lanes = lane_width(lanes);
    const bool ab = !versus_lanes.empty() || versus_skin > 0.0 || versus_single;
    gf::SimulationOptions options_b = options;
    if (!versus_lanes.empty()) options_b.lanes = lane_width(versus_lanes);
    if (versus_skin > 0.0) options_b.skin = versus_skin;
    std::vector<std::size_t> sizes;
    try {
        sizes = parse_sizes(sizes_text);
    } catch (const std::exception& e) {
        std::cerr << "grainfork_bench: " << e.what() << "\n";
        return 2;
    }
    const int all = max_threads > 0 ? max_threads : omp_get_num_procs();

    nlohmann::json report;
    report["machine"] = {{"nproc", std::thread::hardware_concurrency()},
                         {"omp_num_procs", omp_get_num_procs()},
                         {"cpu_model", cpu_model()},
                         {"loadavg_at_start", read_first_line("/proc/loadavg")}};
    report["build"] = {{"version", gf::build::kVersion},
                       {"git_commit", gf::build::kGitCommit},
                       {"compiler", gf::build::kCompiler},
                       {"flags", gf::build::kFlags},
                       {"build_type", gf::build::kBuildType}};
    report["workload"] = {{"law", "hertz/history"},
                          {"kn", 2.2},
                          {"kt", 1.81},
                          {"gamma_n", 99.8},
                          {"gamma_t", 94.2},
                          {"mu", 0.7},
                          {"dt", 1.4e-3},
                          {"shear_rate", 2.625e-5},
                          {"sigma_yy_target", "packing's own after preparation"},
                          {"t_p", 2.0},
                          {"b_ref", 1e-2},
                          {"skin", options.skin},
                          {"lanes", lanes},
                          {"wide_lanes", gf::resolve_lanes(options.lanes) != gf::LaneWidth::Sse2},
                          {"lanes_resolved", gf::lanes_name(gf::resolve_lanes(options.lanes))},
                          {"warmup_steps", warmup}};
    std::printf("grainfork_bench  %s  %s  %s  nproc=%u  threads(all)=%d\n", gf::build::kGitCommit,
                gf::build::kCompiler, gf::build::kFlags, std::thread::hardware_concurrency(), all);
    std::printf("%9s %7s %9s %7s %6s %9s | %12s %9s | %12s %9s %7s | %s\n", "N", "steps", "prep[s]",
                "phi", "Z", "P", "1 thread", "rebuilds", "all threads", "rebuilds", "speedup",
                "identical");

    bool disagreed = false;  // some final states that must be equal were not: exit 1
    for (const std::size_t n : sizes) {
        // Small systems prepare faster on one thread (fork/join overhead per step dominates,
        // badly so on a shared machine); the result does not depend on the thread count.
        omp_set_num_threads(n >= 20000 ? all : 1);
        const Prepared prep = prepare(n, seed);
        omp_set_num_threads(all);
        // warm up under the measured dynamics (the run-start evaluation happens here)
        gf::State start = prep.state;
        start.dynamics.law = gf::HertzHistory::Params{};
        start.contacts.clear();  // the frictionless stage leaves unloaded springs: start fresh
        start.forces_valid = false;
        const double sigma_yy = gf::Simulation(start).stress_sample().yy;
        start.dynamics = shear_dynamics(sigma_yy);
        gf::Observables o0;
        {
            gf::Simulation sim(std::move(start));
            check(sim.run(warmup), "warm-up");
            o0 = sim.observe();
            start = sim.state();
        }
        const std::uint64_t steps =
            steps_flag > 0
                ? steps_flag
                : std::clamp<std::uint64_t>(
                      static_cast<std::uint64_t>(2e7 / static_cast<double>(n)), 200, 20000);
        const std::string load = read_first_line("/proc/loadavg");
        if (ab) {
            const Versus v =
                versus(start, steps, options, options_b, versus_threads, versus_single);
            std::printf(
                "%9zu %7llu  %d thread(s)  A %s skin %.3g: %.4g (rebuilds %llu)  B %s skin "
                "%.3g%s: %.4g (rebuilds %llu)  B/A %.3f  identical %s\n",
                n, static_cast<unsigned long long>(steps), versus_threads, lanes.c_str(),
                options.skin, v.rate_a, static_cast<unsigned long long>(v.rebuilds_a),
                (versus_lanes.empty() ? lanes : versus_lanes).c_str(), options_b.skin,
                versus_single ? " single steps" : "", v.rate_b,
                static_cast<unsigned long long>(v.rebuilds_b), v.rate_b / v.rate_a,
                v.identical ? "yes" : "NO");
            report["results"].push_back({{"n", n},
                                         {"steps", steps},
                                         {"a",
                                          {{"lanes", lanes},
                                           {"skin", options.skin},
                                           {"particle_steps_per_second", v.rate_a},
                                           {"neighbor_rebuilds", v.rebuilds_a}}},
                                         {"threads", versus_threads},
                                         {"b",
                                          {{"lanes", versus_lanes.empty() ? lanes : versus_lanes},
                                           {"skin", options_b.skin},
                                           {"single_steps", versus_single},
                                           {"particle_steps_per_second", v.rate_b},
                                           {"neighbor_rebuilds", v.rebuilds_b}}},
                                         {"b_over_a", v.rate_b / v.rate_a},
                                         {"loadavg_before_runs", load},
                                         {"bitwise_identical", v.identical}});
            if (!v.identical) {
                std::cerr << "grainfork_bench: N=" << n << ": A and B disagree!\n";
                disagreed = true;
            }
            continue;
        }
        const Measurement par = measure(start, steps, all, max_seconds, options);
        const Measurement one = measure(start, par.steps, 1, max_seconds, options);
        const bool identical = one.steps == par.steps && one.state == par.state;
        std::printf("%9zu %7llu %9.1f %7.4f %6.3f %9.3g | %12.4g %9llu | %12.4g %9llu %7.2f | %s\n",
                    n, static_cast<unsigned long long>(one.steps), prep.seconds, o0.phi, o0.z,
                    o0.pressure, one.rate, static_cast<unsigned long long>(one.rebuilds), par.rate,
                    static_cast<unsigned long long>(par.rebuilds), par.rate / one.rate,
                    identical ? "yes" : "NO");
        std::fflush(stdout);
        nlohmann::json runs = nlohmann::json::array();
        for (const Measurement* m : {&one, &par})
            runs.push_back({{"threads", m->threads},
                            {"steps", m->steps},
                            {"seconds", m->seconds},
                            {"particle_steps_per_second", m->rate},
                            {"neighbor_rebuilds", m->rebuilds},
                            {"end_pressure", m->end.pressure},
                            {"end_sigma_yy", m->end.syy},
                            {"end_tau", m->end.tau},
                            {"end_z", m->end.z},
                            {"end_sliding_contacts", m->end.sliding}});
        report["results"].push_back({{"n", n},
                                     {"steps_requested", steps},
                                     {"prepare_seconds", prep.seconds},
                                     {"prepare_steps", prep.steps},
                                     {"start_phi", o0.phi},
                                     {"start_z", o0.z},
                                     {"start_pressure", o0.pressure},
                                     {"start_sigma_yy", o0.syy},
                                     {"sigma_yy_target", sigma_yy},
                                     {"runs", runs},
                                     {"speedup", par.rate / one.rate},
                                     {"loadavg_before_runs", load},
                                     {"bitwise_identical_across_threads", identical}});
        if (!identical) {
            std::cerr << "grainfork_bench: N=" << n << ": thread counts disagree!\n";
            disagreed = true;
        }
    }
    report["machine"]["loadavg_at_end"] = read_first_line("/proc/loadavg");
    const double load1 = std::atof(read_first_line("/proc/loadavg").c_str());
    if (load1 > static_cast<double>(omp_get_num_procs()) - 0.5)
        std::printf(
            "note: load average %.2f on %d processors: other work shares the cores, so\n"
            "      the multi-thread figures (fork/join barriers) are pessimistic\n",
            load1, omp_get_num_procs());
    if (!json_path.empty()) {
        std::ofstream out(json_path);
        out << report.dump(2) << "\n";
        if (!out) {
            std::cerr << "grainfork_bench: cannot write " << json_path << "\n";
            return 2;
        }
    }
    return disagreed ? 1 : 0;
}
