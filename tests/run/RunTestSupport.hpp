#pragma once
// What the run/ tests share: an empty scratch directory per test and quiet run options.
#include <filesystem>
#include <string>

#include "run/Pipeline.hpp"

namespace grainfork::test {

/// An empty directory under the temporary directory (names are unique across the run tests:
/// ctest runs them in parallel).
inline std::filesystem::path scratch(const std::string& name) {
    const std::filesystem::path d =
        std::filesystem::temp_directory_path() / ("grainfork-run-test-" + name);
    std::filesystem::remove_all(d);
    std::filesystem::create_directories(d);
    return d;
}

/// Run options without the progress display.
inline RunOptions quiet() {
    RunOptions o;
    o.quiet = true;
    return o;
}

}  // namespace grainfork::test
