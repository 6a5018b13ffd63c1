#include "analysis/Plot.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "analysis/RunAnalysis.hpp"
#include "engine/Error.hpp"

extern char** environ;

namespace grainfork::analysis {

namespace fs = std::filesystem;

fs::path plot_script() {
    fs::path p;
    if (const char* env = std::getenv("GRAINFORK_PLOT_SCRIPT"); env && *env)
        p = env;
    else
        p = fs::path(GRAINFORK_SOURCE_DIR) / "scripts" / "plot.py";
    if (!fs::exists(p))
        throw Error("plot script " + p.string() +
                    " not found (set GRAINFORK_PLOT_SCRIPT to the path of scripts/plot.py)");
    return p;
}

fs::path plot_python() {
    if (const char* env = std::getenv("GRAINFORK_PYTHON"); env && *env) return env;
    return "/usr/bin/python3";
}

void plot(const fs::path& dir, bool quiet, bool micro) {
    const fs::path script = plot_script();
    const fs::path python = plot_python();
    if (!fs::exists(python))
        throw Error(python.string() +
                    " not found: the figures need Debian's python3 with python3-matplotlib "
                    "(apt-get install python3-matplotlib), or set GRAINFORK_PYTHON");
    std::vector<std::string> args = {python.string(), script.string(), dir.string()};
    if (quiet) args.emplace_back("--quiet");
    if (micro) args.emplace_back("--micro");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    // The environment plus MPLBACKEND=Agg (no display needed).
    std::vector<std::string> env_store;
    for (char** e = environ; *e; ++e)
        if (std::strncmp(*e, "MPLBACKEND=", 11) != 0) env_store.emplace_back(*e);
    env_store.emplace_back("MPLBACKEND=Agg");
    std::vector<char*> envp;
    for (auto& e : env_store) envp.push_back(e.data());
    envp.push_back(nullptr);

    pid_t pid = 0;
    const int rc = posix_spawn(&pid, python.c_str(), nullptr, nullptr, argv.data(), envp.data());
    if (rc != 0) throw Error("cannot start " + python.string() + ": " + std::strerror(rc));
    int status = 0;
    while (waitpid(pid, &status, 0) < 0)
        if (errno != EINTR) throw Error(std::string("waitpid: ") + std::strerror(errno));
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
    if (WIFEXITED(status))
        throw Error("plot script " + script.string() + " failed with exit status " +
                    std::to_string(WEXITSTATUS(status)) + " (its messages are above)");
    throw Error("plot script " + script.string() + " killed by signal " +
                std::to_string(WTERMSIG(status)));
}

bool analyze_and_plot(const fs::path& dir, bool quiet) {
    try {
        analyze_run(dir);
        if (!quiet) std::fprintf(stderr, "grainfork: tables in %s\n", (dir / "analysis").c_str());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "grainfork: analysis of %s failed: %s\n", dir.c_str(), e.what());
        return false;
    }
    try {
        plot(dir, quiet);
        if (!quiet)
            std::fprintf(stderr, "grainfork: figures in %s\n",
                         (dir / "analysis" / "figures").c_str());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "grainfork: figures of %s not drawn: %s\n", dir.c_str(), e.what());
        return false;
    }
    return true;
}

}  // namespace grainfork::analysis
