#pragma once
#include <cstdint>
#include <filesystem>
#include <span>
#include <string_view>
#include <vector>

namespace grainfork {

/// A file written so that its final name only ever holds a complete file: the data go to a
/// temporary file in the same directory (".<name>.tmp.<pid>.<n>"); commit() fsyncs it, renames
/// it over `path` and fsyncs the directory so the rename survives a crash. Destroyed without
/// commit() (an exception on the way), it removes the temporary file and `path` keeps its
/// previous content. Every failure (ENOSPC, EIO, EFBIG, a missing or read-only directory)
/// throws through throw_file_error (io/FileError.hpp), naming `path` and the cause. The file
/// gets mode 0666 & ~umask, like an ordinary new file.
class AtomicFileWriter {
  public:
    explicit AtomicFileWriter(std::filesystem::path path);
    ~AtomicFileWriter();
    AtomicFileWriter(const AtomicFileWriter&) = delete;
    AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

    void write(std::span<const std::uint8_t> bytes);
    void commit();
    const std::filesystem::path& path() const { return path_; }

  private:
    [[noreturn]] void fail(const char* what, int err);
    std::filesystem::path path_, tmp_;
    int fd_ = -1;
};

/// The whole file at once through an AtomicFileWriter.
void write_file_atomic(const std::filesystem::path& path, std::span<const std::uint8_t> bytes);
void write_file_atomic(const std::filesystem::path& path, std::string_view text);

/// fsync of a directory (after a rename into it); file systems that cannot (EINVAL) are let be.
void sync_directory(const std::filesystem::path& dir);

/// Reads a whole file; the error (throw_file_error) names the file if it is missing, a
/// directory or unreadable.
std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path);

}  // namespace grainfork
