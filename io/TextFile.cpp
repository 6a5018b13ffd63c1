#include "io/TextFile.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "engine/Error.hpp"

namespace grainfork {

namespace {
std::atomic<unsigned> g_counter{0};

[[noreturn]] void fail(const std::filesystem::path& file, const char* what, int err) {
    throw Error(file.string() + ": " + what + ": " + std::strerror(err));
}
}  // namespace

void write_text_atomic(const std::filesystem::path& file, std::string_view content) {
    const std::filesystem::path dir = file.has_parent_path() ? file.parent_path() : ".";
    const std::filesystem::path tmp =
        dir / ("." + file.filename().string() + ".tmp." + std::to_string(::getpid()) + "." +
               std::to_string(g_counter++));
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) fail(file, "cannot create temporary file", errno);
    const char* p = content.data();
    std::size_t left = content.size();
    while (left > 0) {
        const ssize_t w = ::write(fd, p, left);
        if (w < 0) {
            if (errno == EINTR) continue;
            const int err = errno;
            ::close(fd);
            ::unlink(tmp.c_str());
            fail(file, "write failed", err);
        }
        p += w;
        left -= static_cast<std::size_t>(w);
    }
    if (::fsync(fd) != 0 || ::close(fd) != 0) {
        const int err = errno;
        ::unlink(tmp.c_str());
        fail(file, "fsync/close failed", err);
    }
    if (::rename(tmp.c_str(), file.c_str()) != 0) {
        const int err = errno;
        ::unlink(tmp.c_str());
        fail(file, "rename failed", err);
    }
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
}

std::string read_text(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw Error(file.string() + ": cannot open for reading");
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad()) throw Error(file.string() + ": read error");
    return ss.str();
}

}  // namespace grainfork
