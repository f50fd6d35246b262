#include "retarget/bvh_source.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace odoru::retarget {
namespace {

using formats::BvhChannel;
constexpr double kDegree = 3.14159265358979323846 / 180.0;

Quat axis_rotation(BvhChannel c, double degrees) {
  const double a = degrees * kDegree;
  switch (c) {
    case BvhChannel::kXrotation: return Quat(Eigen::AngleAxisd(a, Vec3::UnitX()));
    case BvhChannel::kYrotation: return Quat(Eigen::AngleAxisd(a, Vec3::UnitY()));
    case BvhChannel::kZrotation: return Quat(Eigen::AngleAxisd(a, Vec3::UnitZ()));
    default: return Quat::Identity();
  }
}

int position_axis(BvhChannel c) {
  switch (c) {
    case BvhChannel::kXposition: return 0;
    case BvhChannel::kYposition: return 1;
    case BvhChannel::kZposition: return 2;
    default: return -1;
  }
}

}  // namespace

BvhSource bvh_to_canonical(const formats::BvhMotion& bvh) {
  BvhSource out;
  const std::size_t n = bvh.joints.size();
  const std::size_t width = bvh.channel_count();
  std::vector<bool> has_position(n, false);
  for (std::size_t j = 0; j < n; ++j) {
    for (BvhChannel c : bvh.joints[j].channels) has_position[j] = has_position[j] || position_axis(c) >= 0;
  }

  // Raw (file-unit) tracks first; units are decided from the frame-0 pose.
  Motion raw;
  raw.fps = bvh.frame_time > 0 ? 1.0 / bvh.frame_time : 30.0;
  raw.resize(bvh.frame_count, n);
  for (std::size_t f = 0; f < bvh.frame_count; ++f) {
    const double* row = bvh.values.data() + f * width;
    std::size_t col = 0;
    for (std::size_t j = 0; j < n; ++j) {
      const formats::BvhJoint& joint = bvh.joints[j];
      Quat q = Quat::Identity();
      Vec3 t(joint.offset[0], joint.offset[1], joint.offset[2]);
      for (BvhChannel c : joint.channels) {
        const double v = row[col++];
        const int axis = position_axis(c);
        if (axis >= 0) {
          t[axis] = v;
        } else {
          q = q * axis_rotation(c, v);
        }
      }
      raw.rotation(f, j) = q.normalized();
      raw.root_position(f, j) = t;
    }
  }

  Skeleton& s = out.skeleton;
  s.joints.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    const formats::BvhJoint& bj = bvh.joints[j];
    Joint& joint = s.joints[j];
    joint.name = bj.name;
    joint.parent = bj.parent;
    joint.offset = Vec3(bj.offset[0], bj.offset[1], bj.offset[2]);
    // A non-root joint with position channels: its frame-0 values are its rest offset.
    if (bj.parent >= 0 && has_position[j] && bvh.frame_count > 0) joint.offset = raw.root_position(0, j);
    if (bj.has_end_site) joint.end_site = Vec3(bj.end_site[0], bj.end_site[1], bj.end_site[2]);
    joint.animated_offset = bj.parent >= 0 && has_position[j];
  }

  // Height at frame 0 (or the rest pose when there are no frames), file units.
  double lo = std::numeric_limits<double>::max(), hi = -lo;
  {
    WorldFrame w;
    Motion first;
    first.fps = raw.fps;
    if (bvh.frame_count > 0) {
      first.resize(1, n);
      std::copy_n(raw.rotations.begin(), n, first.rotations.begin());
      std::copy_n(raw.root_positions.begin(), n, first.root_positions.begin());
    } else {
      first.resize(1, n);
      for (std::size_t j = 0; j < n; ++j) first.root_position(0, j) = s.joints[j].offset;
    }
    forward_kinematics(s, first, 0, w);
    for (std::size_t j = 0; j < n; ++j) {
      lo = std::min(lo, w.position[j].y());
      hi = std::max(hi, w.position[j].y());
      if (s.joints[j].end_site) {
        const Vec3 e = w.position[j] + w.rotation[j] * *s.joints[j].end_site;
        lo = std::min(lo, e.y());
        hi = std::max(hi, e.y());
      }
    }
  }
  const double height = n > 0 ? hi - lo : 0;
  struct Unit { const char* name; double metres; };
  // People are 1.0 to 2.3 m tall; the first unit that makes this one so wins.
  const Unit units[] = {{"cm", 0.01}, {"m", 1.0}, {"mm", 0.001}, {"inch", 0.0254}};
  out.unit = "scaled";
  out.metres_per_unit = height > 0 ? 1.65 / height : 0.01;
  for (const Unit& u : units) {
    const double h = height * u.metres;
    if (h >= 1.0 && h <= 2.3) {
      out.unit = u.name;
      out.metres_per_unit = u.metres;
      break;
    }
  }
  const double k = out.metres_per_unit;
  out.height = height * k;
  for (Joint& j : s.joints) {
    j.offset *= k;
    if (j.end_site) *j.end_site *= k;
  }
  for (Vec3& p : raw.root_positions) p *= k;
  make_sign_continuous(raw);
  out.motion = std::move(raw);
  return out;
}

}  // namespace odoru::retarget
