#pragma once
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace grainfork {

/// Layout of a run directory (docs/run-directory.md):
///   config.toml        resolved configuration (every default filled in)
///   manifest.json      what the run holds: prepared state, snapshots (strain, step, hash, size),
///                      shear status and the latest checkpoint
///   thermo.csv         thermo table of every stage (column `stage`)
///   prepared.gfsnap    state at the end of the preparation
///   checkpoint.gfsnap  latest resume point written between snapshots (may be absent)
///   snapshots/         NN_gamma_<strain>.gfsnap at each snapshot strain, NN = event index
///   branches/          tests forked from snapshots
///   analysis/          tables and figures
namespace layout {
inline constexpr const char* kConfig = "config.toml";
inline constexpr const char* kManifest = "manifest.json";
inline constexpr const char* kThermo = "thermo.csv";
inline constexpr const char* kPrepared = "prepared.gfsnap";
inline constexpr const char* kCheckpoint = "checkpoint.gfsnap";
inline constexpr const char* kSnapshots = "snapshots";
inline constexpr const char* kBranches = "branches";
inline constexpr const char* kAnalysis = "analysis";
/// Relative path of snapshot `index` taken at target strain `target`.
std::string snapshot_file(std::size_t index, double target);
}  // namespace layout

/// The run directory holding a snapshot file (…/RUN/snapshots/x.gfsnap or …/RUN/x.gfsnap: the
/// nearest of the two with config.toml and manifest.json), absolute and normalised.
std::optional<std::filesystem::path> run_dir_of(const std::filesystem::path& snapshot_file);

struct SnapshotEntry {
    std::size_t index = 0;
    double target_strain = 0.0;
    double strain = 0.0;
    std::uint64_t step = 0;
    double time = 0.0;
    std::string file;  ///< relative to the run directory
    std::string state_hash;
    std::uint64_t bytes = 0;
};

/// manifest.json, rewritten atomically after every change.
struct Manifest {
    int format_version = 1;
    std::string config_hash;
    std::string prepared_hash;
    std::uint64_t prepared_step = 0;
    std::vector<SnapshotEntry> snapshots;
    std::string shear_status =
        "not started";  ///< not started | running | interrupted | complete | failed
    std::string checkpoint_hash;
    std::uint64_t checkpoint_step = 0;
    std::string final_hash;  ///< state hash at the end of the shear
    std::string message;     ///< failure message, if any

    static Manifest read(const std::filesystem::path& dir);
    void write(const std::filesystem::path& dir) const;
    /// Inserts or replaces the entry with the same index, keeping entries sorted by index.
    void put(const SnapshotEntry& e);
};

}  // namespace grainfork
