#include "io/TextFile.hpp"

namespace grainfork {

std::string read_text(const std::filesystem::path& file) {
    const std::vector<std::uint8_t> bytes = read_file_bytes(file);
    return std::string(bytes.begin(), bytes.end());
}

}  // namespace grainfork
