// VMD records built by hand: the expected bytes are written out here from the layout in
// FORMATS.md, not produced by the writer under test.
#include "formats/vmd.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "formats/text.h"

namespace odoru::formats {
namespace {

std::vector<std::uint8_t> from_hex(std::string_view hex) {
  std::vector<std::uint8_t> out;
  int hi = -1;
  for (char c : hex) {
    int v = (c >= '0' && c <= '9') ? c - '0' : (c >= 'a' && c <= 'f') ? c - 'a' + 10 : -1;
    if (v < 0) continue;
    if (hi < 0) {
      hi = v;
    } else {
      out.push_back(static_cast<std::uint8_t>(hi * 16 + v));
      hi = -1;
    }
  }
  return out;
}

// "Vocaloid Motion Data 0002" + 5 NUL, then a 20-byte model name "miku" (NUL padded).
const char* kHeaderHex =
    "566f63616c6f6964204d6f74696f6e20446174612030303032 0000000000"
    "6d696b75 00000000000000000000000000000000";

// One bone key: センター (83 5a 83 93 83 5e 81 5b), frame 30, position (1, 2, -0.5),
// rotation (0, 0, 0, 1), linear curves as old MMD wrote them.
const char* kBoneKeyHex =
    "835a8393835e815b 00000000000000"  // name, 15 bytes
    "1e000000"                          // frame 30
    "0000803f 00000040 000000bf"        // position 1, 2, -0.5
    "00000000 00000000 00000000 0000803f"  // rotation x y z w
    "14141414 14141414 6b6b6b6b 6b6b6b6b"  // row 0
    "141414 14141414 6b6b6b6b 6b6b6b6b 01"  // row 1
    "1414 14141414 6b6b6b6b 6b6b6b6b 0100"  // row 2
    "14 14141414 6b6b6b6b 6b6b6b6b 010000";  // row 3

TEST(VmdWriter, BoneKeyBytesAreTheDocumentedLayout) {
  VmdMotion m;
  m.model_name = text::to_field<20>("miku");
  BoneKey k;
  k.name = text::to_field<15>(text::utf8_to_cp932("センター").bytes);
  k.frame = 30;
  k.position = {1.0f, 2.0f, -0.5f};
  k.rotation = {0, 0, 0, 1};
  k.interpolation = BoneInterpolation::make({kLinearBezier, kLinearBezier, kLinearBezier,
                                             kLinearBezier});
  m.bones.push_back(k);
  m.sections = 2;  // bone and morph counts only, as a file that ends after the morph section
  const std::vector<std::uint8_t> expected =
      from_hex(std::string(kHeaderHex) + "01000000" + kBoneKeyHex + "00000000");
  EXPECT_EQ(write_vmd(m), expected);
}

TEST(VmdInterpolation, EachChannelIsReadFromItsOwnRow) {
  // C = [Xx1 Yx1 Zx1 Rx1 | Xy1 Yy1 Zy1 Ry1 | Xx2 Yx2 Zx2 Rx2 | Xy2 Yy2 Zy2 Ry2]
  //   = [ 1  2  3  4 | 11 12 13 14 | 21 22 23 24 | 31 32 33 34 ] (decimal), row k = C << k.
  const std::array<Bezier, 4> curves = {Bezier{1, 11, 21, 31}, Bezier{2, 12, 22, 32},
                                        Bezier{3, 13, 23, 33}, Bezier{4, 14, 24, 34}};
  const BoneInterpolation b = BoneInterpolation::make(curves);
  const std::vector<std::uint8_t> expected = from_hex(
      "01020304 0b0c0d0e 15161718 1f202122"
      "020304 0b0c0d0e 15161718 1f202122 01"
      "0304 0b0c0d0e 15161718 1f202122 0100"
      "04 0b0c0d0e 15161718 1f202122 010000");
  ASSERT_EQ(expected.size(), 64u);
  EXPECT_TRUE(std::equal(expected.begin(), expected.end(), b.bytes.begin()));
  for (int c = 0; c < 4; ++c) EXPECT_EQ(b.curve(static_cast<BoneChannel>(c)), curves[c]);
  EXPECT_FALSE(b.physics_off());

  // MMD 9 writes 00 00 or 63 0F into row 0 bytes 2-3; Z and R must still come from rows 2, 3.
  BoneInterpolation mmd9 = b;
  mmd9.bytes[2] = 0x63;
  mmd9.bytes[3] = 0x0F;
  EXPECT_TRUE(mmd9.physics_off());
  EXPECT_EQ(mmd9.curve(BoneChannel::kZ), curves[2]);
  EXPECT_EQ(mmd9.curve(BoneChannel::kRotation), curves[3]);
  EXPECT_TRUE(BoneInterpolation::make(curves, true).physics_off());
  mmd9.bytes[3] = 0x00;
  EXPECT_FALSE(mmd9.physics_off());  // only 63 0F means off
}

// Builds a complete file with one record in every section, from bytes written out by hand.
std::vector<std::uint8_t> every_section_file() {
  std::string hex = kHeaderHex;
  hex += "01000000";
  hex += kBoneKeyHex;
  // morph あ (82 a0), frame 5, weight 0.25
  hex += "01000000 82a0 00000000000000000000000000 05000000 0000803e";
  // camera: frame 0, distance -45, target (0, 10, 0), rotation (0.5, 0, 0), interpolation
  // 24 bytes 20 107 20 107 ..., view angle 30, perspective 0
  hex += "01000000 00000000 000034c2 00000000 00002041 00000000 0000003f 00000000 00000000";
  hex += "146b146b 146b146b 146b146b 146b146b 146b146b 146b146b 1e000000 00";
  // light: frame 0, colour (0.6, 0.6, 0.6), direction (-0.5, -1, 0.5)
  hex += "01000000 00000000 9a99193f 9a99193f 9a99193f 000000bf 000080bf 0000003f";
  // self shadow: frame 0, mode 1, distance 0.0088
  hex += "01000000 00000000 01 e02d103c";
  // show/IK: frame 0, show 1, two IK states 左足ＩＫ on, 右足ＩＫ off
  hex += "01000000 00000000 01 02000000";
  hex += "8db691ab8268826a 000000000000000000000000 01";
  hex += "8945 91ab8268826a 000000000000000000000000 00";
  return from_hex(hex);
}

TEST(VmdReader, ReadsEverySection) {
  const auto file = every_section_file();
  Warnings w;
  auto r = read_vmd(file, w);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(w.empty());
  const VmdMotion& m = r.value();
  EXPECT_EQ(m.version, VmdVersion::kV2);
  EXPECT_EQ(m.sections, 6);
  ASSERT_EQ(m.bones.size(), 1u);
  EXPECT_EQ(text::cp932_to_utf8(text::until_nul(m.bones[0].name)), "センター");
  EXPECT_EQ(m.bones[0].frame, 30u);
  EXPECT_EQ(m.bones[0].position[2], -0.5f);
  EXPECT_EQ(m.bones[0].rotation[3], 1.0f);
  ASSERT_EQ(m.morphs.size(), 1u);
  EXPECT_EQ(text::cp932_to_utf8(text::until_nul(m.morphs[0].name)), "あ");
  EXPECT_EQ(m.morphs[0].frame, 5u);
  EXPECT_EQ(m.morphs[0].weight, 0.25f);
  ASSERT_EQ(m.cameras.size(), 1u);
  EXPECT_EQ(m.cameras[0].distance, -45.0f);
  EXPECT_EQ(m.cameras[0].target[1], 10.0f);
  EXPECT_EQ(m.cameras[0].rotation[0], 0.5f);
  EXPECT_EQ(m.cameras[0].interpolation[1], 107);
  EXPECT_EQ(m.cameras[0].view_angle, 30u);
  EXPECT_EQ(m.cameras[0].perspective, 0);
  ASSERT_EQ(m.lights.size(), 1u);
  EXPECT_FLOAT_EQ(m.lights[0].color[0], 0.6f);
  EXPECT_EQ(m.lights[0].direction[1], -1.0f);
  ASSERT_EQ(m.shadows.size(), 1u);
  EXPECT_EQ(m.shadows[0].mode, 1);
  EXPECT_FLOAT_EQ(m.shadows[0].distance, 0.0088f);
  ASSERT_EQ(m.show_ik.size(), 1u);
  ASSERT_EQ(m.show_ik[0].ik.size(), 2u);
  EXPECT_EQ(text::cp932_to_utf8(text::until_nul(m.show_ik[0].ik[1].name)), "右足ＩＫ");
  EXPECT_EQ(m.show_ik[0].ik[0].enabled, 1);
  EXPECT_EQ(m.show_ik[0].ik[1].enabled, 0);
  EXPECT_EQ(last_frame(m), 30u);
  EXPECT_EQ(write_vmd(m), file);
}

TEST(VmdReader, FileMayEndAtAnySectionBoundary) {
  const auto full = every_section_file();
  // Offsets of each section count: header 50, bones 4 + 111, morphs 4 + 23, camera 4 + 61,
  // light 4 + 28, shadow 4 + 9.
  const std::size_t ends[] = {50, 165, 192, 257, 289, 302};
  for (int sections = 0; sections < 6; ++sections) {
    const std::vector<std::uint8_t> cut(full.begin(), full.begin() + ends[sections]);
    Warnings w;
    auto r = read_vmd(cut, w);
    ASSERT_TRUE(r.ok());
    EXPECT_TRUE(w.empty()) << sections;
    EXPECT_EQ(r.value().sections, sections);
    EXPECT_EQ(write_vmd(r.value()), cut) << "sections " << sections;
  }
}

TEST(VmdReader, OldSignatureHasATenByteName) {
  std::string hex = "566f63616c6f6964204d6f74696f6e20446174612066696c65 0000000000";
  hex += "8f8989b9837e834e 0000";  // 初音ミク in a 10-byte name
  hex += "01000000";
  hex += kBoneKeyHex;
  const auto file = from_hex(hex);
  Warnings w;
  auto r = read_vmd(file, w);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.value().version, VmdVersion::kOld);
  EXPECT_EQ(r.value().model_name_size(), 10u);
  EXPECT_EQ(text::cp932_to_utf8(text::until_nul(r.value().model_name)), "初音ミク");
  ASSERT_EQ(r.value().bones.size(), 1u);
  EXPECT_EQ(r.value().bones[0].frame, 30u);
  EXPECT_EQ(write_vmd(r.value()), file);
}

TEST(VmdReader, SignatureJunkAfterTheNulIsKept) {
  auto file = every_section_file();
  std::memcpy(file.data() + 26, "JKLM", 4);
  Warnings w;
  auto r = read_vmd(file, w);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(write_vmd(r.value()), file);
}

TEST(VmdReader, DamagedCountDropsTheRestWithAWarning) {
  auto file = every_section_file();
  // The light count sits after header 50 + bones 115 + morphs 27 + camera 65 = byte 257.
  file[257] = 0xE7;
  file[258] = file[259] = file[260] = 0xFF;
  Warnings w;
  auto r = read_vmd(file, w);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.value().bones.size(), 1u);
  EXPECT_EQ(r.value().morphs.size(), 1u);
  EXPECT_EQ(r.value().cameras.size(), 1u);
  EXPECT_TRUE(r.value().lights.empty());
  EXPECT_TRUE(r.value().show_ik.empty());
  EXPECT_EQ(r.value().sections, 3);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].section, "light keys");
  EXPECT_EQ(w[0].offset, 257u);
  EXPECT_NE(w[0].what.find("4294967271"), std::string::npos) << w[0].what;
}

TEST(VmdReader, BadIkCountInShowIkIsCaught) {
  auto file = every_section_file();
  // show/IK count at 302, record at 306: frame 4, show 1, then n at 311.
  file[311] = 0xFF;
  file[312] = 0xFF;
  Warnings w;
  auto r = read_vmd(file, w);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r.value().show_ik.empty());
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].offset, 306u);
}

TEST(VmdReader, TrailingBytesAreReported) {
  auto file = every_section_file();
  file.push_back(0);
  file.push_back(0);
  Warnings w;
  auto r = read_vmd(file, w);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].offset, file.size() - 2);
}

TEST(VmdReader, NotAVmdIsAnError) {
  Warnings w;
  const std::string text = "Vocaloid Pose Data file";
  auto r = read_vmd(Bytes(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()), w);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().section, "signature");
  auto header_only = from_hex(kHeaderHex);
  header_only.resize(40);
  auto cut = read_vmd(header_only, w);
  ASSERT_FALSE(cut.ok());
  EXPECT_EQ(cut.error().section, "header");
}

TEST(VmdReader, InvalidNameIsWarnedOnceAndKept) {
  auto file = every_section_file();
  // Make the bone name end in a lone lead byte (0x83) and the morph name an unassigned pair.
  file[54 + 8] = 0x83;
  file[165 + 4] = 0x85;
  file[165 + 5] = 0x40;
  Warnings w;
  auto r = read_vmd(file, w);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].section, "names");
  EXPECT_EQ(w[0].offset, 54u);
  EXPECT_NE(w[0].what.find("センター\uFFFD"), std::string::npos) << w[0].what;
  EXPECT_EQ(write_vmd(r.value()), file);
}

TEST(VmdReader, EveryPrefixReadsOrFailsCleanly) {
  const auto full = every_section_file();
  for (std::size_t n = 0; n < full.size(); ++n) {
    const std::vector<std::uint8_t> cut(full.begin(), full.begin() + n);
    Warnings w;
    auto r = read_vmd(cut, w);
    if (n < 50) {
      EXPECT_FALSE(r.ok()) << n;
    } else {
      ASSERT_TRUE(r.ok()) << n;
      // What was kept is a prefix of what the full file holds.
      EXPECT_LE(write_vmd(r.value()).size(), n);
    }
  }
}

}  // namespace
}  // namespace odoru::formats
