#pragma once
#include <filesystem>
#include <string>
#include <string_view>

#include "io/AtomicFile.hpp"

namespace grainfork {

/// Text convenience over write_file_atomic (io/AtomicFile.hpp): the final name only ever holds
/// a complete file; errors name the file and the cause.
inline void write_text_atomic(const std::filesystem::path& file, std::string_view content) {
    write_file_atomic(file, content);
}

/// Whole file as a string; grainfork::Error naming the file if it cannot be read.
std::string read_text(const std::filesystem::path& file);

}  // namespace grainfork
