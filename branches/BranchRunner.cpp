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

#include "branches/FaultHook.hpp"
#include "engine/Error.hpp"
#include "grainfork/BuildInfo.hpp"
#include "io/Sha256.hpp"
#include "io/TextFile.hpp"
#include "io/UtcTime.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::duration d) {
    return std::chrono::duration<double>(d).count();
}

std::int64_t monotonic_ns() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

/// A summary field for result.json: a finite number, JSON null (NaN from a fit that did not
/// succeed), a count or a text.
nlohmann::ordered_json json_cell(double v) {
    if (!std::isfinite(v)) return nullptr;
    return v;
}
nlohmann::ordered_json json_cell(std::uint64_t v) {
    return v;
}
nlohmann::ordered_json json_cell(const std::string& v) {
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

State branch_start_state(State parent, const BranchSpec& spec) {
    parent.protocol = ProtocolState{};
    spec.kind->start(parent, spec.params);
    parent.box_rate = Box{0.0, 0.0, 0.0};
    return parent;
}

BranchOutput run_branch(State parent, const BranchSpec& spec, const SimulationOptions& options) {
    spec.validate();
    const auto t_start = Clock::now();
    BranchOutput out;
    Simulation sim(branch_start_state(std::move(parent), spec), options);
    Protocol protocol;
    protocol.push_back(spec.kind->stage(spec.params));
    const std::unique_ptr<BranchRecorder> recorder = spec.kind->recorder(spec.params, sim);
    FirstStepClock clock;
    const RunOutcome outcome = run_protocol(protocol, sim, {recorder.get(), &clock});
    out.setup_seconds = seconds(clock.at - t_start);
    out.first_step_monotonic_ns = clock.at_monotonic_ns;
    if (outcome.kind != RunOutcome::Kind::Finished) {
        out.ok = false;
        out.message = outcome.message;
        return out;
    }
    out.final_state = sim.state();
    out.record = std::move(recorder->record());
    out.timeseries = out.record.csv();
    out.summary = spec.kind->summary(out.record, spec.params, sim.dynamics().dt);
    nlohmann::ordered_json summary = nlohmann::ordered_json::object();
    for (const auto& [name, v] : out.summary)
        std::visit([&, &key = name](const auto& x) { summary[key] = json_cell(x); }, v);
    nlohmann::ordered_json j;
    j["kind"] = spec.kind->name;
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
    const std::string started = utc_timestamp();
    const fs::path dir = spec_file.has_parent_path() ? spec_file.parent_path() : fs::path(".");
    const BranchSpec spec = BranchSpec::from_json(read_text(spec_file), spec_file.string());
    apply_test_fault(*spec.kind, fs::absolute(dir).lexically_normal().string(), attempt);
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
        std::fprintf(stderr, "grainfork: branch %s from %s: %s\n", spec.kind->name.c_str(),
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
    p["finished_utc"] = utc_timestamp();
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
        if (j.at("kind").get<std::string>() != spec.kind->name) return false;
        if (j.at("parent_hash").get<std::string>() != spec.parent_hash) return false;
        if (j.at("spec_hash").get<std::string>() != spec.spec_hash()) return false;
        return j.at("timeseries_sha256").get<std::string>() ==
               sha256_hex(read_text(job_dir / job_files::kTimeseries));
    } catch (const std::exception&) {
        return false;  // unreadable or malformed: damaged
    }
}

}  // namespace grainfork
