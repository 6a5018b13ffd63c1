// The whole pipeline on examples/quickstart: `grainfork run`, `grainfork analyze`,
// `grainfork plot`; every table and figure must exist and hold finite values where a fit
// succeeded. Slow (minutes): label "slow". Set GRAINFORK_QUICKSTART_DIR to an existing run
// directory of the quickstart to skip the simulation and only test the analysis of it.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "analysis/CsvTable.hpp"
#include "analysis/Plot.hpp"
#include "io/TextFile.hpp"

namespace grainfork::analysis {
namespace {

namespace fs = std::filesystem;

int run(const std::string& cmd) {
    const int s = std::system(cmd.c_str());
    return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

bool have_matplotlib() {
    return run(plot_python().string() + " -c 'import matplotlib, numpy' >/dev/null 2>&1") == 0;
}

void expect_ok_rows_finite(const CsvTable& t, const std::string& q,
                           const std::vector<std::string>& cols) {
    const auto status = t.strings(q + "_status");
    const auto reason = t.strings(q + "_reason");
    for (std::size_t r = 0; r < t.rows(); ++r) {
        ASSERT_TRUE(status[r] == "ok" || status[r] == "no_fit") << status[r];
        if (status[r] != "ok") {
            EXPECT_FALSE(reason[r].empty()) << q << " row " << r;
            continue;
        }
        for (const auto& c : cols) {
            const double v = t.numbers(q + c)[r];
            EXPECT_TRUE(std::isfinite(v)) << q << c << " row " << r;
        }
    }
}

TEST(Quickstart, RunAnalyzePlotProducesEveryTableAndFigure) {
    const fs::path exe = fs::path(GRAINFORK_BINARY_DIR) / "cli" / "grainfork";
    ASSERT_TRUE(fs::exists(exe)) << exe;
    fs::path dir;
    if (const char* d = std::getenv("GRAINFORK_QUICKSTART_DIR"); d && *d) {
        dir = d;
    } else {
        dir = fs::temp_directory_path() / ("grainfork_quickstart_" + std::to_string(::getpid()));
        fs::remove_all(dir);
        const std::string config =
            (fs::path(GRAINFORK_SOURCE_DIR) / "examples" / "quickstart" / "config.toml").string();
        const int rc = run(exe.string() + " run " + config + " --out " + dir.string() + " --quiet");
        // 1: the run finished but a branch failed; its rows must then say so (checked below).
        ASSERT_TRUE(rc == 0 || rc == 1) << "grainfork run exit status " << rc;
    }
    ASSERT_EQ(run(exe.string() + " analyze " + dir.string()), 0);

    const fs::path a = dir / "analysis";
    const auto s = nlohmann::json::parse(read_text(a / "summary.json"));
    for (const auto& f : s["files"]) ASSERT_TRUE(fs::exists(a / f.get<std::string>())) << f;
    const auto manifest = nlohmann::json::parse(read_text(dir / "manifest.json"));
    const CsvTable m = CsvTable::read(a / "moduli.csv");
    const CsvTable r = CsvTable::read(a / "relaxation.csv");
    EXPECT_EQ(m.rows(), manifest["snapshots"].size());
    EXPECT_EQ(r.rows(), manifest["snapshots"].size());
    for (const char* q : {"G", "K", "G_s"})
        expect_ok_rows_finite(m, q, {"", "_err", "_loss", "_axis", "_strain_amp", "_stress_amp"});
    for (const char* q : {"P", "tau"})
        expect_ok_rows_finite(r, q, {"_sigma_0", "_sigma_c", "_beta", "_iota", "_t_star", "_r2"});

    EXPECT_EQ(s["shear"]["status"], "ok") << s["shear"]["reason"];
    EXPECT_EQ(s["shear"]["stationary"]["status"], "ok") << s["shear"]["stationary"]["reason"];
    EXPECT_TRUE(s["shear"]["stationary"]["mu"].is_number());
    EXPECT_TRUE(s["shear"]["stationary"]["inertial_number"].is_number());
    EXPECT_TRUE(s["shear"]["peak"]["tau"].is_number());

    if (!have_matplotlib())
        GTEST_SKIP() << plot_python() << " lacks matplotlib: figures not checked";
    ASSERT_EQ(run(exe.string() + " plot " + dir.string()), 0);
    // the shear curves and every run figure a kind names
    std::vector<std::string> figures = {"shear_curves"};
    for (const auto& k : s["kinds"])
        for (const auto& f : k["figures"])
            if (!f["ensemble"].get<bool>()) figures.push_back(f["figure"].get<std::string>());
    EXPECT_GE(figures.size(), 9u);
    for (const auto& f : figures)
        for (const char* ext : {".png", ".pdf"})
            EXPECT_TRUE(fs::exists(a / "figures" / (f + ext))) << f << ext;
    if (!std::getenv("GRAINFORK_QUICKSTART_DIR") && !std::getenv("GRAINFORK_KEEP_FIGURES"))
        fs::remove_all(dir);
}

}  // namespace
}  // namespace grainfork::analysis
