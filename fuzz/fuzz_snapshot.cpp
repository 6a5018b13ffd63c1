// libFuzzer target for the snapshot reader (scripts/fuzz.sh builds and runs it).
//
// Every input is decoded twice:
//  1. as a snapshot file, the way load_snapshot sees it (magic, header, zstd frame);
//  2. as the Cap'n Proto message inside a valid container (the input framed with a correct
//     header, as each schema version, and zstd checksum), so the fuzzer also reaches the message
//     decoder and the state checks behind the checksums, which it could not forge on its own.
// Both must either decode or throw grainfork::Error; anything else (a crash, a sanitizer
// report, another exception) is a bug.
#include <cstddef>
#include <cstdint>
#include <span>

#include "snapshot/Snapshot.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::span<const std::uint8_t> bytes(data, size);
    try {
        grainfork::decode_snapshot(bytes, "fuzz-input");
    } catch (const grainfork::Error&) {
    }
    if (size >= 8)  // framed as each version (the message must say the header's)
        for (std::uint32_t version = 1; version <= grainfork::kSchemaVersion; ++version) try {
                const auto file =
                    grainfork::frame_snapshot_message(bytes.first(size - size % 8), version, -5);
                grainfork::decode_snapshot(file, "fuzz-message");
            } catch (const grainfork::Error&) {
            }
    return 0;
}
