#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace grainfork {

/// A campaign file (docs/campaigns.md): a base run config, the loading table, the seeds, the
/// branch kinds and the analysis groupings, plus executor settings. Parsed and validated as
/// strictly as a run config: every problem names the file and the key.
struct CampaignSpec {
    std::string name;
    std::filesystem::path base;  ///< the base run config, absolute
    std::string overrides_toml;  ///< [overrides]: keys merged over the base (TOML text)
    struct Loading {
        std::string id;  ///< "c1", "c2", ... in table order unless given
        double sigma_yy = 0.0;
        double rate = 0.0;                   ///< γ̇, or 0 if an inertial number is given
        double inertial_number = 0.0;        ///< I, or 0 if not given
        double paper_inertial_number = 0.0;  ///< one of the paper's I labels, or 0 if not given
        double pressure = 0.0;  ///< preparation pressure P (default: sigma_yy, as in the paper)
        std::uint64_t n = 0;    ///< grains (0: the base config's [system] n)
    };
    std::vector<Loading> loading;
    std::vector<std::uint64_t> seeds;
    /// Branch kinds of every run; empty list: no branches; absent: the base config's kinds.
    std::vector<std::string> kinds;
    bool kinds_given = false;
    bool ensembles = true;      ///< analysis per loading condition (ensemble over its seeds)
    bool mu_of_i = true;        ///< μ(I) over all runs, across conditions
    std::uint64_t retries = 1;  ///< re-submissions of a task that ended without a result
    struct Local {
        std::uint64_t jobs = 0;  ///< processes at a time (0: the core count)
    } local;
    struct Slurm {
        std::string partition, account;
        std::string time_limit = "01:00:00";  ///< per task (sbatch --time)
        std::string shear_time_limit;         ///< shear tasks (default: time_limit)
        std::uint64_t cpus_per_task = 1;      ///< also OMP_NUM_THREADS of each task
        std::uint64_t signal_seconds = 120;   ///< checkpoint warning before the time limit
        std::vector<std::string> extra;       ///< more sbatch options, verbatim
    } slurm;

    static CampaignSpec from_file(const std::filesystem::path& file);
    /// `text` named `name` in messages; `base` is relative to `dir` (the file's directory).
    static CampaignSpec from_string(const std::string& text, const std::string& name,
                                    const std::filesystem::path& dir);
};

/// One run of the campaign: a loading condition and a seed.
struct CampaignRun {
    std::string id;         ///< "<condition>_s<seed>"
    std::string condition;  ///< loading id
    std::uint64_t seed = 0;
    std::string config_toml;  ///< the resolved run config (RunConfig::to_toml)
};

/// What kind of work a task does (one `grainfork campaign-task` process each).
enum class TaskKind { Shear, Branch, Ensemble, MuOfI };

/// A set of tasks of one kind submitted together: one task, or an array (a run's branch jobs,
/// one task per snapshot × kind, item i = BranchJobs run_jobs()[i]).
struct TaskUnit {
    std::string id;  ///< "shear/c1_s1", "branches/c1_s1", "ensemble/c1", "mu-of-i"
    TaskKind kind = TaskKind::Shear;
    std::string subject;  ///< run id (Shear, Branch), condition id (Ensemble), "" (MuOfI)
    std::size_t items = 1;
    std::vector<std::string> deps;  ///< units that must have ended first
    /// Branch units need their shear to have succeeded; analysis runs on whatever ended.
    bool needs_deps_ok = false;

    /// Submitted as an array (item = array index): a run's branch jobs, whatever their number.
    bool is_array() const { return kind == TaskKind::Branch; }
    /// The id as a file name ("shear_c1_s1"), for logs and job names.
    std::string file_stem() const {
        std::string s = id;
        for (char& c : s)
            if (c == '/') c = '_';
        return s;
    }
};

/// The campaign expanded: runs, conditions and the task graph. Written to DIR/plan.json when a
/// campaign directory is created; every task process reads it back, so the directory alone
/// says what to do.
struct CampaignPlan {
    std::string name;
    std::vector<CampaignSpec::Loading> conditions;
    std::vector<CampaignRun> runs;
    std::vector<std::string> kinds;
    std::size_t snapshots_per_run = 0;
    /// (snapshot, kind) pairs that run per run: snapshots × kinds unless `[branches.at]`
    /// restricts a kind to some snapshots.
    std::size_t branch_jobs_per_run = 0;
    bool ensembles = true, mu_of_i = true;

    static CampaignPlan expand(const CampaignSpec& spec);
    std::string to_json() const;
    static CampaignPlan from_json(const std::string& text, const std::string& name);
    static CampaignPlan read(const std::filesystem::path& campaign_dir);
    /// What differs between this plan (a campaign directory's) and `expanded` (what a campaign
    /// file expands to now), or "" if they are the same campaign. Run configs are compared key
    /// by key as this grainfork resolves them (RunConfig::differences): a plan written by an
    /// earlier version lacks newer keys, and the comments of a resolved file ("# from
    /// paper_inertial_number = ...") do not survive a re-read.
    std::string difference(const CampaignPlan& expanded) const;

    std::vector<TaskUnit> units() const;
    const CampaignRun& run(const std::string& id) const;
    std::vector<const CampaignRun*> runs_of(const std::string& condition) const;
};

/// Layout of a campaign directory (docs/campaigns.md).
namespace campaign_layout {
inline constexpr const char* kPlan = "plan.json";
inline constexpr const char* kState = "submissions.json";  ///< the driver's record of submissions
inline constexpr const char* kResults = "results.json";    ///< result digests, per task and in all
inline constexpr const char* kRuns = "runs";
inline constexpr const char* kEnsembles = "ensembles";
inline constexpr const char* kMuOfI = "mu_of_i";
inline constexpr const char* kLogs = "logs";
}  // namespace campaign_layout

std::string to_string(TaskKind k);

}  // namespace grainfork
