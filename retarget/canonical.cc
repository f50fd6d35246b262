#include "retarget/canonical.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

namespace odoru::retarget {
namespace {

constexpr std::array<std::string_view, kRoleCount> kRoleNames = {
    "none",          "hips",          "spine",         "chest",         "upperChest",
    "neck",          "head",          "leftShoulder",  "leftUpperArm",  "leftLowerArm",
    "leftHand",      "rightShoulder", "rightUpperArm", "rightLowerArm", "rightHand",
    "leftUpperLeg",  "leftLowerLeg",  "leftFoot",      "leftToes",      "rightUpperLeg",
    "rightLowerLeg", "rightFoot",     "rightToes"};

}  // namespace

std::string_view role_name(Role r) { return kRoleNames[static_cast<std::size_t>(r)]; }

std::optional<Role> role_from_name(std::string_view name) {
  for (std::size_t i = 1; i < kRoleCount; ++i)
    if (kRoleNames[i] == name) return static_cast<Role>(i);
  return std::nullopt;
}

int Skeleton::find(std::string_view name) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

int Skeleton::find(Role role) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].role == role) return static_cast<int>(i);
  return -1;
}

std::vector<Vec3> Skeleton::rest_positions() const {
  std::vector<Vec3> p(joints.size());
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const int parent = joints[i].parent;
    p[i] = (parent >= 0 ? p[parent] : Vec3::Zero()) + joints[i].offset;
  }
  return p;
}

void Motion::resize(std::size_t frame_count, std::size_t joint_count) {
  frames = frame_count;
  joints = joint_count;
  rotations.assign(frames * joints, Quat::Identity());
  root_positions.assign(frames * joints, Vec3::Zero());
}

void forward_kinematics(const Skeleton& s, const Motion& m, std::size_t frame, WorldFrame& out) {
  const std::size_t n = s.joints.size();
  out.position.resize(n);
  out.rotation.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    const int parent = s.joints[j].parent;
    const Quat& local = m.rotation(frame, j);
    if (parent < 0) {
      out.position[j] = m.root_position(frame, j);
      out.rotation[j] = local;
    } else {
      const Vec3& offset =
          s.joints[j].animated_offset ? m.root_position(frame, j) : s.joints[j].offset;
      out.position[j] = out.position[parent] + out.rotation[parent] * offset;
      out.rotation[j] = out.rotation[parent] * local;
    }
  }
}

void make_sign_continuous(Motion& m, std::size_t joint) {
  for (std::size_t f = 1; f < m.frames; ++f) {
    Quat& q = m.rotation(f, joint);
    if (q.dot(m.rotation(f - 1, joint)) < 0) q.coeffs() = -q.coeffs();
  }
}

void make_sign_continuous(Motion& m) {
  for (std::size_t j = 0; j < m.joints; ++j) make_sign_continuous(m, j);
}

Motion resample(const Skeleton& s, const Motion& in, double fps, bool smooth) {
  (void)s;
  Motion src = in;
  make_sign_continuous(src);
  const double ratio = in.fps / fps;  // source frames per output frame
  if (smooth && ratio > 1.5 && in.frames > 2) {
    // Gaussian low-pass, sigma = half an output frame in source frames. Quaternions of a
    // sign-continuous track are averaged component-wise and renormalised: exact enough for the
    // small angles one output frame spans.
    const double sigma = 0.5 * ratio;
    const int radius = static_cast<int>(std::ceil(3 * sigma));
    std::vector<double> w(2 * radius + 1);
    for (int k = -radius; k <= radius; ++k) w[k + radius] = std::exp(-0.5 * k * k / (sigma * sigma));
    Motion filtered = src;
    const auto last = static_cast<int>(in.frames) - 1;
    for (int f = 0; f <= last; ++f) {
      for (std::size_t j = 0; j < in.joints; ++j) {
        Eigen::Vector4d q = Eigen::Vector4d::Zero();
        Vec3 p = Vec3::Zero();
        double sum = 0;
        for (int k = -radius; k <= radius; ++k) {
          const int g = std::clamp(f + k, 0, last);
          q += w[k + radius] * src.rotation(g, j).coeffs();
          p += w[k + radius] * src.root_position(g, j);
          sum += w[k + radius];
        }
        filtered.rotation(f, j).coeffs() = q.normalized();
        filtered.root_position(f, j) = p / sum;
      }
    }
    src = std::move(filtered);
  }
  Motion out;
  out.fps = fps;
  if (in.frames == 0) {
    out.resize(0, in.joints);
    return out;
  }
  const double duration = static_cast<double>(in.frames - 1) / in.fps;  // seconds
  const auto frames = static_cast<std::size_t>(std::floor(duration * fps + 1e-9)) + 1;
  out.resize(frames, in.joints);
  for (std::size_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f) * ratio;  // source frame, fractional
    const auto f0 = std::min(static_cast<std::size_t>(std::floor(t)), in.frames - 1);
    const std::size_t f1 = std::min(f0 + 1, in.frames - 1);
    const double a = std::clamp(t - static_cast<double>(f0), 0.0, 1.0);
    for (std::size_t j = 0; j < in.joints; ++j) {
      out.rotation(f, j) = src.rotation(f0, j).slerp(a, src.rotation(f1, j)).normalized();
      out.root_position(f, j) =
          (1 - a) * src.root_position(f0, j) + a * src.root_position(f1, j);
    }
  }
  make_sign_continuous(out);
  return out;
}

namespace {

// Unit directions of the bones a calibration pose is told by, at one frame (zero when a role is
// missing): upper arms, thighs, shins, hips -> neck.
std::array<Vec3, 7> calibration_bones(const Skeleton& s, const WorldFrame& w) {
  constexpr std::array<std::pair<Role, Role>, 7> kBones = {{
      {Role::kLeftUpperArm, Role::kLeftLowerArm}, {Role::kRightUpperArm, Role::kRightLowerArm},
      {Role::kLeftUpperLeg, Role::kLeftLowerLeg}, {Role::kLeftLowerLeg, Role::kLeftFoot},
      {Role::kRightUpperLeg, Role::kRightLowerLeg}, {Role::kRightLowerLeg, Role::kRightFoot},
      {Role::kHips, Role::kNeck}}};
  std::array<Vec3, 7> d;
  for (std::size_t i = 0; i < kBones.size(); ++i) {
    const int a = s.find(kBones[i].first), b = s.find(kBones[i].second);
    d[i] = Vec3::Zero();
    if (a >= 0 && b >= 0 && (w.position[b] - w.position[a]).norm() > 1e-9) d[i] = (w.position[b] - w.position[a]).normalized();
  }
  return d;
}

bool is_t_pose(const std::array<Vec3, 7>& d) {
  const double sin20 = std::sin(20.0 * std::numbers::pi / 180), cos20 = std::cos(20.0 * std::numbers::pi / 180);
  if (d[0].isZero() || d[1].isZero()) return false;
  if (std::abs(d[0].y()) > sin20 || std::abs(d[1].y()) > sin20 || d[0].dot(d[1]) > -cos20) return false;
  for (std::size_t i = 2; i < 6; ++i)
    if (d[i].isZero() || d[i].y() > -cos20) return false;
  return true;
}

}  // namespace

CalibrationFrames find_calibration_frames(const Skeleton& s, const Motion& m) {
  CalibrationFrames out;
  const auto limit = std::min<std::size_t>(m.frames, static_cast<std::size_t>(std::ceil(0.5 * m.fps)) + 1);
  WorldFrame w;
  std::array<Vec3, 7> last{};
  for (std::size_t f = 0; f < limit; ++f) {
    forward_kinematics(s, m, f, w);
    const std::array<Vec3, 7> d = calibration_bones(s, w);
    if (f > 0) {
      double turn = 0;  // degrees
      for (std::size_t i = 0; i < d.size(); ++i)
        if (!d[i].isZero() && !last[i].isZero())
          turn = std::max(turn, std::atan2(d[i].cross(last[i]).norm(), d[i].dot(last[i])) * 180 / std::numbers::pi);
      if (turn > 30) {
        out.count = f;
        out.jump_deg = turn;
        return out;
      }
    }
    if (!is_t_pose(d)) return out;  // not (or no longer) a T-pose, and no jump out of it
    last = d;
  }
  return out;
}

void hold_first_dance_frame(Motion& m, std::size_t count) {
  if (count == 0 || count >= m.frames) return;
  for (std::size_t f = 0; f < count; ++f)
    for (std::size_t j = 0; j < m.joints; ++j) {
      m.rotation(f, j) = m.rotation(count, j);
      m.root_position(f, j) = m.root_position(count, j);
    }
}

}  // namespace odoru::retarget
