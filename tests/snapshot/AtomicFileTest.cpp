// write_file_atomic: the final name holds the old file or the complete new one, never a part.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <csignal>

#include "io/AtomicFile.hpp"
#include "snapshot/Snapshot.hpp"
#include "tests/snapshot/TestStates.hpp"

namespace grainfork {
namespace {

namespace fs = std::filesystem;

std::size_t entries(const fs::path& dir) {
    return static_cast<std::size_t>(
        std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

TEST(AtomicFile, WritesAndReplaces) {
    const auto dir = test::scratch_dir("WritesAndReplaces");
    write_file_atomic(dir / "a.txt", std::string_view("first"));
    EXPECT_EQ(test::read_bytes(dir / "a.txt"),
              std::vector<std::uint8_t>({'f', 'i', 'r', 's', 't'}));
    write_file_atomic(dir / "a.txt", std::string_view("second, longer"));
    const auto b = read_file_bytes(dir / "a.txt");
    EXPECT_EQ(std::string(b.begin(), b.end()), "second, longer");
    write_file_atomic(dir / "empty", std::span<const std::uint8_t>());
    EXPECT_EQ(fs::file_size(dir / "empty"), 0u);
    EXPECT_EQ(entries(dir), 2u);  // no temporary files left behind
}

TEST(AtomicFile, ModeFollowsUmask) {
    const auto dir = test::scratch_dir("ModeFollowsUmask");
    const mode_t old = ::umask(022);
    write_file_atomic(dir / "m", std::string_view("x"));
    ::umask(old);
    struct stat st {};
    ASSERT_EQ(::stat((dir / "m").c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0644u);
}

TEST(AtomicFile, MissingParentDirectory) {
    const auto dir = test::scratch_dir("MissingParent");
    const fs::path target = dir / "no" / "such" / "dir" / "s.gfsnap";
    try {
        save_snapshot(target, test::sample_state(10), Provenance{});
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()),
                  target.string() + ": cannot create file (No such file or directory)");
        EXPECT_EQ(dynamic_cast<const IoError*>(&e), nullptr);  // a bad path: bad input, exit 2
    }
    EXPECT_FALSE(fs::exists(target));
    EXPECT_EQ(entries(dir), 0u);
}

TEST(AtomicFile, TargetIsADirectory) {
    const auto dir = test::scratch_dir("TargetIsDir");
    fs::create_directory(dir / "d");
    EXPECT_THROW(write_file_atomic(dir / "d", std::string_view("x")), Error);
    EXPECT_TRUE(fs::is_directory(dir / "d"));
    EXPECT_EQ(entries(dir), 1u);  // the temporary file was removed
}

TEST(AtomicFile, ReadOnlyDirectory) {
    if (::geteuid() == 0) GTEST_SKIP() << "root ignores directory permissions";
    const auto dir = test::scratch_dir("ReadOnly");
    fs::create_directory(dir / "ro");
    fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec);
    try {
        write_file_atomic(dir / "ro" / "f", std::string_view("x"));
        ADD_FAILURE();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("Permission denied"), std::string::npos);
    }
    fs::permissions(dir / "ro", fs::perms::owner_all);
    EXPECT_EQ(entries(dir / "ro"), 0u);
}

/// A write that fails half way (the file-size limit stands in for a full disk): the old
/// content stays under the final name and the temporary file is gone.
TEST(AtomicFile, FailureHalfWayKeepsTheOldFile) {
    const auto dir = test::scratch_dir("FailureHalfWay");
    const fs::path target = dir / "state.gfsnap";
    const State old_state = test::sample_state(50, 1);
    save_snapshot(target, old_state, Provenance{});
    const auto old_bytes = test::read_bytes(target);

    struct rlimit saved {};
    ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
    auto* old_handler = std::signal(SIGXFSZ, SIG_IGN);  // so write() returns EFBIG instead
    struct rlimit small = saved;
    small.rlim_cur = 4096;
    ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
    std::string message;
    try {
        save_snapshot(target, test::sample_state(5000, 2), Provenance{});
    } catch (const IoError& e) {  // the data did not reach the disk: a run failure, exit 1
        message = e.what();
    }
    ::setrlimit(RLIMIT_FSIZE, &saved);
    std::signal(SIGXFSZ, old_handler);

    EXPECT_EQ(message, target.string() + ": write failed (File too large)");
    EXPECT_EQ(test::read_bytes(target), old_bytes);
    EXPECT_TRUE(bitwise_equal(load_snapshot(target).state, old_state));
    EXPECT_EQ(entries(dir), 1u);
}

TEST(AtomicFile, WriterInPiecesCommitsOnceAndLeavesTheOldFileIfAbandoned) {
    const auto dir = test::scratch_dir("WriterInPieces");
    const fs::path target = dir / "t.txt";
    write_file_atomic(target, std::string_view("old"));
    const auto bytes = [](std::string_view s) {
        return std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(s.data()),
                                             s.size());
    };
    {
        AtomicFileWriter w(target);
        w.write(bytes("new, "));
        EXPECT_EQ(entries(dir), 2u);  // the temporary file besides the old one
    }                                 // abandoned (an exception on the way, say)
    EXPECT_EQ(entries(dir), 1u);
    EXPECT_EQ(test::read_bytes(target), std::vector<std::uint8_t>({'o', 'l', 'd'}));
    AtomicFileWriter w(target);
    w.write(bytes("new, "));
    w.write(bytes("in two pieces"));
    EXPECT_EQ(test::read_bytes(target).size(), 3u);  // nothing shows before the commit
    w.commit();
    const auto b = read_file_bytes(target);
    EXPECT_EQ(std::string(b.begin(), b.end()), "new, in two pieces");
    EXPECT_EQ(entries(dir), 1u);
    EXPECT_THROW(w.write(bytes("x")), Error);
}

TEST(AtomicFile, ReadFileBytesOfLargeFile) {
    const auto dir = test::scratch_dir("ReadLarge");
    std::vector<std::uint8_t> big(3'000'001);
    for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<std::uint8_t>(i * 131);
    write_file_atomic(dir / "big", big);
    EXPECT_EQ(read_file_bytes(dir / "big"), big);
}

}  // namespace
}  // namespace grainfork
