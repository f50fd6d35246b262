#include "retarget/canonical.h"

#include <algorithm>
#include <cmath>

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

}  // namespace odoru::retarget
