#include "snapshot/Archive.hpp"

#include <archive.h>
#include <archive_entry.h>
#include <dlfcn.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <ctime>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>

#include "engine/Error.hpp"
#include "grainfork/BuildInfo.hpp"
#include "io/AtomicFile.hpp"
#include "io/FileError.hpp"
#include "io/Sha256.hpp"
#include "io/UtcTime.hpp"
#include "snapshot/Snapshot.hpp"

namespace grainfork {

namespace fs = std::filesystem;

namespace {

#include "snapshot/LibArchive.hpp"

constexpr const char* kFormatName = "grainfork-archive";
constexpr std::size_t kChunk = 1 << 20;

bool ends_with(const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() &&
           s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

enum class Compression { None, Zstd };

Compression compression_for(const fs::path& file) {
    const std::string name = file.filename().string();
    if (ends_with(name, ".tar.zst") || ends_with(name, ".tzst")) return Compression::Zstd;
    if (ends_with(name, ".tar")) return Compression::None;
    throw Error(file.string() + ": archive name must end in .tar or .tar.zst");
}

/// Why `path` (as stored in an archive) is unsafe to extract, or "" if it is fine.
std::string unsafe_path(const std::string& path) {
    if (path.empty()) return "empty path";
    if (path.front() == '/') return "absolute path";
    if (path.find('\\') != std::string::npos) return "backslash in path";
    std::size_t start = 0;
    while (start <= path.size()) {
        const std::size_t end = std::min(path.find('/', start), path.size());
        const std::string part = path.substr(start, end - start);
        if (part == "..") return "'..' component";
        if (part == "." || part.empty()) {
            if (end != path.size() || part == ".") return "empty or '.' component";
        }
        start = end + 1;
    }
    return "";
}

// --- libarchive handles ---------------------------------------------------------------------

struct ReadFree {
    void operator()(archive* a) const { archive_read_free(a); }
};
struct WriteFree {
    void operator()(archive* a) const { archive_write_free(a); }
};
struct EntryFree {
    void operator()(archive_entry* e) const { archive_entry_free(e); }
};
using Reader = std::unique_ptr<archive, ReadFree>;

std::string la_error(archive* a) {
    const char* s = archive_error_string(a);
    return s ? s : "unknown libarchive error";
}

Reader open_reader(const fs::path& file) {
    Reader a(archive_read_new());
    if (!a) throw std::bad_alloc();
    archive_read_support_filter_all(a.get());
    archive_read_support_format_tar(a.get());
    if (archive_read_open_filename(a.get(), file.c_str(), 1 << 16) != ARCHIVE_OK)
        throw Error(file.string() + ": cannot open archive (" + la_error(a.get()) + ")");
    return a;
}

/// Reads the current entry's data, passing each block to `sink(ptr, size)`. Returns "" or
/// the libarchive error.
template <class Sink>
std::string read_entry_data(archive* a, Sink sink) {
    for (;;) {
        const void* buf = nullptr;
        size_t size = 0;
        la_int64_t offset = 0;
        const int r = archive_read_data_block(a, &buf, &size, &offset);
        if (r == ARCHIVE_EOF) return "";
        if (r < ARCHIVE_WARN) return la_error(a);
        sink(static_cast<const std::uint8_t*>(buf), size);
    }
}

struct Scanned {
    std::uint64_t size = 0;
    std::string sha256;
};

/// Hashes a file from disk; `keep` receives its bytes if it looks like a snapshot.
Scanned scan_file(const fs::path& p, std::vector<std::uint8_t>* snapshot_bytes) {
    const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw_file_error(p, "cannot open", errno);
    Sha256 h;
    Scanned s;
    std::vector<std::uint8_t> buf(kChunk);
    bool first = true, is_snapshot = false;
    for (;;) {
        const ssize_t r = ::read(fd, buf.data(), buf.size());
        if (r < 0) {
            if (errno == EINTR) continue;
            const int err = errno;
            ::close(fd);
            throw_file_error(p, "read failed", err);
        }
        if (r == 0) break;
        const auto chunk = std::span<const std::uint8_t>(buf.data(), static_cast<std::size_t>(r));
        if (first) is_snapshot = snapshot_bytes && has_snapshot_magic(chunk);
        first = false;
        if (is_snapshot) snapshot_bytes->insert(snapshot_bytes->end(), chunk.begin(), chunk.end());
        h.update(chunk);
        s.size += static_cast<std::uint64_t>(r);
    }
    ::close(fd);
    s.sha256 = h.finish_hex();
    return s;
}

/// `check(ok, what)` throws the sink's error, or `what` with libarchive's message.
template <class Check>
void write_all(archive* a, const void* data, std::size_t n, const Check& check,
               const std::string& member) {
    const auto* p = static_cast<const std::uint8_t*>(data);
    while (n > 0) {
        const la_ssize_t w = archive_write_data(a, p, n);
        check(w > 0, "writing member " + member + " failed");
        p += w;
        n -= static_cast<std::size_t>(w);
    }
}

/// Removes a temporary file or directory on scope exit unless released.
struct TempPath {
    fs::path path;
    ~TempPath() {
        if (!path.empty()) {
            std::error_code ec;
            fs::remove_all(path, ec);
        }
    }
};

/// libarchive's output into an AtomicFileWriter (a C callback: errors are kept, not thrown).
struct ArchiveSink {
    AtomicFileWriter& file;
    std::exception_ptr error;
    static la_ssize_t write(archive* a, void* self, const void* buf, size_t n) {
        auto* s = static_cast<ArchiveSink*>(self);
        try {
            s->file.write(std::span<const std::uint8_t>(static_cast<const std::uint8_t*>(buf), n));
        } catch (...) {
            s->error = std::current_exception();
            archive_set_error(a, EIO, "write failed");
            return -1;
        }
        return static_cast<la_ssize_t>(n);
    }
};

std::string tmp_suffix() {
    static int counter = 0;
    return ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
}

}  // namespace

// ---------------------------------------------------------------------------------------------

std::string format_archive_manifest(const ArchiveManifest& m) {
    nlohmann::ordered_json j;
    j["format"] = kFormatName;
    j["format_version"] = m.format_version;
    j["created_utc"] = m.created_utc;
    j["grainfork_version"] = m.grainfork_version;
    j["git_commit"] = m.git_commit;
    nlohmann::ordered_json members = nlohmann::ordered_json::array();
    for (const ArchiveMember& a : m.members) {
        nlohmann::ordered_json e;
        e["path"] = a.path;
        e["size"] = a.size;
        e["sha256"] = a.sha256;
        if (a.snapshot) {
            e["snapshot"] = {{"state_hash", a.snapshot->state_hash},
                             {"step", a.snapshot->step},
                             {"n", a.snapshot->n}};
        }
        members.push_back(std::move(e));
    }
    j["members"] = std::move(members);
    return j.dump(2) + "\n";
}

ArchiveManifest parse_archive_manifest(const std::string& text) {
    ArchiveManifest m;
    try {
        const auto j = nlohmann::json::parse(text);
        if (j.value("format", std::string()) != kFormatName)
            throw Error(std::string("manifest: \"format\" is not \"") + kFormatName + "\"");
        m.format_version = j.at("format_version").get<std::uint32_t>();
        if (m.format_version > 1)
            throw Error("manifest format_version " + std::to_string(m.format_version) +
                        " is newer than this grainfork (supports <= 1)");
        m.created_utc = j.value("created_utc", std::string());
        m.grainfork_version = j.value("grainfork_version", std::string());
        m.git_commit = j.value("git_commit", std::string());
        for (const auto& e : j.at("members")) {
            ArchiveMember a;
            a.path = e.at("path").get<std::string>();
            a.size = e.at("size").get<std::uint64_t>();
            a.sha256 = e.at("sha256").get<std::string>();
            if (e.contains("snapshot")) {
                const auto& s = e.at("snapshot");
                a.snapshot = ArchiveSnapshotInfo{s.at("state_hash").get<std::string>(),
                                                 s.at("step").get<std::uint64_t>(),
                                                 s.at("n").get<std::uint64_t>()};
            }
            m.members.push_back(std::move(a));
        }
    } catch (const nlohmann::json::exception& e) {
        throw Error(std::string("manifest is not valid: ") + e.what());
    }
    return m;
}

ArchiveManifest pack_archive(const fs::path& dir, const fs::path& file) {
    const Compression compression = compression_for(file);
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) throw Error(dir.string() + ": not a directory");

    // Which files, in a deterministic order.
    const fs::path out_abs = fs::weakly_canonical(fs::absolute(file), ec);
    std::vector<std::pair<std::string, fs::path>> files;  // (member path, disk path)
    for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator();
         ++it) {
        const fs::path& p = it->path();
        const std::string rel = fs::relative(p, dir).generic_string();
        const fs::file_status st = it->symlink_status();
        if (fs::is_directory(st)) continue;
        if (fs::is_symlink(st))
            throw Error(p.string() + ": symbolic links cannot be archived (copy the file instead)");
        if (!fs::is_regular_file(st)) throw Error(p.string() + ": not a regular file");
        if (rel == kArchiveManifestName) continue;
        if (fs::weakly_canonical(fs::absolute(p), ec) == out_abs) continue;
        if (const std::string why = unsafe_path(rel); !why.empty())
            throw Error(p.string() + ": cannot archive this path (" + why + ")");
        files.emplace_back(rel, p);
    }
    std::sort(files.begin(), files.end());

    ArchiveManifest manifest;
    manifest.created_utc = utc_timestamp();
    manifest.grainfork_version = build::kVersion;
    manifest.git_commit = build::kGitCommit;
    for (const auto& [rel, p] : files) {
        std::vector<std::uint8_t> snap;
        const Scanned s = scan_file(p, &snap);
        ArchiveMember a{rel, s.size, s.sha256, std::nullopt};
        if (!snap.empty()) {  // a snapshot: record what it holds (and refuse a damaged one)
            const Snapshot d = decode_snapshot(snap, p.string());
            a.snapshot = ArchiveSnapshotInfo{state_hash(d.state), d.state.step,
                                             static_cast<std::uint64_t>(d.state.particles.size())};
        }
        manifest.members.push_back(std::move(a));
    }
    const std::string manifest_text = format_archive_manifest(manifest);

    AtomicFileWriter out(file);
    {
        ArchiveSink sink{out, nullptr};
        std::unique_ptr<archive, WriteFree> a(archive_write_new());
        if (!a) throw std::bad_alloc();
        archive_write_set_format_pax_restricted(a.get());
        archive_write_set_bytes_in_last_block(a.get(), 1);  // no padding after the last member
        if (compression == Compression::Zstd &&
            archive_write_add_filter_zstd(a.get()) != ARCHIVE_OK)
            throw Error(file.string() + ": zstd compression unavailable (" + la_error(a.get()) +
                        ")");
        // a failed write surfaces as the writer's own error (disk full, ...), naming the file
        auto check = [&](bool ok, const std::string& what) {
            if (sink.error) std::rethrow_exception(sink.error);
            if (!ok) throw Error(file.string() + ": " + what + " (" + la_error(a.get()) + ")");
        };
        check(
            archive_write_open(a.get(), &sink, nullptr, &ArchiveSink::write, nullptr) == ARCHIVE_OK,
            "cannot start the archive");
        const std::time_t now = std::time(nullptr);
        auto header = [&](const std::string& path, std::uint64_t size, int perm, std::time_t mtime,
                          long mtime_ns) {
            std::unique_ptr<archive_entry, EntryFree> e(archive_entry_new());
            archive_entry_set_pathname(e.get(), path.c_str());
            archive_entry_set_size(e.get(), static_cast<la_int64_t>(size));
            archive_entry_set_filetype(e.get(), AE_IFREG);
            archive_entry_set_perm(e.get(), perm);
            archive_entry_set_mtime(e.get(), mtime, mtime_ns);
            check(archive_write_header(a.get(), e.get()) == ARCHIVE_OK,
                  "writing member " + path + " failed");
        };
        header(kArchiveManifestName, manifest_text.size(), 0644, now, 0);
        write_all(a.get(), manifest_text.data(), manifest_text.size(), check, kArchiveManifestName);

        std::vector<std::uint8_t> buf(kChunk);
        for (std::size_t k = 0; k < files.size(); ++k) {
            const auto& [rel, p] = files[k];
            const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
            if (fd < 0) throw_file_error(p, "cannot open", errno);
            struct stat st {};
            ::fstat(fd, &st);
            header(rel, manifest.members[k].size, (st.st_mode & S_IXUSR) ? 0755 : 0644,
                   st.st_mtim.tv_sec, st.st_mtim.tv_nsec);
            Sha256 h;
            std::uint64_t size = 0;
            for (;;) {
                const ssize_t r = ::read(fd, buf.data(), buf.size());
                if (r < 0 && errno == EINTR) continue;
                if (r < 0) {
                    const int err = errno;
                    ::close(fd);
                    throw_file_error(p, "read failed", err);
                }
                if (r == 0) break;
                h.update(buf.data(), static_cast<std::size_t>(r));
                size += static_cast<std::uint64_t>(r);
                if (size > manifest.members[k].size) break;
                write_all(a.get(), buf.data(), static_cast<std::size_t>(r), check, rel);
            }
            ::close(fd);
            if (size != manifest.members[k].size || h.finish_hex() != manifest.members[k].sha256)
                throw Error(p.string() + ": file changed while it was being archived");
        }
        check(archive_write_close(a.get()) == ARCHIVE_OK, "finishing the archive failed");
    }
    out.commit();
    return manifest;
}

ArchiveManifest list_archive(const fs::path& file) {
    Reader a = open_reader(file);
    archive_entry* e = nullptr;
    for (;;) {
        const int r = archive_read_next_header(a.get(), &e);
        if (r == ARCHIVE_EOF) break;
        if (r < ARCHIVE_WARN)
            throw Error(file.string() + ": damaged archive (" + la_error(a.get()) + ")");
        if (std::string(archive_entry_pathname(e) ? archive_entry_pathname(e) : "") !=
            kArchiveManifestName)
            continue;
        std::string text;
        const std::string err = read_entry_data(a.get(), [&](const std::uint8_t* p, std::size_t n) {
            text.append(reinterpret_cast<const char*>(p), n);
        });
        if (!err.empty()) throw Error(file.string() + ": damaged archive (" + err + ")");
        try {
            return parse_archive_manifest(text);
        } catch (const Error& ex) {
            throw Error(file.string() + ": " + ex.what());
        }
    }
    throw Error(file.string() + ": not a grainfork archive (no " + kArchiveManifestName + ")");
}

ArchiveReport verify_archive(const fs::path& file) {
    ArchiveReport report;
    Reader a = open_reader(file);
    std::optional<ArchiveManifest> manifest;
    std::map<std::string, Scanned> seen;
    std::string last = "(start)";
    archive_entry* e = nullptr;
    int retries = 0;
    for (;;) {
        const int r = archive_read_next_header(a.get(), &e);
        if (r == ARCHIVE_EOF) break;
        if (r == ARCHIVE_RETRY && ++retries < 64) {
            report.problems.push_back("damaged archive after member " + last + " (" +
                                      la_error(a.get()) + ")");
            continue;
        }
        if (r < ARCHIVE_WARN) {
            report.problems.push_back("damaged archive after member " + last + " (" +
                                      la_error(a.get()) + "); later members could not be read");
            break;
        }
        const char* name = archive_entry_pathname(e);
        const std::string path = name ? name : "";
        last = path;
        if (archive_entry_filetype(e) == AE_IFDIR) continue;
        if (archive_entry_filetype(e) != AE_IFREG) {
            report.problems.push_back(path + ": not a regular file");
            continue;
        }
        if (path == kArchiveManifestName) {
            std::string text;
            const std::string err =
                read_entry_data(a.get(), [&](const std::uint8_t* p, std::size_t n) {
                    text.append(reinterpret_cast<const char*>(p), n);
                });
            if (!err.empty()) {
                report.problems.push_back(std::string(kArchiveManifestName) + ": " + err);
                continue;
            }
            if (manifest) {
                report.problems.push_back(std::string(kArchiveManifestName) + " occurs twice");
                continue;
            }
            try {
                manifest = parse_archive_manifest(text);
            } catch (const Error& ex) {
                report.problems.push_back(std::string(kArchiveManifestName) + ": " + ex.what());
            }
            continue;
        }
        Sha256 h;
        Scanned s;
        const std::string err = read_entry_data(a.get(), [&](const std::uint8_t* p, std::size_t n) {
            h.update(p, n);
            s.size += n;
        });
        if (!err.empty()) {
            report.problems.push_back(path + ": cannot read (" + err + ")");
            report.corrupted.push_back(path);
            seen[path] = s;
            continue;
        }
        s.sha256 = h.finish_hex();
        ++report.checked;
        if (seen.count(path)) report.problems.push_back(path + " occurs twice in the archive");
        seen[path] = s;
    }
    if (!manifest) {
        report.problems.push_back(std::string("no readable ") + kArchiveManifestName +
                                  ": not a grainfork archive, or its manifest is damaged");
        for (const auto& [path, s] : seen) report.extra.push_back(path);
        return report;
    }
    std::set<std::string> listed;
    for (const ArchiveMember& m : manifest->members) {
        listed.insert(m.path);
        const auto it = seen.find(m.path);
        if (it == seen.end()) {
            report.missing.push_back(m.path);
        } else if (it->second.size != m.size || it->second.sha256 != m.sha256) {
            if (std::find(report.corrupted.begin(), report.corrupted.end(), m.path) ==
                report.corrupted.end())
                report.corrupted.push_back(m.path);
        }
    }
    for (const auto& [path, s] : seen)
        if (!listed.count(path)) report.extra.push_back(path);
    return report;
}

ArchiveManifest unpack_archive(const fs::path& file, const fs::path& dir) {
    std::error_code ec;
    if (fs::exists(dir, ec)) {
        if (!fs::is_directory(dir, ec))
            throw Error(dir.string() + ": exists and is not a directory");
        if (!fs::is_empty(dir, ec))
            throw Error(dir.string() + ": directory exists and is not empty");
    }
    const fs::path parent = dir.has_parent_path() ? dir.parent_path() : fs::path(".");
    if (!fs::is_directory(parent, ec))
        throw Error(dir.string() + ": parent directory " + parent.string() + " does not exist");
    const std::string base =
        dir.filename().empty() ? dir.parent_path().filename().string() : dir.filename().string();
    TempPath tmp{parent / ("." + base + tmp_suffix())};
    if (!fs::create_directory(tmp.path, ec))
        throw_file_error(tmp.path, "cannot create", ec.value());

    Reader a = open_reader(file);
    std::optional<ArchiveManifest> manifest;
    std::map<std::string, Scanned> seen;
    std::vector<std::pair<fs::path, struct timespec>> mtimes;
    archive_entry* e = nullptr;
    std::vector<std::string> problems;
    for (;;) {
        const int r = archive_read_next_header(a.get(), &e);
        if (r == ARCHIVE_EOF) break;
        if (r < ARCHIVE_WARN) {
            problems.push_back("damaged archive (" + la_error(a.get()) + ")");
            break;
        }
        const char* name = archive_entry_pathname(e);
        const std::string path = name ? name : "";
        if (const std::string why = unsafe_path(path); !why.empty())
            throw Error(file.string() + ": refusing to unpack member \"" + path + "\" (" + why +
                        ")");
        const auto type = archive_entry_filetype(e);
        if (type == AE_IFDIR) continue;
        if (type != AE_IFREG)
            throw Error(file.string() + ": refusing to unpack member \"" + path +
                        "\" (not a regular file)");
        if (path == kArchiveManifestName) {
            std::string text;
            const std::string err =
                read_entry_data(a.get(), [&](const std::uint8_t* p, std::size_t n) {
                    text.append(reinterpret_cast<const char*>(p), n);
                });
            if (!err.empty()) throw Error(file.string() + ": damaged manifest (" + err + ")");
            try {
                manifest = parse_archive_manifest(text);
            } catch (const Error& ex) {
                throw Error(file.string() + ": " + ex.what());
            }
            continue;
        }
        if (seen.count(path))
            throw Error(file.string() + ": member " + path + " occurs twice in the archive");
        const fs::path out = tmp.path / fs::path(path);
        fs::create_directories(out.parent_path(), ec);
        if (ec) throw_file_error(out.parent_path(), "cannot create", ec.value());
        const int perm = (archive_entry_perm(e) & 0100) ? 0755 : 0644;
        const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, perm);
        if (fd < 0) throw_file_error(out, "cannot create", errno);
        Sha256 h;
        Scanned s;
        int write_err = 0;
        const std::string err = read_entry_data(a.get(), [&](const std::uint8_t* p, std::size_t n) {
            h.update(p, n);
            s.size += n;
            while (n > 0 && write_err == 0) {
                const ssize_t w = ::write(fd, p, n);
                if (w < 0 && errno == EINTR) continue;
                if (w <= 0) {
                    write_err = w < 0 ? errno : EIO;
                    break;
                }
                p += w;
                n -= static_cast<std::size_t>(w);
            }
        });
        if (write_err == 0 && ::fsync(fd) != 0) write_err = errno;
        ::close(fd);
        if (write_err != 0) throw_file_error(out, "write failed", write_err);
        if (!err.empty()) problems.push_back(path + ": cannot read (" + err + ")");
        s.sha256 = h.finish_hex();
        seen[path] = s;
        struct timespec ts {};
        ts.tv_sec = archive_entry_mtime(e);
        ts.tv_nsec = archive_entry_mtime_nsec(e);
        mtimes.emplace_back(out, ts);
    }
    if (!manifest)
        throw Error(file.string() + ": not a grainfork archive (no " + kArchiveManifestName + ")");
    std::set<std::string> listed;
    for (const ArchiveMember& m : manifest->members) {
        listed.insert(m.path);
        const auto it = seen.find(m.path);
        if (it == seen.end())
            problems.push_back("missing member " + m.path);
        else if (it->second.size != m.size || it->second.sha256 != m.sha256)
            problems.push_back("corrupted member " + m.path +
                               " (SHA-256 differs from the manifest)");
    }
    for (const auto& [path, s] : seen)
        if (!listed.count(path))
            problems.push_back("extra member " + path + " (not in the manifest)");
    if (!problems.empty()) {
        std::string msg = file.string() + ": not unpacked, the archive is damaged:";
        for (const std::string& p : problems) msg += "\n  " + p;
        throw Error(msg);
    }
    for (const auto& [path, ts] : mtimes) {
        const struct timespec times[2] = {ts, ts};
        ::utimensat(AT_FDCWD, path.c_str(), times, 0);
    }
    if (fs::exists(dir, ec)) fs::remove(dir, ec);  // the empty directory the rename replaces
    if (::rename(tmp.path.c_str(), dir.c_str()) != 0)
        throw_file_error(dir, "cannot move the unpacked run into place", errno);
    tmp.path.clear();
    sync_directory(parent);
    return *manifest;
}

}  // namespace grainfork
