#include "expressive/posture.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

#include "expressive/knee_filter.h"

namespace odoru::expressive {
namespace {

using retarget::Motion;
using retarget::Quat;
using retarget::Role;
using retarget::Skeleton;
using retarget::Vec3;
using retarget::WorldFrame;

constexpr double kDegPerRad = 180 / std::numbers::pi;
const Vec3 kUp = Vec3::UnitY();

std::size_t uz(int i) { return static_cast<std::size_t>(i); }

std::vector<WorldFrame> world_poses(const Skeleton& s, const Motion& m) {
  std::vector<WorldFrame> out(m.frames);
  for (std::size_t f = 0; f < m.frames; ++f) retarget::forward_kinematics(s, m, f, out[f]);
  return out;
}

// Tilt of `v` from vertical, degrees in [0, 180].
double tilt_deg(const Vec3& v) { return std::atan2(v.cross(kUp).norm(), v.dot(kUp)) * kDegPerRad; }

// The head's top: its End Site when the skeleton has one, else the head joint itself.
Vec3 head_top(const Skeleton& s, const WorldFrame& w, int head) {
  const auto& j = s.joints[uz(head)];
  return j.end_site ? Vec3(w.position[uz(head)] + w.rotation[uz(head)] * *j.end_site) : w.position[uz(head)];
}

// Rotates joint j (world pivot at its position) by `angle` radians about the world axis `axis`:
// its local rotation is left-multiplied by the rotation expressed in its parent's frame.
void rotate_joint_world(const Skeleton& s, Motion& m, std::size_t f, const WorldFrame& w, int j, const Vec3& axis,
                        double angle) {
  const int parent = s.joints[uz(j)].parent;
  const Quat parent_rot = parent >= 0 ? w.rotation[uz(parent)] : Quat::Identity();
  Quat& local = m.rotation(f, uz(j));
  local = (Quat(Eigen::AngleAxisd(angle, parent_rot.conjugate() * axis)) * local).normalized();
}

int root_of(const Skeleton& s, int j) {
  while (j >= 0 && s.joints[uz(j)].parent >= 0) j = s.joints[uz(j)].parent;
  return j;
}

// The knee filter's keying on one elbow: ratio at minima that are bends, 1 at maxima, linear
// in frame count between, held before the first and after the last key.
std::vector<double> elbow_ratio_profile(const std::vector<double>& angle, double ratio, double hysteresis,
                                        std::size_t* bends) {
  const KneeExtrema e = find_extrema(angle, hysteresis);
  std::vector<std::pair<std::size_t, double>> keys;
  for (std::size_t f : e.minima) {
    const bool bend = angle[f] <= 180 - hysteresis;
    keys.emplace_back(f, bend ? ratio : 1.0);
    if (bend) ++*bends;
  }
  for (std::size_t f : e.maxima) keys.emplace_back(f, 1.0);
  std::sort(keys.begin(), keys.end());
  std::vector<double> r(angle.size(), 1.0);
  if (keys.empty()) return r;
  std::size_t k = 0;
  for (std::size_t f = 0; f < angle.size(); ++f) {
    if (f <= keys.front().first) { r[f] = keys.front().second; continue; }
    if (f >= keys.back().first) { r[f] = keys.back().second; continue; }
    while (keys[k + 1].first < f) ++k;
    const auto& [f0, r0] = keys[k];
    const auto& [f1, r1] = keys[k + 1];
    r[f] = f1 > f0 ? r0 + static_cast<double>(f - f0) / static_cast<double>(f1 - f0) * (r1 - r0) : r1;
  }
  return r;
}

}  // namespace

PostureJoints posture_joints(const Skeleton& s) {
  PostureJoints p;
  p.hips = s.find(Role::kHips);
  p.left_arm = {s.find(Role::kLeftUpperArm), s.find(Role::kLeftLowerArm), s.find(Role::kLeftHand)};
  p.right_arm = {s.find(Role::kRightUpperArm), s.find(Role::kRightLowerArm), s.find(Role::kRightHand)};
  p.spine = s.find(Role::kSpine) >= 0 ? s.find(Role::kSpine) : s.find(Role::kChest);
  p.neck = s.find(Role::kNeck);
  p.head = s.find(Role::kHead);
  return p;
}

std::vector<double> moving_mean(const std::vector<double>& v, int window) {
  const int n = static_cast<int>(v.size());
  const int half = std::max(0, window / 2);
  std::vector<double> prefix(v.size() + 1, 0.0);
  for (int i = 0; i < n; ++i) prefix[uz(i + 1)] = prefix[uz(i)] + v[uz(i)];
  std::vector<double> out(v.size());
  for (int i = 0; i < n; ++i) {
    const int h = std::min({half, i, n - 1 - i});  // symmetric, so a straight ramp is its own mean
    out[uz(i)] = (prefix[uz(i + h + 1)] - prefix[uz(i - h)]) / (2 * h + 1);
  }
  return out;
}

PostureCurves posture_curves(const Skeleton& s, const Motion& m, const PostureOptions& o) {
  const PostureJoints j = posture_joints(s);
  const std::vector<WorldFrame> world = world_poses(s, m);
  PostureCurves c;
  if (j.hips >= 0) {
    for (const WorldFrame& w : world) c.hips_height.push_back(w.position[uz(j.hips)].y());
    c.hips_baseline = moving_mean(c.hips_height, static_cast<int>(std::lround(o.baseline_seconds * m.fps)));
  }
  for (int side = 0; side < 2; ++side) {
    const auto& arm = side == 0 ? j.left_arm : j.right_arm;
    if (arm[0] < 0 || arm[1] < 0 || arm[2] < 0) continue;
    for (const WorldFrame& w : world)
      c.elbow_deg[uz(side)].push_back(
          interior_angle_deg(w.position[uz(arm[0])], w.position[uz(arm[1])], w.position[uz(arm[2])]));
  }
  if (j.spine >= 0 && j.neck >= 0)
    for (const WorldFrame& w : world) c.lean_deg.push_back(tilt_deg(w.position[uz(j.neck)] - w.position[uz(j.spine)]));
  if (j.neck >= 0 && j.head >= 0)
    for (const WorldFrame& w : world) c.head_height.push_back((head_top(s, w, j.head) - w.position[uz(j.neck)]).y());
  return c;
}

void apply_posture_filter(const Skeleton& s, Motion& m, const PostureRatios& ratios, double strength,
                          PostureReport* report, const PostureOptions& o) {
  PostureReport local;
  PostureReport& rep = report ? *report : local;
  rep = PostureReport{};
  auto eff = [strength](double r) { return 1 + strength * (r - 1); };
  rep.effective = {eff(ratios.up_down), eff(ratios.arm), eff(ratios.lean), eff(ratios.head)};
  const PostureRatios& r = rep.effective;
  if (r.identity() || m.frames == 0) return;
  const PostureJoints j = posture_joints(s);

  // Arms: the knee filter's rule on each elbow (the arms' subtrees are disjoint: one FK serves both).
  if (r.arm != 1.0) {
    const std::vector<WorldFrame> world = world_poses(s, m);
    for (int side = 0; side < 2; ++side) {
      const auto& arm = side == 0 ? j.left_arm : j.right_arm;
      if (arm[0] < 0 || arm[1] < 0 || arm[2] < 0) continue;
      const LegJoints limb{arm[0], arm[1], arm[2], -1};
      std::vector<double> angle(m.frames);
      for (std::size_t f = 0; f < m.frames; ++f)
        angle[f] = interior_angle_deg(world[f].position[uz(arm[0])], world[f].position[uz(arm[1])],
                                      world[f].position[uz(arm[2])]);
      const Vec3 axis = knee_hinge_axis(s, m, limb);
      const std::vector<double> profile = elbow_ratio_profile(angle, r.arm, o.hysteresis_deg, &rep.elbow_bends);
      for (std::size_t f = 0; f < m.frames; ++f)
        if (profile[f] != 1.0) (void)scale_knee_angle(s, m, f, world[f], limb, axis, profile[f]);
      retarget::make_sign_continuous(m, uz(arm[1]));
      rep.arm = true;
    }
  }
  // Lean: the spine joint turned so the spine-to-neck line's tilt becomes r x tilt.
  if (r.lean != 1.0 && j.spine >= 0 && j.neck >= 0) {
    const std::vector<WorldFrame> world = world_poses(s, m);
    for (std::size_t f = 0; f < m.frames; ++f) {
      const Vec3 line = world[f].position[uz(j.neck)] - world[f].position[uz(j.spine)];
      const Vec3 axis = line.cross(kUp);  // a positive turn about it raises the line toward vertical
      if (axis.norm() < 1e-9) continue;     // upright: no direction to lean in
      const double tilt = tilt_deg(line);
      const double target = std::clamp(r.lean * tilt, 0.0, 180.0);
      rotate_joint_world(s, m, f, world[f], j.spine, axis.normalized(), (tilt - target) / kDegPerRad);
    }
    retarget::make_sign_continuous(m, uz(j.spine));
    rep.lean = true;
  }
  // Head: the neck turned so the head top's height above the neck becomes r x height.
  if (r.head != 1.0 && j.neck >= 0 && j.head >= 0) {
    const std::vector<WorldFrame> world = world_poses(s, m);
    for (std::size_t f = 0; f < m.frames; ++f) {
      const Vec3 line = head_top(s, world[f], j.head) - world[f].position[uz(j.neck)];
      const double length = line.norm();
      const Vec3 axis = line.cross(kUp);
      if (length < 1e-9 || axis.norm() < 1e-9) continue;
      const double tilt = tilt_deg(line);
      const double target = std::acos(std::clamp(r.head * line.y() / length, -1.0, 1.0)) * kDegPerRad;
      rotate_joint_world(s, m, f, world[f], j.neck, axis.normalized(), (tilt - target) / kDegPerRad);
    }
    retarget::make_sign_continuous(m, uz(j.neck));
    rep.head = true;
  }
  // Up-down: the root moved so the hips' deviation from its baseline is r times as big.
  if (r.up_down != 1.0 && j.hips >= 0) {
    const int root = root_of(s, j.hips);
    const PostureCurves c = posture_curves(s, m, o);
    for (std::size_t f = 0; f < m.frames; ++f)
      m.root_position(f, uz(root)).y() += (r.up_down - 1) * (c.hips_height[f] - c.hips_baseline[f]);
    rep.up_down = true;
  }
}

}  // namespace odoru::expressive
