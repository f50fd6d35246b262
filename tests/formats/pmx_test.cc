#include "formats/pmx.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include "byte_builder.h"
#include "formats/text.h"
#include "test_data.h"

namespace odoru::formats {
namespace {

// Appends PMX values little-endian; texts in the file's encoding, indices in their sizes.
struct PmxBytes : test::ByteBuilder {
  bool utf8 = false;
  std::uint8_t vsz = 1, tsz = 1, msz = 1, bsz = 1, osz = 1, rsz = 1;

  void text(std::string_view utf8_text) {
    const std::string bytes = utf8 ? std::string(utf8_text) : text::utf8_to_utf16le(utf8_text);
    i32(static_cast<std::int32_t>(bytes.size()));
    raw(bytes);
  }
  void index(std::uint8_t size, std::int32_t v) {
    if (size == 1) u8(static_cast<std::uint8_t>(static_cast<std::int8_t>(v)));
    else if (size == 2) u16(static_cast<std::uint16_t>(static_cast<std::int16_t>(v)));
    else i32(v);
  }
  void vertex_index(std::uint32_t v) {
    if (vsz == 1) u8(static_cast<std::uint8_t>(v));
    else if (vsz == 2) u16(static_cast<std::uint16_t>(v));
    else i32(static_cast<std::int32_t>(v));
  }
  void bone(std::int32_t v) { index(bsz, v); }
  void tex(std::int32_t v) { index(tsz, v); }
  void mat(std::int32_t v) { index(msz, v); }
  void morph(std::int32_t v) { index(osz, v); }
  void rigid(std::int32_t v) { index(rsz, v); }

  // "PMX " + version + globals + the four model texts.
  void header(bool v21, std::uint8_t additional_uvs) {
    raw("PMX ");
    if (v21) {
      raw(std::string_view("\x66\x66\x06\x40", 4));  // 2.1 as PMXEditor writes it
    } else {
      f32(2.0f);
    }
    u8(8);
    u8(utf8 ? 1 : 0);
    u8(additional_uvs);
    u8(vsz), u8(tsz), u8(msz), u8(bsz), u8(osz), u8(rsz);
    text("テストモデル");
    text("Test model");
    text("コメント\r\n二行目");
    text("comment");
  }
};

// ---- a small PMX 2.0, UTF-16LE, every index 1 byte, one additional UV ----------------------

constexpr std::size_t kMinimalVertices = 130;  // so that vertex indices 128 and 129 exist

struct Minimal {
  std::vector<std::uint8_t> bytes;
  std::size_t vertex_count_at = 0;  // offset of the vertex count
  std::size_t bone_count_at = 0;
};

Minimal minimal_pmx20() {
  PmxBytes w;
  w.header(false, 1);
  Minimal out;
  out.vertex_count_at = w.b.size();
  w.i32(kMinimalVertices);
  for (std::size_t i = 0; i < kMinimalVertices; ++i) {
    const float x = static_cast<float>(i);
    w.v3(x, 1, 2);
    w.v3(0, 1, 0);
    w.v2(0.5f, 0.25f);
    w.v4(1, 2, 3, x);
    if (i == 129) {
      w.u8(1);  // BDEF2
      w.bone(0), w.bone(1), w.f32(0.75f);
    } else {
      w.u8(0);  // BDEF1
      w.bone(0);
    }
    w.f32(1.0f);
  }
  // Faces: one triangle using vertex indices >= 128 (0x80, 0x81 as one byte: unsigned).
  w.i32(3);
  w.vertex_index(0), w.vertex_index(129), w.vertex_index(128);
  // Textures.
  w.i32(2);
  w.text("tex\\a.png");
  w.text("トゥーン.bmp");
  // Materials: one with a shared toon, one with a texture toon.
  w.i32(2);
  w.text("材質"), w.text("mat");
  w.v4(0.1f, 0.2f, 0.3f, 0.4f);
  w.v3(0.5f, 0.6f, 0.7f);
  w.f32(8.0f);
  w.v3(0.9f, 0.8f, 0.7f);
  w.u8(0x1F);
  w.v4(0, 0, 0, 1);
  w.f32(1.5f);
  w.tex(0), w.tex(-1);
  w.u8(2);
  w.u8(1), w.u8(3);  // shared toon03
  w.text("メモ");
  w.i32(3);
  w.text("材質2"), w.text("");
  w.v4(1, 1, 1, 1), w.v3(0, 0, 0), w.f32(5), w.v3(0.5f, 0.5f, 0.5f), w.u8(0x10);
  w.v4(0, 0, 0, 1), w.f32(1), w.tex(-1), w.tex(-1), w.u8(0);
  w.u8(0), w.tex(1);  // toon is texture 1
  w.text(""), w.i32(0);
  // Bones.
  out.bone_count_at = w.b.size();
  w.i32(2);
  w.text("センター"), w.text("center");
  w.v3(0, 8, 0), w.bone(-1), w.i32(0), w.u16(0x001E), w.v3(0, -1, 0);
  w.text("上半身"), w.text("upper body");
  w.v3(0, 10, 0), w.bone(0), w.i32(0), w.u16(0x001B), w.bone(-1);
  // Morphs: a vertex morph on vertices 129 and 128, a group morph using it.
  w.i32(2);
  w.text("あ"), w.text("a"), w.u8(3), w.u8(1);
  w.i32(2);
  w.vertex_index(129), w.v3(0.1f, 0.2f, 0.3f);
  w.vertex_index(128), w.v3(-1, -2, -3);
  w.text("グループ"), w.text("group"), w.u8(4), w.u8(0);
  w.i32(1);
  w.morph(0), w.f32(0.5f);
  // Display frames.
  w.i32(2);
  w.text("Root"), w.text("Root"), w.u8(1), w.i32(1), w.u8(0), w.bone(0);
  w.text("表情"), w.text("Exp"), w.u8(1), w.i32(2), w.u8(1), w.morph(0), w.u8(1), w.morph(1);
  // Rigid bodies.
  w.i32(2);
  w.text("頭"), w.text("head");
  w.bone(1), w.u8(3), w.u16(0xFFFE), w.u8(2);
  w.v3(1, 2, 3), w.v3(4, 5, 6), w.v3(0.1f, 0.2f, 0.3f);
  w.f32(1.5f), w.f32(0.5f), w.f32(0.6f), w.f32(0.7f), w.f32(0.8f), w.u8(1);
  w.text("体"), w.text("");
  w.bone(0), w.u8(0), w.u16(0xFFFF), w.u8(0);
  w.v3(1, 1, 1), w.v3(0, 0, 0), w.v3(0, 0, 0);
  w.f32(1), w.f32(0), w.f32(0), w.f32(0), w.f32(0), w.u8(0);
  // Joints.
  w.i32(1);
  w.text("首"), w.text("neck");
  w.u8(0), w.rigid(0), w.rigid(1);
  w.v3(1, 2, 3), w.v3(4, 5, 6), w.v3(-1, -2, -3), w.v3(1, 2, 3);
  w.v3(-0.1f, -0.2f, -0.3f), w.v3(0.1f, 0.2f, 0.3f), w.v3(7, 8, 9), w.v3(10, 11, 12);
  out.bytes = std::move(w.b);
  return out;
}

TEST(PmxReader, Minimal20Utf16WithUnsignedOneByteVertexIndices) {
  const Minimal file = minimal_pmx20();
  ASSERT_TRUE(looks_like_pmx(file.bytes));
  Warnings warnings;
  auto r = read_pmx(file.bytes, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(warnings.empty()) << describe(warnings.front());
  const PmxModel& m = r.value();

  EXPECT_EQ(m.version, PmxVersion::k20);
  EXPECT_EQ(m.version_value, 2.0f);
  EXPECT_EQ(m.globals.encoding, PmxEncoding::kUtf16le);
  EXPECT_EQ(m.globals.additional_uvs, 1);
  EXPECT_EQ(m.globals.vertex_index_size, 1);
  EXPECT_EQ(m.globals.rigid_index_size, 1);
  EXPECT_TRUE(m.globals.extra.empty());
  EXPECT_EQ(m.name, "テストモデル");
  EXPECT_EQ(m.name_en, "Test model");
  EXPECT_EQ(m.comment, "コメント\r\n二行目");
  EXPECT_EQ(m.comment_en, "comment");

  ASSERT_EQ(m.vertices.size(), kMinimalVertices);
  const PmxVertex& v5 = m.vertices[5];
  EXPECT_EQ(v5.position, (Vec3f{5, 1, 2}));
  EXPECT_EQ(v5.normal, (Vec3f{0, 1, 0}));
  EXPECT_EQ(v5.uv, (Vec2f{0.5f, 0.25f}));
  EXPECT_EQ(v5.additional_uv[0], (Vec4f{1, 2, 3, 5}));
  EXPECT_EQ(v5.additional_uv[1], (Vec4f{0, 0, 0, 0}));
  EXPECT_EQ(v5.weight_type, PmxWeightType::kBdef1);
  EXPECT_EQ(v5.bones, (std::array<std::int32_t, 4>{0, -1, -1, -1}));
  EXPECT_EQ(v5.weights, (std::array<float, 4>{1, 0, 0, 0}));
  EXPECT_EQ(v5.edge_scale, 1.0f);
  const PmxVertex& v129 = m.vertices[129];
  EXPECT_EQ(v129.weight_type, PmxWeightType::kBdef2);
  EXPECT_EQ(v129.bones, (std::array<std::int32_t, 4>{0, 1, -1, -1}));
  EXPECT_EQ(v129.weights, (std::array<float, 4>{0.75f, 0.25f, 0, 0}));

  // 0x81 and 0x80 as one-byte vertex indices are 129 and 128, not -127 and -128.
  EXPECT_EQ(m.indices, (std::vector<std::uint32_t>{0, 129, 128}));

  EXPECT_EQ(m.textures, (std::vector<std::string>{"tex\\a.png", "トゥーン.bmp"}));

  ASSERT_EQ(m.materials.size(), 2u);
  const PmxMaterial& mt = m.materials[0];
  EXPECT_EQ(mt.name, "材質");
  EXPECT_EQ(mt.name_en, "mat");
  EXPECT_EQ(mt.diffuse, (Vec4f{0.1f, 0.2f, 0.3f, 0.4f}));
  EXPECT_EQ(mt.specular, (Vec3f{0.5f, 0.6f, 0.7f}));
  EXPECT_EQ(mt.specular_power, 8.0f);
  EXPECT_EQ(mt.ambient, (Vec3f{0.9f, 0.8f, 0.7f}));
  EXPECT_EQ(mt.flags, 0x1F);
  EXPECT_EQ(mt.edge_color, (Vec4f{0, 0, 0, 1}));
  EXPECT_EQ(mt.edge_size, 1.5f);
  EXPECT_EQ(mt.texture, 0);
  EXPECT_EQ(mt.sphere, -1);
  EXPECT_EQ(mt.sphere_mode, 2);
  EXPECT_EQ(mt.shared_toon, 1);
  EXPECT_EQ(mt.toon, 3);
  EXPECT_EQ(mt.memo, "メモ");
  EXPECT_EQ(mt.index_count, 3);
  EXPECT_EQ(m.materials[1].name_en, "");
  EXPECT_EQ(m.materials[1].shared_toon, 0);
  EXPECT_EQ(m.materials[1].toon, 1);
  EXPECT_EQ(m.materials[1].index_count, 0);

  ASSERT_EQ(m.bones.size(), 2u);
  EXPECT_EQ(m.bones[0].name, "センター");
  EXPECT_EQ(m.bones[0].name_en, "center");
  EXPECT_EQ(m.bones[0].position, (Vec3f{0, 8, 0}));
  EXPECT_EQ(m.bones[0].parent, -1);
  EXPECT_EQ(m.bones[0].flags, 0x001E);
  EXPECT_FALSE(m.bones[0].has(PmxBone::kTailIsBone));
  EXPECT_EQ(m.bones[0].tail_offset, (Vec3f{0, -1, 0}));
  EXPECT_EQ(m.bones[0].tail_bone, -1);
  EXPECT_EQ(m.bones[1].parent, 0);
  EXPECT_TRUE(m.bones[1].has(PmxBone::kTailIsBone));
  EXPECT_EQ(m.bones[1].tail_bone, -1);

  ASSERT_EQ(m.morphs.size(), 2u);
  const PmxMorph& a = m.morphs[0];
  EXPECT_EQ(a.name, "あ");
  EXPECT_EQ(a.name_en, "a");
  EXPECT_EQ(a.panel, 3);
  EXPECT_EQ(a.type, PmxMorphType::kVertex);
  ASSERT_EQ(a.vertex.size(), 2u);
  EXPECT_EQ(a.offset_count(), 2u);
  EXPECT_EQ(a.vertex[0].vertex, 129);
  EXPECT_EQ(a.vertex[0].offset, (Vec3f{0.1f, 0.2f, 0.3f}));
  EXPECT_EQ(a.vertex[1].vertex, 128);
  EXPECT_EQ(a.vertex[1].offset, (Vec3f{-1, -2, -3}));
  const PmxMorph& g = m.morphs[1];
  EXPECT_EQ(g.type, PmxMorphType::kGroup);
  EXPECT_EQ(g.panel, 4);
  ASSERT_EQ(g.group.size(), 1u);
  EXPECT_EQ(g.group[0].morph, 0);
  EXPECT_EQ(g.group[0].weight, 0.5f);

  ASSERT_EQ(m.display_frames.size(), 2u);
  EXPECT_EQ(m.display_frames[0].name, "Root");
  EXPECT_EQ(m.display_frames[0].special, 1);
  ASSERT_EQ(m.display_frames[0].elements.size(), 1u);
  EXPECT_EQ(m.display_frames[0].elements[0].type, 0);
  EXPECT_EQ(m.display_frames[0].elements[0].index, 0);
  EXPECT_EQ(m.display_frames[1].name, "表情");
  EXPECT_EQ(m.display_frames[1].name_en, "Exp");
  ASSERT_EQ(m.display_frames[1].elements.size(), 2u);
  EXPECT_EQ(m.display_frames[1].elements[1].type, 1);
  EXPECT_EQ(m.display_frames[1].elements[1].index, 1);

  ASSERT_EQ(m.rigid_bodies.size(), 2u);
  const PmxRigidBody& rb = m.rigid_bodies[0];
  EXPECT_EQ(rb.name, "頭");
  EXPECT_EQ(rb.name_en, "head");
  EXPECT_EQ(rb.bone, 1);
  EXPECT_EQ(rb.group, 3);
  EXPECT_EQ(rb.no_collision_mask, 0xFFFE);
  EXPECT_EQ(rb.shape, 2);
  EXPECT_EQ(rb.size, (Vec3f{1, 2, 3}));
  EXPECT_EQ(rb.position, (Vec3f{4, 5, 6}));
  EXPECT_EQ(rb.rotation, (Vec3f{0.1f, 0.2f, 0.3f}));
  EXPECT_EQ(rb.mass, 1.5f);
  EXPECT_EQ(rb.linear_damping, 0.5f);
  EXPECT_EQ(rb.angular_damping, 0.6f);
  EXPECT_EQ(rb.restitution, 0.7f);
  EXPECT_EQ(rb.friction, 0.8f);
  EXPECT_EQ(rb.mode, 1);

  ASSERT_EQ(m.joints.size(), 1u);
  const PmxJoint& j = m.joints[0];
  EXPECT_EQ(j.name, "首");
  EXPECT_EQ(j.name_en, "neck");
  EXPECT_EQ(j.type, 0);
  EXPECT_EQ(j.rigid_a, 0);
  EXPECT_EQ(j.rigid_b, 1);
  EXPECT_EQ(j.position, (Vec3f{1, 2, 3}));
  EXPECT_EQ(j.rotation, (Vec3f{4, 5, 6}));
  EXPECT_EQ(j.position_min, (Vec3f{-1, -2, -3}));
  EXPECT_EQ(j.position_max, (Vec3f{1, 2, 3}));
  EXPECT_EQ(j.rotation_min, (Vec3f{-0.1f, -0.2f, -0.3f}));
  EXPECT_EQ(j.rotation_max, (Vec3f{0.1f, 0.2f, 0.3f}));
  EXPECT_EQ(j.spring_position, (Vec3f{7, 8, 9}));
  EXPECT_EQ(j.spring_rotation, (Vec3f{10, 11, 12}));
  EXPECT_TRUE(m.soft_bodies.empty());

  const ModelSummary s = summarize(m);
  EXPECT_EQ(s.format, "PMX 2.0");
  EXPECT_EQ(s.encoding, "UTF-16LE");
  EXPECT_EQ(s.name, "テストモデル");
  EXPECT_EQ(s.vertices, kMinimalVertices);
  EXPECT_EQ(s.faces, 1u);
  EXPECT_EQ(s.textures, 2u);
  EXPECT_EQ(s.materials, 2u);
  EXPECT_EQ(s.bones, 2u);
  EXPECT_EQ(s.ik_bones, 0u);
  EXPECT_EQ(s.morphs, 2u);
  EXPECT_EQ(s.display_frames, 2u);
  EXPECT_EQ(s.rigid_bodies, 2u);
  EXPECT_EQ(s.joints, 1u);
  EXPECT_EQ(s.soft_bodies, 0u);
}

// ---- PMX 2.1, UTF-8: every weight type, 2.1 morphs, a joint type, a soft body ---------------

std::vector<std::uint8_t> pmx21() {
  PmxBytes w;
  w.utf8 = true;
  w.vsz = 2, w.tsz = 1, w.msz = 1, w.bsz = 2, w.osz = 1, w.rsz = 4;
  w.header(true, 2);
  w.i32(4);
  auto head = [&](float x) {
    w.v3(x, 0, 0), w.v3(0, 0, -1), w.v2(x, 1 - x), w.v4(1, 0, 0, 1), w.v4(0, 1, 0, 1);
  };
  head(0);  // QDEF
  w.u8(4), w.bone(0), w.bone(1), w.bone(2), w.bone(-1);
  w.v4(0.4f, 0.3f, 0.2f, 0.1f), w.f32(0.5f);
  head(1);  // SDEF
  w.u8(3), w.bone(1), w.bone(2), w.f32(0.6f);
  w.v3(1, 2, 3), w.v3(4, 5, 6), w.v3(7, 8, 9), w.f32(2.0f);
  head(0.5f);  // BDEF4
  w.u8(2), w.bone(2), w.bone(1), w.bone(0), w.bone(0);
  w.v4(0.25f, 0.25f, 0.25f, 0.25f), w.f32(1.0f);
  head(0.25f);  // BDEF2
  w.u8(1), w.bone(0), w.bone(2), w.f32(1.0f), w.f32(0.0f);
  w.i32(3), w.vertex_index(0), w.vertex_index(1), w.vertex_index(2);
  w.i32(0);  // textures
  w.i32(1);  // one material drawing the triangle
  w.text("布"), w.text("cloth");
  w.v4(1, 1, 1, 1), w.v3(0, 0, 0), w.f32(5), w.v3(0.5f, 0.5f, 0.5f), w.u8(0xE1);
  w.v4(0, 0, 0, 1), w.f32(1), w.tex(-1), w.tex(-1), w.u8(0), w.u8(1), w.u8(0);
  w.text(""), w.i32(3);
  w.i32(3);  // bones
  for (int i = 0; i < 3; ++i) {
    w.text(i == 0 ? "センター" : i == 1 ? "スカート1" : "スカート2"), w.text("");
    w.v3(0, static_cast<float>(i), 0), w.bone(i - 1), w.i32(0), w.u16(0x001E), w.v3(0, 1, 0);
  }
  w.i32(5);  // morphs: flip, impulse, material, bone, additional UV 1
  w.text("フリップ"), w.text("flip"), w.u8(4), w.u8(9);
  w.i32(1), w.morph(1), w.f32(0.75f);
  w.text("インパルス"), w.text("impulse"), w.u8(4), w.u8(10);
  w.i32(1), w.rigid(0), w.u8(1), w.v3(1, 2, 3), w.v3(4, 5, 6);
  w.text("材質モーフ"), w.text(""), w.u8(4), w.u8(8);
  w.i32(1), w.mat(-1), w.u8(1);
  w.v4(1, 2, 3, 4), w.v3(5, 6, 7), w.f32(8), w.v3(9, 10, 11), w.v4(12, 13, 14, 15), w.f32(16);
  w.v4(17, 18, 19, 20), w.v4(21, 22, 23, 24), w.v4(25, 26, 27, 28);
  w.text("ボーンモーフ"), w.text(""), w.u8(4), w.u8(2);
  w.i32(1), w.bone(2), w.v3(0.5f, 0, 0), w.v4(0, 0, 0.70710677f, 0.70710677f);
  w.text("UV1"), w.text(""), w.u8(4), w.u8(4);
  w.i32(1), w.vertex_index(3), w.v4(0.1f, 0.2f, 0.3f, 0.4f);
  w.i32(0);  // display frames
  w.i32(1);  // rigid bodies
  w.text("剛体"), w.text("");
  w.bone(1), w.u8(1), w.u16(0xFFFF), w.u8(1), w.v3(1, 1, 1), w.v3(0, 1, 0), w.v3(0, 0, 0);
  w.f32(1), w.f32(0.5f), w.f32(0.5f), w.f32(0), w.f32(0.5f), w.u8(1);
  w.i32(1);  // joints: a hinge, type 5 (2.1)
  w.text("ヒンジ"), w.text("hinge"), w.u8(5), w.rigid(0), w.rigid(-1);
  for (int k = 0; k < 8; ++k) w.v3(0, 0, 0);
  w.i32(1);  // soft bodies
  w.text("スカート"), w.text("skirt");
  w.u8(0), w.mat(0), w.u8(2), w.u16(0xFFFB), w.u8(0x05);
  w.i32(2), w.i32(3), w.f32(1.5f), w.f32(0.05f), w.i32(1);
  for (int k = 0; k < 12; ++k) w.f32(static_cast<float>(k) + 0.5f);  // config
  for (int k = 0; k < 6; ++k) w.f32(static_cast<float>(k) * 0.1f);   // cluster
  w.i32(10), w.i32(11), w.i32(12), w.i32(13);                       // iterations
  w.f32(1.0f), w.f32(0.9f), w.f32(0.8f);                            // stiffness
  w.i32(2);                                                         // anchors
  w.rigid(0), w.vertex_index(1), w.u8(1);
  w.rigid(0), w.vertex_index(2), w.u8(0);
  w.i32(3), w.vertex_index(0), w.vertex_index(3), w.vertex_index(2);  // pins
  return std::move(w.b);
}

TEST(PmxReader, Pmx21Utf8WithQdefSdef21MorphsAndSoftBody) {
  const std::vector<std::uint8_t> bytes = pmx21();
  Warnings warnings;
  auto r = read_pmx(bytes, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(warnings.empty()) << describe(warnings.front());
  const PmxModel& m = r.value();
  EXPECT_EQ(m.version, PmxVersion::k21);
  EXPECT_EQ(m.version_value, 2.1f);
  EXPECT_LT(static_cast<double>(m.version_value), 2.1);  // 2.0999999: equal to 2.1 only as a float
  EXPECT_EQ(m.globals.encoding, PmxEncoding::kUtf8);
  EXPECT_EQ(m.globals.additional_uvs, 2);
  EXPECT_EQ(m.name, "テストモデル");
  EXPECT_EQ(m.comment, "コメント\r\n二行目");

  ASSERT_EQ(m.vertices.size(), 4u);
  const PmxVertex& q = m.vertices[0];
  EXPECT_EQ(q.weight_type, PmxWeightType::kQdef);
  EXPECT_EQ(q.bones, (std::array<std::int32_t, 4>{0, 1, 2, -1}));
  EXPECT_EQ(q.weights, (std::array<float, 4>{0.4f, 0.3f, 0.2f, 0.1f}));
  EXPECT_EQ(q.edge_scale, 0.5f);
  EXPECT_EQ(q.additional_uv[0], (Vec4f{1, 0, 0, 1}));
  EXPECT_EQ(q.additional_uv[1], (Vec4f{0, 1, 0, 1}));
  EXPECT_EQ(q.normal, (Vec3f{0, 0, -1}));
  const PmxVertex& sd = m.vertices[1];
  EXPECT_EQ(sd.weight_type, PmxWeightType::kSdef);
  EXPECT_EQ(sd.position, (Vec3f{1, 0, 0}));
  EXPECT_EQ(sd.uv, (Vec2f{1, 0}));
  EXPECT_EQ(sd.bones, (std::array<std::int32_t, 4>{1, 2, -1, -1}));
  EXPECT_FLOAT_EQ(sd.weights[0], 0.6f);
  EXPECT_FLOAT_EQ(sd.weights[1], 0.4f);
  EXPECT_EQ(sd.sdef_c, (Vec3f{1, 2, 3}));
  EXPECT_EQ(sd.sdef_r0, (Vec3f{4, 5, 6}));
  EXPECT_EQ(sd.sdef_r1, (Vec3f{7, 8, 9}));
  EXPECT_EQ(sd.edge_scale, 2.0f);
  EXPECT_EQ(m.vertices[2].weight_type, PmxWeightType::kBdef4);
  EXPECT_EQ(m.vertices[2].bones, (std::array<std::int32_t, 4>{2, 1, 0, 0}));
  EXPECT_EQ(m.vertices[3].weight_type, PmxWeightType::kBdef2);
  EXPECT_EQ(m.vertices[3].bones, (std::array<std::int32_t, 4>{0, 2, -1, -1}));
  EXPECT_EQ(m.vertices[3].weights, (std::array<float, 4>{1, 0, 0, 0}));
  EXPECT_EQ(m.vertices[3].edge_scale, 0.0f);

  EXPECT_EQ(m.indices, (std::vector<std::uint32_t>{0, 1, 2}));
  ASSERT_EQ(m.materials.size(), 1u);
  EXPECT_EQ(m.materials[0].flags, 0xE1);
  EXPECT_EQ(m.materials[0].toon, 0);
  EXPECT_EQ(m.bones[2].name, "スカート2");
  EXPECT_EQ(m.bones[2].parent, 1);

  ASSERT_EQ(m.morphs.size(), 5u);
  EXPECT_EQ(m.morphs[0].type, PmxMorphType::kFlip);
  ASSERT_EQ(m.morphs[0].group.size(), 1u);
  EXPECT_EQ(m.morphs[0].group[0].morph, 1);
  EXPECT_EQ(m.morphs[0].group[0].weight, 0.75f);
  EXPECT_EQ(m.morphs[1].type, PmxMorphType::kImpulse);
  ASSERT_EQ(m.morphs[1].impulse.size(), 1u);
  EXPECT_EQ(m.morphs[1].impulse[0].rigid, 0);
  EXPECT_EQ(m.morphs[1].impulse[0].local, 1);
  EXPECT_EQ(m.morphs[1].impulse[0].velocity, (Vec3f{1, 2, 3}));
  EXPECT_EQ(m.morphs[1].impulse[0].torque, (Vec3f{4, 5, 6}));
  EXPECT_EQ(m.morphs[2].type, PmxMorphType::kMaterial);
  ASSERT_EQ(m.morphs[2].material.size(), 1u);
  const PmxMaterialOffset& mo = m.morphs[2].material[0];
  EXPECT_EQ(mo.material, -1);
  EXPECT_EQ(mo.operation, 1);
  EXPECT_EQ(mo.diffuse, (Vec4f{1, 2, 3, 4}));
  EXPECT_EQ(mo.specular, (Vec3f{5, 6, 7}));
  EXPECT_EQ(mo.specular_power, 8.0f);
  EXPECT_EQ(mo.ambient, (Vec3f{9, 10, 11}));
  EXPECT_EQ(mo.edge_color, (Vec4f{12, 13, 14, 15}));
  EXPECT_EQ(mo.edge_size, 16.0f);
  EXPECT_EQ(mo.texture_tint, (Vec4f{17, 18, 19, 20}));
  EXPECT_EQ(mo.sphere_tint, (Vec4f{21, 22, 23, 24}));
  EXPECT_EQ(mo.toon_tint, (Vec4f{25, 26, 27, 28}));
  EXPECT_EQ(m.morphs[3].type, PmxMorphType::kBone);
  ASSERT_EQ(m.morphs[3].bone.size(), 1u);
  EXPECT_EQ(m.morphs[3].bone[0].bone, 2);
  EXPECT_EQ(m.morphs[3].bone[0].translation, (Vec3f{0.5f, 0, 0}));
  EXPECT_EQ(m.morphs[3].bone[0].rotation, (Quatf{0, 0, 0.70710677f, 0.70710677f}));
  EXPECT_EQ(m.morphs[4].type, PmxMorphType::kUv1);
  ASSERT_EQ(m.morphs[4].uv.size(), 1u);
  EXPECT_EQ(m.morphs[4].uv[0].vertex, 3);
  EXPECT_EQ(m.morphs[4].uv[0].offset, (Vec4f{0.1f, 0.2f, 0.3f, 0.4f}));

  ASSERT_EQ(m.joints.size(), 1u);
  EXPECT_EQ(m.joints[0].type, 5);
  EXPECT_EQ(m.joints[0].rigid_a, 0);
  EXPECT_EQ(m.joints[0].rigid_b, -1);

  ASSERT_EQ(m.soft_bodies.size(), 1u);
  const PmxSoftBody& sb = m.soft_bodies[0];
  EXPECT_EQ(sb.name, "スカート");
  EXPECT_EQ(sb.name_en, "skirt");
  EXPECT_EQ(sb.shape, 0);
  EXPECT_EQ(sb.material, 0);
  EXPECT_EQ(sb.group, 2);
  EXPECT_EQ(sb.no_collision_mask, 0xFFFB);
  EXPECT_EQ(sb.flags, PmxSoftBody::kBendingLinks | PmxSoftBody::kLinkCrossing);
  EXPECT_EQ(sb.bending_link_distance, 2);
  EXPECT_EQ(sb.cluster_count, 3);
  EXPECT_EQ(sb.total_mass, 1.5f);
  EXPECT_EQ(sb.collision_margin, 0.05f);
  EXPECT_EQ(sb.aero_model, 1);
  for (std::size_t k = 0; k < 12; ++k) EXPECT_EQ(sb.config[k], static_cast<float>(k) + 0.5f);
  for (std::size_t k = 0; k < 6; ++k) EXPECT_EQ(sb.cluster[k], static_cast<float>(k) * 0.1f);
  EXPECT_EQ(sb.iterations, (std::array<std::int32_t, 4>{10, 11, 12, 13}));
  EXPECT_EQ(sb.stiffness, (std::array<float, 3>{1.0f, 0.9f, 0.8f}));
  ASSERT_EQ(sb.anchors.size(), 2u);
  EXPECT_EQ(sb.anchors[0].rigid, 0);
  EXPECT_EQ(sb.anchors[0].vertex, 1);
  EXPECT_EQ(sb.anchors[0].near_mode, 1);
  EXPECT_EQ(sb.anchors[1].vertex, 2);
  EXPECT_EQ(sb.anchors[1].near_mode, 0);
  EXPECT_EQ(sb.pins, (std::vector<std::int32_t>{0, 3, 2}));

  const ModelSummary s = summarize(m);
  EXPECT_EQ(s.format, "PMX 2.1");
  EXPECT_EQ(s.encoding, "UTF-8");
  EXPECT_EQ(s.soft_bodies, 1u);
  EXPECT_EQ(s.faces, 1u);
}

// ---- bone index sizes 1, 2, 4 with -1, and a bone with every flag ---------------------------

// Three bones; bone 1 has every flag (tail bone index, IK with a limited and an unlimited
// link, ...), bone 2 a tail offset and an IK without links. One vertex weighted to bone 2.
std::vector<std::uint8_t> bones_file(std::uint8_t bone_size) {
  PmxBytes w;
  w.bsz = bone_size;
  w.header(false, 0);
  w.i32(1);
  w.v3(0, 0, 0), w.v3(0, 1, 0), w.v2(0, 0), w.u8(0), w.bone(2), w.f32(1);
  w.i32(0), w.i32(0), w.i32(0);  // faces, textures, materials
  w.i32(3);
  w.text("全ての親"), w.text("root");
  w.v3(0, 0, 0), w.bone(-1), w.i32(0), w.u16(0x001F), w.bone(-1);
  w.text("全部"), w.text("everything");
  w.v3(1, 2, 3), w.bone(0), w.i32(2), w.u16(0x3FBF);
  w.bone(2);                                     // tail: bone 2
  w.bone(0), w.f32(-0.5f);                       // inherit
  w.v3(0.6f, 0.8f, 0);                           // fixed axis
  w.v3(1, 0, 0), w.v3(0, 0, 1);                  // local axes
  w.i32(7);                                      // external parent key
  w.bone(2), w.i32(40), w.f32(2.0f), w.i32(2);   // IK: target, loops, limit, 2 links
  w.bone(2), w.u8(1), w.v3(-3.1415927f, 0, 0), w.v3(-0.0087266f, 0, 0);
  w.bone(0), w.u8(0);
  w.text("IK先"), w.text("");
  w.v3(4, 5, 6), w.bone(1), w.i32(-1), w.u16(0x0020), w.v3(0, 0, 1.5f);
  w.bone(-1), w.i32(0), w.f32(0.0f), w.i32(0);
  w.i32(0), w.i32(0), w.i32(0), w.i32(0);  // morphs, frames, rigid bodies, joints
  return std::move(w.b);
}

TEST(PmxReader, BoneIndexSizesAndEveryBoneFlag) {
  for (std::uint8_t size : std::initializer_list<std::uint8_t>{1, 2, 4}) {
    SCOPED_TRACE(testing::Message() << "bone index size " << int{size});
    const std::vector<std::uint8_t> bytes = bones_file(size);
    Warnings warnings;
    auto r = read_pmx(bytes, warnings);
    ASSERT_TRUE(r.ok()) << describe(r.error());
    EXPECT_TRUE(warnings.empty()) << describe(warnings.front());
    const PmxModel& m = r.value();
    EXPECT_EQ(m.globals.bone_index_size, size);
    ASSERT_EQ(m.vertices.size(), 1u);
    EXPECT_EQ(m.vertices[0].bones[0], 2);
    ASSERT_EQ(m.bones.size(), 3u);

    const PmxBone& root = m.bones[0];
    EXPECT_EQ(root.name, "全ての親");
    EXPECT_EQ(root.parent, -1);  // FF, FF FF, FF FF FF FF
    EXPECT_EQ(root.tail_bone, -1);

    const PmxBone& b = m.bones[1];
    EXPECT_EQ(b.name, "全部");
    EXPECT_EQ(b.name_en, "everything");
    EXPECT_EQ(b.position, (Vec3f{1, 2, 3}));
    EXPECT_EQ(b.parent, 0);
    EXPECT_EQ(b.layer, 2);
    EXPECT_EQ(b.flags, 0x3FBF);
    for (std::uint16_t flag :
         {PmxBone::kTailIsBone, PmxBone::kRotatable, PmxBone::kMovable, PmxBone::kVisible,
          PmxBone::kOperable, PmxBone::kIk, PmxBone::kLocalInherit, PmxBone::kInheritRotation,
          PmxBone::kInheritTranslation, PmxBone::kFixedAxis, PmxBone::kLocalAxes,
          PmxBone::kAfterPhysics, PmxBone::kExternalParent})
      EXPECT_TRUE(b.has(flag)) << flag;
    EXPECT_EQ(b.tail_bone, 2);
    EXPECT_EQ(b.tail_offset, (Vec3f{0, 0, 0}));
    EXPECT_EQ(b.inherit_parent, 0);
    EXPECT_EQ(b.inherit_ratio, -0.5f);
    EXPECT_EQ(b.fixed_axis, (Vec3f{0.6f, 0.8f, 0}));
    EXPECT_EQ(b.local_x, (Vec3f{1, 0, 0}));
    EXPECT_EQ(b.local_z, (Vec3f{0, 0, 1}));
    EXPECT_EQ(b.external_key, 7);
    EXPECT_EQ(b.ik.target, 2);
    EXPECT_EQ(b.ik.loop_count, 40);
    EXPECT_EQ(b.ik.limit_angle, 2.0f);
    ASSERT_EQ(b.ik.links.size(), 2u);
    EXPECT_EQ(b.ik.links[0].bone, 2);
    EXPECT_EQ(b.ik.links[0].has_limit, 1);
    EXPECT_EQ(b.ik.links[0].limit_min, (Vec3f{-3.1415927f, 0, 0}));
    EXPECT_EQ(b.ik.links[0].limit_max, (Vec3f{-0.0087266f, 0, 0}));
    EXPECT_EQ(b.ik.links[1].bone, 0);
    EXPECT_EQ(b.ik.links[1].has_limit, 0);
    EXPECT_EQ(b.ik.links[1].limit_min, (Vec3f{0, 0, 0}));

    const PmxBone& t = m.bones[2];
    EXPECT_EQ(t.parent, 1);
    EXPECT_EQ(t.layer, -1);
    EXPECT_FALSE(t.has(PmxBone::kTailIsBone));
    EXPECT_EQ(t.tail_bone, -1);
    EXPECT_EQ(t.tail_offset, (Vec3f{0, 0, 1.5f}));
    EXPECT_EQ(t.inherit_parent, -1);
    EXPECT_EQ(t.ik.target, -1);
    EXPECT_TRUE(t.ik.links.empty());
    EXPECT_EQ(summarize(m).ik_bones, 2u);
  }
}

TEST(PmxReader, SignedIndicesOutOfRangeWarnAndAreKept) {
  // Bone index 2 bytes: a parent of 0x8000 reads as -32768; 1 byte: 0x80 as -128.
  for (std::uint8_t size : std::initializer_list<std::uint8_t>{1, 2, 4}) {
    SCOPED_TRACE(testing::Message() << "bone index size " << int{size});
    std::vector<std::uint8_t> bytes = bones_file(size);
    PmxBytes probe;
    probe.bsz = size;
    probe.header(false, 0);
    // Bone 0's parent sits after the vertex section, 3 empty counts, the bone count, two texts
    // and the position.
    const std::size_t parent_at = probe.b.size() + 4 + (12 + 12 + 8 + 1 + size + 4) + 12 + 4 +
                                  (4 + 8) + (4 + 8) + 12;
    const std::int32_t value = size == 1 ? -128 : size == 2 ? -32768 : 1000;
    PmxBytes patch;
    patch.index(size, value);
    std::memcpy(bytes.data() + parent_at, patch.b.data(), size);
    Warnings warnings;
    auto r = read_pmx(bytes, warnings);
    ASSERT_TRUE(r.ok()) << describe(r.error());
    EXPECT_EQ(r.value().bones[0].parent, value);
    ASSERT_EQ(warnings.size(), 1u);
    EXPECT_EQ(warnings[0].section, "bones");
    EXPECT_NE(warnings[0].what.find("bone indices out of range"), std::string::npos)
        << warnings[0].what;
  }
}

// ---- damage ---------------------------------------------------------------------------------

TEST(PmxReader, EveryPrefixOfAValidFileIsAnError) {
  for (const std::vector<std::uint8_t>& bytes :
       {minimal_pmx20().bytes, pmx21(), bones_file(2)}) {
    for (std::size_t n = 0; n < bytes.size(); ++n) {
      Warnings warnings;
      auto r = read_pmx(Bytes(bytes.data(), n), warnings);
      ASSERT_FALSE(r.ok()) << "prefix of " << n << " of " << bytes.size() << " bytes was read";
      EXPECT_LE(r.error().offset, n);
      EXPECT_FALSE(r.error().section.empty());
    }
  }
}

TEST(PmxReader, HugeCountIsAnErrorNamingSectionAndOffset) {
  Minimal file = minimal_pmx20();
  const std::int32_t huge = 0x7FFFFFFF;
  std::memcpy(file.bytes.data() + file.vertex_count_at, &huge, 4);
  Warnings warnings;
  auto r = read_pmx(file.bytes, warnings);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().section, "vertices");
  EXPECT_EQ(r.error().offset, file.vertex_count_at);
  EXPECT_NE(r.error().what.find("2147483647"), std::string::npos) << r.error().what;

  file = minimal_pmx20();
  const std::int32_t negative = -1;
  std::memcpy(file.bytes.data() + file.bone_count_at, &negative, 4);
  r = read_pmx(file.bytes, warnings);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().section, "bones");
  EXPECT_EQ(r.error().offset, file.bone_count_at);

  // A bone count that fits 4-byte counts but not the 26-byte minimum bone.
  file = minimal_pmx20();
  const std::int32_t many = static_cast<std::int32_t>(file.bytes.size());
  std::memcpy(file.bytes.data() + file.bone_count_at, &many, 4);
  r = read_pmx(file.bytes, warnings);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().section, "bones");
  EXPECT_EQ(r.error().offset, file.bone_count_at);
}

TEST(PmxReader, BadTextLengthIsAnError) {
  Minimal file = minimal_pmx20();
  const std::size_t name_at = 4 + 4 + 1 + 8;  // the model name's length
  for (std::int32_t len : {-1, 0x7FFFFFF0}) {
    std::memcpy(file.bytes.data() + name_at, &len, 4);
    Warnings warnings;
    auto r = read_pmx(file.bytes, warnings);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().section, "model info");
    EXPECT_EQ(r.error().offset, name_at);
  }
}

TEST(PmxReader, BadVersionIsAnError) {
  for (float v : {1.0f, 2.2f, 2.05f, 3.0f, std::nanf("")}) {
    std::vector<std::uint8_t> bytes = minimal_pmx20().bytes;
    std::memcpy(bytes.data() + 4, &v, 4);
    Warnings warnings;
    auto r = read_pmx(bytes, warnings);
    ASSERT_FALSE(r.ok()) << v;
    EXPECT_EQ(r.error().section, "header");
    EXPECT_EQ(r.error().offset, 4u);
  }
  std::vector<std::uint8_t> bytes = minimal_pmx20().bytes;
  bytes[0] = 'P', bytes[1] = 'm', bytes[2] = 'd';
  Warnings warnings;
  EXPECT_FALSE(looks_like_pmx(bytes));
  auto r = read_pmx(bytes, warnings);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().offset, 0u);
}

TEST(PmxReader, BadGlobalsAreAnError) {
  const std::size_t globals_at = 9;  // after "PMX ", the version and the global count
  for (std::size_t k = 2; k < 8; ++k) {
    for (std::uint8_t bad : std::initializer_list<std::uint8_t>{0, 3, 8}) {
      std::vector<std::uint8_t> bytes = minimal_pmx20().bytes;
      bytes[globals_at + k] = bad;
      Warnings warnings;
      auto r = read_pmx(bytes, warnings);
      ASSERT_FALSE(r.ok()) << "index size " << int{bad} << " at global " << k;
      EXPECT_EQ(r.error().section, "globals");
      EXPECT_EQ(r.error().offset, globals_at + k);
      EXPECT_NE(r.error().what.find("index size"), std::string::npos) << r.error().what;
    }
  }
  std::vector<std::uint8_t> bytes = minimal_pmx20().bytes;
  bytes[globals_at] = 2;  // encoding
  Warnings warnings;
  EXPECT_FALSE(read_pmx(bytes, warnings).ok());
  bytes = minimal_pmx20().bytes;
  bytes[globals_at + 1] = 5;  // additional UVs
  EXPECT_FALSE(read_pmx(bytes, warnings).ok());
  bytes = minimal_pmx20().bytes;
  bytes[globals_at - 1] = 7;  // global count
  EXPECT_FALSE(read_pmx(bytes, warnings).ok());
}

TEST(PmxReader, UnknownWeightTypeIsAnError) {
  Minimal file = minimal_pmx20();
  // The first vertex's weight type follows position, normal, uv and one additional UV.
  const std::size_t type_at = file.vertex_count_at + 4 + 32 + 16;
  ASSERT_EQ(file.bytes[type_at], 0);
  file.bytes[type_at] = 5;
  Warnings warnings;
  auto r = read_pmx(file.bytes, warnings);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().section, "vertices");
  EXPECT_EQ(r.error().offset, type_at);
}

TEST(PmxReader, TrailingBytesAreAWarningWithTheOffset) {
  std::vector<std::uint8_t> bytes = minimal_pmx20().bytes;
  const std::size_t end = bytes.size();
  bytes.insert(bytes.end(), {1, 2, 3});
  Warnings warnings;
  auto r = read_pmx(bytes, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].offset, end);
  EXPECT_EQ(warnings[0].section, "end");
}

TEST(PmxReader, InvalidTextWarnsOnceAndKeepsGoing) {
  PmxBytes w;
  w.utf8 = true;
  w.raw("PMX "), w.f32(2.0f), w.u8(8), w.u8(1), w.u8(0);
  for (int k = 0; k < 6; ++k) w.u8(1);
  w.i32(3), w.raw("a\xFF" "b");  // not UTF-8
  w.i32(2), w.raw("\xC3\x28");   // a lead byte without its continuation
  w.text(""), w.text("");
  for (int k = 0; k < 9; ++k) w.i32(0);
  Warnings warnings;
  auto r = read_pmx(w.b, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_EQ(r.value().name, "a\xEF\xBF\xBD" "b");
  EXPECT_EQ(r.value().name_en, "\xEF\xBF\xBD(");
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].section, "model info");
}

// ---- real files -----------------------------------------------------------------------------

const PmxBone* find_bone(const PmxModel& m, std::string_view name) {
  for (const PmxBone& b : m.bones)
    if (b.name == name) return &b;
  return nullptr;
}

TEST(PmxReader, RealHatsuneMikuPmx20) {
  ODORU_REAL_FILE(path, "mmd/MMD-Blender__blender_mmd_tools__hatsune_miku.pmx");
  const std::vector<std::uint8_t> bytes = test::slurp(path);
  ASSERT_EQ(bytes.size(), 1459049u);
  Warnings warnings;
  auto r = read_pmx(bytes, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(warnings.empty()) << describe(warnings.front());  // also: ends exactly at EOF
  const PmxModel& m = r.value();
  EXPECT_EQ(m.version, PmxVersion::k20);
  EXPECT_EQ(m.globals.encoding, PmxEncoding::kUtf16le);
  EXPECT_EQ(m.globals.additional_uvs, 2);
  EXPECT_EQ(m.globals.vertex_index_size, 2);
  EXPECT_EQ(m.name, "初音ミク");
  const ModelSummary s = summarize(m);
  EXPECT_EQ(s.vertices, 14590u);
  EXPECT_EQ(s.faces, 14987u);
  EXPECT_EQ(s.textures, 1u);
  EXPECT_EQ(s.materials, 17u);
  EXPECT_EQ(s.bones, 122u);
  EXPECT_EQ(s.ik_bones, 7u);
  EXPECT_EQ(s.morphs, 19u);
  EXPECT_EQ(s.rigid_bodies, 45u);
  EXPECT_EQ(s.joints, 27u);
  EXPECT_EQ(s.soft_bodies, 0u);

  const PmxBone* ik = find_bone(m, "左足ＩＫ");
  ASSERT_NE(ik, nullptr);
  EXPECT_TRUE(ik->has(PmxBone::kIk));
  EXPECT_EQ(ik->flags, 0x003F);
  EXPECT_EQ(ik->parent, -1);
  EXPECT_EQ(ik->layer, 1);
  ASSERT_TRUE(ik->has(PmxBone::kTailIsBone));
  ASSERT_GE(ik->tail_bone, 0);
  EXPECT_EQ(m.bones[static_cast<std::size_t>(ik->tail_bone)].name, "左足ＩＫ先");
  EXPECT_NEAR(ik->position[0], 0.875424f, 1e-5f);
  EXPECT_NEAR(ik->position[1], 1.34f, 1e-5f);
  EXPECT_EQ(ik->position[2], 0.0f);
  EXPECT_EQ(ik->inherit_parent, -1);
  ASSERT_GE(ik->ik.target, 0);
  EXPECT_EQ(m.bones[static_cast<std::size_t>(ik->ik.target)].name, "左足首");
  EXPECT_EQ(ik->ik.loop_count, 40);
  EXPECT_NEAR(ik->ik.limit_angle, 2.0f, 1e-5f);
  ASSERT_EQ(ik->ik.links.size(), 2u);
  const PmxIkLink& knee = ik->ik.links[0];
  EXPECT_EQ(m.bones[static_cast<std::size_t>(knee.bone)].name, "左ひざ");
  EXPECT_EQ(knee.has_limit, 1);
  EXPECT_NEAR(knee.limit_min[0], -3.14159265f, 1e-5f);
  EXPECT_NEAR(knee.limit_max[0], -0.5f * 3.14159265f / 180.0f, 1e-6f);  // -0.5 degree
  EXPECT_EQ(knee.limit_min[1], 0.0f);
  EXPECT_EQ(knee.limit_max[2], 0.0f);
  const PmxIkLink& leg = ik->ik.links[1];
  EXPECT_EQ(m.bones[static_cast<std::size_t>(leg.bone)].name, "左足");
  EXPECT_EQ(leg.has_limit, 0);
}

TEST(PmxReader, RealMlibSampleModel) {
  ODORU_REAL_FILE(path, "mmd/miu200521358__mlib_go__sample_model.pmx");
  const std::vector<std::uint8_t> bytes = test::slurp(path);
  Warnings warnings;
  auto r = read_pmx(bytes, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(warnings.empty()) << describe(warnings.front());
  const PmxModel& m = r.value();
  EXPECT_EQ(m.name, "v2配布用素体03");
  const ModelSummary s = summarize(m);
  EXPECT_EQ(s.vertices, 22744u);
  EXPECT_EQ(s.faces, 37879u);
  EXPECT_EQ(s.materials, 20u);
  EXPECT_EQ(s.textures, 33u);
  EXPECT_EQ(s.bones, 160u);
  EXPECT_EQ(s.ik_bones, 4u);
  EXPECT_EQ(s.morphs, 171u);
  EXPECT_EQ(s.rigid_bodies, 0u);
  EXPECT_EQ(s.joints, 0u);

  const PmxBone* cancel = find_bone(m, "腰キャンセル左");
  ASSERT_NE(cancel, nullptr);
  EXPECT_TRUE(cancel->has(PmxBone::kInheritRotation));
  ASSERT_GE(cancel->inherit_parent, 0);
  EXPECT_EQ(m.bones[static_cast<std::size_t>(cancel->inherit_parent)].name, "腰");
  EXPECT_EQ(cancel->inherit_ratio, -1.0f);

  const PmxBone* twist = find_bone(m, "左腕捩");
  ASSERT_NE(twist, nullptr);
  EXPECT_TRUE(twist->has(PmxBone::kFixedAxis));
  EXPECT_TRUE(twist->has(PmxBone::kLocalAxes));
  // The axis runs along the arm: down and out to the model's left (+X), about 35 degrees.
  EXPECT_NEAR(twist->fixed_axis[0], 0.819152f, 1e-5f);
  EXPECT_NEAR(twist->fixed_axis[1], -0.573576f, 1e-5f);
  EXPECT_NEAR(twist->fixed_axis[2], 0.0f, 1e-5f);

  const PmxBone* twist1 = find_bone(m, "左腕捩1");
  ASSERT_NE(twist1, nullptr);
  EXPECT_EQ(m.bones[static_cast<std::size_t>(twist1->inherit_parent)].name, "左腕捩");
  EXPECT_EQ(twist1->inherit_ratio, 0.25f);
}

TEST(PmxReader, RealPmx21Utf8SoftBody) {
  ODORU_REAL_FILE(path, "mmd/miu200521358__mlib_go__sample_model_PMX2.1_UTF-8.pmx");
  const std::vector<std::uint8_t> bytes = test::slurp(path);
  ASSERT_EQ(bytes.size(), 362u);
  Warnings warnings;
  auto r = read_pmx(bytes, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(warnings.empty()) << describe(warnings.front());  // read to exactly byte 362
  const PmxModel& m = r.value();
  EXPECT_EQ(m.version, PmxVersion::k21);
  EXPECT_EQ(m.globals.encoding, PmxEncoding::kUtf8);
  EXPECT_EQ(m.name, "サンプルモデル迪卢克");
  EXPECT_TRUE(m.vertices.empty());
  ASSERT_EQ(m.bones.size(), 1u);
  EXPECT_EQ(m.bones[0].name, "センター");
  EXPECT_EQ(m.bones[0].name_en, "center");
  ASSERT_EQ(m.display_frames.size(), 2u);
  EXPECT_EQ(m.display_frames[0].name, "Root");
  EXPECT_EQ(m.display_frames[1].name, "表情");
  ASSERT_EQ(m.soft_bodies.size(), 1u);
  const PmxSoftBody& sb = m.soft_bodies[0];
  EXPECT_EQ(sb.name, "新規SoftBody1");
  EXPECT_EQ(sb.material, -1);
  EXPECT_EQ(sb.no_collision_mask, 0xFFFF);
  EXPECT_EQ(sb.flags, PmxSoftBody::kBendingLinks | PmxSoftBody::kLinkCrossing);
  EXPECT_EQ(sb.bending_link_distance, 2);
  EXPECT_EQ(sb.total_mass, 1.0f);
  EXPECT_NEAR(sb.collision_margin, 0.05f, 1e-7f);
  EXPECT_TRUE(sb.anchors.empty());
  EXPECT_TRUE(sb.pins.empty());
  EXPECT_EQ(summarize(m).soft_bodies, 1u);
}

TEST(PmxReader, RealFilesCutInHalfAreErrors) {
  for (const char* name : {"mmd/MMD-Blender__blender_mmd_tools__hatsune_miku.pmx",
                           "mmd/miu200521358__mlib_go__sample_model.pmx",
                           "mmd/miu200521358__mlib_go__sample_model_PMX2.1_UTF-8.pmx"}) {
    ODORU_REAL_FILE(path, name);
    const std::vector<std::uint8_t> bytes = test::slurp(path);
    Warnings warnings;
    auto r = read_pmx(Bytes(bytes.data(), bytes.size() / 2), warnings);
    ASSERT_FALSE(r.ok()) << name;
    EXPECT_FALSE(r.error().section.empty());
    EXPECT_LE(r.error().offset, bytes.size() / 2);
  }
}

}  // namespace
}  // namespace odoru::formats
