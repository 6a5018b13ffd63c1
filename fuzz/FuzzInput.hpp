#pragma once
// Shared by the libFuzzer targets: the input as text, and a check that aborts (a finding)
// with a message when a property that must hold does not.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace grainfork::fuzz {

inline std::string text(const std::uint8_t* data, std::size_t size) {
    return std::string(reinterpret_cast<const char*>(data), size);
}

inline void require(bool ok, const char* property, const std::string& detail = "") {
    if (ok) return;
    std::fprintf(stderr, "fuzz: property violated: %s\n%s\n", property, detail.c_str());
    std::abort();
}

}  // namespace grainfork::fuzz
