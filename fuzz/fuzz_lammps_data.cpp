// libFuzzer target for LAMMPS data files (parse_lammps_data), scripts/fuzz.sh. Any input either
// parses or throws grainfork::Error; a parsed file written back (format_lammps_data) reads
// back losslessly: writing it again gives the same text.
#include "engine/Error.hpp"
#include "fuzz/FuzzInput.hpp"
#include "io/LammpsData.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace grainfork;
    State s;
    try {
        s = parse_lammps_data(fuzz::text(data, size), "fuzz.data");
    } catch (const Error&) {
        return 0;
    }
    const std::string written = format_lammps_data(s);
    std::string again;
    try {
        again = format_lammps_data(parse_lammps_data(written, "written.data"));
    } catch (const Error& e) {
        fuzz::require(false, "what grainfork writes, it reads",
                      std::string(e.what()) + "\n" + written);
    }
    fuzz::require(again == written, "read -> write -> read is lossless",
                  written + "\n---\n" + again);
    return 0;
}
