#include "formats/pmd.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "byte_builder.h"
#include "formats/text.h"
#include "test_data.h"

namespace odoru::formats {
namespace {

// Appends PMD values little-endian; names as CP932 fields padded like MMD (NUL, then 0xFD).
struct PmdBytes : test::ByteBuilder {
  // A fixed field of `size` bytes holding the CP932 form of a UTF-8 name.
  void name(std::string_view utf8, std::size_t size) {
    const std::string cp932 = text::utf8_to_cp932(utf8).bytes;
    std::vector<std::uint8_t> field(size, 0xFD);
    const std::size_t n = std::min(cp932.size(), size);
    std::memcpy(field.data(), cp932.data(), n);
    if (n < size) field[n] = 0;
    b.insert(b.end(), field.begin(), field.end());
  }
};

// Offsets of the optional parts' starts (a file cut exactly there is valid).
struct HandMade {
  std::vector<std::uint8_t> bytes;
  std::size_t english_at = 0, toons_at = 0, rigid_at = 0, joints_at = 0;
};

// Three vertices, one triangle, two materials, three bones, one IK chain, three morphs (base +
// 2), both display lists, two frame names, English names, toons, two rigid bodies, one joint.
HandMade hand_made() {
  PmdBytes w;
  w.raw("Pmd");
  w.f32(1.0f);
  w.name("テストモデル", 20);
  w.name("コメント\n二行目", 256);
  w.u32(3);
  for (int i = 0; i < 3; ++i) {
    const float x = static_cast<float>(i);
    w.v3(x, 2 * x, -x), w.v3(0, 1, 0), w.v2(x / 2, 1 - x / 2);
    w.u16(static_cast<std::uint16_t>(i)), w.u16(2), w.u8(static_cast<std::uint8_t>(100 - 25 * i));
    w.u8(i == 2 ? 1 : 0);
  }
  w.u32(3), w.u16(0), w.u16(2), w.u16(1);
  w.u32(2);
  w.v4(0.1f, 0.2f, 0.3f, 0.4f), w.f32(5), w.v3(0.5f, 0.6f, 0.7f), w.v3(0.8f, 0.9f, 1.0f);
  w.u8(3), w.u8(1), w.u32(3), w.name("tex.bmp*sph.sph", 20);
  w.v4(1, 1, 1, 1), w.f32(0), w.v3(0, 0, 0), w.v3(0, 0, 0);
  w.u8(0xFF), w.u8(0), w.u32(0), w.name("", 20);
  w.u16(3);  // bones
  w.name("センター", 20), w.u16(0xFFFF), w.u16(1), w.u8(1), w.u16(0), w.v3(0, 8, 0);
  w.name("左ひざ", 20), w.u16(0), w.u16(2), w.u8(0), w.u16(0), w.v3(1, 5, 0);
  w.name("左足ＩＫ", 20), w.u16(0), w.u16(0), w.u8(2), w.u16(0), w.v3(1, 1, 0);
  w.u16(1);  // IK chains
  w.u16(2), w.u16(1), w.u8(2), w.u16(40), w.f32(0.5f), w.u16(1), w.u16(0);
  w.u16(3);  // morphs
  w.name("base", 20), w.u32(2), w.u8(0);
  w.u32(0), w.v3(0, 0, 0), w.u32(2), w.v3(2, 4, -2);
  w.name("まばたき", 20), w.u32(1), w.u8(2), w.u32(1), w.v3(0, -0.5f, 0);
  w.name("あ", 20), w.u32(0), w.u8(3);
  w.u8(2), w.u16(1), w.u16(2);  // morph display list
  w.u8(2);                      // display frame names
  w.name("センター\n", 50), w.name("足\n", 50);
  w.u32(2), w.u16(1), w.u8(1), w.u16(2), w.u8(2);  // bone display list
  HandMade out;
  out.english_at = w.b.size();
  w.u8(1);
  w.name("Test model", 20), w.name("comment", 256);
  w.name("center", 20), w.name("knee_L", 20), w.name("leg IK_L", 20);
  w.name("blink", 20), w.name("a", 20);  // morphs 1 and 2: the base has no English name
  w.name("Center", 50), w.name("Legs", 50);
  out.toons_at = w.b.size();
  for (int i = 1; i <= 10; ++i) w.name(i == 10 ? "toon10.bmp" : "toon0" + std::to_string(i) + ".bmp", 100);
  out.rigid_at = w.b.size();
  w.u32(2);
  w.name("頭", 20), w.u16(0), w.u8(3), w.u16(0xFFFE), w.u8(1);
  w.v3(1, 2, 3), w.v3(4, 5, 6), w.v3(0.1f, 0.2f, 0.3f);
  w.f32(1.5f), w.f32(0.5f), w.f32(0.6f), w.f32(0.7f), w.f32(0.8f), w.u8(2);
  w.name("浮き", 20), w.u16(0xFFFF), w.u8(0), w.u16(0xFFFF), w.u8(0);
  w.v3(1, 1, 1), w.v3(0, 0, 0), w.v3(0, 0, 0);
  w.f32(1), w.f32(0), w.f32(0), w.f32(0), w.f32(0), w.u8(0);
  out.joints_at = w.b.size();
  w.u32(1);
  w.name("首", 20), w.u32(0), w.u32(1);
  w.v3(1, 2, 3), w.v3(4, 5, 6), w.v3(-1, -2, -3), w.v3(1, 2, 3);
  w.v3(-0.1f, -0.2f, -0.3f), w.v3(0.1f, 0.2f, 0.3f), w.v3(7, 8, 9), w.v3(10, 11, 12);
  out.bytes = std::move(w.b);
  return out;
}

TEST(PmdReader, HandMadeFileWithEveryPart) {
  const HandMade file = hand_made();
  ASSERT_TRUE(looks_like_pmd(file.bytes));
  Warnings warnings;
  auto r = read_pmd(file.bytes, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(warnings.empty()) << describe(warnings.front());
  const PmdModel& m = r.value();
  EXPECT_EQ(m.version, 1.0f);
  EXPECT_EQ(m.name, "テストモデル");
  EXPECT_EQ(m.comment, "コメント\n二行目");
  // The raw field keeps MMD's padding: CP932 bytes, NUL, then 0xFD.
  EXPECT_EQ(m.name_raw[12], 0);
  EXPECT_EQ(m.name_raw[13], 0xFD);
  EXPECT_EQ(m.name_raw[19], 0xFD);

  ASSERT_EQ(m.vertices.size(), 3u);
  EXPECT_EQ(m.vertices[1].position, (Vec3f{1, 2, -1}));
  EXPECT_EQ(m.vertices[1].normal, (Vec3f{0, 1, 0}));
  EXPECT_EQ(m.vertices[1].uv, (Vec2f{0.5f, 0.5f}));
  EXPECT_EQ(m.vertices[1].bones, (std::array<std::uint16_t, 2>{1, 2}));
  EXPECT_EQ(m.vertices[1].weight, 75);
  EXPECT_EQ(m.vertices[1].no_edge, 0);
  EXPECT_EQ(m.vertices[2].no_edge, 1);
  EXPECT_EQ(m.indices, (std::vector<std::uint16_t>{0, 2, 1}));

  ASSERT_EQ(m.materials.size(), 2u);
  const PmdMaterial& mt = m.materials[0];
  EXPECT_EQ(mt.diffuse, (Vec4f{0.1f, 0.2f, 0.3f, 0.4f}));
  EXPECT_EQ(mt.specular_power, 5.0f);
  EXPECT_EQ(mt.specular, (Vec3f{0.5f, 0.6f, 0.7f}));
  EXPECT_EQ(mt.ambient, (Vec3f{0.8f, 0.9f, 1.0f}));
  EXPECT_EQ(mt.toon, 3);
  EXPECT_EQ(mt.edge, 1);
  EXPECT_EQ(mt.index_count, 3u);
  EXPECT_EQ(mt.texture, "tex.bmp*sph.sph");
  EXPECT_EQ(m.materials[1].toon, 0xFF);
  EXPECT_EQ(m.materials[1].texture, "");

  ASSERT_EQ(m.bones.size(), 3u);
  EXPECT_EQ(m.bones[0].name, "センター");
  EXPECT_EQ(m.bones[0].name_en, "center");
  EXPECT_EQ(m.bones[0].parent, kPmdNoBone);
  EXPECT_EQ(m.bones[0].tail, 1);
  EXPECT_EQ(m.bones[0].type, 1);
  EXPECT_EQ(m.bones[0].position, (Vec3f{0, 8, 0}));
  EXPECT_EQ(m.bones[2].name, "左足ＩＫ");
  EXPECT_EQ(m.bones[2].name_en, "leg IK_L");
  EXPECT_EQ(m.bones[2].type, 2);

  ASSERT_EQ(m.iks.size(), 1u);
  const PmdIk& ik = m.iks[0];
  EXPECT_EQ(ik.bone, 2);
  EXPECT_EQ(ik.target, 1);
  EXPECT_EQ(ik.iterations, 40);
  EXPECT_EQ(ik.limit, 0.5f);
  EXPECT_EQ(ik.limit_radians(), 2.0f);
  EXPECT_EQ(ik.chain, (std::vector<std::uint16_t>{1, 0}));

  ASSERT_EQ(m.morphs.size(), 3u);
  EXPECT_EQ(m.morphs[0].name, "base");
  EXPECT_EQ(m.morphs[0].name_en, "");
  EXPECT_EQ(m.morphs[0].type, 0);
  ASSERT_EQ(m.morphs[0].vertices.size(), 2u);
  EXPECT_EQ(m.morphs[0].vertices[1].index, 2u);
  EXPECT_EQ(m.morphs[0].vertices[1].offset, (Vec3f{2, 4, -2}));
  EXPECT_EQ(m.morphs[1].name, "まばたき");
  EXPECT_EQ(m.morphs[1].name_en, "blink");
  EXPECT_EQ(m.morphs[1].type, 2);
  ASSERT_EQ(m.morphs[1].vertices.size(), 1u);
  EXPECT_EQ(m.morphs[1].vertices[0].index, 1u);
  EXPECT_EQ(m.morphs[1].vertices[0].offset, (Vec3f{0, -0.5f, 0}));
  EXPECT_EQ(m.morphs[2].name_en, "a");
  EXPECT_TRUE(m.morphs[2].vertices.empty());
  EXPECT_EQ(m.morph_display, (std::vector<std::uint16_t>{1, 2}));

  ASSERT_EQ(m.display_frames.size(), 2u);
  EXPECT_EQ(m.display_frames[0].name, "センター\n");
  EXPECT_EQ(m.display_frames[1].name_en, "Legs");
  ASSERT_EQ(m.bone_display.size(), 2u);
  EXPECT_EQ(m.bone_display[1].bone, 2);
  EXPECT_EQ(m.bone_display[1].frame, 2);

  EXPECT_TRUE(m.has_english);
  EXPECT_TRUE(m.english);
  EXPECT_EQ(m.name_en, "Test model");
  EXPECT_EQ(m.comment_en, "comment");
  EXPECT_TRUE(m.has_toons);
  EXPECT_EQ(m.toons[0], "toon01.bmp");
  EXPECT_EQ(m.toons[9], "toon10.bmp");

  EXPECT_TRUE(m.has_rigid_bodies);
  ASSERT_EQ(m.rigid_bodies.size(), 2u);
  const PmdRigidBody& rb = m.rigid_bodies[0];
  EXPECT_EQ(rb.name, "頭");
  EXPECT_EQ(rb.bone, 0);
  EXPECT_EQ(rb.group, 3);
  EXPECT_EQ(rb.no_collision_mask, 0xFFFE);
  EXPECT_EQ(rb.shape, 1);
  EXPECT_EQ(rb.size, (Vec3f{1, 2, 3}));
  EXPECT_EQ(rb.position, (Vec3f{4, 5, 6}));
  EXPECT_EQ(rb.rotation, (Vec3f{0.1f, 0.2f, 0.3f}));
  EXPECT_EQ(rb.mass, 1.5f);
  EXPECT_EQ(rb.linear_damping, 0.5f);
  EXPECT_EQ(rb.angular_damping, 0.6f);
  EXPECT_EQ(rb.restitution, 0.7f);
  EXPECT_EQ(rb.friction, 0.8f);
  EXPECT_EQ(rb.mode, 2);
  EXPECT_EQ(m.rigid_bodies[1].bone, kPmdNoBone);

  EXPECT_TRUE(m.has_joints);
  ASSERT_EQ(m.joints.size(), 1u);
  const PmdJoint& j = m.joints[0];
  EXPECT_EQ(j.name, "首");
  EXPECT_EQ(j.rigid_a, 0u);
  EXPECT_EQ(j.rigid_b, 1u);
  EXPECT_EQ(j.position, (Vec3f{1, 2, 3}));
  EXPECT_EQ(j.rotation, (Vec3f{4, 5, 6}));
  EXPECT_EQ(j.position_min, (Vec3f{-1, -2, -3}));
  EXPECT_EQ(j.position_max, (Vec3f{1, 2, 3}));
  EXPECT_EQ(j.rotation_min, (Vec3f{-0.1f, -0.2f, -0.3f}));
  EXPECT_EQ(j.rotation_max, (Vec3f{0.1f, 0.2f, 0.3f}));
  EXPECT_EQ(j.spring_position, (Vec3f{7, 8, 9}));
  EXPECT_EQ(j.spring_rotation, (Vec3f{10, 11, 12}));

  const ModelSummary s = summarize(m);
  EXPECT_EQ(s.format, "PMD 1.0");
  EXPECT_EQ(s.encoding, "cp932");
  EXPECT_EQ(s.name, "テストモデル");
  EXPECT_EQ(s.vertices, 3u);
  EXPECT_EQ(s.faces, 1u);
  EXPECT_EQ(s.materials, 2u);
  EXPECT_EQ(s.bones, 3u);
  EXPECT_EQ(s.ik_bones, 1u);
  EXPECT_EQ(s.morphs, 3u);
  EXPECT_EQ(s.rigid_bodies, 2u);
  EXPECT_EQ(s.joints, 1u);
}

TEST(PmdReader, FileMayEndAfterEachOptionalPart) {
  const HandMade file = hand_made();
  for (std::size_t end : {file.english_at, file.toons_at, file.rigid_at, file.joints_at}) {
    Warnings warnings;
    auto r = read_pmd(Bytes(file.bytes.data(), end), warnings);
    ASSERT_TRUE(r.ok()) << end << ": " << describe(r.error());
    EXPECT_TRUE(warnings.empty()) << describe(warnings.front());
    const PmdModel& m = r.value();
    EXPECT_EQ(m.has_english, end > file.english_at);
    EXPECT_EQ(m.has_toons, end > file.toons_at);
    EXPECT_EQ(m.has_rigid_bodies, end > file.rigid_at);
    EXPECT_FALSE(m.has_joints);
    EXPECT_EQ(m.bones[1].name_en, end > file.english_at ? "knee_L" : "");
  }
}

TEST(PmdReader, EnglishFlagZero) {
  PmdBytes w;
  w.raw("Pmd"), w.f32(1.0f), w.name("x", 20), w.name("", 256);
  w.u32(0), w.u32(0), w.u32(0), w.u16(0), w.u16(0), w.u16(0), w.u8(0), w.u8(0), w.u32(0);
  w.u8(0);  // no English names; the toon list follows directly
  for (int i = 0; i < 10; ++i) w.name("t.bmp", 100);
  Warnings warnings;
  auto r = read_pmd(w.b, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(warnings.empty());
  EXPECT_TRUE(r.value().has_english);
  EXPECT_FALSE(r.value().english);
  EXPECT_TRUE(r.value().has_toons);
  EXPECT_EQ(r.value().toons[3], "t.bmp");
  EXPECT_FALSE(r.value().has_rigid_bodies);
}

TEST(PmdReader, EveryOtherPrefixIsAnError) {
  const HandMade file = hand_made();
  const std::size_t valid[] = {file.english_at, file.toons_at, file.rigid_at, file.joints_at,
                               file.bytes.size()};
  for (std::size_t n = 0; n <= file.bytes.size(); ++n) {
    Warnings warnings;
    auto r = read_pmd(Bytes(file.bytes.data(), n), warnings);
    const bool boundary = std::find(std::begin(valid), std::end(valid), n) != std::end(valid);
    ASSERT_EQ(r.ok(), boundary) << "prefix of " << n << " of " << file.bytes.size() << " bytes";
    if (!r.ok()) {
      EXPECT_LE(r.error().offset, n);
      EXPECT_FALSE(r.error().section.empty());
    }
  }
}

TEST(PmdReader, HugeCountIsAnErrorNamingSectionAndOffset) {
  HandMade file = hand_made();
  const std::uint32_t huge = 0xFFFFFFF0;
  std::memcpy(file.bytes.data() + kPmdHeaderSize, &huge, 4);
  Warnings warnings;
  auto r = read_pmd(file.bytes, warnings);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().section, "vertices");
  EXPECT_EQ(r.error().offset, kPmdHeaderSize);
  EXPECT_NE(r.error().what.find("4294967280"), std::string::npos) << r.error().what;

  file = hand_made();
  std::memcpy(file.bytes.data() + file.rigid_at, &huge, 4);
  r = read_pmd(file.bytes, warnings);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().section, "rigid bodies");
  EXPECT_EQ(r.error().offset, file.rigid_at);
}

TEST(PmdReader, BadHeaderAndFlagsAreErrors) {
  std::vector<std::uint8_t> bytes = hand_made().bytes;
  const float v = 2.0f;
  std::memcpy(bytes.data() + 3, &v, 4);
  Warnings warnings;
  auto r = read_pmd(bytes, warnings);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().section, "header");
  EXPECT_EQ(r.error().offset, 3u);

  bytes = hand_made().bytes;
  bytes[0] = 'X';
  EXPECT_FALSE(looks_like_pmd(bytes));
  EXPECT_FALSE(read_pmd(bytes, warnings).ok());

  HandMade file = hand_made();
  file.bytes[file.english_at] = 2;
  r = read_pmd(file.bytes, warnings);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().section, "English names");
  EXPECT_EQ(r.error().offset, file.english_at);

  // A face index count that is not a multiple of 3.
  file = hand_made();
  const std::size_t faces_at = kPmdHeaderSize + 4 + 3 * kPmdVertexSize;
  file.bytes[faces_at] = 2;
  r = read_pmd(file.bytes, warnings);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().section, "faces");
  EXPECT_EQ(r.error().offset, faces_at);
}

TEST(PmdReader, OutOfRangeIndicesAndTrailingBytesWarn) {
  HandMade file = hand_made();
  // The first face index -> 9 (3 vertices).
  file.bytes[kPmdHeaderSize + 4 + 3 * kPmdVertexSize + 4] = 9;
  const std::size_t end = file.bytes.size();
  file.bytes.push_back(0);
  Warnings warnings;
  auto r = read_pmd(file.bytes, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_EQ(r.value().indices[0], 9);
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_EQ(warnings[0].section, "faces");
  EXPECT_EQ(warnings[1].section, "end");
  EXPECT_EQ(warnings[1].offset, end);
}

TEST(PmdReader, InvalidCp932NameWarnsOnceAndKeepsTheBytes) {
  HandMade file = hand_made();
  const std::size_t bone_names = kPmdHeaderSize + 4 + 3 * kPmdVertexSize + 4 + 6 + 4 +
                                 2 * kPmdMaterialSize + 2;
  file.bytes[bone_names + 0] = 0x81;  // a lone lead byte, then the NUL
  file.bytes[bone_names + 1] = 0x00;
  file.bytes[bone_names + kPmdBoneSize] = 0x82;
  file.bytes[bone_names + kPmdBoneSize + 1] = 0x00;
  Warnings warnings;
  auto r = read_pmd(file.bytes, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].section, "bones");
  EXPECT_EQ(warnings[0].offset, bone_names);
  EXPECT_EQ(r.value().bones[0].name_raw[0], 0x81);
  EXPECT_NE(r.value().bones[0].name.find("\xEF\xBF\xBD"), std::string::npos);
}

TEST(PmdReader, RealGlasses) {
  ODORU_REAL_FILE(path, "mmd/mmdagent-ex__example__glasses.pmd");
  const std::vector<std::uint8_t> bytes = test::slurp(path);
  ASSERT_EQ(bytes.size(), 451449u);
  Warnings warnings;
  auto r = read_pmd(bytes, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(warnings.empty()) << describe(warnings.front());  // also: ends exactly at EOF
  const PmdModel& m = r.value();
  EXPECT_EQ(m.name, "モブメガネ2");
  ASSERT_EQ(m.bones.size(), 17u);
  EXPECT_EQ(m.bones[0].name, "全ての親");
  EXPECT_EQ(m.bones[0].parent, kPmdNoBone);
  // The raw field: CP932 全ての親 (8 bytes), NUL, 0xFD padding.
  EXPECT_EQ(m.bones[0].name_raw[8], 0);
  EXPECT_EQ(m.bones[0].name_raw[9], 0xFD);
  EXPECT_EQ(m.bones[3].name, "センター");
  EXPECT_EQ(m.bones[3].name_en, "center");
  ASSERT_EQ(m.morphs.size(), 18u);
  EXPECT_EQ(m.morphs[0].name, "base");
  EXPECT_EQ(m.morphs[0].type, 0);
  EXPECT_TRUE(m.has_english);
  EXPECT_TRUE(m.english);
  EXPECT_TRUE(m.has_toons);
  EXPECT_EQ(m.toons[0], "toon01.bmp");
  EXPECT_TRUE(m.has_rigid_bodies);
  EXPECT_TRUE(m.has_joints);
  const ModelSummary s = summarize(m);
  EXPECT_EQ(s.encoding, "cp932");
  EXPECT_EQ(s.vertices, 2864u);
  EXPECT_EQ(s.faces, 5136u);
  EXPECT_EQ(s.materials, 7u);
  EXPECT_EQ(s.bones, 17u);
  EXPECT_EQ(s.ik_bones, 0u);
  EXPECT_EQ(s.morphs, 18u);
  EXPECT_EQ(s.rigid_bodies, 0u);
  EXPECT_EQ(s.joints, 0u);
}

TEST(PmdReader, RealGlassesCutInHalfIsAnError) {
  ODORU_REAL_FILE(path, "mmd/mmdagent-ex__example__glasses.pmd");
  const std::vector<std::uint8_t> bytes = test::slurp(path);
  Warnings warnings;
  auto r = read_pmd(Bytes(bytes.data(), bytes.size() / 2), warnings);
  ASSERT_FALSE(r.ok());
  EXPECT_FALSE(r.error().section.empty());
  EXPECT_LE(r.error().offset, bytes.size() / 2);
}

}  // namespace
}  // namespace odoru::formats
