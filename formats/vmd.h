// VMD (Vocaloid Motion Data), MikuMikuDance's motion file: structs that mirror the file, a reader
// that survives any bytes, and a writer that reproduces a well-formed file byte for byte.
//
// File: 30-byte signature, model name (20 bytes; 10 in the old "file" format), then six sections,
// each a u32 count and packed little-endian records: bone (111 bytes), morph (23), camera (61),
// light (28), self-shadow (9), show/IK (variable). Any section may be missing at the end.
// Units are MMD's: 1 unit = 8 cm, 30 frames per second, left-handed, Y up.
//
// Reader rules:
//  - Not a VMD (signature) or cut inside the header: an error.
//  - A count whose records do not fit in the bytes left, or a cut record: a warning; that section
//    and everything after it are dropped, everything before is kept (issue1.vmd's light count of
//    0xFFFFFFE7). Bytes after the last section: a warning, dropped.
//  - Names stay raw bytes (CP932, NUL then 0x00 or 0xFD padding) so a rewrite is byte-identical;
//    names that are not valid CP932 are warned about once per file.
// Writer rules: every record is written as it is held, the 64 interpolation bytes included, so a
// dance converted plainly onto its own model (issue 16) comes back with the animator's curves,
// row tails and physics switches (63 0F) byte for byte; odoru's own keys are made with
// BoneInterpolation::make.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "formats/byte_io.h"
#include "formats/diagnostics.h"

namespace odoru::formats {

using Vec3f = std::array<float, 3>;
using Quatf = std::array<float, 4>;  // x, y, z, w as stored

// A VMD Bézier: P0 = (0, 0), P1 = (x1, y1), P2 = (x2, y2), P3 = (127, 127); values 0..127.
struct Bezier {
  std::uint8_t x1 = 20, y1 = 20, x2 = 107, y2 = 107;  // MMD's default, a straight line
  friend bool operator==(const Bezier&, const Bezier&) = default;
};
inline constexpr Bezier kLinearBezier{20, 20, 107, 107};

enum class BoneChannel : int { kX = 0, kY = 1, kZ = 2, kRotation = 3 };

// The 64-byte bone interpolation block: four rows of 16 bytes, row k the 16 values
// [Xx1 Yx1 Zx1 Rx1 Xy1 Yy1 Zy1 Ry1 Xx2 Yx2 Zx2 Rx2 Xy2 Yy2 Zy2 Ry2] shifted left by k.
// Channel c is read from its own row (row c), which is what MMD does; MMD 9 reuses row 0's
// bytes 2-3 as a physics switch (63 0F = physics off for this key).
struct BoneInterpolation {
  std::array<std::uint8_t, 64> bytes{};

  Bezier curve(BoneChannel c) const;
  bool physics_off() const { return bytes[2] == 0x63 && bytes[3] == 0x0F; }

  // The block as old MMD wrote it, which every reader understands: rows shifted, row tails
  // 01 / 01 00 / 01 00 00, row 0 bytes 2-3 = Z x1, R x1 — or 63 0F when physics is off.
  static BoneInterpolation make(const std::array<Bezier, 4>& curves, bool physics_off = false);
};

struct BoneKey {
  std::array<std::uint8_t, 15> name{};  // CP932, raw
  std::uint32_t frame = 0;
  Vec3f position{};                     // offset from the bone's rest position, MMD units
  Quatf rotation{0, 0, 0, 1};           // local rotation, x y z w
  BoneInterpolation interpolation;      // shapes the span from the previous key to this one
};

struct MorphKey {
  std::array<std::uint8_t, 15> name{};
  std::uint32_t frame = 0;
  float weight = 0;  // 0..1 (values outside occur and are kept)
};

struct CameraKey {
  std::uint32_t frame = 0;
  float distance = 0;  // negative: the camera sits behind the target
  Vec3f target{};      // MMD units
  Vec3f rotation{};    // Euler, radians
  // Six groups of [x1, x2, y1, y2] in the order X, Y, Z, rotation, distance, view angle.
  std::array<std::uint8_t, 24> interpolation{};
  std::uint32_t view_angle = 30;  // whole degrees
  std::uint8_t perspective = 0;   // 0 = perspective on
};

struct LightKey {
  std::uint32_t frame = 0;
  Vec3f color{};      // 0..1
  Vec3f direction{};
};

struct SelfShadowKey {
  std::uint32_t frame = 0;
  std::uint8_t mode = 0;  // 0 off, 1 mode 1, 2 mode 2
  float distance = 0;
};

struct IkState {
  std::array<std::uint8_t, 20> name{};  // IK bone name, CP932, raw
  std::uint8_t enabled = 1;
};

struct ShowIkKey {
  std::uint32_t frame = 0;
  std::uint8_t show = 1;
  std::vector<IkState> ik;
};

enum class VmdVersion { kV2,   // "Vocaloid Motion Data 0002", 20-byte model name
                        kOld  // "Vocaloid Motion Data file" (MMD <= 1.30), 10-byte model name
};

struct VmdMotion {
  VmdVersion version = VmdVersion::kV2;
  std::array<std::uint8_t, 30> signature = default_signature();  // raw, junk after the NUL kept
  std::array<std::uint8_t, 20> model_name{};  // raw; only the first 10 bytes in kOld
  std::vector<BoneKey> bones;
  std::vector<MorphKey> morphs;
  std::vector<CameraKey> cameras;
  std::vector<LightKey> lights;
  std::vector<SelfShadowKey> shadows;
  std::vector<ShowIkKey> show_ik;
  // How many section counts the file had (0..6). The writer writes at least this many, and
  // every section up to the last non-empty one.
  int sections = 6;

  std::size_t model_name_size() const { return version == VmdVersion::kV2 ? 20 : 10; }
  static std::array<std::uint8_t, 30> default_signature();
};

inline constexpr std::size_t kVmdBoneKeySize = 111;
inline constexpr std::size_t kVmdMorphKeySize = 23;
inline constexpr std::size_t kVmdCameraKeySize = 61;
inline constexpr std::size_t kVmdLightKeySize = 28;
inline constexpr std::size_t kVmdSelfShadowKeySize = 9;
inline constexpr std::size_t kVmdIkStateSize = 21;

// True when the bytes start with a VMD signature (either version).
bool looks_like_vmd(Bytes data);

Result<VmdMotion> read_vmd(Bytes data, Warnings& warnings);

// What `odoru inspect` says of a VMD, counted in place from the bytes (no key decoded into a
// struct, no string made per key), with exactly read_vmd's errors and warnings: a section that
// read_vmd drops is not counted.
struct VmdCensus {
  VmdVersion version = VmdVersion::kV2;
  std::array<std::uint8_t, 20> model_name{};  // raw; only the first 10 bytes in kOld
  std::size_t bone_keys = 0, morph_keys = 0, camera_keys = 0, light_keys = 0, shadow_keys = 0, ik_keys = 0;
  std::size_t bones = 0, morphs = 0;  // distinct names of the bone and morph keys
  std::size_t ik_states = 0;          // distinct IK bones the show/IK keys switch
  std::size_t physics_off_keys = 0;   // bone keys whose interpolation says physics off (63 0F)
  std::uint32_t last_frame = 0;       // largest frame of any key
  int sections = 0;                   // section counts the file had (0..6)

  std::size_t model_name_size() const { return version == VmdVersion::kV2 ? 20 : 10; }
};
Result<VmdCensus> census_vmd(Bytes data, Warnings& warnings);
std::vector<std::uint8_t> write_vmd(const VmdMotion& motion);

// The largest frame number of any key, 0 for an empty motion.
std::uint32_t last_frame(const VmdMotion& motion);

}  // namespace odoru::formats
