// grainfork analyze DIR... [--out ADIR] [--plot] | grainfork plot DIR|ADIR (docs/analysis.md).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "analysis/EnsembleAnalysis.hpp"
#include "analysis/Plot.hpp"
#include "analysis/RunAnalysis.hpp"
#include "cli/Command.hpp"
#include "engine/Error.hpp"

namespace grainfork::cli {

namespace {

namespace fs = std::filesystem;

// One line per run on stdout: what was fitted and what was not.
void report(const analysis::RunAnalysis& a) {
    std::string fits;  // "G 19, K 19, ..., relaxation: P 19, tau 19" from the tables' "<q>_ok"
    for (const auto& t : a.tables) {
        std::string part;
        for (const auto& [name, v] : t.result.summary)
            if (name.size() > 3 && name.compare(name.size() - 3, 3, "_ok") == 0)
                part += (part.empty() ? "" : ", ") + name.substr(0, name.size() - 3) + " " +
                        std::to_string(std::get<std::uint64_t>(v));
        if (!part.empty()) fits += (fits.empty() ? "" : "; ") + t.table->name + ": " + part;
    }
    const auto& f = a.features;
    std::printf("%s: %zu snapshots; fits %s; ", a.dir.string().c_str(), a.snapshots.size(),
                fits.c_str());
    if (f.stationary_status == analysis::Status::ok)
        std::printf("stationary mu %.4g, I %.3g\n", f.stationary_mu, a.inertial_number);
    else
        std::printf("no stationary mu (%s)\n", f.stationary_reason.c_str());
    for (const auto& n : a.notes) std::printf("  note: %s\n", n.c_str());
}

}  // namespace

void register_analyze(CLI::App& app) {
    struct Opt {
        std::vector<std::string> dirs;
        std::string out;
        bool plot = false;
    };
    auto o = std::make_shared<Opt>();
    CLI::App* cmd = app.add_subcommand(
        "analyze",
        "fit moduli, relaxations and shear-curve features of run directories into DIR/analysis/ "
        "(moduli.csv, relaxation.csv, summary.json); with --out, ensemble statistics over the "
        "runs and a mu(I) fit into ADIR");
    cmd->add_option("DIR", o->dirs, "run directories")->required()->check(CLI::ExistingDirectory);
    cmd->add_option("--out", o->out,
                    "ensemble directory for statistics over the runs (required for several DIRs)");
    cmd->add_flag("--plot", o->plot, "also draw the figures (as `grainfork plot`)");
    cmd->callback([o] {
        if (o->dirs.size() > 1 && o->out.empty())
            throw Error("analyze: several run directories need --out ADIR for the ensemble tables");
        if (o->out.empty()) {
            const analysis::RunAnalysis a = analysis::analyze_run(o->dirs.front());
            report(a);
            std::printf("tables in %s\n",
                        (fs::path(o->dirs.front()) / "analysis").string().c_str());
            if (o->plot) analysis::plot(o->dirs.front());
        } else {
            std::vector<fs::path> dirs(o->dirs.begin(), o->dirs.end());
            const analysis::EnsembleAnalysis e = analysis::analyze_ensemble(dirs, o->out);
            for (const auto& a : e.runs) report(a);
            std::printf("%zu runs in %zu loading conditions; mu(I): %s%s\n", e.runs.size(),
                        e.conditions.size(), analysis::to_string(e.mu_of_i.status),
                        e.mu_of_i.ok() ? "" : (" (" + e.mu_of_i.reason + ")").c_str());
            if (e.mu_of_i.ok())
                std::printf("  mu_1 = %.4g +- %.2g, mu_2 = %.4g +- %.2g, I_0 = %.4g +- %.2g\n",
                            e.mu_of_i.mu_1, e.mu_of_i.mu_1_err, e.mu_of_i.mu_2, e.mu_of_i.mu_2_err,
                            e.mu_of_i.i_0, e.mu_of_i.i_0_err);
            for (const auto& n : e.notes) std::printf("  note: %s\n", n.c_str());
            std::printf("ensemble tables in %s\n", o->out.c_str());
            if (o->plot) {
                for (const auto& d : dirs) analysis::plot(d);
                analysis::plot(o->out);
            }
        }
        set_exit(kOk);
    });
}

void register_plot(CLI::App& app) {
    auto dir = std::make_shared<std::string>();
    auto micro = std::make_shared<bool>(false);
    CLI::App* cmd = app.add_subcommand(
        "plot",
        "draw the figures (PNG and PDF) of an analysed run directory into DIR/analysis/figures/, "
        "or of an ensemble directory into ADIR/figures/ (needs /usr/bin/python3 with matplotlib)");
    cmd->add_option("DIR", *dir, "run directory or ensemble directory")
        ->required()
        ->check(CLI::ExistingDirectory);
    cmd->add_flag("--micro", *micro,
                  "the micro-mechanical figures of a run instead (force chains, coordination "
                  "maps, force distribution, sliding fraction, and the force chains and "
                  "non-affine displacement of a relaxation's frames; docs/micro.md)");
    cmd->callback([dir, micro] {
        const fs::path d = *dir;
        if (*micro) {
            plot_micro(d);
            set_exit(kOk);
            return;
        }
        // A run that was never analysed is analysed first: the figures are drawn from the tables.
        if (!fs::exists(d / "ensemble.json") && !fs::exists(d / "analysis" / "summary.json") &&
            fs::exists(d / "manifest.json")) {
            std::fprintf(stderr, "grainfork plot: %s has no analysis yet: analysing it first\n",
                         d.string().c_str());
            report(analysis::analyze_run(d));
        }
        analysis::plot(d);
        set_exit(kOk);
    });
}

}  // namespace grainfork::cli
