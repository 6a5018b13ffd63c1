#pragma once
// The micro-mechanical tables of a run directory that `grainfork plot DIR --micro` draws
// (docs/micro.md, "Figures").
#include <filesystem>
#include <string>
#include <vector>

namespace grainfork {

/// The strains whose nearest snapshots get full tables by default: the paper's force-chain and
/// coordination maps (γ = 0, 0.15, 0.3).
inline const std::vector<double> kMicroMapStrains = {0.0, 0.15, 0.3};

/// Writes DIR/analysis/micro/: `frames.csv` (one row per shear snapshot: file, strain, time,
/// grains, contacts, sliding, mean_fn, lx, ly, xy, map = 1 for the snapshots nearest each of
/// `map_strains`), and for those the export tables `<stem>.csv` (grains) and
/// `<stem>_contacts.csv`; then `relaxation/` (replaced as a whole) with the frames the
/// relaxation of one snapshot saved (write_relaxation_tables). Each file atomically.
/// grainfork::Error if the run has no snapshot. Returns one line for the log about the
/// relaxation frames: which were tabulated, or why there are none.
std::string write_micro_tables(const std::filesystem::path& dir,
                               const std::vector<double>& map_strains = kMicroMapStrains);

/// DIR/analysis/micro/relaxation/ (removed first): the frames of the relaxation branch of the
/// snapshot at `[micro] relaxation_strain` (default: the largest snapshot strain whose
/// relaxation saved frames) as `frames.csv` (file, snapshot, strain, t_asked_tN, t_tN, time,
/// step, grains, contacts, sliding, mean_fn, lx, ly, xy, u_rms, u_max; one row per frame) and
/// per frame `t_<k>.csv` (grains, with ux, uy the non-affine displacement cumulated from the
/// branch's start state through the preceding frames, and d2min over that span against the
/// start's contacts) and `t_<k>_contacts.csv`. Each frame is checked against the state hash
/// its result.json records. Returns the log line (as write_micro_tables); nothing is written
/// when there are no frames.
std::string write_relaxation_tables(const std::filesystem::path& dir);

}  // namespace grainfork
