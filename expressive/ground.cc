#include "expressive/ground.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace odoru::expressive {
namespace {

using retarget::Motion;
using retarget::Quat;
using retarget::Skeleton;
using retarget::Vec3;
using retarget::WorldFrame;

constexpr double kPi = 3.14159265358979323846;
constexpr double kFootChoiceScale = 0.01;  // metres: the lower-toe weighting of the paper's rule

std::size_t idx(int j) { return static_cast<std::size_t>(j); }

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

Quat parent_rotation(const Skeleton& s, const WorldFrame& w, int j) {
  const int p = s.joints[idx(j)].parent;
  return p >= 0 ? w.rotation[idx(p)] : Quat::Identity();
}

int root_of(const Skeleton& s, int j) {
  while (s.joints[idx(j)].parent >= 0) j = s.joints[idx(j)].parent;
  return j;
}

// Runs of `value` shorter than min_run that have the other value on both sides take that value.
void absorb_short_runs(std::vector<bool>& c, bool value, std::size_t min_run) {
  const std::size_t n = c.size();
  std::size_t i = 0;
  while (i < n) {
    if (c[i] != value) {
      ++i;
      continue;
    }
    std::size_t end = i;
    while (end < n && c[end] == value) ++end;
    if (end - i < min_run && i > 0 && end < n) std::fill(c.begin() + static_cast<std::ptrdiff_t>(i),
                                                         c.begin() + static_cast<std::ptrdiff_t>(end), !value);
    i = end;
  }
}

FeetMeasure measure(const Skeleton& s, const Motion& m, const std::array<LegJoints, 2>& legs,
                    double floor, const std::array<std::vector<bool>, 2>& contact, int root) {
  FeetMeasure out;
  WorldFrame w;
  std::array<Vec3, 2> previous = {Vec3::Zero(), Vec3::Zero()};
  double slide = 0;  // metres travelled horizontally while in contact
  std::size_t pairs = 0;
  double low = std::numeric_limits<double>::infinity(), high = -low;
  for (std::size_t f = 0; f < m.frames; ++f) {
    retarget::forward_kinematics(s, m, f, w);
    low = std::min(low, w.position[idx(root)].y());
    high = std::max(high, w.position[idx(root)].y());
    for (std::size_t k = 0; k < 2; ++k) {
      if (!legs[k].valid()) continue;
      const Vec3 toe = toe_point(s, w, legs[k]);
      out.penetration_max_cm = std::max(out.penetration_max_cm, (floor - toe.y()) * 100);
      if (f > 0 && contact[k][f] && contact[k][f - 1]) {
        slide += std::hypot(toe.x() - previous[k].x(), toe.z() - previous[k].z());
        ++pairs;
      }
      previous[k] = toe;
    }
  }
  out.sliding_cm_per_s = pairs > 0 ? slide * 100 * m.fps / static_cast<double>(pairs) : 0;
  out.root_height_range_cm = m.frames > 0 ? (high - low) * 100 : 0;
  return out;
}

// 2-bone IK: hip and knee so that the toe reaches `target` with the foot's world orientation
// unchanged. `w` is the frame's current FK and is refreshed. Returns the miss, metres.
double reach(const Skeleton& s, Motion& m, std::size_t f, WorldFrame& w, const LegJoints& leg,
             const Vec3& stable_axis, const Vec3& target) {
  const Vec3 hip = w.position[idx(leg.upper)];
  const Vec3 knee = w.position[idx(leg.lower)];
  const Vec3 ankle = w.position[idx(leg.foot)];
  const Quat foot = w.rotation[idx(leg.foot)];
  const Vec3 ankle_target = target - (toe_point(s, w, leg) - ankle);
  const double l1 = (knee - hip).norm(), l2 = (ankle - knee).norm();
  // The law of cosines for the hip-ankle distance wanted (clamped to what the leg can span).
  const double d = std::clamp((ankle_target - hip).norm(), std::abs(l1 - l2) + 1e-9, l1 + l2);
  const double c = std::clamp((l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2), -1.0, 1.0);
  set_knee_angle(s, m, f, w, leg, stable_axis, std::acos(c) * 180 / kPi);
  retarget::forward_kinematics(s, m, f, w);

  // Swing the thigh so hip->ankle points at the target: the smallest rotation, about the hip.
  const Vec3 now = w.position[idx(leg.foot)] - hip, want = ankle_target - hip;
  if (now.norm() > 1e-12 && want.norm() > 1e-12) {
    const Quat swing = Quat::FromTwoVectors(now, want);
    const Quat parent = parent_rotation(s, w, leg.upper);
    Quat& local = m.rotation(f, idx(leg.upper));
    local = (parent.conjugate() * swing * parent * local).normalized();
    retarget::forward_kinematics(s, m, f, w);
  }
  // The foot keeps its world orientation.
  m.rotation(f, idx(leg.foot)) = (parent_rotation(s, w, leg.foot).conjugate() * foot).normalized();
  retarget::forward_kinematics(s, m, f, w);
  return (toe_point(s, w, leg) - target).norm();
}

}  // namespace

Vec3 toe_point(const Skeleton& s, const WorldFrame& w, const LegJoints& leg) {
  if (leg.toes >= 0) {
    const retarget::Joint& t = s.joints[idx(leg.toes)];
    if (t.end_site) return w.position[idx(leg.toes)] + w.rotation[idx(leg.toes)] * *t.end_site;
    return w.position[idx(leg.toes)];
  }
  const retarget::Joint& foot = s.joints[idx(leg.foot)];
  if (foot.end_site) return w.position[idx(leg.foot)] + w.rotation[idx(leg.foot)] * *foot.end_site;
  return w.position[idx(leg.foot)];
}

void fix_feet(const Skeleton& s, const Motion& before, Motion& after, const FeetOptions& options,
              FeetReport* report) {
  const std::array<LegJoints, 2> legs = {leg_joints(s, Side::kLeft), leg_joints(s, Side::kRight)};
  if (!legs[0].valid() && !legs[1].valid()) return;
  if (before.frames != after.frames || before.joints != after.joints || before.frames == 0) return;
  const std::size_t n = before.frames;
  const int root = root_of(s, legs[0].valid() ? legs[0].upper : legs[1].upper);

  // `before`: toe points and foot orientations.
  std::array<std::vector<Vec3>, 2> toe_before;
  std::array<std::vector<Quat>, 2> foot_before;
  WorldFrame w;
  for (std::size_t k = 0; k < 2; ++k) {
    toe_before[k].resize(n);
    foot_before[k].resize(n);
  }
  double lowest = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < n; ++f) {
    retarget::forward_kinematics(s, before, f, w);
    for (std::size_t k = 0; k < 2; ++k) {
      if (!legs[k].valid()) continue;
      toe_before[k][f] = toe_point(s, w, legs[k]);
      foot_before[k][f] = w.rotation[idx(legs[k].foot)];
      lowest = std::min(lowest, toe_before[k][f].y());
    }
  }
  const double floor = options.floor_height.value_or(lowest);

  // Contact on `before`.
  std::array<std::vector<bool>, 2> contact;
  for (std::size_t k = 0; k < 2; ++k) {
    contact[k].assign(n, false);
    if (!legs[k].valid()) continue;
    for (std::size_t f = 0; f < n; ++f) {
      const std::size_t a = f > 0 ? f - 1 : f, b = std::min(f + 1, n - 1);
      const Vec3 step = toe_before[k][b] - toe_before[k][a];
      const double speed = b > a ? std::hypot(step.x(), step.z()) * before.fps / static_cast<double>(b - a) : 0;
      contact[k][f] = toe_before[k][f].y() - floor <= options.contact_height_m &&
                      speed < options.contact_speed_mps;
    }
    absorb_short_runs(contact[k], false, options.min_run_frames);  // fill short gaps first
    absorb_short_runs(contact[k], true, options.min_run_frames);
  }

  // Step 3: the feet keep their orientation (only where the shin's turned, so untouched frames
  // stay bit for bit).
  if (options.keep_foot_orientation) {
    WorldFrame wb;
    for (std::size_t f = 0; f < n; ++f) {
      retarget::forward_kinematics(s, after, f, w);
      retarget::forward_kinematics(s, before, f, wb);
      for (std::size_t k = 0; k < 2; ++k) {
        if (!legs[k].valid()) continue;
        const Quat pa = parent_rotation(s, w, legs[k].foot), pb = parent_rotation(s, wb, legs[k].foot);
        if (pa.coeffs() == pb.coeffs()) continue;
        after.rotation(f, idx(legs[k].foot)) = (pa.conjugate() * foot_before[k][f]).normalized();
      }
    }
  }

  // Step 4: body offset.
  std::array<std::vector<Vec3>, 2> gap;  // toe in `before` - toe now, per side per frame
  // The body's vertical offset that makes hip->ankle (the ankle where `before` had it) as long as
  // the filtered leg's: with it the leg's IK only swings the thigh (a plie: the foot stays under
  // the body) and keeps the knee at the filter's angle.
  std::array<std::vector<double>, 2> drop;
  for (std::size_t k = 0; k < 2; ++k) {
    gap[k].assign(n, Vec3::Zero());
    drop[k].assign(n, 0.0);
  }
  WorldFrame wb;
  for (std::size_t f = 0; f < n; ++f) {
    retarget::forward_kinematics(s, after, f, w);
    retarget::forward_kinematics(s, before, f, wb);
    for (std::size_t k = 0; k < 2; ++k) {
      if (!legs[k].valid()) continue;
      gap[k][f] = toe_before[k][f] - toe_point(s, w, legs[k]);
      const Vec3 v = wb.position[idx(legs[k].foot)] - w.position[idx(legs[k].upper)];
      const double length = (w.position[idx(legs[k].foot)] - w.position[idx(legs[k].upper)]).norm();
      // |v - drop y| = length, the root nearer zero.
      drop[k][f] = v.y() + std::sqrt(std::max(0.0, v.y() * v.y() - v.squaredNorm() + length * length));
    }
  }
  auto contact_set = [&](std::size_t f) {
    return (contact[0][f] ? 1u : 0u) | (contact[1][f] ? 2u : 0u);
  };
  auto rule = [&](unsigned set, std::size_t f) -> Vec3 {
    Vec3 sum = Vec3::Zero();
    double weight = 0;
    if (set != 0) {
      for (std::size_t k = 0; k < 2; ++k) {
        if ((set >> k & 1u) == 0) continue;
        sum += Vec3(0, drop[k][f], 0);
        weight += 1;
      }
    } else {
      double low = std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < 2; ++k)
        if (legs[k].valid()) low = std::min(low, toe_before[k][f].y());
      for (std::size_t k = 0; k < 2; ++k) {
        if (!legs[k].valid()) continue;
        const double wk = std::exp(-(toe_before[k][f].y() - low) / kFootChoiceScale);
        sum += wk * gap[k][f];
        weight += wk;
      }
    }
    return weight > 0 ? Vec3(sum / weight) : Vec3::Zero();
  };
  std::vector<Vec3> offset(n);
  for (std::size_t f = 0; f < n; ++f) offset[f] = rule(contact_set(f), f);
  const auto k_blend = static_cast<std::ptrdiff_t>(options.blend_frames);
  if (k_blend > 0) {
    for (std::size_t c = 1; c < n; ++c) {
      const unsigned was = contact_set(c - 1), is = contact_set(c);
      if (was == is) continue;
      const Vec3 jump = rule(is, c) - rule(was, c);
      const auto cc = static_cast<std::ptrdiff_t>(c);
      for (std::ptrdiff_t g = cc - k_blend; g < cc + k_blend; ++g) {
        if (g < 0 || g >= static_cast<std::ptrdiff_t>(n)) continue;
        const double ramp = smoothstep((static_cast<double>(g - (cc - k_blend)) + 0.5) /
                                       static_cast<double>(2 * k_blend));
        const double step = g >= cc ? 1.0 : 0.0;
        offset[static_cast<std::size_t>(g)] += (ramp - step) * jump;
      }
    }
  }
  double max_offset = 0;
  for (std::size_t f = 0; f < n; ++f) {
    after.root_position(f, idx(root)) += offset[f];
    max_offset = std::max(max_offset, offset[f].norm());
  }

  // Step 5: IK, weight 1 in contact, ramping over blend_frames on either side.
  std::array<std::vector<double>, 2> ik_weight;
  for (std::size_t k = 0; k < 2; ++k) {
    ik_weight[k].assign(n, 0.0);
    if (!legs[k].valid()) continue;
    const std::size_t reach_frames = options.blend_frames;
    for (std::size_t f = 0; f < n; ++f) {
      if (!contact[k][f]) continue;
      ik_weight[k][f] = 1;
      for (std::size_t d = 1; d <= reach_frames; ++d) {
        const double wd = smoothstep(static_cast<double>(reach_frames + 1 - d) /
                                     static_cast<double>(reach_frames + 1));
        if (f >= d) ik_weight[k][f - d] = std::max(ik_weight[k][f - d], wd);
        if (f + d < n) ik_weight[k][f + d] = std::max(ik_weight[k][f + d], wd);
      }
    }
  }
  std::array<Vec3, 2> axis = {Vec3::UnitX(), Vec3::UnitX()};
  for (std::size_t k = 0; k < 2; ++k)
    if (legs[k].valid()) axis[k] = knee_hinge_axis(s, after, legs[k]);
  double max_miss = 0;
  for (std::size_t f = 0; f < n; ++f) {
    retarget::forward_kinematics(s, after, f, w);
    for (std::size_t k = 0; k < 2; ++k) {
      if (!legs[k].valid()) continue;
      const Vec3 free = toe_point(s, w, legs[k]);
      Vec3 target = free + ik_weight[k][f] * (toe_before[k][f] - free);
      target.y() = std::max(target.y(), floor);
      if ((target - free).norm() < 1e-9) continue;
      max_miss = std::max(max_miss, reach(s, after, f, w, legs[k], axis[k], target));
    }
  }
  for (const LegJoints& leg : legs) {
    if (!leg.valid()) continue;
    for (int j : {leg.upper, leg.lower, leg.foot}) {
      for (std::size_t f = 1; f < n; ++f) {
        Quat& q = after.rotation(f, idx(j));
        if (q.dot(after.rotation(f - 1, idx(j))) < 0) q.coeffs() = -q.coeffs();
      }
    }
  }

  if (report == nullptr) return;
  report->floor_m = floor;
  report->contact = contact;
  for (std::size_t k = 0; k < 2; ++k)
    report->contact_frames[k] = static_cast<std::size_t>(std::count(contact[k].begin(), contact[k].end(), true));
  report->before = measure(s, before, legs, floor, contact, root);
  report->after = measure(s, after, legs, floor, contact, root);
  report->max_offset_cm = max_offset * 100;
  report->max_ik_miss_cm = max_miss * 100;
}

}  // namespace odoru::expressive
