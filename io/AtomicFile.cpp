#include "io/AtomicFile.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <string>

#include "engine/Error.hpp"
#include "io/FileError.hpp"

namespace grainfork {

namespace {

/// Closes a descriptor on scope exit.
struct Fd {
    int fd = -1;
    ~Fd() {
        if (fd >= 0) ::close(fd);
    }
};

}  // namespace

void sync_directory(const std::filesystem::path& dir) {
    const std::filesystem::path d = dir.empty() ? "." : dir;
    Fd f;
    f.fd = ::open(d.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (f.fd < 0) throw_file_error(d, "cannot open directory to sync it", errno);
    // Some file systems cannot fsync a directory (EINVAL); the rename itself has happened.
    if (::fsync(f.fd) != 0 && errno != EINVAL) throw_file_error(d, "cannot sync directory", errno);
}

AtomicFileWriter::AtomicFileWriter(std::filesystem::path path) : path_(std::move(path)) {
    static std::atomic<unsigned> counter{0};
    const std::string name = path_.filename().string();
    if (name.empty() || name == "." || name == "..")
        throw Error(path_.string() + ": not a file name");
    tmp_ = path_.parent_path() / ("." + name + ".tmp." + std::to_string(::getpid()) + "." +
                                  std::to_string(counter.fetch_add(1)));
    fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ < 0) throw_file_error(path_, "cannot create file", errno);
}

AtomicFileWriter::~AtomicFileWriter() {
    if (fd_ >= 0) {
        ::close(fd_);
        ::unlink(tmp_.c_str());
    }
}

void AtomicFileWriter::fail(const char* what, int err) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    ::unlink(tmp_.c_str());
    throw_file_error(path_, what, err);
}

void AtomicFileWriter::write(std::span<const std::uint8_t> bytes) {
    if (fd_ < 0) throw Error(path_.string() + ": write after commit");
    const std::uint8_t* p = bytes.data();
    std::size_t left = bytes.size();
    while (left > 0) {
        const ssize_t w = ::write(fd_, p, left);
        if (w < 0) {
            if (errno == EINTR) continue;
            fail("write failed", errno);
        }
        if (w == 0) fail("write failed", EIO);
        p += w;
        left -= static_cast<std::size_t>(w);
    }
}

void AtomicFileWriter::commit() {
    if (fd_ < 0) throw Error(path_.string() + ": committed twice");
    if (::fsync(fd_) != 0) fail("fsync failed", errno);
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) {  // NFS and some others report delayed write errors only here
        const int err = errno;
        ::unlink(tmp_.c_str());
        throw_file_error(path_, "close failed", err);
    }
    if (::rename(tmp_.c_str(), path_.c_str()) != 0) {
        const int err = errno;
        ::unlink(tmp_.c_str());
        throw_file_error(path_, "cannot rename the temporary file into place", err);
    }
    sync_directory(path_.parent_path());
}

void write_file_atomic(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
    AtomicFileWriter w(path);
    w.write(bytes);
    w.commit();
}

void write_file_atomic(const std::filesystem::path& path, std::string_view text) {
    write_file_atomic(path, std::span<const std::uint8_t>(
                                reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path) {
    Fd f;
    f.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (f.fd < 0) throw_file_error(path, "cannot open", errno);
    struct stat st {};
    if (::fstat(f.fd, &st) != 0) throw_file_error(path, "cannot stat", errno);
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
                throw_file_error(path, "read failed", errno);
            }
            out.resize(old + static_cast<std::size_t>(r));
            if (r == 0) break;
            continue;
        }
        const ssize_t r = ::read(f.fd, buf, sizeof buf);
        if (r < 0) {
            if (errno == EINTR) continue;
            throw_file_error(path, "read failed", errno);
        }
        if (r == 0) break;
        out.insert(out.end(), buf, buf + r);
    }
    return out;
}

}  // namespace grainfork
