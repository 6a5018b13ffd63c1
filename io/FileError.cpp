#include "io/FileError.hpp"

#include <cerrno>
#include <cstring>

#include "engine/Error.hpp"

namespace grainfork {

bool is_unusable_path_errno(int err) {
    switch (err) {
        case ENOENT:
        case ENOTDIR:
        case EISDIR:
        case EACCES:
        case EPERM:
        case EROFS:
        case ENAMETOOLONG:
        case ELOOP:
        case EEXIST:
            return true;
        default:
            return false;
    }
}

void throw_file_error(const std::filesystem::path& path, const std::string& what, int err) {
    const std::string msg = path.string() + ": " + what + " (" + std::strerror(err) + ")";
    if (is_unusable_path_errno(err)) throw Error(msg);
    throw IoError(msg);
}

}  // namespace grainfork
