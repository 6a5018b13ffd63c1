#pragma once
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace grainfork {

/// Name of the manifest member of an archive (always the first member). Reserved: a file of
/// this name at the top of a run directory is not packed (the archive's own manifest replaces
/// it) and is not unpacked.
inline constexpr const char* kArchiveManifestName = "ARCHIVE-MANIFEST.json";

/// What the manifest records for a member that is a grainfork snapshot.
struct ArchiveSnapshotInfo {
    std::string state_hash;
    std::uint64_t step = 0;
    std::uint64_t n = 0;
    bool operator==(const ArchiveSnapshotInfo&) const = default;
};

struct ArchiveMember {
    std::string path;  ///< relative, '/'-separated, no "." or ".." components
    std::uint64_t size = 0;
    std::string sha256;  ///< lowercase hex of the member's bytes
    std::optional<ArchiveSnapshotInfo> snapshot;
    bool operator==(const ArchiveMember&) const = default;
};

/// The content of ARCHIVE-MANIFEST.json (docs/snapshot-format.md §6).
struct ArchiveManifest {
    std::uint32_t format_version = 1;
    std::string created_utc;
    std::string grainfork_version;
    std::string git_commit;
    std::vector<ArchiveMember> members;  ///< sorted by path
};

/// Parses the text of an ARCHIVE-MANIFEST.json; grainfork::Error says what is wrong (without
/// a file name: the caller adds it).
ArchiveManifest parse_archive_manifest(const std::string& text);
/// The manifest as the JSON text pack_archive writes.
std::string format_archive_manifest(const ArchiveManifest& m);

/// Packs every regular file under `dir` (recursively, sorted by path) into `file`, a POSIX tar
/// (pax where ustar cannot hold a name) that is zstd-compressed if `file` ends in ".tar.zst"
/// and plain if it ends in ".tar". The manifest comes first. Written atomically (temporary
/// file, fsync, rename). Symbolic links and special files are refused, as is a snapshot member
/// that does not decode. `file` itself is skipped if it lies inside `dir`.
ArchiveManifest pack_archive(const std::filesystem::path& dir, const std::filesystem::path& file);

/// The manifest of `file` (read from the start of the archive, members are not checked).
ArchiveManifest list_archive(const std::filesystem::path& file);

/// What verify_archive found; ok() iff every list is empty.
struct ArchiveReport {
    std::vector<std::string> corrupted;  ///< size or SHA-256 differ from the manifest
    std::vector<std::string> missing;    ///< in the manifest, not in the archive
    std::vector<std::string> extra;      ///< in the archive, not in the manifest
    std::vector<std::string> problems;   ///< anything else (damaged container, bad manifest...)
    std::size_t checked = 0;             ///< members read and hashed
    bool ok() const {
        return corrupted.empty() && missing.empty() && extra.empty() && problems.empty();
    }
};

/// Reads every member of `file` and compares it with the manifest. Throws grainfork::Error only
/// if `file` cannot be opened at all; everything found inside is reported.
ArchiveReport verify_archive(const std::filesystem::path& file);

/// Unpacks `file` into the run directory `dir` (which must not exist or be empty): members are
/// extracted into a sibling temporary directory, checked against the manifest, and the
/// directory is renamed into place only if all is well, so `dir` never holds a partial or
/// corrupted run. Absolute paths, ".." components, links and special files are refused.
ArchiveManifest unpack_archive(const std::filesystem::path& file, const std::filesystem::path& dir);

}  // namespace grainfork
