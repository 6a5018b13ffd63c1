#pragma once
#include <string>
#include <string_view>

namespace grainfork {

/// Lowercase hex SHA-256 of `bytes` (the same digest `sha256sum` prints).
std::string sha256_hex(std::string_view bytes);

}  // namespace grainfork
