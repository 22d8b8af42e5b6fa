#include "traction/io/sha256.hpp"

#include <nettle/sha2.h>

#include <cstdint>
#include <vector>

#include "traction/io/atomic_file.hpp"

namespace traction::io {

namespace {

std::string hex_of(sha256_ctx& ctx) {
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

// Nettle's SHA-256 is a plain function call; OpenSSL's EVP interface first sets up its
// default provider, which cost more than hashing and parsing data/soils.csv.
std::string sha256_hex(const std::string& bytes) {
  sha256_ctx ctx;
  sha256_init(&ctx);
  sha256_update(&ctx, bytes.size(), reinterpret_cast<const std::uint8_t*>(bytes.data()));
  return hex_of(ctx);
}

std::string sha256_of_file(const std::string& path) {
  InputStream in(path, kMaxStreamedInputBytes);
  sha256_ctx ctx;
  sha256_init(&ctx);
  std::vector<char> buffer(1 << 16);
  while (const std::size_t n = in.read(buffer.data(), buffer.size()))
    sha256_update(&ctx, n, reinterpret_cast<const std::uint8_t*>(buffer.data()));
  return hex_of(ctx);
}

}  // namespace traction::io
