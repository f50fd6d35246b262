// CP932 and UTF-16 text. Expected bytes come from the CP932 code table (cross-checked with
// glibc's iconv: `printf 髙 | iconv -f utf-8 -t cp932 | xxd -p` gives fbfc).
#include "formats/text.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace odoru::formats::text {
namespace {

std::vector<std::uint8_t> bytes(std::initializer_list<int> b) {
  std::vector<std::uint8_t> v;
  for (int x : b) v.push_back(static_cast<std::uint8_t>(x));
  return v;
}
std::string hex(std::string_view s) {
  std::string out;
  static const char* digits = "0123456789abcdef";
  for (unsigned char c : s) {
    out += digits[c >> 4];
    out += digits[c & 15];
  }
  return out;
}

TEST(Cp932, DecodesTheCharactersStrictShiftJisLacks) {
  // 髙 and 﨑 are IBM/NEC extensions, ～ is the full-width tilde, ① an NEC special.
  EXPECT_EQ(cp932_to_utf8(bytes({0xFB, 0xFC})), "髙");
  EXPECT_EQ(cp932_to_utf8(bytes({0xFA, 0xB1})), "﨑");
  EXPECT_EQ(cp932_to_utf8(bytes({0x81, 0x60})), "～");
  EXPECT_EQ(cp932_to_utf8(bytes({0x87, 0x40})), "①");
  // 初音ミク, as in issue1.vmd's model name.
  EXPECT_EQ(cp932_to_utf8(bytes({0x8F, 0x89, 0x89, 0xB9, 0x83, 0x7E, 0x83, 0x4E})), "初音ミク");
  // Half-width katakana are single bytes (ｾﾝﾀｰ).
  EXPECT_EQ(cp932_to_utf8(bytes({0xBE, 0xDD, 0xC0, 0xB0})), "ｾﾝﾀｰ");
  // Backslash stays a backslash, not a yen sign.
  EXPECT_EQ(cp932_to_utf8(bytes({0x5C})), "\\");
}

TEST(Cp932, EncodesTheSameBytesBack) {
  EXPECT_EQ(hex(utf8_to_cp932("髙").bytes), "fbfc");
  EXPECT_EQ(hex(utf8_to_cp932("﨑").bytes), "fab1");
  EXPECT_EQ(hex(utf8_to_cp932("～").bytes), "8160");
  EXPECT_EQ(hex(utf8_to_cp932("①").bytes), "8740");
  EXPECT_EQ(hex(utf8_to_cp932("左足ＩＫ").bytes), "8db691ab8268826a");
  EXPECT_TRUE(utf8_to_cp932("センター").lossless);
}

TEST(Cp932, MarksCharactersWithoutACode) {
  const Encoded e = utf8_to_cp932("a😀b");  // no emoji in CP932
  EXPECT_EQ(e.bytes, "a?b");
  EXPECT_FALSE(e.lossless);
  const Encoded bad = utf8_to_cp932(std::string("x\xC3", 2));  // invalid UTF-8
  EXPECT_EQ(bad.bytes, "x?");
  EXPECT_FALSE(bad.lossless);
}

TEST(Cp932, NameCutMidCharacterShowsASubstitute) {
  // "右ひざ" cut after the lead byte of ざ (0x82 0xB4): MMD's raw 15-byte truncation does this.
  bool invalid = false;
  EXPECT_EQ(cp932_to_utf8(bytes({0x89, 0x45, 0x82, 0xD0, 0x82}), &invalid), "右ひ\uFFFD");
  EXPECT_TRUE(invalid);
  // A lead byte followed by ASCII: only the lead byte is lost.
  invalid = false;
  EXPECT_EQ(cp932_to_utf8(bytes({0x81, 0x41, 0x81, 0x20, 0x41}), &invalid), "、\uFFFD A");
  EXPECT_TRUE(invalid);
  // A valid name sets nothing.
  invalid = false;
  cp932_to_utf8(bytes({0x89, 0x45}), &invalid);
  EXPECT_FALSE(invalid);
}

TEST(Cp932, TruncatesByRawBytesLikeMmd) {
  // 右足首ＩＫ親ボーン is 18 bytes in CP932; MMD keeps 15 and so splits ー (0x81 0x5B).
  const std::string name = utf8_to_cp932("右足首ＩＫ親ボーン").bytes;
  ASSERT_EQ(name.size(), 18u);
  const std::string_view cut = truncate_raw(name, 15);
  EXPECT_EQ(cut.size(), 15u);
  EXPECT_EQ(static_cast<unsigned char>(cut.back()), 0x81);
  const auto field = to_field<15>(name);
  EXPECT_TRUE(name_matches(field, "右足首ＩＫ親ボーン"));
  EXPECT_TRUE(name_matches(field, "右足首ＩＫ親ボーンX"));  // collides after the cut, as in MMD
  EXPECT_FALSE(name_matches(field, "右足首ＩＫ親"));
}

TEST(Cp932, FieldsPadAfterTheNul) {
  const auto f = to_field<15>("abc", 0xFD);
  EXPECT_EQ(f[3], 0);
  EXPECT_EQ(f[4], 0xFD);
  EXPECT_EQ(f[14], 0xFD);
  EXPECT_EQ(until_nul(f).size(), 3u);
  const auto full = to_field<4>("abcdef");
  EXPECT_EQ(until_nul(full).size(), 4u);  // no NUL when the name fills the field
  EXPECT_TRUE(name_matches(to_field<15>(utf8_to_cp932("センター").bytes), "センター"));
  EXPECT_FALSE(name_matches(to_field<15>(utf8_to_cp932("センター").bytes), "グルーブ"));
}

TEST(Utf16, DecodesSurrogatesAndFlagsDamage) {
  EXPECT_EQ(utf16le_to_utf8(bytes({0x1D, 0x52, 0xF3, 0x97})), "初音");
  EXPECT_EQ(utf16le_to_utf8(bytes({0x3D, 0xD8, 0x00, 0xDE})), "😀");
  bool invalid = false;
  EXPECT_EQ(utf16le_to_utf8(bytes({0x3D, 0xD8, 0x41, 0x00}), &invalid), "\uFFFDA");
  EXPECT_TRUE(invalid);
  invalid = false;
  EXPECT_EQ(utf16le_to_utf8(bytes({0x41, 0x00, 0x42}), &invalid), "A\uFFFD");
  EXPECT_TRUE(invalid);
  EXPECT_EQ(utf8_to_utf16le("初音😀"),
            std::string("\x1D\x52\xF3\x97\x3D\xD8\x00\xDE", 8));
}

TEST(Utf8, Validates) {
  EXPECT_TRUE(is_valid_utf8("サンプルモデル迪卢克"));
  EXPECT_FALSE(is_valid_utf8(std::string("\xE3\x82", 2)));
  EXPECT_FALSE(is_valid_utf8(std::string("\xC0\xAF", 2)));  // overlong
}

TEST(Utf8, RepairsOneBadByteAtATime) {
  bool invalid = false;
  EXPECT_EQ(repair_utf8("サンプルモデル迪卢克😀", &invalid), "サンプルモデル迪卢克😀");
  EXPECT_FALSE(invalid);
  EXPECT_EQ(repair_utf8("", &invalid), "");
  EXPECT_FALSE(invalid);

  // Overlong: '/' (U+002F) written with two bytes and with three.
  EXPECT_EQ(repair_utf8("a\xC0\xAF" "b", &invalid), "a\uFFFD\uFFFDb");
  EXPECT_TRUE(invalid);
  EXPECT_EQ(repair_utf8("\xE0\x80\xAF"), "\uFFFD\uFFFD\uFFFD");
  // A surrogate (U+D800) written as UTF-8.
  EXPECT_EQ(repair_utf8("\xED\xA0\x80"), "\uFFFD\uFFFD\uFFFD");
  // Truncated sequences: the first two bytes of "ア" (E3 82 A2) at the end and before ASCII.
  EXPECT_EQ(repair_utf8("モ\xE3\x82"), "モ\uFFFD\uFFFD");
  EXPECT_EQ(repair_utf8("\xE3\x82" "A"), "\uFFFD\uFFFDA");
  // A stray continuation byte and a byte that never appears in UTF-8.
  EXPECT_EQ(repair_utf8("\x80" "x\xFF"), "\uFFFDx\uFFFD");
}

}  // namespace
}  // namespace odoru::formats::text
