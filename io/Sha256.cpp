#include "io/Sha256.hpp"

#include <openssl/evp.h>

#include <stdexcept>

namespace grainfork {

namespace {
EVP_MD_CTX* as_ctx(void* p) {
    return static_cast<EVP_MD_CTX*>(p);
}
}  // namespace

Sha256::Sha256() : ctx_(EVP_MD_CTX_new()) {
    if (ctx_ == nullptr || EVP_DigestInit_ex(as_ctx(ctx_), EVP_sha256(), nullptr) != 1)
        throw std::runtime_error("OpenSSL: cannot initialise SHA-256");
}

Sha256::~Sha256() {
    EVP_MD_CTX_free(as_ctx(ctx_));
}

void Sha256::update(const void* data, std::size_t bytes) {
    if (bytes != 0 && EVP_DigestUpdate(as_ctx(ctx_), data, bytes) != 1)
        throw std::runtime_error("OpenSSL: SHA-256 update failed");
}

std::array<std::uint8_t, 32> Sha256::finish() {
    std::array<std::uint8_t, 32> out{};
    unsigned int len = 0;
    if (EVP_DigestFinal_ex(as_ctx(ctx_), out.data(), &len) != 1 || len != out.size())
        throw std::runtime_error("OpenSSL: SHA-256 final failed");
    return out;
}

std::string Sha256::finish_hex() {
    const auto d = finish();
    return hex(d);
}

std::string Sha256::hex(std::span<const std::uint8_t> bytes) {
    static constexpr char kDigits[] = "0123456789abcdef";
    std::string s(2 * bytes.size(), '0');
    for (std::size_t i = 0; i < bytes.size(); ++i) {
        s[2 * i] = kDigits[bytes[i] >> 4];
        s[2 * i + 1] = kDigits[bytes[i] & 0xF];
    }
    return s;
}

std::string Sha256::of(std::span<const std::uint8_t> bytes) {
    Sha256 h;
    h.update(bytes);
    return h.finish_hex();
}

}  // namespace grainfork
