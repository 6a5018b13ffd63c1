#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "analysis/EnsembleAnalysis.hpp"
#include "analysis/Plot.hpp"
#include "analysis/RunAnalysis.hpp"
#include "engine/Error.hpp"
#include "tests/analysis/RunFixture.hpp"

namespace grainfork::analysis {
namespace {

namespace fs = std::filesystem;

bool have_matplotlib() {
    const std::string cmd =
        plot_python().string() + " -c 'import matplotlib, numpy' >/dev/null 2>&1";
    return std::system(cmd.c_str()) == 0;
}

// (the fixture has no creep branches: its figures say so)
const std::vector<std::string> kRunFigures = {"shear_curves",       "moduli",
                                              "relaxation_curves",  "relaxation_parameters",
                                              "residual_vs_damage", "oscillation_loops",
                                              "creep_curves",       "creep_parameters"};
const std::vector<std::string> kEnsembleFigures = {
    "ensemble_shear", "ensemble_moduli", "ensemble_relaxation", "ensemble_residual_vs_damage",
    "ensemble_creep", "mu_of_I"};

void expect_figures(const fs::path& dir, const std::vector<std::string>& names) {
    for (const auto& n : names)
        for (const char* ext : {".png", ".pdf"}) {
            const fs::path f = dir / (n + ext);
            EXPECT_TRUE(fs::exists(f)) << f;
            if (fs::exists(f)) {
                EXPECT_GT(fs::file_size(f), 5000u) << f;
            }
        }
}

TEST(Plot, ScriptIsFound) {
    EXPECT_TRUE(fs::exists(plot_script()));
    ::setenv("GRAINFORK_PLOT_SCRIPT", "/nonexistent/plot.py", 1);
    EXPECT_THROW(plot_script(), Error);
    ::unsetenv("GRAINFORK_PLOT_SCRIPT");
}

TEST(Plot, RunAndEnsembleFigures) {
    if (!have_matplotlib())
        GTEST_SKIP() << plot_python() << " lacks matplotlib/numpy (apt-get install "
                     << "python3-matplotlib python3-numpy): figures not tested";
    const fs::path root = test::fresh_dir("plot");
    std::vector<fs::path> dirs;
    for (double I : {1e-3, 5e-3, 2e-2, 1e-1})
        for (std::uint64_t seed = 1; seed <= 2; ++seed) {
            test::FixtureSpec s;
            s.seed = seed;
            s.shear_rate = I * std::sqrt(1.02 * s.sigma_yy);
            s.mu_stationary = 0.28 + 0.47 / (0.01 / I + 1) + 2e-3 * (double(seed) - 1.5);
            s.modulus_scatter = 0.03;
            s.noise = 0.01;
            s.degenerate = seed == 1;
            dirs.push_back(root / ("run_I" + std::to_string(I) + "_s" + std::to_string(seed)));
            test::write_run_fixture(dirs.back(), s);
        }
    analyze_ensemble(dirs, root / "ensemble");
    plot(dirs[0]);
    expect_figures(dirs[0] / "analysis" / "figures", kRunFigures);
    plot(root / "ensemble");
    expect_figures(root / "ensemble" / "figures", kEnsembleFigures);
    // Kept for a look with GRAINFORK_KEEP_FIGURES=1.
    if (!std::getenv("GRAINFORK_KEEP_FIGURES")) fs::remove_all(root);
}

// The hook of `grainfork run`: reports instead of throwing, so a run without matplotlib (or
// with an unreadable directory) still finishes.
TEST(Plot, AnalyzeAndPlotNeverThrows) {
    const fs::path root = test::fresh_dir("analyze_and_plot");
    EXPECT_FALSE(analyze_and_plot(root / "nonexistent", true));
    test::FixtureSpec s;
    s.degenerate = true;
    test::write_run_fixture(root / "run", s);
    fs::remove_all(root / "run" / "branches");  // a run whose branches never ran
    EXPECT_EQ(analyze_and_plot(root / "run", true), have_matplotlib());
    EXPECT_TRUE(fs::exists(root / "run" / "analysis" / "summary.json"));
    if (have_matplotlib()) expect_figures(root / "run" / "analysis" / "figures", kRunFigures);
    fs::remove_all(root);
}

TEST(Plot, NotAnAnalysedDirectoryFails) {
    if (!have_matplotlib()) GTEST_SKIP() << "no matplotlib";
    const fs::path d = test::fresh_dir("plot_empty");
    EXPECT_THROW(plot(d), Error);
    fs::remove_all(d);
}

}  // namespace
}  // namespace grainfork::analysis
