// Run-directory archives: round trip, and verify names every corrupted, missing or extra member.
#include <archive.h>
#include <archive_entry.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include <algorithm>
#include <csignal>
#include <functional>
#include <map>

#include "io/AtomicFile.hpp"
#include "snapshot/Archive.hpp"
#include "snapshot/Snapshot.hpp"
#include "tests/snapshot/TestStates.hpp"

namespace grainfork {
namespace {

namespace fs = std::filesystem;
using Tree = std::map<std::string, std::vector<std::uint8_t>>;

/// A run directory: config, a run manifest, two snapshots, results in a subdirectory.
fs::path make_run(const fs::path& dir) {
    fs::create_directories(dir / "snapshots");
    fs::create_directories(dir / "results" / "curves");
    write_file_atomic(dir / "config.toml", std::string_view("[system]\nn = 100\nseed = 7\n"));
    write_file_atomic(dir / "manifest.json", std::string_view("{\"run\": \"test\"}\n"));
    save_snapshot(dir / "snapshots" / "000000.gfsnap", test::sample_state(100, 1), Provenance{});
    save_snapshot(dir / "snapshots" / "001000.gfsnap", test::sample_state(100, 2), Provenance{});
    write_file_atomic(dir / "results" / "curves" / "shear.csv",
                      std::string_view("strain,stress\n0,0\n0.01,0.002\nUNIQUE-MARKER-CSV\n"));
    write_file_atomic(dir / "results" / "empty.txt", std::string_view(""));
    return dir;
}

Tree read_tree(const fs::path& dir) {
    Tree t;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.is_regular_file())
            t[fs::relative(e.path(), dir).generic_string()] = read_file_bytes(e.path());
    return t;
}

/// Copies the tar `in` to `out` entry by entry: `edit(path, data)` returns false to drop an
/// entry and may change its data; `extra` entries are appended.
void rewrite_tar(const fs::path& in, const fs::path& out,
                 const std::function<bool(const std::string&, std::string&)>& edit,
                 const std::vector<std::pair<std::string, std::string>>& extra = {}) {
    archive* r = archive_read_new();
    archive_read_support_filter_all(r);
    archive_read_support_format_tar(r);
    ASSERT_EQ(archive_read_open_filename(r, in.c_str(), 65536), ARCHIVE_OK);
    archive* w = archive_write_new();
    archive_write_set_format_pax_restricted(w);
    ASSERT_EQ(archive_write_open_filename(w, out.c_str()), ARCHIVE_OK);
    auto put = [&](const std::string& path, const std::string& data) {
        archive_entry* e = archive_entry_new();
        archive_entry_set_pathname(e, path.c_str());
        archive_entry_set_size(e, static_cast<la_int64_t>(data.size()));
        archive_entry_set_filetype(e, AE_IFREG);
        archive_entry_set_perm(e, 0644);
        archive_write_header(w, e);
        archive_write_data(w, data.data(), data.size());
        archive_entry_free(e);
    };
    archive_entry* e = nullptr;
    while (archive_read_next_header(r, &e) == ARCHIVE_OK) {
        std::string path = archive_entry_pathname(e);
        std::string data(static_cast<std::size_t>(archive_entry_size(e)), '\0');
        archive_read_data(r, data.data(), data.size());
        if (edit(path, data)) put(path, data);
    }
    for (const auto& [path, data] : extra) put(path, data);
    archive_write_close(w);
    archive_write_free(w);
    archive_read_free(r);
}

TEST(Archive, RoundTripPlainAndZstd) {
    const auto dir = test::scratch_dir("ArchiveRoundTrip");
    const fs::path run = make_run(dir / "run");
    for (const char* name : {"run.tar", "run.tar.zst"}) {
        const ArchiveManifest packed = pack_archive(run, dir / name);
        ASSERT_EQ(packed.members.size(), 6u);
        EXPECT_EQ(packed.members[0].path, "config.toml");
        EXPECT_TRUE(std::is_sorted(packed.members.begin(), packed.members.end(),
                                   [](const auto& a, const auto& b) { return a.path < b.path; }));
        const ArchiveManifest listed = list_archive(dir / name);
        EXPECT_EQ(listed.members, packed.members);
        const auto snap =
            std::find_if(listed.members.begin(), listed.members.end(),
                         [](const auto& m) { return m.path == "snapshots/001000.gfsnap"; });
        ASSERT_NE(snap, listed.members.end());
        ASSERT_TRUE(snap->snapshot.has_value());
        EXPECT_EQ(snap->snapshot->state_hash, state_hash(test::sample_state(100, 2)));
        EXPECT_EQ(snap->snapshot->n, 100u);
        EXPECT_FALSE(listed.members[0].snapshot.has_value());

        const ArchiveReport report = verify_archive(dir / name);
        EXPECT_TRUE(report.ok());
        EXPECT_EQ(report.checked, 6u);

        const fs::path out = dir / (std::string("unpacked-") + name);
        unpack_archive(dir / name, out);
        EXPECT_EQ(read_tree(out), read_tree(run));  // an unpacked archive is the run directory
        EXPECT_FALSE(fs::exists(out / kArchiveManifestName));
        // ustar keeps whole seconds of the modification time
        const auto seconds = [](const fs::path& p) {
            struct stat st {};
            ::stat(p.c_str(), &st);
            return st.st_mtim.tv_sec;
        };
        EXPECT_EQ(seconds(out / "config.toml"), seconds(run / "config.toml"));
    }
}

TEST(Archive, OrdinaryTarListsIt) {
    if (std::system("tar --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "no tar";
    const auto dir = test::scratch_dir("ArchiveTar");
    pack_archive(make_run(dir / "run"), dir / "run.tar");
    const std::string cmd =
        "tar -tf " + (dir / "run.tar").string() + " > " + (dir / "list").string();
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    const auto b = read_file_bytes(dir / "list");
    const std::string list(b.begin(), b.end());
    EXPECT_EQ(list.rfind(std::string(kArchiveManifestName) + "\n", 0), 0u) << list;  // first
    EXPECT_NE(list.find("results/curves/shear.csv\n"), std::string::npos) << list;
}

TEST(Archive, VerifyNamesCorruptedMember) {
    const auto dir = test::scratch_dir("ArchiveCorrupt");
    pack_archive(make_run(dir / "run"), dir / "run.tar");
    auto bytes = read_file_bytes(dir / "run.tar");
    const std::string marker = "UNIQUE-MARKER-CSV";
    const auto it = std::search(bytes.begin(), bytes.end(), marker.begin(), marker.end());
    ASSERT_NE(it, bytes.end());
    *it ^= 0x20;  // one flipped bit inside the member's data
    write_file_atomic(dir / "run.tar", bytes);
    const ArchiveReport r = verify_archive(dir / "run.tar");
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.corrupted, std::vector<std::string>{"results/curves/shear.csv"});
    EXPECT_TRUE(r.missing.empty());
    EXPECT_TRUE(r.extra.empty());
    // unpack refuses it and leaves no directory behind
    try {
        unpack_archive(dir / "run.tar", dir / "out");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("corrupted member results/curves/shear.csv"),
                  std::string::npos)
            << e.what();
    }
    EXPECT_FALSE(fs::exists(dir / "out"));
    for (const auto& e : fs::directory_iterator(dir))
        EXPECT_EQ(e.path().filename().string().find(".out.tmp"), std::string::npos);
}

TEST(Archive, VerifyNamesMissingAndExtraMembers) {
    const auto dir = test::scratch_dir("ArchiveMissingExtra");
    pack_archive(make_run(dir / "run"), dir / "run.tar");
    rewrite_tar(dir / "run.tar", dir / "tampered.tar",
                [](const std::string& path, std::string& data) {
                    if (path == "manifest.json") data += " ";  // corrupted
                    return path != "snapshots/000000.gfsnap";  // missing
                },
                {{"results/sneaked-in.txt", "hello"}, {"notes.md", "x"}});  // extra
    const ArchiveReport r = verify_archive(dir / "tampered.tar");
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.corrupted, std::vector<std::string>{"manifest.json"});
    EXPECT_EQ(r.missing, std::vector<std::string>{"snapshots/000000.gfsnap"});
    EXPECT_EQ(r.extra, (std::vector<std::string>{"notes.md", "results/sneaked-in.txt"}));
    EXPECT_TRUE(r.problems.empty());
}

TEST(Archive, VerifyWithoutManifest) {
    const auto dir = test::scratch_dir("ArchiveNoManifest");
    pack_archive(make_run(dir / "run"), dir / "run.tar");
    rewrite_tar(dir / "run.tar", dir / "bare.tar",
                [](const std::string& path, std::string&) { return path != kArchiveManifestName; });
    const ArchiveReport r = verify_archive(dir / "bare.tar");
    EXPECT_FALSE(r.ok());
    ASSERT_EQ(r.problems.size(), 1u);
    EXPECT_NE(r.problems[0].find("no readable ARCHIVE-MANIFEST.json"), std::string::npos);
    EXPECT_EQ(r.extra.size(), 6u);
    EXPECT_THROW(list_archive(dir / "bare.tar"), Error);
}

TEST(Archive, DamagedCompressedArchiveIsReported) {
    const auto dir = test::scratch_dir("ArchiveDamagedZst");
    pack_archive(make_run(dir / "run"), dir / "run.tar.zst");
    auto bytes = read_file_bytes(dir / "run.tar.zst");
    bytes[bytes.size() / 2] ^= 0x55;
    write_file_atomic(dir / "run.tar.zst", bytes);
    const ArchiveReport r = verify_archive(dir / "run.tar.zst");
    EXPECT_FALSE(r.ok());
    EXPECT_FALSE(r.corrupted.empty() && r.missing.empty() && r.problems.empty());
}

TEST(Archive, TruncatedArchiveIsReported) {
    const auto dir = test::scratch_dir("ArchiveTruncated");
    pack_archive(make_run(dir / "run"), dir / "run.tar");
    auto bytes = read_file_bytes(dir / "run.tar");
    bytes.resize(bytes.size() / 2);
    write_file_atomic(dir / "run.tar", bytes);
    const ArchiveReport r = verify_archive(dir / "run.tar");
    EXPECT_FALSE(r.ok());
    EXPECT_FALSE(r.missing.empty() && r.corrupted.empty());
}

TEST(Archive, UnpackRefusesUnsafePaths) {
    const auto dir = test::scratch_dir("ArchiveUnsafe");
    pack_archive(make_run(dir / "run"), dir / "run.tar");
    for (const std::string bad : {"../escape.txt", "/tmp/grainfork-absolute.txt", "a/../../b"}) {
        rewrite_tar(dir / "run.tar", dir / "evil.tar",
                    [](const std::string&, std::string&) { return true; }, {{bad, "x"}});
        try {
            unpack_archive(dir / "evil.tar", dir / "out");
            ADD_FAILURE() << bad;
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("refusing to unpack member"), std::string::npos)
                << e.what();
        }
        EXPECT_FALSE(fs::exists(dir / "out"));
        EXPECT_FALSE(fs::exists(dir / "escape.txt"));
        EXPECT_FALSE(fs::exists("/tmp/grainfork-absolute.txt"));
    }
}

TEST(Archive, UnpackIntoNonEmptyDirectoryIsRefused) {
    const auto dir = test::scratch_dir("ArchiveNonEmpty");
    pack_archive(make_run(dir / "run"), dir / "run.tar");
    EXPECT_THROW(unpack_archive(dir / "run.tar", dir / "run"), Error);
    fs::create_directory(dir / "empty");
    unpack_archive(dir / "run.tar", dir / "empty");  // an empty directory is fine
    EXPECT_EQ(read_tree(dir / "empty"), read_tree(dir / "run"));
}

TEST(Archive, PackRefusals) {
    const auto dir = test::scratch_dir("ArchivePackRefusals");
    const fs::path run = make_run(dir / "run");
    EXPECT_THROW(pack_archive(run, dir / "run.zip"), Error);
    EXPECT_THROW(pack_archive(dir / "nope", dir / "x.tar"), Error);
    fs::create_symlink("config.toml", run / "link.toml");
    EXPECT_THROW(pack_archive(run, dir / "x.tar"), Error);
    fs::remove(run / "link.toml");
    // a damaged snapshot in the run is not archived silently
    auto snap = read_file_bytes(run / "snapshots" / "000000.gfsnap");
    snap.resize(snap.size() - 10);
    write_file_atomic(run / "snapshots" / "000000.gfsnap", snap);
    try {
        pack_archive(run, dir / "x.tar");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("000000.gfsnap: truncated"), std::string::npos)
            << e.what();
    }
    EXPECT_FALSE(fs::exists(dir / "x.tar"));
}

TEST(Archive, APackThatCannotBeWrittenKeepsTheOldArchive) {
    const auto dir = test::scratch_dir("ArchivePackFull");
    const fs::path run = make_run(dir / "run");
    pack_archive(run, dir / "run.tar");
    const auto old_bytes = read_file_bytes(dir / "run.tar");
    save_snapshot(run / "snapshots" / "002000.gfsnap", test::sample_state(3000, 3), Provenance{});
    // a file-size limit stands in for a full disk: write() fails with EFBIG half way
    struct rlimit saved {};
    ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
    auto* old_handler = std::signal(SIGXFSZ, SIG_IGN);
    struct rlimit small = saved;
    small.rlim_cur = old_bytes.size() + 4096;
    ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
    std::string message;
    try {
        pack_archive(run, dir / "run.tar");
    } catch (const IoError& e) {
        message = e.what();
    }
    ::setrlimit(RLIMIT_FSIZE, &saved);
    std::signal(SIGXFSZ, old_handler);
    EXPECT_EQ(message, (dir / "run.tar").string() + ": write failed (File too large)");
    EXPECT_EQ(read_file_bytes(dir / "run.tar"), old_bytes);
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
    EXPECT_EQ(files, 1u);  // no temporary file left
    EXPECT_TRUE(verify_archive(dir / "run.tar").ok());
}

TEST(Archive, ArchiveInsideTheRunIsNotPackedIntoItself) {
    const auto dir = test::scratch_dir("ArchiveSelf");
    const fs::path run = make_run(dir / "run");
    pack_archive(run, run / "self.tar");
    const ArchiveManifest again = pack_archive(run, run / "self.tar");
    for (const auto& m : again.members) EXPECT_NE(m.path, "self.tar");
    EXPECT_TRUE(verify_archive(run / "self.tar").ok());
}

}  // namespace
}  // namespace grainfork
