// The two CP932 backends (ICU on Linux, the Win32 API's code page 932 on Windows) give the same
// bytes, not just on the hand-picked cases of text_test.cc but on every input class: each lead
// byte with each second byte, every BMP code point and a sample of the astral planes, and short
// runs of broken UTF-8. The whole table is folded into one FNV-1a digest; this test runs in the
// Linux build and in the Windows build (under Wine), and both must reach the same value. The value
// was taken from the Linux build and seen equal on the Windows build when the Win32 backend was
// written (a difference showed five single bytes and one private-use code point that the two
// libraries map differently; formats/text.cc now rules on those itself).
#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "formats/text.h"

namespace {

using namespace odoru::formats::text;

struct Digest {
  std::uint64_t h = 14695981039346656037ull;
  void add(const std::string& s) {
    for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
    h = (h ^ 0xFF) * 1099511628211ull;  // a separator, so "ab"+"c" differs from "a"+"bc"
  }
  void add(bool b) { add(std::string(1, b ? '1' : '0')); }
};

std::string utf8_of(char32_t cp) {
  std::string u;
  if (cp < 0x800) {
    u += static_cast<char>(0xC0 | (cp >> 6));
  } else if (cp < 0x10000) {
    u += static_cast<char>(0xE0 | (cp >> 12));
    u += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
  } else {
    u += static_cast<char>(0xF0 | (cp >> 18));
    u += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    u += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
  }
  u += static_cast<char>(0x80 | (cp & 0x3F));
  return u;
}

TEST(Cp932Backends, DecodeEveryPairLikeIcu) {
  Digest d;
  int invalid_count = 0;
  for (int a = 0x80; a < 0x100; ++a) {
    for (int b = -1; b < 0x100; ++b) {
      std::string in(1, static_cast<char>(a));
      if (b >= 0) in += static_cast<char>(b);
      in += ' ';  // what follows a broken pair (never a trail byte) must survive
      bool bad = false;
      const std::string out = cp932_to_utf8(Bytes(reinterpret_cast<const std::uint8_t*>(in.data()), in.size()), &bad);
      d.add(out);
      d.add(bad);
      invalid_count += bad;
      ASSERT_EQ(out.back(), ' ') << std::hex << a << " " << b;
    }
  }
  // 128 x 257 inputs; how many are damage (a lone byte 0x80, 0xA0, 0xFD-0xFF, a lead byte at the
  // end or before a non-trail byte, an unassigned pair) as ICU counts them.
  EXPECT_EQ(invalid_count, 11196);
  EXPECT_EQ(d.h, 0xbe8ba0eb69b45a8eull) << std::hex << d.h;
}

TEST(Cp932Backends, EncodeEveryCodePointLikeIcu) {
  Digest d;
  int encoded = 0;
  for (char32_t cp = 0x80; cp < 0x110000; cp = cp < 0x10000 ? cp + 1 : cp + 0x1111) {
    if (cp >= 0xD800 && cp < 0xE000) continue;
    const Encoded e = utf8_to_cp932(utf8_of(cp));
    d.add(e.bytes);
    d.add(e.lossless);
    encoded += e.lossless;
  }
  EXPECT_EQ(encoded, 9269);  // characters with a round-trip CP932 code, as ICU counts them
  EXPECT_EQ(d.h, 0xb0d8743b583f14dfull) << std::hex << d.h;
}

TEST(Cp932Backends, BrokenUtf8LikeIcu) {
  const unsigned char bytes[] = {0x41, 0x7f, 0x80, 0x8f, 0x90, 0x9f, 0xa0, 0xbf, 0xc0, 0xc1, 0xc2,
                                 0xdf, 0xe0, 0xe1, 0xed, 0xee, 0xef, 0xf0, 0xf1, 0xf4, 0xf5, 0xff};
  Digest d;
  for (unsigned char x : bytes)
    for (unsigned char y : bytes)
      for (unsigned char z : bytes)
        for (unsigned char w : bytes) {
          const std::string s{static_cast<char>(x), static_cast<char>(y), static_cast<char>(z), static_cast<char>(w)};
          bool bad = false;
          d.add(utf8_to_cp932(s).bytes);
          d.add(utf8_to_utf16le(s));
          d.add(repair_utf8(s, &bad));
          d.add(bad);
          d.add(is_valid_utf8(s));
        }
  EXPECT_EQ(d.h, 0x9ec179b45564fa97ull) << std::hex << d.h;
}

}  // namespace
