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

// The figure's extent along Y (joints and End Sites) at frame `f`, or in the rest pose when there
// are no frames, in the skeleton's current units.
double vertical_extent(const Skeleton& s, const Motion& m, std::size_t f) {
  const std::size_t n = s.joints.size();
  WorldFrame w;
  if (f < m.frames) {
    forward_kinematics(s, m, f, w);
  } else {
    Motion rest;  // the offsets as the root positions, no rotation
    rest.fps = m.fps;
    rest.resize(1, n);
    for (std::size_t j = 0; j < n; ++j) rest.root_position(0, j) = s.joints[j].offset;
    forward_kinematics(s, rest, 0, w);
  }
  double lo = std::numeric_limits<double>::max(), hi = -lo;
  for (std::size_t j = 0; j < n; ++j) {
    lo = std::min(lo, w.position[j].y());
    hi = std::max(hi, w.position[j].y());
    if (s.joints[j].end_site) {
      const Vec3 e = w.position[j] + w.rotation[j] * *s.joints[j].end_site;
      lo = std::min(lo, e.y());
      hi = std::max(hi, e.y());
    }
  }
  return n > 0 ? hi - lo : 0;
}

struct UnitChoice {
  const char* name;
  double metres;  // per file unit
};
// People are 1.0 to 2.3 m tall; the first unit that makes a figure of `height` (file units) so
// wins, else it is scaled to 1.65 m.
UnitChoice choose_unit(double height) {
  const UnitChoice units[] = {{"cm", 0.01}, {"m", 1.0}, {"mm", 0.001}, {"inch", 0.0254}};
  for (const UnitChoice& u : units) {
    const double h = height * u.metres;
    if (h >= 1.0 && h <= 2.3) return u;
  }
  return {"scaled", height > 0 ? 1.65 / height : 0.01};
}

struct Units {
  UnitChoice unit;
  double height = 0;       // file units: the figure's height the unit was chosen on
  bool from_take = false;  // the take's median height, not frame 0's
};
// The file's units from the figure's standing height (file units): frame 0's, as most takes open
// standing (a calibration T-pose, a dancer's first pose); when no unit fits that one (a take that
// opens lying, kneeling or curled up: 0.3-0.9 m in any unit), the median height over up to 101
// frames spread across the take, when a unit fits it (a dancer who stands for half the take). A
// figure no unit fits either way is scaled from frame 0's height, as before. `per_length`: file
// units per unit of the skeleton's lengths as they are (1 before they are scaled).
Units decide_units(const Skeleton& s, const Motion& m, double per_length = 1.0) {
  const double first = vertical_extent(s, m, 0) * per_length;
  Units out{choose_unit(first), first};
  if (std::string_view(out.unit.name) != "scaled" || m.frames < 2) return out;
  const std::size_t samples = std::min<std::size_t>(m.frames, 101);
  std::vector<double> heights(samples);
  for (std::size_t i = 0; i < samples; ++i)
    heights[i] = vertical_extent(s, m, i * (m.frames - 1) / (samples - 1)) * per_length;
  std::nth_element(heights.begin(), heights.begin() + static_cast<std::ptrdiff_t>(samples / 2), heights.end());
  const double typical = heights[samples / 2];
  const UnitChoice u = choose_unit(typical);
  if (std::string_view(u.name) != "scaled") out = {u, typical, true};
  return out;
}

// Every length of the skeleton and motion times k.
void scale_lengths(Skeleton& s, Motion& m, double k) {
  for (Joint& j : s.joints) {
    j.offset *= k;
    if (j.end_site) *j.end_site *= k;
  }
  for (Vec3& p : m.root_positions) p *= k;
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

  // Height at frame 0 (or the rest pose when there are no frames; a take opening lying down:
  // decide_units), file units.
  const Units units = n > 0 ? decide_units(s, raw) : Units{choose_unit(0), 0};
  out.unit = units.unit.name;
  out.metres_per_unit = units.unit.metres;
  out.height = units.height * units.unit.metres;
  out.units_from_take = units.from_take;
  scale_lengths(s, raw, units.unit.metres);
  make_sign_continuous(raw);
  out.motion = std::move(raw);
  return out;
}

void stand_upright(BvhSource& source, std::string_view up_axis) {
  Skeleton& s = source.skeleton;
  Motion& m = source.motion;
  source.up = "+Y";
  struct Convention {
    Vec3 axis;
    const char* name;
    Quat turn;  // takes `axis` to +Y
    bool detected;  // found from the motion (a take upside down is more likely a headstand than -Y up)
  };
  const double quarter = 90 * kDegree;
  const Convention conventions[] = {
      {Vec3::UnitZ(), "+Z", Quat(Eigen::AngleAxisd(-quarter, Vec3::UnitX())), true},
      {-Vec3::UnitZ(), "-Z", Quat(Eigen::AngleAxisd(quarter, Vec3::UnitX())), true},
      {Vec3::UnitX(), "+X", Quat(Eigen::AngleAxisd(quarter, Vec3::UnitZ())), true},
      {-Vec3::UnitX(), "-X", Quat(Eigen::AngleAxisd(-quarter, Vec3::UnitZ())), true},
      {-Vec3::UnitY(), "-Y", Quat(Eigen::AngleAxisd(2 * quarter, Vec3::UnitZ())), false},
  };
  if (up_axis == "+Y") return;
  const Convention* chosen = nullptr;
  if (up_axis != "auto") {
    for (const Convention& c : conventions)
      if (up_axis == c.name) chosen = &c;
    if (!chosen) return;
  } else {
    const int hips = s.find(Role::kHips);
    int top = -1;
    for (Role r : {Role::kHead, Role::kNeck, Role::kUpperChest, Role::kChest, Role::kSpine})
      if ((top = s.find(r)) >= 0) break;
    if (hips < 0 || top < 0 || m.frames == 0 || m.joints != s.joints.size()) return;
    const std::size_t step = std::max<std::size_t>(1, (m.frames + 1999) / 2000);
    Vec3 sum = Vec3::Zero();
    std::size_t count = 0;
    WorldFrame w;
    for (std::size_t f = 0; f < m.frames; f += step) {
      forward_kinematics(s, m, f, w);
      const Vec3 d = w.position[top] - w.position[hips];
      if (!(d.norm() > 1e-9)) continue;
      sum += d.normalized();
      ++count;
    }
    if (count == 0) return;
    const Vec3 mean = sum / static_cast<double>(count);
    if (!(mean.norm() >= 0.5) || mean.normalized().y() >= std::cos(60 * kDegree)) return;
    for (const Convention& c : conventions)
      if (c.detected && mean.normalized().dot(c.axis) >= std::cos(30 * kDegree)) chosen = &c;
    if (!chosen) return;
  }
  const Convention& c = *chosen;
  for (std::size_t j = 0; j < s.joints.size(); ++j) {
    if (s.joints[j].parent >= 0) continue;
    s.joints[j].offset = c.turn * s.joints[j].offset;
    for (std::size_t f = 0; f < m.frames; ++f) {
      m.rotation(f, j) = (c.turn * m.rotation(f, j)).normalized();
      m.root_position(f, j) = c.turn * m.root_position(f, j);
    }
  }
  // The units again, now that the standing height is along Y (in file units: / metres_per_unit).
  // (The skeleton is in metres by now: its heights / metres_per_unit are in file units.)
  const Units units = decide_units(s, m, 1.0 / source.metres_per_unit);
  scale_lengths(s, m, units.unit.metres / source.metres_per_unit);
  source.unit = units.unit.name;
  source.metres_per_unit = units.unit.metres;
  source.height = units.height * units.unit.metres;
  source.units_from_take = units.from_take;
  source.up = c.name;
}

}  // namespace odoru::retarget
