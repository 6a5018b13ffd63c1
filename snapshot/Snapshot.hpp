#pragma once
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "engine/Error.hpp"
#include "engine/State.hpp"
#include "snapshot/StateHash.hpp"

namespace grainfork {

/// The newest schema version this grainfork reads and writes; readers accept files with a
/// version <= their own (docs/snapshot-format.md §4 says when it is bumped). 2: the grains'
/// rotation angle (particles.theta), which a version-1 reader would drop.
inline constexpr std::uint32_t kSchemaVersion = 2;
/// The version a state is written with: 2 if it tracks the rotation angle, else 1 (a state
/// read from a version-1 file is written back as one, byte for byte).
std::uint32_t schema_version_of(const State& state);

/// Where a snapshot came from. Not part of the state hash.
struct Provenance {
    std::string version;      ///< grainfork version that wrote it
    std::string git_commit;   ///< commit of that build
    std::string compiler;     ///< e.g. "GNU 12.2.0"
    std::string flags;        ///< optimisation and floating-point flags of that build
    std::string created_utc;  ///< ISO 8601 UTC time of writing, "2024-05-01T12:00:00Z"
    std::string parent_hash;  ///< state hash of the snapshot the run started from ("" if none)
    std::string config_hash;  ///< hash of the run's config ("" if none)
    std::string note;         ///< free text
    bool operator==(const Provenance&) const = default;
};

/// This build's identity (grainfork/BuildInfo.hpp) and the current time; hashes and note empty.
Provenance current_provenance();

struct Snapshot {
    State state;
    Provenance provenance;
    std::uint32_t schema_version = kSchemaVersion;  ///< version of the file it was read from
    /// state_hash(state) as the reader verified it against the file (empty if not read)
    std::string read_hash;
};

/// Knobs of the encoder (the defaults are what save_snapshot uses).
struct EncodeOptions {
    int zstd_level = 1;   ///< zstd compression level; the benchmark picks the default
    bool shuffle = true;  ///< byte-shuffled columns; false writes them plain (for comparison)
};

/// The snapshot file bytes of `state`: magic, header, one zstd frame (content checksum on)
/// holding a flat Cap'n Proto message (docs/snapshot-format.md). Throws grainfork::Error if the
/// state is structurally inconsistent (array lengths differ, duplicate ids, contacts unsorted
/// or naming absent grains), which a reader would refuse.
std::vector<std::uint8_t> encode_snapshot(const State& state, const Provenance& provenance,
                                          const EncodeOptions& options = {});

/// Decodes snapshot bytes. Every problem (truncation, corruption, bad magic, a newer schema,
/// an inconsistent state) throws grainfork::Error("<name_for_errors>: <what is wrong>"); a
/// decoded state is exactly the one written (its stored state hash is re-checked).
Snapshot decode_snapshot(std::span<const std::uint8_t> bytes, const std::string& name_for_errors);

/// encode_snapshot + write_file_atomic: the file under `path` is always complete.
void save_snapshot(const std::filesystem::path& path, const State& state,
                   const Provenance& provenance);

/// Reads and decodes `path`; errors name the file.
Snapshot load_snapshot(const std::filesystem::path& path);

/// True if `bytes` start with the snapshot magic (a quick sniff, no validation).
bool has_snapshot_magic(std::span<const std::uint8_t> bytes);

/// The unframed flat Cap'n Proto message of a snapshot (what the zstd frame of a file holds),
/// for the fuzzer's seed corpus and for tests that edit messages.
std::vector<std::uint8_t> encode_snapshot_message(const State& state, const Provenance& provenance);

/// Frames an already-built flat Cap'n Proto message (whole words) as a snapshot file with the
/// given header version: the container layer of encode_snapshot, exposed for the fuzzer and
/// for tests that need files with other versions or hand-made messages.
std::vector<std::uint8_t> frame_snapshot_message(std::span<const std::uint8_t> message,
                                                 std::uint32_t schema_version, int zstd_level = 1);

}  // namespace grainfork
