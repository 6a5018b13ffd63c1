#pragma once
#include <filesystem>
#include <string>
#include <string_view>

namespace grainfork {

/// Writes `content` to `file` atomically: a temporary file in the same directory, fsync,
/// rename over the final name, fsync of the directory. On any failure (full disk, missing
/// directory, permissions) the temporary file is removed, the final name keeps its previous
/// content, and grainfork::Error names the file and the system error.
void write_text_atomic(const std::filesystem::path& file, std::string_view content);

/// Whole file as a string; grainfork::Error naming the file if it cannot be read.
std::string read_text(const std::filesystem::path& file);

}  // namespace grainfork
