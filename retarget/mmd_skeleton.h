// An MMD model's skeleton as the evaluator needs it: bones with rest positions, parents, deform
// order, inherit (付与) and IK chains. Built from a PMX or PMD, or the built-in default skeleton.
//
// Space: MMD's own — left-handed, Y up, the model faces -Z, its left is +X, 1 unit = 8 cm.
// All maths on this skeleton works on the file's numbers directly (a quaternion from a VMD acts
// on these positions as stored); conversion to the canonical right-handed metres happens only
// where an MMD pose meets a BVH one (see canonical.h).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace odoru::formats {
struct PmxModel;
struct PmdModel;
}  // namespace odoru::formats

namespace odoru::retarget {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;

struct IkLink {
  int bone = -1;
  bool limited = false;
  Vec3 min = Vec3::Zero(), max = Vec3::Zero();  // Euler limits, radians, MMD axes
};

struct IkChain {
  int target = -1;          // the bone pulled onto the IK bone (足首 for 足ＩＫ)
  int loops = 0;            // iterations MMD runs
  double limit_angle = 0;   // radians: the most a link turns in one iteration
  std::vector<IkLink> links;  // from the target's parent up (ひざ, then 足)
};

struct MmdBone {
  std::string name;        // UTF-8
  std::string name_cp932;  // the name as CP932 bytes, uncut (VMD keys hold its first 15 bytes)
  int parent = -1;
  Vec3 position = Vec3::Zero();  // rest position, model space, MMD units
  int layer = 0;                 // deform layer; evaluation sorts by (after_physics, layer, index)
  bool after_physics = false;
  bool rotatable = true, movable = false;
  int inherit_parent = -1;       // 付与親
  double inherit_ratio = 0;      // may be negative (腰キャンセル: -1)
  bool inherit_rotation = false, inherit_translation = false, inherit_local = false;
  std::optional<Vec3> fixed_axis;  // unit vector, model space (腕捩)
  int tail_bone = -1;              // the bone the display tail points at, or -1
  Vec3 tail_offset = Vec3::Zero(); // otherwise the tail as an offset from position
  std::optional<IkChain> ik;
};

struct MmdSkeleton {
  std::string model_name;  // UTF-8
  std::vector<MmdBone> bones;

  // Index of the bone with this UTF-8 name, or -1.
  int find(std::string_view name) const;
  // Bone indices in MMD's deform order: before-physics first, then by layer, then by index.
  std::vector<int> evaluation_order() const;
  // World position of the bone's tail at rest (tail bone's position or position + offset).
  Vec3 tail_position(int bone) const;
};

// Column k of a unit quaternion's rotation matrix: q applied to the unit vector e_k (the
// bone's axis k in model space), without building the matrix.
inline Vec3 axis_column(const Quat& q, int k) {
  const double x = q.x(), y = q.y(), z = q.z(), w = q.w();
  switch (k) {
    case 0:
      return Vec3(1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y));
    case 1:
      return Vec3(2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x));
    default:
      return Vec3(2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y));
  }
}

// What an inherit (付与) of `ratio` takes from the inherit parent's local rotation q:
// slerp(identity, q, ratio) along q's shortest arc, for any real ratio (negative turns the other
// way: 腰キャンセル's -1 is q's inverse). MMD applies it as key * inherit_power(q, ratio).
Quat inherit_power(const Quat& q, double ratio);

MmdSkeleton skeleton_from_pmx(const formats::PmxModel& model);
MmdSkeleton skeleton_from_pmd(const formats::PmdModel& model);

// odoru's own standard skeleton (no model given): 全ての親, センター, グルーブ, 腰, 上半身,
// 上半身2, 首, 頭, 両目, 下半身, 肩, 腕, ひじ, 手首, 足, ひざ, 足首, つま先, 足ＩＫ, つま先ＩＫ for
// both sides, in an A-pose, about 20 units (1.6 m) tall, with MMD's usual IK settings.
const MmdSkeleton& default_skeleton();

}  // namespace odoru::retarget
