#pragma once
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "branches/LocalPoolExecutor.hpp"
#include "campaign/Campaign.hpp"
#include "campaign/Driver.hpp"

namespace grainfork {

/// `--executor local`: each item is a child process on this machine (the branch engine's
/// LocalPoolExecutor), `jobs` at a time, one OpenMP thread each.
class LocalBackend final : public CampaignBackend {
  public:
    /// `command`: how to run a task, before `UNIT --index I` (e.g. {exe, "campaign-task", DIR}).
    LocalBackend(std::filesystem::path dir, std::vector<std::string> command, unsigned jobs);
    std::string name() const override { return "local"; }
    bool holds_dependencies() const override { return false; }
    bool jobs_outlive_driver() const override { return false; }
    std::string submit(const TaskUnit& unit, const std::vector<std::size_t>& items,
                       const std::vector<std::string>& after, int attempt) override;
    std::vector<EndedItem> poll(const std::vector<Submission>& alive,
                                std::chrono::milliseconds wait) override;
    void cancel(const Submission& s, const std::vector<std::size_t>& items) override;
    void stop() override { pool_.cancel_all(); }

  private:
    std::filesystem::path dir_;
    LocalPoolExecutor pool_;
    std::uint64_t next_ = 0;
    std::map<std::uint64_t, std::pair<std::string, std::size_t>>
        jobs_;  ///< exec id → (handle, item)
};

/// `--executor slurm`: each submission is one sbatch job (an array for a run's branch jobs),
/// with `--dependency=afterok` on the jobs it needs. Tracked with squeue (and scontrol for
/// how a job ended); no accounting database is needed. Shear tasks are submitted with
/// `--requeue --signal=B:USR1@S`: warned before their time limit, they checkpoint and requeue
/// themselves, and the requeued job resumes from the checkpoint.
class SlurmBackend final : public CampaignBackend {
  public:
    SlurmBackend(std::filesystem::path dir, std::string exe, CampaignSpec::Slurm settings,
                 std::string campaign_name);
    std::string name() const override { return "slurm"; }
    bool holds_dependencies() const override { return true; }
    bool jobs_outlive_driver() const override { return true; }
    std::string submit(const TaskUnit& unit, const std::vector<std::size_t>& items,
                       const std::vector<std::string>& after, int attempt) override;
    std::vector<EndedItem> poll(const std::vector<Submission>& alive,
                                std::chrono::milliseconds wait) override;
    void cancel(const Submission& s, const std::vector<std::size_t>& items) override;
    void stop() override {}

    /// The batch script every task runs (written to DIR/slurm/task.sh).
    static std::string batch_script(const std::string& exe, const std::filesystem::path& dir);

  private:
    std::filesystem::path dir_;
    std::string exe_;
    CampaignSpec::Slurm settings_;
    std::string name_;
    std::filesystem::path script_;
};

/// "0,3,5-9": Slurm's --array list of sorted indices.
std::string slurm_array_list(const std::vector<std::size_t>& items);

/// This executable's absolute path (/proc/self/exe).
std::string self_executable();

}  // namespace grainfork
