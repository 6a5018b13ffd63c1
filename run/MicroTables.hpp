#pragma once
// The micro-mechanical tables of a run directory that `grainfork plot DIR --micro` draws
// (docs/micro.md, "Figures").
#include <filesystem>
#include <vector>

namespace grainfork {

/// The strains whose nearest snapshots get full tables by default: the paper's force-chain and
/// coordination maps (γ = 0, 0.15, 0.3).
inline const std::vector<double> kMicroMapStrains = {0.0, 0.15, 0.3};

/// Writes DIR/analysis/micro/: `frames.csv` (one row per shear snapshot: file, strain, time,
/// grains, contacts, sliding, mean_fn, lx, ly, xy, map = 1 for the snapshots nearest each of
/// `map_strains`), and for those the export tables `<stem>.csv` (grains) and
/// `<stem>_contacts.csv`. Each file atomically. grainfork::Error if the run has no snapshot.
void write_micro_tables(const std::filesystem::path& dir,
                        const std::vector<double>& map_strains = kMicroMapStrains);

}  // namespace grainfork
