// SHA-256 of bytes and of files against the test vectors of FIPS 180-2 (appendix B).

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "traction/io/sha256.hpp"

namespace {

using traction::io::sha256_hex;
using traction::io::sha256_of_file;

TEST(Sha256, BytesGiveTheStandardsTestVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

// A million 'a' spans 16 of the reader's 64 KiB pieces and ends inside one.
TEST(Sha256, AFileReadInPiecesGivesTheStandardsTestVector) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() / ("traction_sha256_test_" + std::to_string(::getpid()));
  {
    std::ofstream out(path, std::ios::binary);
    out << std::string(1000000, 'a');
  }
  const std::string expected = "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0";
  EXPECT_EQ(sha256_of_file(path.string()), expected);
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')), expected);
  std::filesystem::remove(path);
}

}  // namespace
