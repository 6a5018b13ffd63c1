#include "branches/BranchJobs.hpp"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <set>

#include "branches/BranchRunner.hpp"
#include "engine/Error.hpp"
#include "io/FileLock.hpp"
#include "io/TextFile.hpp"

namespace grainfork {

namespace fs = std::filesystem;

std::string snapshot_stem(const std::string& snapshot_file) {
    std::string name = fs::path(snapshot_file).filename().string();
    const std::string ext = ".gfsnap";
    if (name.size() > ext.size() && name.compare(name.size() - ext.size(), ext.size(), ext) == 0)
        name.resize(name.size() - ext.size());
    return name;
}

BranchJob run_job(const fs::path& run_dir, const std::string& parent_file,
                  const std::string& parent_hash, const BranchKind& kind, const RunConfig& config,
                  const std::string& stem_override) {
    BranchJob j;
    const std::string stem = stem_override.empty() ? snapshot_stem(parent_file) : stem_override;
    j.spec = make_spec(kind, config, parent_file, parent_hash);
    j.dir = run_dir / layout::kBranches / stem / kind.name;
    j.label = stem + "/" + kind.name;
    return j;
}

BranchJob out_job(const fs::path& out, const std::string& parent_file,
                  const std::string& parent_hash, const BranchKind& kind, const RunConfig& config,
                  const std::string& stem) {
    BranchJob j;
    j.spec = make_spec(kind, config, parent_file, parent_hash);
    j.dir = out / kind.name;
    j.label = stem + "/" + kind.name;
    return j;
}

std::vector<BranchJob> snapshot_jobs(const fs::path& run_dir, const SnapshotEntry& e,
                                     const std::vector<const BranchKind*>& kinds,
                                     const RunConfig& config) {
    std::vector<BranchJob> out;
    for (const BranchKind* k : kinds)
        if (config.branches.runs_at(k->name, e.target_strain))
            out.push_back(run_job(run_dir, e.file, e.state_hash, *k, config));
    return out;
}

std::vector<BranchJob> event_jobs(const fs::path& run_dir, const EventSnapshotEntry& e,
                                  const std::vector<const BranchKind*>& kinds,
                                  const RunConfig& config) {
    std::vector<BranchJob> out;
    const auto& listed = config.events.kinds;
    for (const BranchKind* k : kinds)
        if (std::find(listed.begin(), listed.end(), k->name) != listed.end())
            out.push_back(run_job(run_dir, e.file, e.state_hash, *k, config));
    return out;
}

std::vector<BranchJob> run_jobs(const fs::path& run_dir,
                                const std::vector<const BranchKind*>& kinds,
                                const RunConfig& config) {
    const Manifest m = Manifest::read(run_dir);
    std::vector<BranchJob> out;
    for (const SnapshotEntry& e : m.snapshots)
        for (auto& j : snapshot_jobs(run_dir, e, kinds, config)) out.push_back(std::move(j));
    return out;
}

std::vector<BranchJob> run_event_jobs(const fs::path& run_dir,
                                      const std::vector<const BranchKind*>& kinds,
                                      const RunConfig& config) {
    std::vector<BranchJob> out;
    for (const EventSnapshotEntry& e : Manifest::read(run_dir).event_snapshots)
        for (auto& j : event_jobs(run_dir, e, kinds, config)) out.push_back(std::move(j));
    return out;
}

RunConfig with_branch_settings(const RunConfig& config, const std::vector<std::string>& settings,
                               const std::string& origin) {
    for (const std::string& s : settings)
        if (s.rfind("branches.", 0) != 0)
            throw Error(origin + " " + s + ": only [branches] keys can be set for a branch");
    return config.with_settings(settings, origin);
}

int try_lock_job(const fs::path& dir, std::chrono::milliseconds wait) {
    return try_lock_file(dir / job_files::kLock, wait);
}

bool job_locked(const fs::path& dir) {
    return file_locked(dir / job_files::kLock);
}

std::string to_string(JobState s) {
    switch (s) {
        case JobState::Done:
            return "done";
        case JobState::Running:
            return "running";
        case JobState::Failed:
            return "failed";
        case JobState::Missing:
            break;
    }
    return "missing";
}

JobStatus job_status(const BranchJob& job) {
    JobStatus s{job.label, JobState::Missing, ""};
    std::error_code ec;
    if (!fs::is_directory(job.dir, ec)) return s;
    if (job_locked(job.dir)) {
        s.state = JobState::Running;
        return s;
    }
    const std::string problem = result_problem(job.dir, job.spec);
    if (problem.empty()) {
        s.state = JobState::Done;
        return s;
    }
    const fs::path failure = job.dir / job_files::kFailure;
    if (fs::exists(failure, ec)) {
        try {
            const auto j = nlohmann::json::parse(read_text(failure));
            if (j.value("parent_hash", "") == job.spec.parent_hash &&
                j.value("spec_hash", "") == job.spec.spec_hash()) {
                s.state = JobState::Failed;
                s.detail = j.value("reason", "");
                return s;
            }
            s.detail = "failure.json of another spec or parent";
        } catch (const std::exception&) {
            s.detail = "unreadable failure.json";
        }
        return s;
    }
    if (fs::exists(job.dir / job_files::kResult, ec))
        s.detail = "damaged or stale result: " + problem;
    return s;
}

std::vector<JobStatus> run_status(const fs::path& run_dir,
                                  const std::vector<const BranchKind*>& kinds,
                                  const RunConfig& config) {
    std::vector<JobStatus> out;
    std::set<fs::path> seen;
    std::vector<BranchJob> jobs = run_jobs(run_dir, kinds, config);
    for (BranchJob& j : run_event_jobs(run_dir, kinds, config)) jobs.push_back(std::move(j));
    for (const BranchJob& j : jobs) {
        out.push_back(job_status(j));
        seen.insert(j.dir.lexically_normal());
    }
    // any other job directory (at_gamma_*, other kinds, older parameters): against its own spec
    const fs::path root = run_dir / layout::kBranches;
    std::error_code ec;
    if (!fs::is_directory(root, ec)) return out;
    std::vector<fs::path> extra;
    for (const auto& stem : fs::directory_iterator(root, ec)) {
        if (!stem.is_directory()) continue;
        for (const auto& kind : fs::directory_iterator(stem.path(), ec))
            if (kind.is_directory() && !seen.count(kind.path().lexically_normal()) &&
                fs::exists(kind.path() / job_files::kSpec))
                extra.push_back(kind.path());
    }
    std::sort(extra.begin(), extra.end());
    for (const fs::path& d : extra) {
        BranchJob j;
        j.dir = d;
        j.label = d.parent_path().filename().string() + "/" + d.filename().string();
        try {
            j.spec = BranchSpec::from_json(read_text(d / job_files::kSpec),
                                           (d / job_files::kSpec).string());
            out.push_back(job_status(j));
        } catch (const Error& e) {
            out.push_back({j.label, JobState::Missing, std::string("bad spec.json: ") + e.what()});
        }
    }
    return out;
}

}  // namespace grainfork
