#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace grainfork {

/// Incremental SHA-256 (OpenSSL EVP underneath). Not copyable; one object per digest.
class Sha256 {
  public:
    Sha256();
    ~Sha256();
    Sha256(const Sha256&) = delete;
    Sha256& operator=(const Sha256&) = delete;

    void update(const void* data, std::size_t bytes);
    void update(std::span<const std::uint8_t> bytes) { update(bytes.data(), bytes.size()); }
    /// The digest; the object cannot be updated afterwards.
    std::array<std::uint8_t, 32> finish();
    /// finish() as 64 lowercase hex digits.
    std::string finish_hex();

    static std::string hex(std::span<const std::uint8_t> bytes);
    /// One-shot lowercase hex digest of `bytes`.
    static std::string of(std::span<const std::uint8_t> bytes);

  private:
    void* ctx_;  // EVP_MD_CTX*, kept opaque so OpenSSL headers stay out of users' includes
};

/// Lowercase hex SHA-256 of `bytes` (the digest `sha256sum` prints).
inline std::string sha256_hex(std::string_view bytes) {
    return Sha256::of({reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()});
}

}  // namespace grainfork
