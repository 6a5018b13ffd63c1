#include <cstdio>
#include <exception>
#include <filesystem>

#include "branches/LocalPoolExecutor.hpp"
#include "cli/Command.hpp"
#include "engine/Error.hpp"
#include "grainfork/BuildInfo.hpp"
#include "io/FileError.hpp"

namespace grainfork::cli {
namespace {
int g_exit = kOk;
}
void set_exit(int code) {
    g_exit = code;
}
}  // namespace grainfork::cli

int main(int argc, char** argv) {
    using namespace grainfork;
    die_with_spawning_parent();  // a branch job or campaign task dies with its parent
    CLI::App app{"grainfork: sheared dry frictional granular media in 2D, exactly reproducible"};
    app.require_subcommand(1);
    app.set_version_flag("--version",
                         std::string(build::kVersion) + " (" + build::kGitCommit + ")");
    // The command table: one line per subcommand.
    cli::register_md(app);
    cli::register_run(app);
    cli::register_analyze(app);
    cli::register_plot(app);
    cli::register_branch(app);
    cli::register_replay(app);
    cli::register_import(app);
    cli::register_info(app);
    cli::register_archive(app);
    cli::register_campaign(app);
    cli::register_laws(app);
    cli::register_export(app);
    cli::register_events(app);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : cli::kUserError;
    } catch (const IoError& e) {  // disk full, I/O error: the run failed, the input was fine
        std::fprintf(stderr, "grainfork: error: %s\n", e.what());
        return cli::kFailure;
    } catch (const std::filesystem::filesystem_error& e) {
        std::fprintf(stderr, "grainfork: error: %s\n", e.what());
        return is_unusable_path_errno(e.code().value()) ? cli::kUserError : cli::kFailure;
    } catch (const BlowUp& e) {
        std::fprintf(stderr, "grainfork: %s\n", e.what());
        return cli::kBlowUp;
    } catch (const Error& e) {
        std::fprintf(stderr, "grainfork: error: %s\n", e.what());
        return cli::kUserError;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "grainfork: internal error: %s\n", e.what());
        return cli::kFailure;
    }
    return cli::g_exit;
}
