#include "traction/io/sha256.hpp"

#include <nettle/sha2.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "traction/io/atomic_file.hpp"

namespace traction::io {

namespace {

// Feeds `more(buffer, size) -> bytes` into SHA-256 until it returns 0.
template <class More>
std::string sha256_of(More more) {
  // Nettle's SHA-256 is a plain function call; OpenSSL's EVP interface first sets up its
  // default provider, which cost more than hashing and parsing data/soils.csv.
  sha256_ctx ctx;
  sha256_init(&ctx);
  std::vector<char> buffer(1 << 16);
  while (const std::size_t n = more(buffer.data(), buffer.size()))
    sha256_update(&ctx, n, reinterpret_cast<const std::uint8_t*>(buffer.data()));
  std::uint8_t digest[SHA256_DIGEST_SIZE];
  sha256_digest(&ctx, SHA256_DIGEST_SIZE, digest);
  constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  for (const std::uint8_t b : digest) {
    hex += kHex[b >> 4];
    hex += kHex[b & 0xf];
  }
  return hex;
}

}  // namespace

std::string sha256_hex(const std::string& bytes) {
  std::size_t at = 0;
  return sha256_of([&](char* buffer, std::size_t size) {
    const std::size_t n = std::min(size, bytes.size() - at);
    std::copy_n(bytes.data() + at, n, buffer);
    at += n;
    return n;
  });
}

std::string sha256_of_file(const std::string& path) {
  InputStream in(path, kMaxStreamedInputBytes);
  return sha256_of([&](char* buffer, std::size_t size) { return in.read(buffer, size); });
}

}  // namespace traction::io
