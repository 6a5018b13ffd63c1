// The whole pipeline on examples/quickstart: `grainfork run` (which analyses and draws at its
// end), then `grainfork analyze` again; every table and figure must exist and hold finite
// values where a fit succeeded. The quickstart's own config, every key as written, but fewer
// snapshot strains, a shorter shear, shorter relaxations and creeps and fewer rewound events
// (1.5 minutes instead of 7 on 2 cores; the README's quickstart command runs the whole one).
// Set GRAINFORK_QUICKSTART_DIR to an existing run directory of the quickstart to skip the
// simulation and only test its analysis and figures.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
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
        ASSERT_TRUE(status[r] == "ok" || status[r] == "no_fit" || status[r] == "no_decay")
            << status[r];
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

/// `toml` with the value of `key` (the first line that assigns it, a value that may continue on
/// the following lines up to its closing bracket) replaced by `value`; fails if it is absent, so
/// that the test follows the quickstart's keys.
std::string with_value(const std::string& toml, const std::string& key, const std::string& value) {
    std::istringstream in(toml);
    std::ostringstream out;
    bool done = false, skipping = false;
    for (std::string line; std::getline(in, line);) {
        if (skipping) {
            skipping = line.find(']') == std::string::npos;
            continue;
        }
        // "key = value", spaces around '=' optional
        const std::size_t eq = line.find('=');
        const bool assigns = !done && line.starts_with(key) && eq != std::string::npos &&
                             line.find_first_not_of(' ', key.size()) == eq;
        if (assigns) {
            out << key << " = " << value << "\n";
            const std::size_t v = line.find_first_not_of(' ', eq + 1);
            skipping =
                v != std::string::npos && line[v] == '[' && line.find(']', v) == std::string::npos;
            done = true;
            continue;
        }
        out << line << "\n";
    }
    EXPECT_TRUE(done) << "examples/quickstart/config.toml has no key " << key;
    return out.str();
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
        std::string toml =
            read_text(fs::path(GRAINFORK_SOURCE_DIR) / "examples" / "quickstart" / "config.toml");
        for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
                 {"gamma_max", "0.2"},
                 {"strains", "[0.0, 1e-3, 1e-2, 4.6e-2, 0.2]"},
                 {"relaxation_time", "300.0"},
                 {"frames", "[10.0, 20.0, 50.0]"},  // t_N: within the 300 τ = 80 t_N
                 {"creep_time", "50.0"},
                 {"rewind_largest", "2"}})
            toml = with_value(toml, key, value);
        const fs::path config = fs::temp_directory_path() /
                                ("grainfork_quickstart_" + std::to_string(::getpid()) + ".toml");
        write_text_atomic(config, toml);
        const int rc =
            run(exe.string() + " run " + config.string() + " --out " + dir.string() + " --quiet");
        fs::remove(config);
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
        expect_ok_rows_finite(r, q,
                              {"_sigma_0", "_sigma_c", "_beta", "_iota", "_t_star", "_r2",
                               "_t_star_over_tN", "_iota_over_tN"});
    // The residual stresses as the paper defines them (final-window means) exist for every
    // snapshot, whatever the fit: in every branch's result.json and in relaxation.csv.
    for (const auto& snap : manifest["snapshots"]) {
        const fs::path res = dir / "branches" / fs::path(snap["file"].get<std::string>()).stem() /
                             "relaxation" / "result.json";
        ASSERT_TRUE(fs::exists(res)) << res;
        const auto summary = nlohmann::json::parse(read_text(res))["summary"];
        for (const char* f : {"P_c", "tau_c", "P_c_err", "tau_c_err"})
            EXPECT_TRUE(summary[f].is_number() && std::isfinite(summary[f].get<double>()))
                << res << " " << f;
    }
    for (const char* q : {"P_sigma_c", "tau_sigma_c", "P_sigma_c_err", "tau_sigma_c_err"})
        for (std::size_t k = 0; k < r.rows(); ++k)
            EXPECT_TRUE(std::isfinite(r.numbers(q)[k])) << q << " row " << k;
    EXPECT_EQ(s["relaxation"]["P_sigma_c"], r.rows());
    EXPECT_EQ(s["relaxation"]["tau_sigma_c"], r.rows());
    // t_N as the resolved config.toml's [units] states it
    EXPECT_NEAR(s["condition"]["t_N"].get<double>(), 3.754, 5e-4);

    EXPECT_EQ(s["shear"]["status"], "ok") << s["shear"]["reason"];
    EXPECT_EQ(s["shear"]["stationary"]["status"], "ok") << s["shear"]["stationary"]["reason"];
    EXPECT_TRUE(s["shear"]["stationary"]["mu"].is_number());
    EXPECT_TRUE(s["shear"]["stationary"]["inertial_number"].is_number());
    EXPECT_TRUE(s["shear"]["peak"]["tau"].is_number());

    if (!have_matplotlib())
        GTEST_SKIP() << plot_python() << " lacks matplotlib: figures not checked";
    // the figures `grainfork run` drew at its end (the same call as `grainfork plot DIR`; with
    // GRAINFORK_QUICKSTART_DIR the directory's figures are redrawn first)
    if (std::getenv("GRAINFORK_QUICKSTART_DIR")) {
        ASSERT_EQ(run(exe.string() + " plot " + dir.string()), 0);
        ASSERT_EQ(run(exe.string() + " plot " + dir.string() + " --micro > /dev/null"), 0);
    }
    // the shear curves and every run figure a kind names
    std::vector<std::string> figures = {"shear_curves"};
    // the quickstart turns the detectors on and rewinds the peak and the largest drops (2 here;
    // before and after each), with an oscillatory-shear test from every rewound state
    ASSERT_TRUE(fs::exists(dir / "events.csv"));
    EXPECT_TRUE(manifest.value("event_warnings", nlohmann::json::array()).empty())
        << manifest["event_warnings"];
    EXPECT_GE(manifest.value("event_snapshots", nlohmann::json::array()).size(), 6u);
    for (const char* f : {"event_sizes", "events_shear_curve", "event_moduli"})
        figures.push_back(f);
    for (const auto& k : s["kinds"])
        for (const auto& f : k["figures"])
            if (!f["ensemble"].get<bool>()) figures.push_back(f["figure"].get<std::string>());
    EXPECT_GE(figures.size(), 9u);
    for (const auto& f : figures)
        for (const char* ext : {".png", ".pdf"})
            EXPECT_TRUE(fs::exists(a / "figures" / (f + ext))) << f << ext;
    // the micro-mechanical maps ([micro] figures = true), with those of the relaxation frames of
    // the last snapshot
    for (const char* f :
         {"micro_force_chains", "micro_coordination", "micro_force_distribution",
          "micro_sliding_fraction", "micro_relaxation_force_chains", "micro_relaxation_nonaffine"})
        for (const char* ext : {".png", ".pdf"})
            EXPECT_TRUE(fs::exists(a / "figures" / (f + std::string(ext)))) << f << ext;
    EXPECT_EQ(CsvTable::read(a / "micro" / "relaxation" / "frames.csv").rows(), 3u);
    if (!std::getenv("GRAINFORK_QUICKSTART_DIR") && !std::getenv("GRAINFORK_KEEP_FIGURES"))
        fs::remove_all(dir);
}

}  // namespace
}  // namespace grainfork::analysis
