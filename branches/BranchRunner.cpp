#include "branches/BranchRunner.hpp"

#include <malloc.h>
#include <omp.h>
#include <sys/mman.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <nlohmann/json.hpp>

#include "analysis/Oscillation.hpp"
#include "analysis/RelaxationFit.hpp"
#include "branches/FaultHook.hpp"
#include "engine/Error.hpp"
#include "grainfork/BuildInfo.hpp"
#include "io/Sha256.hpp"
#include "io/TextFile.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::duration d) {
    return std::chrono::duration<double>(d).count();
}

std::string g17(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

std::string utc_now() {
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&now, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
}

std::int64_t monotonic_ns() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

/// A finite number, or JSON null (NaN from a fit that did not succeed).
nlohmann::ordered_json number(double v) {
    if (!std::isfinite(v)) return nullptr;
    return v;
}

/// Maps and populates `bytes` of heap in one call and leaves them free in the heap (with the
/// trim threshold raised), so the allocations that follow reuse resident pages instead of taking
/// one page fault per 4 KiB. On a virtual machine each fault is an exit to the hypervisor, and
/// first-touch faults were most of a branch's launch time. Best effort: without
/// MADV_POPULATE_WRITE (Linux < 5.14) the pages fault in on first use as usual.
void prefault_heap(std::size_t bytes) {
#ifdef MADV_POPULATE_WRITE
    void* p = std::malloc(bytes);
    if (!p) return;
    const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
    const auto a = reinterpret_cast<std::uintptr_t>(p);
    const std::uintptr_t b = (a + page - 1) & ~(page - 1), e = (a + bytes) & ~(page - 1);
    if (e > b) ::madvise(reinterpret_cast<void*>(b), e - b, MADV_POPULATE_WRITE);
    std::free(p);
#else
    (void)bytes;
#endif
}

/// Notes the wall time at which the first step is about to run (the stage has started).
struct FirstStepClock final : Observer {
    Clock::time_point at{};
    std::int64_t at_monotonic_ns = 0;
    void on_event(const Event& e, Simulation&) override {
        if (e.kind == Event::Kind::StageStarted) {
            at = Clock::now();
            at_monotonic_ns = monotonic_ns();
        }
    }
};

}  // namespace

OscillationSummary summarize_oscillation(const std::vector<OscillationRow>& rows, BranchKind kind,
                                         const OscillationParams& p) {
    std::vector<double> t, strain, stress;
    t.reserve(rows.size());
    strain.reserve(rows.size());
    stress.reserve(rows.size());
    for (const auto& r : rows) {
        t.push_back(r.time);
        strain.push_back(r.strain);
        stress.push_back(r.stress);
    }
    OscillationSummary s;
    const analysis::SampleWindow w =
        analysis::select_last_cycles(t, p.period, static_cast<double>(p.fit_cycles));
    const std::span<const double> ts(t), es(strain), ss(stress);
    const analysis::OscillationFit f =
        analysis::fit_oscillation(w.slice(ts), w.slice(es), w.slice(ss), p.period);
    s.fit_samples = w.size();
    s.fit_status = analysis::to_string(f.status);
    s.fit_reason = f.reason;
    const double nan = std::nan("");
    s.storage_modulus = f.ok() ? f.storage_modulus : nan;
    s.loss_modulus = f.ok() ? f.loss_modulus : nan;
    s.principal_axis_slope = f.ok() ? f.principal_axis_slope : nan;
    s.strain_amplitude = f.ok() ? f.strain_amplitude : nan;
    s.stress_amplitude = f.ok() ? f.stress_amplitude : nan;
    // positive moduli (docs/branches.md): G = −E' for pure shear, K = −E' for the bulk test,
    // G_s = +E' for simple shear
    s.modulus = kind == BranchKind::OscillatorySimpleShear ? s.storage_modulus : -s.storage_modulus;
    return s;
}

RelaxationSummary summarize_relaxation(const std::vector<RelaxationRow>& rows) {
    std::vector<double> t, p, tau;
    for (const auto& r : rows) {
        t.push_back(r.time);
        p.push_back(r.pressure);
        tau.push_back(r.tau);
    }
    RelaxationSummary s;
    if (rows.empty()) return s;
    s.p0 = p.front();
    s.tau0 = tau.front();
    const analysis::ResidualStress pc = analysis::residual_stress(t, p);
    const analysis::ResidualStress tc = analysis::residual_stress(t, tau);
    s.pc = pc.value, s.pc_err = pc.err;
    s.tauc = tc.value, s.tauc_err = tc.err;
    s.tail_rows = pc.samples;
    s.tail_start = t.front() + pc.window_begin;
    return s;
}

std::string oscillation_csv(const std::vector<OscillationRow>& rows) {
    std::string out = "step,time,strain,stress,sxx,syy,sxy,P,tau,Z,ke\n";
    out.reserve(rows.size() * 220);
    for (const auto& r : rows) {
        out += std::to_string(r.step);
        for (double v :
             {r.time, r.strain, r.stress, r.sxx, r.syy, r.sxy, r.pressure, r.tau, r.z, r.ke}) {
            out += ',';
            out += g17(v);
        }
        out += '\n';
    }
    return out;
}

std::string relaxation_csv(const std::vector<RelaxationRow>& rows) {
    std::string out = "step,time,P,tau,sxx,syy,sxy,Z,Z_nr,ke\n";
    for (const auto& r : rows) {
        out += std::to_string(r.step);
        for (double v : {r.time, r.pressure, r.tau, r.sxx, r.syy, r.sxy, r.z, r.z_nr, r.ke}) {
            out += ',';
            out += g17(v);
        }
        out += '\n';
    }
    return out;
}

BranchOutput run_branch(State parent, const BranchSpec& spec, const SimulationOptions& options) {
    spec.validate();
    const auto t_start = Clock::now();
    BranchOutput out;
    Simulation sim(branch_start_state(std::move(parent), spec), options);
    Protocol protocol;
    FirstStepClock clock;
    std::unique_ptr<Observer> recorder;
    OscillationRecorder* osc = nullptr;
    RelaxationRecorder* rel = nullptr;
    if (is_oscillatory(spec.kind)) {
        auto st = std::make_unique<OscillationStage>();
        st->kind = spec.kind;
        st->params = spec.oscillation;
        protocol.push_back(std::move(st));
        auto r = std::make_unique<OscillationRecorder>(spec.kind);
        osc = r.get();
        recorder = std::move(r);
    } else {
        auto st = std::make_unique<RelaxationTestStage>();
        st->params = spec.relaxation;
        protocol.push_back(std::move(st));
        auto r = std::make_unique<RelaxationRecorder>(spec.relaxation, sim.dynamics().dt);
        rel = r.get();
        recorder = std::move(r);
    }
    const RunOutcome outcome = run_protocol(protocol, sim, {recorder.get(), &clock});
    out.setup_seconds = seconds(clock.at - t_start);
    out.first_step_monotonic_ns = clock.at_monotonic_ns;
    if (outcome.kind != RunOutcome::Kind::Finished) {
        out.ok = false;
        out.message = outcome.message;
        return out;
    }
    out.final_state = sim.state();
    nlohmann::ordered_json summary;
    if (osc) {
        out.oscillation_rows = osc->rows();
        out.timeseries = oscillation_csv(out.oscillation_rows);
        const OscillationSummary s =
            summarize_oscillation(out.oscillation_rows, spec.kind, spec.oscillation);
        summary["storage_modulus"] = number(s.storage_modulus);
        summary["loss_modulus"] = number(s.loss_modulus);
        summary["principal_axis_slope"] = number(s.principal_axis_slope);
        summary["modulus"] = number(s.modulus);
        summary["strain_amplitude"] = number(s.strain_amplitude);
        summary["stress_amplitude"] = number(s.stress_amplitude);
        summary["fit_status"] = s.fit_status;
        summary["fit_reason"] = s.fit_reason;
        summary["fit_cycles"] = spec.oscillation.fit_cycles;
        summary["fit_samples"] = s.fit_samples;
        summary["steps"] = spec.oscillation.steps();
    } else {
        out.relaxation_rows = rel->rows();
        out.timeseries = relaxation_csv(out.relaxation_rows);
        const RelaxationSummary s = summarize_relaxation(out.relaxation_rows);
        summary["P_0"] = number(s.p0);
        summary["P_c"] = number(s.pc);
        summary["tau_0"] = number(s.tau0);
        summary["tau_c"] = number(s.tauc);
        summary["P_c_err"] = number(s.pc_err);
        summary["tau_c_err"] = number(s.tauc_err);
        summary["tail_rows"] = s.tail_rows;
        summary["tail_start_time"] = number(s.tail_start);
        summary["samples"] = out.relaxation_rows.size();
        summary["steps"] = out.relaxation_rows.empty() ? 0 : out.relaxation_rows.back().step;
        summary["dt"] = sim.dynamics().dt;
    }
    nlohmann::ordered_json j;
    j["kind"] = to_string(spec.kind);
    j["status"] = "ok";
    j["parent_hash"] = spec.parent_hash;
    j["spec_hash"] = spec.spec_hash();
    j["final_state_hash"] = state_hash(out.final_state);
    j["timeseries_sha256"] = sha256_hex(out.timeseries);
    j["summary"] = summary;
    out.result_json = j.dump(2) + "\n";
    return out;
}

fs::path resolve_parent(const fs::path& job_dir, const BranchSpec& spec) {
    const fs::path p(spec.parent_snapshot);
    if (p.is_absolute()) return p;
    for (fs::path d = fs::absolute(job_dir); !d.empty(); d = d.parent_path()) {
        if (fs::exists(d / "manifest.json")) return d / p;
        if (d == d.parent_path()) break;
    }
    throw Error(job_dir.string() + ": parent snapshot '" + spec.parent_snapshot +
                "' is relative but no enclosing run directory (manifest.json) was found");
}

int exec_branch_job(const fs::path& spec_file, int attempt) {
    const auto t0 = Clock::now();
    // A branch process allocates its arrays once and frees little: keep freed memory in the
    // heap instead of returning it to the kernel, so later allocations (decode buffers, then the
    // simulation's arrays) reuse pages that are already mapped. First-touch page faults are
    // most of the launch cost on virtual machines.
    mallopt(M_MMAP_THRESHOLD, 256 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    const std::string started = utc_now();
    const fs::path dir = spec_file.has_parent_path() ? spec_file.parent_path() : fs::path(".");
    const BranchSpec spec = BranchSpec::from_json(read_text(spec_file), spec_file.string());
    apply_test_fault(spec.kind, fs::absolute(dir).lexically_normal().string(), attempt);
    const fs::path parent_file = resolve_parent(dir, spec);
    // the decoded state and the simulation's arrays take about ten times the file (measured at
    // N = 1e4: 0.8 MB file, ~8 MB touched before the first step)
    std::error_code ec;
    const auto file_bytes = fs::file_size(parent_file, ec);
    if (!ec) prefault_heap(std::min<std::uintmax_t>(12 * file_bytes, std::uintmax_t{1} << 30));
    Snapshot parent = load_snapshot(parent_file);
    const auto t_loaded = Clock::now();
    // The snapshot's stored hash was re-checked by the decoder; this ties it to the spec.
    const std::string h = state_hash(parent.state);
    if (h != spec.parent_hash)
        throw Error(parent_file.string() + ": state hash " + h +
                    " differs from the spec's parent_hash " + spec.parent_hash +
                    " (the snapshot changed since the job was planned)");
    const auto t_checked = Clock::now();
    BranchOutput out = run_branch(std::move(parent.state), spec);
    if (!out.ok) {
        std::fprintf(stderr, "grainfork: branch %s from %s: %s\n", to_string(spec.kind).c_str(),
                     parent_file.c_str(), out.message.c_str());
        return 3;
    }
    write_text_atomic(dir / job_files::kTimeseries, out.timeseries);
    nlohmann::ordered_json p;
    p["grainfork_version"] = build::kVersion;
    p["git_commit"] = build::kGitCommit;
    p["compiler"] = build::kCompiler;
    p["flags"] = std::string(build::kFlags) + " (" + build::kBuildType + ")";
    char host[256] = {};
    gethostname(host, sizeof host - 1);
    p["host"] = host;
    p["pid"] = static_cast<long>(getpid());
    p["attempt"] = attempt;
    p["threads"] = omp_get_max_threads();
    p["parent_file"] = parent_file.string();
    p["started_utc"] = started;
    p["finished_utc"] = utc_now();
    p["wall_seconds"] = seconds(Clock::now() - t0);
    p["load_seconds"] = seconds(t_loaded - t0);
    p["hash_check_seconds"] = seconds(t_checked - t_loaded);
    p["setup_seconds"] = out.setup_seconds;
    // launch overhead: from the spawn (its CLOCK_MONOTONIC time, passed by the local executor)
    // to the first step
    if (const char* ns = std::getenv("GRAINFORK_BRANCH_SPAWN_NS")) {
        const long long spawn = std::atoll(ns);
        if (spawn > 0)
            p["launch_seconds"] = static_cast<double>(out.first_step_monotonic_ns - spawn) * 1e-9;
    }
    write_text_atomic(dir / job_files::kProvenance, p.dump(2) + "\n");
    write_text_atomic(dir / job_files::kResult, out.result_json);
    return 0;
}

bool has_valid_result(const fs::path& job_dir, const BranchSpec& spec) {
    std::error_code ec;
    if (!fs::is_regular_file(job_dir / job_files::kResult, ec) ||
        !fs::is_regular_file(job_dir / job_files::kTimeseries, ec))
        return false;
    try {
        const nlohmann::json j = nlohmann::json::parse(read_text(job_dir / job_files::kResult));
        if (j.at("status").get<std::string>() != "ok") return false;
        if (j.at("kind").get<std::string>() != to_string(spec.kind)) return false;
        if (j.at("parent_hash").get<std::string>() != spec.parent_hash) return false;
        if (j.at("spec_hash").get<std::string>() != spec.spec_hash()) return false;
        return j.at("timeseries_sha256").get<std::string>() ==
               sha256_hex(read_text(job_dir / job_files::kTimeseries));
    } catch (const std::exception&) {
        return false;  // unreadable or malformed: damaged
    }
}

}  // namespace grainfork
