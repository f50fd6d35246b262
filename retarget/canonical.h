// The canonical model every filter works on: a Skeleton with humanoid roles and a dense Motion.
//
// Space: right-handed, Y up, metres, the character faces +Z (its left is +X). Formats convert at
// the boundary: BVH through bvh_source.h, MMD through to_mmd()/from_mmd() below (MMD is
// left-handed with 1 unit = 8 cm: position (x, y, -z) x 0.08, quaternion (-x, -y, z, w)).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace odoru::retarget {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;

inline constexpr double kMetresPerMmdUnit = 0.08;

// VRM / Unity humanoid bone names (the ones odoru maps; fingers are left to name matching).
enum class Role : std::uint8_t {
  kNone,
  kHips, kSpine, kChest, kUpperChest, kNeck, kHead,
  kLeftShoulder, kLeftUpperArm, kLeftLowerArm, kLeftHand,
  kRightShoulder, kRightUpperArm, kRightLowerArm, kRightHand,
  kLeftUpperLeg, kLeftLowerLeg, kLeftFoot, kLeftToes,
  kRightUpperLeg, kRightLowerLeg, kRightFoot, kRightToes,
  kCount
};
inline constexpr std::size_t kRoleCount = static_cast<std::size_t>(Role::kCount);

std::string_view role_name(Role r);  // "hips", "leftUpperArm", ... (VRM spelling)
std::optional<Role> role_from_name(std::string_view vrm_name);

struct Joint {
  std::string name;     // as in the source file (UTF-8)
  int parent = -1;      // index into Skeleton::joints; parents come first
  Vec3 offset = Vec3::Zero();  // rest offset from the parent (from the origin for a root), metres
  Role role = Role::kNone;
  std::optional<Vec3> end_site;  // BVH End Site offset from this joint, metres
  // True when the joint's offset changes per frame (BVH position channels on a non-root joint):
  // Motion::root_position then holds its offset for each frame.
  bool animated_offset = false;
};

struct Skeleton {
  std::vector<Joint> joints;

  int find(std::string_view name) const;
  int find(Role role) const;
  std::vector<Vec3> rest_positions() const;  // world positions in the zero pose
};

// Dense motion: per frame a local rotation for every joint (unit, sign-continuous in time) and
// a translation: for a root its world position, for a joint with animated_offset its offset
// from the parent; other joints use Joint::offset.
struct Motion {
  double fps = 30;
  std::size_t frames = 0;
  std::size_t joints = 0;
  std::vector<Quat> rotations;   // frames x joints, frame-major
  std::vector<Vec3> root_positions;  // frames x joints; only root joints' entries are used

  Quat& rotation(std::size_t f, std::size_t j) { return rotations[f * joints + j]; }
  const Quat& rotation(std::size_t f, std::size_t j) const { return rotations[f * joints + j]; }
  Vec3& root_position(std::size_t f, std::size_t j) { return root_positions[f * joints + j]; }
  const Vec3& root_position(std::size_t f, std::size_t j) const {
    return root_positions[f * joints + j];
  }
  void resize(std::size_t frame_count, std::size_t joint_count);
};

// World transforms of one frame (FK).
struct WorldFrame {
  std::vector<Vec3> position;
  std::vector<Quat> rotation;
};
void forward_kinematics(const Skeleton& s, const Motion& m, std::size_t frame, WorldFrame& out);

// Flip quaternion signs so each joint's track is continuous (q and -q are the same rotation).
void make_sign_continuous(Motion& m);
// The same for one joint's track.
void make_sign_continuous(Motion& m, std::size_t joint);

// The angle of rotation q, radians in [0, pi], the same for q and -q: 2 atan2(|v|, |w|), accurate
// near 0 where 2 acos(w) is not.
inline double rotation_angle(const Quat& q) { return 2 * std::atan2(q.vec().norm(), std::abs(q.w())); }

// Resample to `fps` by time: each output frame takes the source's pose at its own instant
// (slerp / lerp between the two nearest source frames), so a dance's hits stay as sharp as
// captured. With `smooth` (convert --smooth) and the rate dropping by more than 1.5x, each
// track is low-passed first (Gaussian, sigma = half a target frame), trading hits for less
// aliasing of a 120 fps capture's jitter. The last output frame is the last one at or before
// the source's last time: 1300 frames at 40 fps (32.475 s) give 975 frames at 30 fps.
Motion resample(const Skeleton& s, const Motion& m, double fps, bool smooth = false);

// A calibration pose opening a take (Perfume's and cgspeed's frame 0): leading frames, within
// the first 0.5 s, in a T-pose (both upper arms within 20 degrees of horizontal and pointing
// apart, every leg bone within 20 degrees of straight down), after which some arm, leg or spine
// bone turns by more than 30 degrees in one frame (the jump into the dance). Needs the roles.
struct CalibrationFrames {
  std::size_t count = 0;  // frames [0, count) are the calibration pose; 0: none found
  double jump_deg = 0;    // the largest bone turn from frame count - 1 to frame count, degrees
};
CalibrationFrames find_calibration_frames(const Skeleton& s, const Motion& m);
// Frames [0, count) take frame `count`'s pose; every frame keeps its time.
void hold_first_dance_frame(Motion& m, std::size_t count);

// MMD's left-handed unit space <-> canonical metres.
inline Vec3 from_mmd(const Vec3& p) { return Vec3(p.x(), p.y(), -p.z()) * kMetresPerMmdUnit; }
inline Vec3 to_mmd(const Vec3& p) { return Vec3(p.x(), p.y(), -p.z()) / kMetresPerMmdUnit; }
inline Vec3 dir_to_mmd(const Vec3& d) { return Vec3(d.x(), d.y(), -d.z()); }
inline Quat rot_to_mmd(const Quat& q) { return Quat(q.w(), -q.x(), -q.y(), q.z()); }
inline Quat rot_from_mmd(const Quat& q) { return Quat(q.w(), -q.x(), -q.y(), q.z()); }

}  // namespace odoru::retarget
