// SHA-256 (expressive/sha256.h) against the FIPS 180-2 examples (appendix B: "abc", the 448-bit
// message, a million 'a') and the empty string's digest, and one real file whose digest
// /work/shared/data/MANIFEST.tsv records (computed when the data set was gathered, and again with
// coreutils' sha256sum for this test: 5764cebc...8032 for bvh/bn1_walk_normal_001.bvh).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "expressive/sha256.h"
#include "takes.h"
#include "test_data.h"

namespace odoru::expressive {
namespace {

TEST(Sha256, FipsExamples) {
  EXPECT_EQ(sha256_hex(std::string_view("abc")), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex(std::string_view("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq")),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  EXPECT_EQ(sha256_hex(std::string_view("")), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

// Lengths around the padding's edge (55, 56, 63, 64 bytes: one or two final blocks) fed in
// pieces of every size give the digest of the whole; the whole's digest for 55 and 56 bytes of
// 'a' are the values sha256sum prints for `printf 'a%.0s' {1..55}` and {1..56}.
TEST(Sha256, PiecesGiveTheWhole) {
  EXPECT_EQ(sha256_hex(std::string(55, 'a')), "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318");
  EXPECT_EQ(sha256_hex(std::string(56, 'a')), "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a");
  for (std::size_t n : {0u, 1u, 55u, 56u, 63u, 64u, 65u, 127u, 128u, 1000u}) {
    std::string text(n, '\0');
    for (std::size_t i = 0; i < n; ++i) text[i] = static_cast<char>('a' + i * 7 % 26);
    const std::string whole = sha256_hex(text);
    for (std::size_t piece : {1u, 3u, 64u, 100u}) {
      Sha256 s;
      for (std::size_t i = 0; i < n; i += piece) s.update(std::string_view(text).substr(i, piece));
      const auto d = s.digest();
      std::string hex;
      for (auto b : d) hex += fmt::format("{:02x}", b);
      EXPECT_EQ(hex, whole) << n << " bytes in pieces of " << piece;
    }
  }
}

TEST(Sha256, RealFileMatchesTheManifest) {
  ODORU_REAL_FILE(path, "bvh/bn1_walk_normal_001.bvh");
  const std::vector<std::uint8_t> bytes = test::slurp(path);
  ASSERT_EQ(bytes.size(), 243939u);  // MANIFEST.tsv's size
  EXPECT_EQ(sha256_hex(bytes), "5764cebc2fedabf287880a7f25cb06753e1679675a02a6f033998de041ba8032");
}

}  // namespace
}  // namespace odoru::expressive
