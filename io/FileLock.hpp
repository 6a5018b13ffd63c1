#pragma once
#include <chrono>
#include <filesystem>

namespace grainfork {

/// An exclusive flock(2) on `file` (created if missing, mode 0644). Returns the descriptor
/// (close-on-exec; the lock lasts until every descriptor of it is closed, also by a killed
/// process's exit), or -1 if another process still holds it after `wait` (polled every 20 ms:
/// a process just killed releases its locks only once it has finished exiting).
int try_lock_file(const std::filesystem::path& file,
                  std::chrono::milliseconds wait = std::chrono::milliseconds(0));

/// True if a process holds the lock on `file` (an absent file is not locked).
bool file_locked(const std::filesystem::path& file);

}  // namespace grainfork
