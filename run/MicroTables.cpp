#include "run/MicroTables.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "engine/Error.hpp"
#include "engine/Micro.hpp"
#include "io/MicroExport.hpp"
#include "io/TextFile.hpp"
#include "kinds/KindRegistry.hpp"
#include "run/RunConfig.hpp"
#include "run/RunDirectory.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

namespace fs = std::filesystem;

namespace {

/// ",<grains>,<contacts>,<sliding>,<mean_fn>,<lx>,<ly>,<xy>": the cells every frame row has.
std::string frame_cells(const State& s, const MicroFields& f) {
    std::size_t sliding = 0;
    double fn = 0.0;
    for (const ContactField& c : f.contacts) {
        sliding += c.sliding ? 1 : 0;
        fn += c.fn;
    }
    char buf[256];
    std::snprintf(buf, sizeof buf, ",%zu,%zu,%zu,%.17g,%.17g,%.17g,%.17g", s.particles.size(),
                  f.contacts.size(), sliding,
                  f.contacts.empty() ? 0.0 : fn / static_cast<double>(f.contacts.size()), s.box.lx,
                  s.box.ly, s.box.xy);
    return buf;
}

// The job files of a branch (branches/BranchRunner.hpp job_files, a layer above this one).
constexpr const char* kRelaxation = "relaxation";
constexpr const char* kResult = "result.json";

}  // namespace

std::string write_relaxation_tables(const fs::path& dir) {
    const fs::path out = dir / layout::kAnalysis / "micro" / kRelaxation;
    fs::remove_all(out);
    const RunConfig c = RunConfig::from_file(dir / layout::kConfig);
    const Manifest m = Manifest::read(dir);
    const BranchKind& relax = find_kind(kRelaxation, "relaxation tables");
    // the chosen snapshot: [micro] relaxation_strain, else the largest strain with frames
    const SnapshotEntry* snap = nullptr;
    nlohmann::json result;
    fs::path job;
    for (auto e = m.snapshots.rbegin(); e != m.snapshots.rend() && !snap; ++e) {
        if (c.micro.relaxation_strain && e->target_strain != *c.micro.relaxation_strain) continue;
        job = dir / layout::kBranches / fs::path(e->file).stem() / kRelaxation;
        std::error_code ec;
        if (!fs::is_regular_file(job / kResult, ec)) continue;
        result = nlohmann::json::parse(read_text(job / kResult));
        if (result.value("status", "") == "ok" && result.contains("frames") &&
            !result["frames"].empty())
            snap = &*e;
    }
    if (!snap) {
        char buf[128];
        if (c.micro.relaxation_strain)
            std::snprintf(buf, sizeof buf, "the relaxation from [micro] relaxation_strain = %.6g",
                          *c.micro.relaxation_strain);
        return std::string("relaxation frames: none, so no relaxation maps (") +
               (c.micro.relaxation_strain ? buf : "no relaxation of the run") +
               " saved frames: [branches] frames, frame_kinds; docs/micro.md)";
    }
    const double t_n = c.t_N();
    // the branch's start state, then its frames: the cumulative field runs through all of them
    std::vector<State> seq{relax.start_state(load_snapshot(dir / snap->file).state,
                                             params_of(relax, c.branches.params))};
    std::vector<nlohmann::json> entries;
    for (const auto& f : result["frames"]) {
        const fs::path file = job / f.at("file").get<std::string>();
        seq.push_back(load_snapshot(file).state);
        if (state_hash(seq.back()) != f.at("state_hash").get<std::string>())
            throw Error(file.string() + ": not the state its result.json records (damaged?)");
        entries.push_back(f);
    }
    const std::vector<NonAffine> u = cumulative_nonaffine(seq);
    const MicroFields start_fields = micro_fields(seq.front());
    const FieldSelection all = select_fields({}, true, "");
    fs::create_directories(out);
    std::string table =
        "file,snapshot,strain,t_asked_tN,t_tN,time,step,grains,contacts,sliding,mean_fn,lx,ly,xy,"
        "u_rms,u_max\n";
    std::string times;
    const std::string stem = fs::path(snap->file).stem().string();
    for (std::size_t k = 1; k < seq.size(); ++k) {
        const State& s = seq[k];
        const nlohmann::json& e = entries[k - 1];
        const MicroFields f = micro_fields(s);
        const std::vector<double> d2 = d2_min(seq.front(), s, u[k], start_fields.contacts);
        const std::string name = fs::path(e.at("file").get<std::string>()).stem().string();
        write_micro_export(out / (name + ".csv"), ExportFormat::Csv, {&s, &f, &u[k], &d2}, all);
        double sum = 0.0, max = 0.0;
        for (std::size_t i = 0; i < u[k].ux.size(); ++i) {
            const double a = std::hypot(u[k].ux[i], u[k].uy[i]);
            sum += a * a;
            max = std::max(max, a);
        }
        const double asked = e.at("time_asked").get<double>(), time = e.at("time").get<double>();
        char buf[512];
        std::snprintf(buf, sizeof buf, "%s,%s,%.17g,%.17g,%.17g,%.17g,%llu", name.c_str(),
                      stem.c_str(), snap->strain, asked / t_n, time / t_n, time,
                      static_cast<unsigned long long>(e.at("step").get<std::uint64_t>()));
        std::string row = buf + frame_cells(s, f);
        std::snprintf(
            buf, sizeof buf, ",%.17g,%.17g\n",
            std::sqrt(sum / static_cast<double>(std::max<std::size_t>(u[k].ux.size(), 1))), max);
        table += row + buf;
        std::snprintf(buf, sizeof buf, "%s%.4g", times.empty() ? "" : ", ", asked / t_n);
        times += buf;
    }
    write_text_atomic(out / "frames.csv", table);
    char buf[128];
    std::snprintf(buf, sizeof buf, " (gamma = %.4g)", snap->strain);
    return "relaxation frames: " + std::to_string(seq.size() - 1) + " of " + stem + buf +
           " at t = " + times + " t_N, in " + out.string();
}

std::string write_micro_tables(const fs::path& dir, const std::vector<double>& map_strains) {
    const Manifest m = Manifest::read(dir);
    if (m.snapshots.empty())
        throw Error(dir.string() + ": manifest.json lists no snapshots (nothing to draw)");
    std::set<std::size_t> maps;  // the snapshot nearest each map strain
    for (double g : map_strains) {
        std::size_t best = 0;
        for (std::size_t k = 1; k < m.snapshots.size(); ++k)
            if (std::abs(m.snapshots[k].strain - g) < std::abs(m.snapshots[best].strain - g))
                best = k;
        maps.insert(best);
    }
    const fs::path out = dir / layout::kAnalysis / "micro";
    fs::create_directories(out);
    std::string frames = "file,strain,time,grains,contacts,sliding,mean_fn,lx,ly,xy,map\n";
    const FieldSelection all = select_fields({}, false, "");
    for (std::size_t k = 0; k < m.snapshots.size(); ++k) {
        const SnapshotEntry& e = m.snapshots[k];
        const State s = load_snapshot(dir / e.file).state;
        const MicroFields f = micro_fields(s);
        const bool map = maps.count(k) > 0;
        const std::string stem = fs::path(e.file).stem().string();
        char buf[256];
        std::snprintf(buf, sizeof buf, "%s,%.17g,%.17g", stem.c_str(), s.strain, s.time);
        frames += buf + frame_cells(s, f) + (map ? ",1\n" : ",0\n");
        if (map) write_micro_export(out / (stem + ".csv"), ExportFormat::Csv, {&s, &f}, all);
    }
    write_text_atomic(out / "frames.csv", frames);
    return write_relaxation_tables(dir);
}

}  // namespace grainfork
