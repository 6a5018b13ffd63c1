#pragma once
#include <filesystem>
#include <string>

namespace grainfork {

/// Throws the error for a failed system call on `path`: "<path>: <what> (<strerror>)".
/// A path that cannot be used at all (missing, not a directory, a directory, no permission,
/// a read-only file system, a name too long) is bad input, grainfork::Error (exit 2); any
/// other failure (ENOSPC, EDQUOT, EIO, EFBIG, ...) happened to data on its way to or from the
/// disk and is grainfork::IoError (exit 1).
[[noreturn]] void throw_file_error(const std::filesystem::path& path, const std::string& what,
                                   int err);

/// True for the errno values throw_file_error reports as bad input.
bool is_unusable_path_errno(int err);

}  // namespace grainfork
