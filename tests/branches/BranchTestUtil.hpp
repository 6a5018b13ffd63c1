#pragma once
// Shared helpers of the branch tests: temporary directories, a tiny run directory (N = 64, a
// short shear with three snapshots), the grainfork binary and file comparisons.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "engine/Packing.hpp"
#include "engine/Simulation.hpp"
#include "io/TextFile.hpp"
#include "run/Pipeline.hpp"
#include "run/RunConfig.hpp"

namespace grainfork::test {

namespace fs = std::filesystem;

/// A fresh directory under the system temporary directory, removed at the end of the test.
class TempDir {
  public:
    explicit TempDir(const std::string& tag) {
        std::string tmpl = (fs::temp_directory_path() / ("grainfork-" + tag + "-XXXXXX")).string();
        if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
        path_ = tmpl;
    }
    ~TempDir() {
        std::error_code ec;
        if (!std::getenv("GRAINFORK_KEEP_TEST_DIRS")) fs::remove_all(path_, ec);
    }
    const fs::path& path() const { return path_; }
    fs::path operator/(const std::string& s) const { return path_ / s; }

  private:
    fs::path path_;
};

/// N = 64, a fast preparation, a shear to γ = 4e-3 with snapshots at 0, 1e-3 and 3e-3, and
/// short branches (12 cycles, fitted on the last 4; relaxation over 1000 steps).
inline std::string tiny_config(const std::string& extra_branches = "") {
    return "[system]\nn = 64\nseed = 5\n"
           "[preparation]\ncompaction_rate = 4e-3\nrelax_time = 20.0\ncheck_every = 100\n"
           "ke_per_grain = 1e-8\ntolerance = 0.02\n"
           "[shear]\ndt = 5e-3\nrate = 1e-3\ngamma_max = 0.004\n"
           "[snapshots]\nstrains = [0.0, 0.001, 0.003]\n"
           "[branches]\ncycles = 12\nfit_cycles = 4\nrelaxation_time = 5.0\nrelaxation_samples = "
           "20\n"
           "jobs = 2\n" +
           extra_branches;
}

/// prepare + shear (no branches) of tiny_config() into `dir`.
inline void make_tiny_run(const fs::path& dir, const std::string& extra_branches = "") {
    const RunConfig c = RunConfig::from_string(tiny_config(extra_branches), "tiny.toml");
    RunOptions o;
    o.quiet = true;
    ASSERT_EQ(prepare_run(c, dir, o), RunStatus::Ok);
    ASSERT_EQ(shear_run(dir, false, o), RunStatus::Ok);
}

/// A frictionless Hertz crystal (8 × 8 unit disks at overlap 1e-3, Δt = 1.4e-3), sheared affinely
/// by `gamma` (so τ ≠ 0: the crystal is centrosymmetric, its response affine), grains moving by
/// `speed`, σ_yy stress-controlled (t_p = 1, B_ref = 1e-2) as in a shear snapshot; forces valid.
inline State sheared_crystal(double gamma, double speed = 0.0) {
    State s = hexagonal_crystal(8, 8, 1.0, 0.999);
    HertzHistory::Params p;  // the paper's table, frictionless
    p.kt = 0.0;
    p.mu = 0.0;
    s.dynamics.law = p;
    s.dynamics.dt = 1.4e-3;
    s.box.xy += gamma * s.box.ly;
    for (std::size_t i = 0; i < s.particles.size(); ++i) {
        s.particles.x[i] += gamma * s.particles.y[i];
        s.particles.vx[i] = speed * std::sin(1.0 + 3.0 * static_cast<double>(i));
        s.particles.vy[i] = speed * std::cos(2.0 + 5.0 * static_cast<double>(i));
    }
    s.forces_valid = false;
    const double syy = Simulation(s).observe().syy;
    s.dynamics.deformation.y = AxisDrive::stress(syy, StressComponent::YY, 1.0, 1e-2);
    return Simulation(std::move(s)).state();
}

/// build/cli/grainfork (cmake --build builds it with the tests).
inline fs::path grainfork_binary() {
    return fs::path(GRAINFORK_BINARY_DIR) / "cli" / "grainfork";
}

/// Skips the test if the grainfork binary has not been built.
#define GRAINFORK_REQUIRE_BINARY()                                           \
    do {                                                                     \
        if (!std::filesystem::exists(::grainfork::test::grainfork_binary())) \
            GTEST_SKIP() << "no grainfork executable in this build tree "    \
                         << "(GRAINFORK_CLI=OFF, e.g. the sanitized one): "  \
                         << ::grainfork::test::grainfork_binary();           \
    } while (0)

/// Runs `grainfork ARGS` through the shell with `env` prefixed (e.g. "VAR=x"); returns the exit
/// status (or 128 + signal). Output goes to `log` if given, else is discarded.
inline int run_grainfork(const std::string& args, const std::string& env = "",
                         const fs::path& log = "") {
    const std::string redirect = log.empty() ? " >/dev/null 2>&1" : " >'" + log.string() + "' 2>&1";
    const std::string cmd = env + (env.empty() ? "" : " ") + "OMP_NUM_THREADS=1 '" +
                            grainfork_binary().string() + "' " + args + redirect;
    const int st = std::system(cmd.c_str());
    if (WIFEXITED(st)) return WEXITSTATUS(st);
    return 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
}

inline std::string slurp(const fs::path& f) {
    return read_text(f);
}

/// The names of the data files that must be bitwise reproducible in a job directory.
inline const std::vector<std::string>& data_files() {
    static const std::vector<std::string> f{"spec.json", "timeseries.csv", "result.json"};
    return f;
}

}  // namespace grainfork::test
