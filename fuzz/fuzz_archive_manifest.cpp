// libFuzzer target for archive manifests (parse_archive_manifest, the ARCHIVE-MANIFEST.json
// that archive list, verify and unpack read first), scripts/fuzz.sh. Any input either parses
// or throws grainfork::Error (never a JSON library exception or a crash); a parsed manifest
// written back parses to the same manifest.
#include "engine/Error.hpp"
#include "fuzz/FuzzInput.hpp"
#include "snapshot/Archive.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace grainfork;
    ArchiveManifest m;
    try {
        m = parse_archive_manifest(fuzz::text(data, size));
    } catch (const Error&) {
        return 0;
    }
    const std::string written = format_archive_manifest(m);
    try {
        fuzz::require(format_archive_manifest(parse_archive_manifest(written)) == written,
                      "manifest round trip", written);
    } catch (const Error& e) {
        fuzz::require(false, "a written manifest parses", std::string(e.what()) + "\n" + written);
    }
    return 0;
}
