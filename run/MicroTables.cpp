#include "run/MicroTables.hpp"

#include <cmath>
#include <cstdio>
#include <set>
#include <string>

#include "engine/Error.hpp"
#include "engine/Micro.hpp"
#include "io/MicroExport.hpp"
#include "io/TextFile.hpp"
#include "run/RunDirectory.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

namespace fs = std::filesystem;

void write_micro_tables(const fs::path& dir, const std::vector<double>& map_strains) {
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
        std::size_t sliding = 0;
        double fn = 0.0;
        for (const ContactField& c : f.contacts) {
            sliding += c.sliding ? 1 : 0;
            fn += c.fn;
        }
        const bool map = maps.count(k) > 0;
        const std::string stem = fs::path(e.file).stem().string();
        char buf[512];
        std::snprintf(buf, sizeof buf, "%s,%.17g,%.17g,%zu,%zu,%zu,%.17g,%.17g,%.17g,%.17g,%d\n",
                      stem.c_str(), s.strain, s.time, s.particles.size(), f.contacts.size(),
                      sliding,
                      f.contacts.empty() ? 0.0 : fn / static_cast<double>(f.contacts.size()),
                      s.box.lx, s.box.ly, s.box.xy, map ? 1 : 0);
        frames += buf;
        if (map) write_micro_export(out / (stem + ".csv"), ExportFormat::Csv, {&s, &f}, all);
    }
    write_text_atomic(out / "frames.csv", frames);
}

}  // namespace grainfork
