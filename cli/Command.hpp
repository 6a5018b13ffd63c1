#pragma once
#include <CLI/CLI.hpp>
#include <filesystem>

namespace grainfork::cli {

/// Exit codes a script can act on.
enum Exit : int {
    kOk = 0,
    kFailure = 1,      ///< a run finished but something in it failed (e.g. a branch, a mismatch)
    kUserError = 2,    ///< bad input: config, file, flag, parameter
    kBlowUp = 3,       ///< numerical blow-up of the dynamics
    kInterrupted = 4,  ///< stopped by SIGINT/SIGTERM after writing a checkpoint
};

/// Each subcommand lives in its own cli/cmd_<name>.cpp and registers itself here; the table
/// is built in one place (main.cpp), not by static initialisation. A command's callback
/// returns its exit code through `set_exit`.
void set_exit(int code);

void register_md(CLI::App& app);
void register_info(CLI::App& app);
void register_archive(CLI::App& app);
void register_run(CLI::App& app);
void register_analyze(CLI::App& app);
void register_plot(CLI::App& app);
void register_branch(CLI::App& app);
void register_replay(CLI::App& app);
void register_import(CLI::App& app);
void register_campaign(CLI::App& app);
void register_laws(CLI::App& app);
void register_export(CLI::App& app);
/// `grainfork plot DIR --micro` (cmd_export.cpp): the micro tables, then the figures.
void plot_micro(const std::filesystem::path& dir, bool quiet = false);
void register_events(CLI::App& app);

}  // namespace grainfork::cli
