#pragma once
#include <cstdint>
#include <filesystem>
#include <span>
#include <string_view>
#include <vector>

namespace grainfork {

/// Writes `bytes` to `path` so that the final name only ever holds a complete file: the data go
/// to a temporary file in the same directory (".<name>.tmp.<pid>.<n>"), which is fsync'ed,
/// renamed over `path`, and the directory is fsync'ed so the rename survives a crash. On any
/// failure (ENOSPC, EIO, EFBIG, a missing or read-only directory) the temporary file is removed,
/// `path` keeps its previous content, and grainfork::Error names `path` and the cause. The file
/// gets mode 0666 & ~umask, like an ordinary new file.
void write_file_atomic(const std::filesystem::path& path, std::span<const std::uint8_t> bytes);
void write_file_atomic(const std::filesystem::path& path, std::string_view text);

/// Reads a whole file; grainfork::Error names the file if it is missing, a directory or
/// unreadable.
std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path);

}  // namespace grainfork
