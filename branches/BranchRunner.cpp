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
#include <optional>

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
#ifdef MADV_HUGEPAGE
    // 2 MiB pages where transparent huge pages are on request (`madvise`): one fault each
    constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
    const std::uintptr_t hb = (a + kHuge - 1) & ~(kHuge - 1), he = (a + bytes) & ~(kHuge - 1);
    if (he > hb) ::madvise(reinterpret_cast<void*>(hb), he - hb, MADV_HUGEPAGE);
#endif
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

/// Keeps the state at the first step whose time from the stage start reaches each of `times`
/// (τ): step whole_steps(t, Δt) of the stage's Δt, the rounding of the stage's own length, so
/// a time equal to the branch's duration is its last step. Reads the simulation only.
class FrameKeeper final : public Observer {
  public:
    explicit FrameKeeper(const std::vector<double>& times) : times_(times) {}
    std::uint64_t steps_to_next(const Simulation& sim) const override {
        if (frames.size() >= steps_.size()) return 0;
        const std::uint64_t k = sim.step_count() - step0_;
        return steps_[frames.size()] > k ? steps_[frames.size()] - k : 1;
    }
    void on_event(const Event& e, Simulation& sim) override {
        if (e.kind == Event::Kind::StageStarted) {
            step0_ = sim.step_count();
            t0_ = sim.time();
            for (double t : times_) steps_.push_back(whole_steps(t, sim.dynamics().dt));
        } else if (e.kind != Event::Kind::Every) {
            return;
        }
        const std::uint64_t k = sim.step_count() - step0_;
        while (frames.size() < steps_.size() && steps_[frames.size()] == k) {
            const std::size_t i = frames.size();
            frames.push_back(
                {times_[i], sim.time() - t0_, k, job_files::frame_file(i), sim.state()});
        }
    }
    std::vector<BranchFrame> frames;

  private:
    const std::vector<double>& times_;
    std::vector<std::uint64_t> steps_;
    std::uint64_t step0_ = 0;
    double t0_ = 0.0;
};

std::string times_text(const std::vector<double>& t) {
    if (t.empty()) return "none";
    std::string s;
    char buf[32];
    for (double x : t) {
        std::snprintf(buf, sizeof buf, "%.6g", x);
        s += (s.empty() ? "" : ", ") + std::string(buf);
    }
    return s + " tau";
}

/// What differs between the spec that made a result and `now` ("relaxation_time 20 -> 30,
/// frames none -> 375.4, 750.8 tau").
std::string spec_changes(const BranchSpec& before, const BranchSpec& now) {
    if (before.kind != now.kind) return "kind " + before.kind->name + " -> " + now.kind->name;
    std::string d;
    for (const KindParam& p : now.kind->params) {
        const auto a = before.params.find(p.key), b = now.params.find(p.key);
        if (a != before.params.end() && b != now.params.end() && a->second != b->second)
            d += (d.empty() ? "" : ", ") + p.key + " " + param_text(a->second) + " -> " +
                 param_text(b->second);
    }
    if (before.frames != now.frames)
        d += (d.empty() ? "" : ", ") + std::string("frames ") + times_text(before.frames) + " -> " +
             times_text(now.frames);
    return d;
}

/// The frames part of result.json for `spec` (nothing without frames): "frames", one entry per
/// frame reached, and "frames_skipped", the times beyond the branch's end.
void add_frames_json(nlohmann::ordered_json& j, const BranchSpec& spec,
                     const std::vector<BranchFrame>& frames, std::uint64_t steps, double dt) {
    if (spec.frames.empty()) return;
    j["frames"] = nlohmann::ordered_json::array();
    for (const BranchFrame& f : frames)
        j["frames"].push_back({{"time_asked", f.time_asked},
                               {"time", f.time},
                               {"step", f.step},
                               {"file", f.file},
                               {"state_hash", state_hash(f.state)}});
    j["frames_skipped"] = nlohmann::ordered_json::array();
    char reason[160];
    std::snprintf(reason, sizeof reason,
                  "beyond the branch's end (%llu steps of %.6g tau: %.6g tau)",
                  static_cast<unsigned long long>(steps), dt, static_cast<double>(steps) * dt);
    for (std::size_t k = frames.size(); k < spec.frames.size(); ++k)
        j["frames_skipped"].push_back({{"time_asked", spec.frames[k]}, {"reason", reason}});
}

}  // namespace

std::string job_files::frame_file(std::size_t k) {
    return std::string(kFrames) + "/t_" + std::to_string(k) + ".gfsnap";
}

State branch_start_state(State parent, const BranchSpec& spec) {
    return spec.kind->start_state(std::move(parent), spec.params);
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
    std::vector<Observer*> observers{recorder.get(), &clock};
    // an observer only when there are frames: a branch without them runs as it always did
    std::optional<FrameKeeper> frames;
    if (!spec.frames.empty()) observers.push_back(&frames.emplace(spec.frames));
    const RunOutcome outcome = run_protocol(protocol, sim, observers);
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
    if (frames) {
        out.frames = std::move(frames->frames);
        add_frames_json(j, spec, out.frames, sim.step_count() - sim.protocol().stage_start_step,
                        sim.dynamics().dt);
    }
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
    // The decoder checked the state against its stored hash; this ties it to the spec.
    const std::string& h = parent.read_hash;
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
    if (!out.frames.empty()) fs::create_directories(dir / job_files::kFrames);
    for (const BranchFrame& f : out.frames) {
        Provenance fp = current_provenance();
        fp.parent_hash = spec.parent_hash;
        char note[160];
        std::snprintf(note, sizeof note, "grainfork branch %s: frame at t = %.17g tau (step %llu)",
                      spec.kind->name.c_str(), f.time, static_cast<unsigned long long>(f.step));
        fp.note = note;
        save_snapshot(dir / f.file, f.state, fp);
    }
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

std::string result_problem(const fs::path& job_dir, const BranchSpec& spec) {
    std::error_code ec;
    if (!fs::is_regular_file(job_dir / job_files::kResult, ec)) return "no result.json";
    if (!fs::is_regular_file(job_dir / job_files::kTimeseries, ec)) return "no timeseries.csv";
    try {
        const nlohmann::json j = nlohmann::json::parse(read_text(job_dir / job_files::kResult));
        if (const std::string status = j.at("status").get<std::string>(); status != "ok")
            return status == "failed" ? "its last run failed" : "status is not ok";
        if (j.at("kind").get<std::string>() != spec.kind->name) return "a result of another kind";
        if (j.at("parent_hash").get<std::string>() != spec.parent_hash)
            return "a result of another parent state";
        const std::string made_by = j.at("spec_hash").get<std::string>();
        if (made_by != spec.spec_hash()) {
            std::string why = "a result of another spec";
            try {  // the spec.json next to it, if that one made it, says what changed
                const BranchSpec before =
                    BranchSpec::from_json(read_text(job_dir / job_files::kSpec), job_files::kSpec);
                if (before.spec_hash() == made_by) why += " (" + spec_changes(before, spec) + ")";
            } catch (const std::exception&) {
            }
            return why;
        }
        if (j.at("timeseries_sha256").get<std::string>() !=
            sha256_hex(read_text(job_dir / job_files::kTimeseries)))
            return "timeseries.csv does not match its timeseries_sha256";
        if (spec.frames.empty()) return "";
        const auto& frames = j.at("frames");
        if (frames.size() + j.at("frames_skipped").size() != spec.frames.size())
            return "result.json does not account for every frame of the spec";
        for (const auto& f : frames) {
            const std::string file = f.at("file").get<std::string>();
            if (!fs::is_regular_file(job_dir / file, ec)) return "frame " + file + " is missing";
            std::string h;
            try {
                h = state_hash(load_snapshot(job_dir / file).state);
            } catch (const std::exception& e) {
                return std::string("frame damaged: ") + e.what();
            }
            if (h != f.at("state_hash").get<std::string>())
                return "frame " + file + " has another state than result.json records";
        }
        return "";
    } catch (const std::exception& e) {
        return std::string("unreadable result.json: ") + e.what();  // malformed: damaged
    }
}

bool has_valid_result(const fs::path& job_dir, const BranchSpec& spec) {
    return result_problem(job_dir, spec).empty();
}

}  // namespace grainfork
