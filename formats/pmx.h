// PMX 2.0 / 2.1, the MikuMikuDance model format of PMXEditor and MMD 7.39+: structs that mirror
// the file and a reader that survives any bytes.
//
// File: "PMX " + version f32 (2.0 or 2.1), a u8 count of global bytes (8) and those bytes
// (text encoding, additional UV count, six index sizes), four texts (model name, English name,
// comment, English comment), then the sections, each an i32 count and variable-size records:
// vertices, faces (an index count), textures, materials, bones, morphs, display frames, rigid
// bodies, joints, and in 2.1 soft bodies. Text is an i32 byte length + bytes, UTF-16LE or UTF-8.
// Indices are 1, 2 or 4 bytes; vertex indices of 1 and 2 bytes are unsigned, every other index
// is signed and -1 means none.
// Units are MMD's: 1 unit = 8 cm, left-handed, Y up, the model faces -Z; angles in radians.
//
// Reader rules:
//  - Not a PMX, an unknown version, bad globals, a cut record, a count that cannot fit in the
//    bytes left, or a value that decides a layout and is unknown (weight type, morph type, ...):
//    an error naming the section and the byte offset. No partial model: a model with a damaged
//    section cannot be trusted (every later section's layout depends on the bytes before it).
//  - Indices out of range of their table, text that is not valid in the file's encoding (decoded
//    with U+FFFD), 2.1 features in a 2.0 file, material index counts that do not add up to the
//    faces, bytes after the last section: warnings; the data is kept.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "formats/byte_io.h"
#include "formats/diagnostics.h"

namespace odoru::formats {

// The same aliases as vmd.h (redeclaring an alias to the same type is allowed).
using Vec2f = std::array<float, 2>;
using Vec3f = std::array<float, 3>;
using Vec4f = std::array<float, 4>;
using Quatf = std::array<float, 4>;  // x, y, z, w as stored

enum class PmxVersion : std::uint8_t { k20, k21 };
enum class PmxEncoding : std::uint8_t { kUtf16le = 0, kUtf8 = 1 };

// The global bytes after the version. Index sizes are 1, 2 or 4 bytes.
struct PmxGlobals {
  PmxEncoding encoding = PmxEncoding::kUtf16le;  // of every text in the file
  std::uint8_t additional_uvs = 0;               // 0..4 extra Vec4f per vertex
  std::uint8_t vertex_index_size = 4;
  std::uint8_t texture_index_size = 4;
  std::uint8_t material_index_size = 4;
  std::uint8_t bone_index_size = 4;
  std::uint8_t morph_index_size = 4;
  std::uint8_t rigid_index_size = 4;
  std::vector<std::uint8_t> extra;  // global bytes after the eight known ones (none in 2.0/2.1)
};

enum class PmxWeightType : std::uint8_t {
  kBdef1 = 0,  // one bone, weight 1
  kBdef2 = 1,  // two bones, weight of the first stored, the second gets 1 - w
  kBdef4 = 2,  // four bones, four weights (not necessarily summing to 1)
  kSdef = 3,   // like BDEF2, plus the spherical-deform centre C and the points R0, R1
  kQdef = 4,   // 2.1: dual-quaternion skinning, stored like BDEF4
};

struct PmxVertex {
  Vec3f position{};  // model space, MMD units
  Vec3f normal{};
  Vec2f uv{};        // texture coordinates, origin at the top left
  std::array<Vec4f, 4> additional_uv{};  // the first PmxGlobals::additional_uvs are read
  PmxWeightType weight_type = PmxWeightType::kBdef1;
  std::array<std::int32_t, 4> bones{-1, -1, -1, -1};  // unused slots stay -1
  // BDEF1: {1, 0, 0, 0}. BDEF2/SDEF: {w, 1 - w, 0, 0} where only w is stored in the file.
  // BDEF4/QDEF: the four stored weights.
  std::array<float, 4> weights{1, 0, 0, 0};
  Vec3f sdef_c{}, sdef_r0{}, sdef_r1{};  // SDEF only; model space
  float edge_scale = 1;                  // multiplies the material's edge size
};

struct PmxMaterial {
  // Drawing flags (u8).
  static constexpr std::uint8_t kDoubleSided = 0x01;
  static constexpr std::uint8_t kGroundShadow = 0x02;
  static constexpr std::uint8_t kCastShadow = 0x04;     // onto the self-shadow map
  static constexpr std::uint8_t kReceiveShadow = 0x08;  // self-shadow
  static constexpr std::uint8_t kEdge = 0x10;
  static constexpr std::uint8_t kVertexColor = 0x20;  // 2.1: additional UV 1 is a colour
  static constexpr std::uint8_t kPointDraw = 0x40;    // 2.1
  static constexpr std::uint8_t kLineDraw = 0x80;     // 2.1

  std::string name, name_en;
  Vec4f diffuse{};  // RGBA, 0..1
  Vec3f specular{};
  float specular_power = 0;
  Vec3f ambient{};
  std::uint8_t flags = 0;
  Vec4f edge_color{};  // RGBA
  float edge_size = 0;  // pixels-ish, MMD's own scale
  std::int32_t texture = -1;  // texture index, -1 none
  std::int32_t sphere = -1;   // texture index, -1 none
  std::uint8_t sphere_mode = 0;  // 0 off, 1 multiply (.sph), 2 add (.spa), 3 sub-texture
  // 1: toon is one of MMD's shared toon01..toon10.bmp, 0..9 stored as a u8.
  // 0: toon is a texture index (-1 none).
  std::uint8_t shared_toon = 0;
  std::int32_t toon = -1;
  std::string memo;
  std::int32_t index_count = 0;  // face indices (3 per triangle) drawn with this material
};

struct PmxIkLink {
  std::int32_t bone = -1;
  std::uint8_t has_limit = 0;
  Vec3f limit_min{}, limit_max{};  // Euler, radians; read only when has_limit
};

struct PmxIk {
  std::int32_t target = -1;  // the bone the IK pulls onto this bone
  std::int32_t loop_count = 0;
  float limit_angle = 0;  // radians per iteration
  std::vector<PmxIkLink> links;
};

struct PmxBone {
  // Flags (u16).
  static constexpr std::uint16_t kTailIsBone = 0x0001;  // tail_bone, else tail_offset
  static constexpr std::uint16_t kRotatable = 0x0002;
  static constexpr std::uint16_t kMovable = 0x0004;
  static constexpr std::uint16_t kVisible = 0x0008;
  static constexpr std::uint16_t kOperable = 0x0010;
  static constexpr std::uint16_t kIk = 0x0020;
  static constexpr std::uint16_t kLocalInherit = 0x0080;
  static constexpr std::uint16_t kInheritRotation = 0x0100;
  static constexpr std::uint16_t kInheritTranslation = 0x0200;
  static constexpr std::uint16_t kFixedAxis = 0x0400;
  static constexpr std::uint16_t kLocalAxes = 0x0800;
  static constexpr std::uint16_t kAfterPhysics = 0x1000;  // deform after physics
  static constexpr std::uint16_t kExternalParent = 0x2000;

  std::string name, name_en;
  Vec3f position{};  // rest position, model space (absolute), MMD units
  std::int32_t parent = -1;
  std::int32_t layer = 0;  // deform order
  std::uint16_t flags = 0;
  std::int32_t tail_bone = -1;  // when kTailIsBone
  Vec3f tail_offset{};          // otherwise: offset from position
  std::int32_t inherit_parent = -1;  // when kInheritRotation or kInheritTranslation
  float inherit_ratio = 0;           // may be negative (腰キャンセル: -1)
  Vec3f fixed_axis{};                // when kFixedAxis (direction, model space)
  Vec3f local_x{}, local_z{};        // when kLocalAxes
  std::int32_t external_key = 0;     // when kExternalParent
  PmxIk ik;                          // when kIk

  bool has(std::uint16_t flag) const { return (flags & flag) != 0; }
};

enum class PmxMorphType : std::uint8_t {
  kGroup = 0,
  kVertex = 1,
  kBone = 2,
  kUv = 3,
  kUv1 = 4,  // additional UV 1..4
  kUv2 = 5,
  kUv3 = 6,
  kUv4 = 7,
  kMaterial = 8,
  kFlip = 9,      // 2.1
  kImpulse = 10,  // 2.1
};

struct PmxGroupOffset {  // group and flip morphs
  std::int32_t morph = -1;
  float weight = 0;
};
struct PmxVertexOffset {
  std::int32_t vertex = 0;
  Vec3f offset{};  // MMD units
};
struct PmxBoneOffset {
  std::int32_t bone = -1;
  Vec3f translation{};
  Quatf rotation{0, 0, 0, 1};
};
struct PmxUvOffset {  // UV and additional UV morphs
  std::int32_t vertex = 0;
  Vec4f offset{};  // UV morphs use x, y
};
struct PmxMaterialOffset {
  std::int32_t material = -1;  // -1: every material
  std::uint8_t operation = 0;  // 0 multiply, 1 add
  Vec4f diffuse{};
  Vec3f specular{};
  float specular_power = 0;
  Vec3f ambient{};
  Vec4f edge_color{};
  float edge_size = 0;
  Vec4f texture_tint{}, sphere_tint{}, toon_tint{};
};
struct PmxImpulseOffset {
  std::int32_t rigid = -1;
  std::uint8_t local = 0;  // 1: velocity and torque in the body's local axes
  Vec3f velocity{}, torque{};
};

// One morph; only the offset list of its type is filled.
struct PmxMorph {
  std::string name, name_en;
  std::uint8_t panel = 0;  // 0 hidden, 1 eyebrow, 2 eye, 3 mouth, 4 other
  PmxMorphType type = PmxMorphType::kVertex;
  std::vector<PmxGroupOffset> group;      // kGroup, kFlip
  std::vector<PmxVertexOffset> vertex;    // kVertex
  std::vector<PmxBoneOffset> bone;        // kBone
  std::vector<PmxUvOffset> uv;            // kUv .. kUv4
  std::vector<PmxMaterialOffset> material;  // kMaterial
  std::vector<PmxImpulseOffset> impulse;  // kImpulse

  std::size_t offset_count() const {
    return group.size() + vertex.size() + bone.size() + uv.size() + material.size() +
           impulse.size();
  }
};

struct PmxDisplayElement {
  std::uint8_t type = 0;     // 0 bone, 1 morph
  std::int32_t index = -1;   // bone or morph index
};
struct PmxDisplayFrame {
  std::string name, name_en;
  std::uint8_t special = 0;  // 1: MMD's fixed frames (Root, 表情)
  std::vector<PmxDisplayElement> elements;
};

struct PmxRigidBody {
  std::string name, name_en;
  std::int32_t bone = -1;
  std::uint8_t group = 0;                // 0..15
  std::uint16_t no_collision_mask = 0;   // bit g set: collides with group g (MMD shows it inverted)
  std::uint8_t shape = 0;                // 0 sphere, 1 box, 2 capsule
  Vec3f size{};                          // radius / half extents / radius, height
  Vec3f position{};                      // model space
  Vec3f rotation{};                      // Euler, radians
  float mass = 0;
  float linear_damping = 0, angular_damping = 0;
  float restitution = 0, friction = 0;
  std::uint8_t mode = 0;  // 0 follows the bone, 1 physics, 2 physics + bone position
};

struct PmxJoint {
  std::string name, name_en;
  std::uint8_t type = 0;  // 0 spring 6DOF; 2.1 adds 1 6DOF, 2 P2P, 3 cone twist, 4 slider, 5 hinge
  std::int32_t rigid_a = -1, rigid_b = -1;
  Vec3f position{}, rotation{};  // model space; rotation Euler, radians
  Vec3f position_min{}, position_max{};
  Vec3f rotation_min{}, rotation_max{};  // radians
  Vec3f spring_position{}, spring_rotation{};
};

struct PmxSoftAnchor {
  std::int32_t rigid = -1;
  std::int32_t vertex = 0;
  std::uint8_t near_mode = 0;
};

// 2.1 soft body (Bullet's btSoftBody parameters, named as PMXEditor names them).
struct PmxSoftBody {
  static constexpr std::uint8_t kBendingLinks = 0x01;
  static constexpr std::uint8_t kClusters = 0x02;
  static constexpr std::uint8_t kLinkCrossing = 0x04;

  std::string name, name_en;
  std::uint8_t shape = 0;  // 0 triangle mesh, 1 rope
  std::int32_t material = -1;
  std::uint8_t group = 0;
  std::uint16_t no_collision_mask = 0;
  std::uint8_t flags = 0;
  std::int32_t bending_link_distance = 0;
  std::int32_t cluster_count = 0;
  float total_mass = 0;
  float collision_margin = 0;
  std::int32_t aero_model = 0;  // 0 V_Point, 1 V_TwoSided, 2 V_OneSided, 3 F_TwoSided, 4 F_OneSided
  // VCF, DP, DG, LF, PR, VC, DF, MT, CHR, KHR, SHR, AHR
  std::array<float, 12> config{};
  // SRHR_CL, SKHR_CL, SSHR_CL, SR_SPLT_CL, SK_SPLT_CL, SS_SPLT_CL
  std::array<float, 6> cluster{};
  // V_IT, P_IT, D_IT, C_IT
  std::array<std::int32_t, 4> iterations{};
  // LST, AST, VST (linear, angular, volume stiffness)
  std::array<float, 3> stiffness{};
  std::vector<PmxSoftAnchor> anchors;
  std::vector<std::int32_t> pins;  // vertex indices
};

struct PmxModel {
  PmxVersion version = PmxVersion::k20;
  float version_value = 2.0f;  // as stored: 2.1 is the float 66 66 06 40 (2.0999999...)
  PmxGlobals globals;
  std::string name, name_en, comment, comment_en;  // UTF-8
  std::vector<PmxVertex> vertices;
  std::vector<std::uint32_t> indices;  // faces: three vertex indices per triangle
  std::vector<std::string> textures;   // paths relative to the model, UTF-8
  std::vector<PmxMaterial> materials;
  std::vector<PmxBone> bones;
  std::vector<PmxMorph> morphs;
  std::vector<PmxDisplayFrame> display_frames;
  std::vector<PmxRigidBody> rigid_bodies;
  std::vector<PmxJoint> joints;
  std::vector<PmxSoftBody> soft_bodies;  // 2.1 only
};

// True when the bytes start with "PMX ".
bool looks_like_pmx(Bytes data);

Result<PmxModel> read_pmx(Bytes data, Warnings& warnings);

// What `odoru inspect` prints about a model (PMX or PMD: see summarize() in pmd.h).
struct ModelSummary {
  std::string format;    // "PMX 2.0", "PMX 2.1", "PMD 1.0"
  std::string encoding;  // "UTF-16LE", "UTF-8", "cp932"
  std::string name, name_en;  // UTF-8
  std::size_t vertices = 0;
  std::size_t faces = 0;  // triangles (indices / 3)
  std::size_t textures = 0;
  std::size_t materials = 0;
  std::size_t bones = 0;
  std::size_t ik_bones = 0;  // PMX: bones with the IK flag; PMD: IK chains
  std::size_t morphs = 0;
  std::size_t display_frames = 0;
  std::size_t rigid_bodies = 0;
  std::size_t joints = 0;
  std::size_t soft_bodies = 0;
};

ModelSummary summarize(const PmxModel& model);

}  // namespace odoru::formats
