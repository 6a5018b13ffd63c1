// grainfork_bench_events: the cost of the event detectors ([events], docs/events.md) on the
// shear: the same prepared run sheared with the detectors off and on (every drop, peak, ke
// and Z detector, sampling every `--every` steps, no keyframes), alternating, `--repeats`
// times each; the detectors must not change the final state (checked) and should cost < 5%.
//
//   grainfork_bench_events [--n 1000] [--gamma 0.02] [--every 100] [--repeats 3] [--json FILE]
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/TextFile.hpp"
#include "run/Pipeline.hpp"
#include "run/RunConfig.hpp"

namespace gf = grainfork;
namespace fs = std::filesystem;

namespace {

double loadavg() {
    std::ifstream f("/proc/loadavg");
    double l = -1.0;
    f >> l;
    return l;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"grainfork_bench_events: shear with the event detectors off vs on"};
    std::uint64_t n = 1000, every = 100;
    unsigned repeats = 3;
    double gamma = 0.02;
    std::string json_out;
    app.add_option("--n", n, "grains");
    app.add_option("--gamma", gamma, "strain of the shear");
    app.add_option("--every", every, "[events] every (steps between samples)");
    app.add_option("--repeats", repeats, "runs of each variant");
    app.add_option("--json", json_out, "write the results here (else stdout)");
    CLI11_PARSE(app, argc, argv);

    // the quickstart's material, preparation and shear (examples/quickstart), a shorter shear
    const std::string base =
        "[system]\nn = " + std::to_string(n) +
        "\n[preparation]\ndt = 1.4e-2\ncompaction_rate = 2e-3\nrelax_time = 200.0\n"
        "check_every = 500\n[shear]\ndt = 5e-3\nrate = 1e-4\ngamma_max = " +
        std::to_string(gamma) +
        "\n[snapshots]\nstrains = [0.0]\n[branches]\nkinds = []\n"
        "[output]\ncheckpoint_minutes = 0\n";
    const std::string events = "[events]\nevery = " + std::to_string(every) +
                               "\ndrop_relative = 0.01\nke_factor = 10\nz_levels = [3.0, 3.5]\n";
    const fs::path root = fs::temp_directory_path() / "grainfork-bench-events";
    fs::remove_all(root);
    gf::RunOptions quiet;
    quiet.quiet = true;
    const gf::RunConfig off = gf::RunConfig::from_string(base, "off");
    if (gf::prepare_run(off, root / "prepared", quiet) != gf::RunStatus::Ok) return 1;
    const double load_start = loadavg();
    nlohmann::ordered_json runs = nlohmann::ordered_json::array();
    std::vector<double> t_off, t_on;
    std::string hash_off;
    for (unsigned r = 0; r < repeats; ++r)
        for (const bool on : {false, true}) {
            const fs::path dir = root / (on ? "on" : "off");
            fs::remove_all(dir);
            fs::copy(root / "prepared", dir, fs::copy_options::recursive);
            const gf::RunConfig c = gf::RunConfig::from_string(base + (on ? events : ""), "c");
            gf::write_text_atomic(dir / "config.toml", c.to_toml());
            const auto t0 = std::chrono::steady_clock::now();
            if (gf::shear_run(dir, false, quiet) != gf::RunStatus::Ok) return 1;
            const double s =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            const std::string hash = gf::Manifest::read(dir).final_hash;
            if (!on) hash_off = hash;
            if (hash != hash_off) {
                std::fprintf(stderr, "grainfork_bench_events: the detectors changed the state\n");
                return 1;
            }
            (on ? t_on : t_off).push_back(s);
            std::uint64_t events_found = 0;
            if (on) {
                const std::string csv = gf::read_text(dir / "events.csv");
                events_found =
                    static_cast<std::uint64_t>(std::count(csv.begin(), csv.end(), '\n')) - 1;
            }
            runs.push_back({{"detectors", on},
                            {"seconds", s},
                            {"final_hash", hash},
                            {"events", events_found}});
        }
    char date[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    nlohmann::ordered_json out{
        {"date", date},
        {"machine", {{"loadavg_at_start", load_start}, {"loadavg_at_end", loadavg()}}},
        {"n", n},
        {"gamma", gamma},
        {"every", every},
        {"repeats", repeats},
        {"runs", runs},
        {"median_seconds_off", median(t_off)},
        {"median_seconds_on", median(t_on)},
        {"ratio_on_off", median(t_on) / median(t_off)},
        {"target_ratio_max", 1.05}};
    fs::remove_all(root);
    if (json_out.empty())
        std::printf("%s\n", out.dump(2).c_str());
    else
        gf::write_text_atomic(json_out, out.dump(2) + "\n");
    std::fprintf(stderr, "detectors on / off: %.4f (median %.3f s / %.3f s)\n",
                 median(t_on) / median(t_off), median(t_on), median(t_off));
    return 0;
}
