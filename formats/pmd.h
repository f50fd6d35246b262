// PMD 1.0, MikuMikuDance's original model format: structs that mirror the file and a reader that
// survives any bytes.
//
// File: "Pmd" + version f32 (1.0) + model name 20 + comment 256, then packed little-endian
// sections: vertices (u32 count x 38 bytes), face indices (u32 count x u16), materials
// (u32 x 70), bones (u16 x 39), IK chains (u16 x variable), morphs ("skins", u16 x variable),
// morph display list (u8 x u16), bone display frame names (u8 x 50), bone display list
// (u32 x 3). Then, each OPTIONAL, in this order: an English block (u8 flag, then names),
// ten toon texture names (10 x 100), rigid bodies (u32 x 83), joints (u32 x 124). The file may
// end after any of those parts.
// Text is CP932 in fixed fields cut at the first NUL; MMD pads after the NUL with 0xFD.
// Units are MMD's: 1 unit = 8 cm, left-handed, Y up, the model faces -Z; angles in radians
// (except the IK limit, stored in units of 4 radians).
//
// Reader rules:
//  - Not a PMD, a version other than 1.0, a count that does not fit in the bytes left, a cut
//    record (also inside an optional part), a face index count not a multiple of 3, an English
//    flag other than 0/1: an error naming the section and the byte offset.
//  - Indices out of range of their tables, names that are not valid CP932 (decoded with U+FFFD,
//    raw bytes kept), material index counts that do not add up to the faces, bytes after the
//    last part: warnings; the data is kept.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "formats/byte_io.h"
#include "formats/diagnostics.h"
#include "formats/pmx.h"  // Vec2f, Vec3f, Vec4f and ModelSummary

namespace odoru::formats {

using PmdName = std::array<std::uint8_t, 20>;  // CP932, NUL then 0xFD padding, raw
using PmdFrameName = std::array<std::uint8_t, 50>;
using PmdComment = std::array<std::uint8_t, 256>;
using PmdToonName = std::array<std::uint8_t, 100>;

inline constexpr std::uint16_t kPmdNoBone = 0xFFFF;

inline constexpr std::size_t kPmdHeaderSize = 283;  // "Pmd", version, name 20, comment 256
inline constexpr std::size_t kPmdVertexSize = 38;
inline constexpr std::size_t kPmdMaterialSize = 70;
inline constexpr std::size_t kPmdBoneSize = 39;
inline constexpr std::size_t kPmdRigidBodySize = 83;
inline constexpr std::size_t kPmdJointSize = 124;

struct PmdVertex {
  Vec3f position{};  // model space, MMD units
  Vec3f normal{};
  Vec2f uv{};
  std::array<std::uint16_t, 2> bones{};
  std::uint8_t weight = 100;  // bones[0]'s share in percent (0..100); bones[1] gets the rest
  std::uint8_t no_edge = 0;   // 1: no outline drawn at this vertex
};

struct PmdMaterial {
  Vec4f diffuse{};  // RGB + alpha, 0..1
  float specular_power = 0;
  Vec3f specular{};
  Vec3f ambient{};
  std::uint8_t toon = 0xFF;  // index into the toon texture list (0..9), 0xFF: toon0.bmp (none)
  std::uint8_t edge = 0;     // 1: outline drawn
  std::uint32_t index_count = 0;  // face indices drawn with this material
  PmdName texture_raw{};          // "tex.bmp", "tex.bmp*sphere.sph", ... CP932
  std::string texture;            // decoded, UTF-8
};

struct PmdBone {
  PmdName name_raw{};
  std::string name;      // decoded, UTF-8
  PmdName name_en_raw{};  // from the English block (zero when absent)
  std::string name_en;
  std::uint16_t parent = kPmdNoBone;
  std::uint16_t tail = 0;  // bone the tail points at (0 or 0xFFFF: none, by convention)
  // 0 rotate, 1 rotate + move, 2 IK, 3 unknown, 4 under IK, 5 rotation follower,
  // 6 IK target, 7 invisible, 8 twist, 9 rotation follower (ratio)
  std::uint8_t type = 0;
  // Meaning depends on type: 4, the IK bone; 9, a signed percentage by which the bone follows
  // the `tail` bone's rotation (glasses.pmd: 100 and 65436 = -100); else usually 0.
  std::uint16_t ik_parent = 0;
  Vec3f position{};             // rest position, model space
};

struct PmdIk {
  std::uint16_t bone = 0;    // the IK bone
  std::uint16_t target = 0;  // the bone pulled onto it
  std::uint16_t iterations = 0;
  float limit = 0;  // as stored: units of 4 radians per iteration
  std::vector<std::uint16_t> chain;  // links, from the target's parent upwards

  float limit_radians() const { return 4.0f * limit; }  // PMX's limit angle
};

struct PmdMorphVertex {
  std::uint32_t index = 0;  // base morph: model vertex index; others: index into the base list
  Vec3f offset{};           // base morph: absolute position; others: offset
};

struct PmdMorph {
  PmdName name_raw{};
  std::string name;
  PmdName name_en_raw{};  // none for the base morph (index 0)
  std::string name_en;
  std::uint8_t type = 0;  // 0 base, 1 eyebrow, 2 eye, 3 lip, 4 other
  std::vector<PmdMorphVertex> vertices;
};

struct PmdDisplayFrame {  // bone display frame ("枠")
  PmdFrameName name_raw{};  // names end with '\n' in MMD's own files
  std::string name;
  PmdFrameName name_en_raw{};
  std::string name_en;
};

struct PmdBoneDisplay {
  std::uint16_t bone = 0;
  std::uint8_t frame = 0;  // 1-based index into the display frames
};

struct PmdRigidBody {
  PmdName name_raw{};
  std::string name;
  std::uint16_t bone = kPmdNoBone;
  std::uint8_t group = 0;
  std::uint16_t no_collision_mask = 0;
  std::uint8_t shape = 0;  // 0 sphere, 1 box, 2 capsule
  Vec3f size{};            // radius / half extents / radius, height
  Vec3f position{};        // relative to the bone (PMX stores model space)
  Vec3f rotation{};        // Euler, radians
  float mass = 0;
  float linear_damping = 0, angular_damping = 0;
  float restitution = 0, friction = 0;
  std::uint8_t mode = 0;  // 0 follows the bone, 1 physics, 2 physics + bone position
};

struct PmdJoint {
  PmdName name_raw{};
  std::string name;
  std::uint32_t rigid_a = 0, rigid_b = 0;
  Vec3f position{}, rotation{};
  Vec3f position_min{}, position_max{};
  Vec3f rotation_min{}, rotation_max{};  // radians
  Vec3f spring_position{}, spring_rotation{};
};

struct PmdModel {
  float version = 1.0f;
  PmdName name_raw{};
  std::string name;
  PmdComment comment_raw{};
  std::string comment;
  std::vector<PmdVertex> vertices;
  std::vector<std::uint16_t> indices;  // three per triangle
  std::vector<PmdMaterial> materials;
  std::vector<PmdBone> bones;
  std::vector<PmdIk> iks;
  std::vector<PmdMorph> morphs;
  std::vector<std::uint16_t> morph_display;  // morph indices shown in the facial panel
  std::vector<PmdDisplayFrame> display_frames;
  std::vector<PmdBoneDisplay> bone_display;

  // Optional parts, in file order; each `has_` says the file carried it.
  bool has_english = false;  // the English flag byte was present
  bool english = false;      // ... and was 1: the English names below are filled
  PmdName name_en_raw{};
  std::string name_en;
  PmdComment comment_en_raw{};
  std::string comment_en;
  bool has_toons = false;
  std::array<PmdToonName, 10> toons_raw{};  // toon01.bmp .. toon10.bmp or the model's own
  std::array<std::string, 10> toons;
  bool has_rigid_bodies = false;  // the rigid body count was present
  std::vector<PmdRigidBody> rigid_bodies;
  bool has_joints = false;
  std::vector<PmdJoint> joints;
};

// True when the bytes start with "Pmd".
bool looks_like_pmd(Bytes data);

Result<PmdModel> read_pmd(Bytes data, Warnings& warnings);

// encoding "cp932"; ik_bones = IK chains.
ModelSummary summarize(const PmdModel& model);

}  // namespace odoru::formats
