// Damaged or foreign files: a clear grainfork::Error naming the file, never a crash or a
// silently different state.
#include <gtest/gtest.h>

#include "snapshot/Snapshot.hpp"
#include "tests/snapshot/TestStates.hpp"

namespace grainfork {
namespace {

/// The message of the Error that decoding `bytes` throws, or "" if it decoded.
std::string decode_error(const std::vector<std::uint8_t>& bytes, const std::string& name,
                         Snapshot* out = nullptr) {
    try {
        Snapshot s = decode_snapshot(bytes, name);
        if (out) *out = std::move(s);
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

bool contains(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

TEST(SnapshotBadInput, TruncatedAtEveryCutPoint) {
    const State s = test::sample_state(60, 2);
    const auto bytes = encode_snapshot(s, current_provenance());
    std::size_t checked = 0;
    for (std::size_t cut = 0; cut < bytes.size();
         cut += (cut < 64 || cut + 64 > bytes.size()) ? 1 : 7) {
        const std::vector<std::uint8_t> part(bytes.begin(), bytes.begin() + cut);
        const std::string e = decode_error(part, "run/cut.gfsnap");
        ASSERT_FALSE(e.empty()) << "cut at " << cut << " of " << bytes.size() << " decoded";
        EXPECT_TRUE(contains(e, "run/cut.gfsnap: ")) << e;
        EXPECT_TRUE(contains(e, "truncated") || (cut == 0 && contains(e, "empty file")))
            << cut << ": " << e;
        ++checked;
    }
    EXPECT_GT(checked, 200u);
    const std::vector<std::uint8_t> most(bytes.begin(), bytes.end() - 1);
    EXPECT_EQ(decode_error(most, "f"), "f: truncated snapshot (zstd frame incomplete)");
}

TEST(SnapshotBadInput, FlippedBytesAreCaughtOrHarmless) {
    const State s = test::sample_state(40, 3);
    const Provenance prov = current_provenance();
    const auto bytes = encode_snapshot(s, prov);
    std::size_t harmless = 0;
    for (std::size_t pos = 0; pos < bytes.size(); ++pos)
        for (std::uint8_t mask : {0x01, 0x80, 0xFF}) {
            auto bad = bytes;
            bad[pos] ^= mask;
            Snapshot got;
            const std::string e = decode_error(bad, "flip.gfsnap", &got);
            if (e.empty()) {
                // Only a bit that leaves the decompressed message unchanged may pass (a few bits
                // of zstd's entropy-table descriptions are redundant): the content is then
                // exactly the one written, which the frame checksum has just confirmed.
                ASSERT_TRUE(bitwise_equal(got.state, s)) << "byte " << pos << " ^ " << int(mask);
                ASSERT_EQ(got.provenance, prov) << "byte " << pos << " ^ " << int(mask);
                ++harmless;
            } else {
                EXPECT_TRUE(contains(e, "flip.gfsnap: ")) << e;
            }
        }
    EXPECT_LT(harmless, bytes.size() * 3 / 200);  // under 0.5% of the flips
}

TEST(SnapshotBadInput, FlipInCompressedDataIsAChecksumOrCorruptionError) {
    const State s = test::sample_state(200, 4);
    const auto bytes = encode_snapshot(s, current_provenance());
    auto bad = bytes;
    bad[bytes.size() / 2] ^= 0x10;
    const std::string e = decode_error(bad, "mid.gfsnap");
    EXPECT_TRUE(contains(e, "checksum mismatch (file corrupted)") || contains(e, "corrupted")) << e;
    bad = bytes;
    bad[bytes.size() - 2] ^= 0x10;  // inside the frame's content checksum
    EXPECT_EQ(decode_error(bad, "end.gfsnap"), "end.gfsnap: checksum mismatch (file corrupted)");
    bad = bytes;
    bad[9] ^= 0x01;  // schema version in the header
    EXPECT_EQ(decode_error(bad, "hdr.gfsnap"),
              "hdr.gfsnap: header checksum mismatch (file corrupted)");
}

TEST(SnapshotBadInput, WrongMagic) {
    auto bytes = encode_snapshot(test::sample_state(5), Provenance{});
    bytes[0] = 'X';
    const std::string e = decode_error(bytes, "m.gfsnap");
    EXPECT_TRUE(contains(e, "m.gfsnap: not a grainfork snapshot (bad magic")) << e;
}

TEST(SnapshotBadInput, NewerSchemaVersion) {
    const std::vector<std::uint8_t> message(64, 0);
    const auto bytes = frame_snapshot_message(message, 7);
    EXPECT_EQ(
        decode_error(bytes, "future.gfsnap"),
        "future.gfsnap: snapshot schema version 7 is newer than this grainfork (supports <= " +
            std::to_string(kSchemaVersion) + "); upgrade grainfork to read it");
}

TEST(SnapshotBadInput, LammpsDataFileNamesTheFileAndTheKind) {
    const auto dir = test::scratch_dir("Lammps");
    const std::string data =
        "LAMMPS data file via write_data, version 2 Aug 2023, timestep = 1000\n\n"
        "20 atoms\n1 atom types\n\n0 5.25 xlo xhi\n0 4.125 ylo yhi\n-0.5 0.5 zlo zhi\n"
        "0.375 0 0 xy xz yz\n\nAtoms # sphere\n\n1 1 1.0 1.0 0.1 0.2 0.0 0 0 0\n";
    test::write_bytes(dir / "in.data", std::vector<std::uint8_t>(data.begin(), data.end()));
    try {
        load_snapshot(dir / "in.data");
        FAIL() << "a LAMMPS data file loaded as a snapshot";
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()),
                  (dir / "in.data").string() +
                      ": not a grainfork snapshot (bad magic; this looks like a LAMMPS data file)");
    }
}

TEST(SnapshotBadInput, OtherForeignFiles) {
    auto bytes_of = [](const std::string& s) {
        return std::vector<std::uint8_t>(s.begin(), s.end());
    };
    EXPECT_TRUE(contains(decode_error(bytes_of("{\"state_hash\": \"ab\"}\n"), "r.json"),
                         "this looks like a JSON text file"));
    EXPECT_TRUE(contains(decode_error(bytes_of("[run]\nn = 100\n"), "c.toml"), "a text file"));
    EXPECT_TRUE(contains(decode_error(bytes_of("ITEM: TIMESTEP\n0\n"), "d.dump"), "LAMMPS dump"));
    EXPECT_TRUE(contains(decode_error({0x28, 0xB5, 0x2F, 0xFD, 0, 0, 0, 0, 0}, "z"), "bare zstd"));
    EXPECT_TRUE(contains(decode_error({0x1F, 0x8B, 8, 0, 1, 2, 3}, "g"), "gzip"));
    EXPECT_TRUE(contains(decode_error({0, 1, 2, 3, 250, 251}, "b"), "binary data"));
    EXPECT_EQ(decode_error({}, "e.gfsnap"), "e.gfsnap: empty file, not a grainfork snapshot");
}

TEST(SnapshotBadInput, MissingFileAndDirectory) {
    const auto dir = test::scratch_dir("Missing");
    try {
        load_snapshot(dir / "nope.gfsnap");
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()),
                  (dir / "nope.gfsnap").string() + ": cannot open (No such file or directory)");
    }
    try {
        load_snapshot(dir);
        FAIL();
    } catch (const Error& e) {
        EXPECT_TRUE(contains(e.what(), "is a directory")) << e.what();
    }
}

TEST(SnapshotBadInput, TrailingBytes) {
    auto bytes = encode_snapshot(test::sample_state(5), Provenance{});
    bytes.push_back(0);
    EXPECT_TRUE(contains(decode_error(bytes, "t"), "1 unexpected bytes after the zstd frame"));
    const auto two = [&] {
        auto b = encode_snapshot(test::sample_state(5), Provenance{});
        auto c = b;
        b.insert(b.end(), c.begin(), c.end());
        return b;
    }();
    EXPECT_TRUE(contains(decode_error(two, "t"), "concatenated"));
}

}  // namespace
}  // namespace grainfork
