#include "branches/AtStrain.hpp"

#include <charconv>
#include <cmath>

#include "engine/Error.hpp"
#include "run/Replay.hpp"
#include "run/RunDirectory.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

namespace fs = std::filesystem;

AtStrainState state_at_strain(const fs::path& run_dir, double gamma, double skin,
                              const fs::path& out_dir) {
    require(std::isfinite(gamma) && gamma >= 0.0, "--at-strain", gamma, "finite and >= 0");
    const Manifest m = Manifest::read(run_dir);
    if (m.prepared_hash.empty())
        throw Error(run_dir.string() + ": the preparation has not finished (no prepared state)");
    AtStrainState out;
    out.source = layout::kPrepared;
    std::string source_hash = m.prepared_hash;
    for (const SnapshotEntry& e : m.snapshots)
        if (e.strain < gamma) {
            out.source = e.file;
            source_hash = e.state_hash;
        }
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, gamma, std::chars_format::scientific);
    out.stem = "at_gamma_" + std::string(buf, r.ptr);
    out.file = out_dir.empty()
                   ? std::string(layout::kBranches) + "/" + out.stem + "/state.gfsnap"
                   : (fs::absolute(out_dir) / (out.stem + ".gfsnap")).lexically_normal().string();
    const fs::path target = out_dir.empty() ? run_dir / out.file : fs::path(out.file);
    if (fs::exists(target)) {
        try {
            const Snapshot s = load_snapshot(target);
            if (s.provenance.parent_hash == source_hash && s.state.strain >= gamma) {
                out.state_hash = state_hash(s.state);
                out.step = s.state.step;
                out.strain = s.state.strain;
                out.reused = true;
                return out;
            }
        } catch (const Error&) {
            // damaged: made again below
        }
    }
    Snapshot start = load_snapshot(run_dir / out.source);
    if (state_hash(start.state) != source_hash)
        throw Error((run_dir / out.source).string() + ": state hash differs from manifest.json");
    ReplayTarget t;
    t.strain = gamma;
    ReplayOptions ro;
    ro.skin = skin;
    const State s = replay(std::move(start.state), t, &run_dir, ro);
    Provenance p = current_provenance();
    p.parent_hash = source_hash;
    p.config_hash = start.provenance.config_hash;
    p.note = "first shear state with strain >= " + std::string(buf, r.ptr) + ", replayed from " +
             out.source;
    fs::create_directories(target.parent_path());
    save_snapshot(target, s, p);
    out.state_hash = state_hash(s);
    out.step = s.step;
    out.strain = s.strain;
    return out;
}

}  // namespace grainfork
