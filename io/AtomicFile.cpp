#include "io/AtomicFile.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <string>

#include "engine/Error.hpp"

namespace grainfork {

namespace {

std::string describe(const std::filesystem::path& path, const std::string& what, int err) {
    return path.string() + ": " + what + " (" + std::strerror(err) + ")";
}

/// Closes a descriptor on scope exit unless released.
struct Fd {
    int fd = -1;
    ~Fd() {
        if (fd >= 0) ::close(fd);
    }
};

void fsync_directory(const std::filesystem::path& dir, const std::filesystem::path& for_errors) {
    const int d = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (d < 0) throw Error(describe(for_errors, "cannot open directory to sync the rename", errno));
    const int rc = ::fsync(d);
    const int err = errno;
    ::close(d);
    // Some file systems cannot fsync a directory (EINVAL); the rename itself has happened.
    if (rc != 0 && err != EINVAL) throw Error(describe(for_errors, "cannot sync directory", err));
}

}  // namespace

void write_file_atomic(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
    static std::atomic<unsigned> counter{0};
    const std::filesystem::path dir = path.parent_path();
    const std::string name = path.filename().string();
    if (name.empty() || name == "." || name == "..")
        throw Error(path.string() + ": not a file name");
    const std::filesystem::path tmp = dir / ("." + name + ".tmp." + std::to_string(::getpid()) +
                                             "." + std::to_string(counter.fetch_add(1)));

    Fd f;
    f.fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (f.fd < 0) throw Error(describe(path, "cannot create file", errno));
    auto fail = [&](const std::string& what, int err) {
        ::close(f.fd);
        f.fd = -1;
        ::unlink(tmp.c_str());
        throw Error(describe(path, what, err));
    };
    const std::uint8_t* p = bytes.data();
    std::size_t left = bytes.size();
    while (left > 0) {
        const ssize_t w = ::write(f.fd, p, left);
        if (w < 0) {
            if (errno == EINTR) continue;
            fail("write failed", errno);
        }
        if (w == 0) fail("write failed", EIO);
        p += w;
        left -= static_cast<std::size_t>(w);
    }
    if (::fsync(f.fd) != 0) fail("fsync failed", errno);
    const int fd = f.fd;
    f.fd = -1;
    if (::close(fd) != 0) {  // NFS and some others report delayed write errors only here
        const int err = errno;
        ::unlink(tmp.c_str());
        throw Error(describe(path, "close failed", err));
    }
    if (::rename(tmp.c_str(), path.c_str()) != 0) {
        const int err = errno;
        ::unlink(tmp.c_str());
        throw Error(describe(path, "cannot rename the temporary file into place", err));
    }
    fsync_directory(dir, path);
}

void write_file_atomic(const std::filesystem::path& path, std::string_view text) {
    write_file_atomic(path, std::span<const std::uint8_t>(
                                reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path) {
    Fd f;
    f.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (f.fd < 0) throw Error(describe(path, "cannot open", errno));
    struct stat st {};
    if (::fstat(f.fd, &st) != 0) throw Error(describe(path, "cannot stat", errno));
    if (S_ISDIR(st.st_mode)) throw Error(path.string() + ": is a directory, not a file");
    std::vector<std::uint8_t> out;
    if (S_ISREG(st.st_mode)) out.reserve(static_cast<std::size_t>(st.st_size));
    std::uint8_t buf[1 << 16];
    for (;;) {
        // Read straight into the vector when its size is known, else through the buffer.
        if (out.capacity() > out.size()) {
            const std::size_t old = out.size();
            out.resize(out.capacity());
            const ssize_t r = ::read(f.fd, out.data() + old, out.size() - old);
            if (r < 0) {
                out.resize(old);
                if (errno == EINTR) continue;
                throw Error(describe(path, "read failed", errno));
            }
            out.resize(old + static_cast<std::size_t>(r));
            if (r == 0) break;
            continue;
        }
        const ssize_t r = ::read(f.fd, buf, sizeof buf);
        if (r < 0) {
            if (errno == EINTR) continue;
            throw Error(describe(path, "read failed", errno));
        }
        if (r == 0) break;
        out.insert(out.end(), buf, buf + r);
    }
    return out;
}

}  // namespace grainfork
