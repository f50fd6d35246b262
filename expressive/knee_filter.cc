#include "expressive/knee_filter.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace odoru::expressive {
namespace {

using retarget::Motion;
using retarget::Quat;
using retarget::Role;
using retarget::Skeleton;
using retarget::Vec3;
using retarget::WorldFrame;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;
// Bend (180 - interior angle), degrees: at and above kFrameAxisBend the frame's own thigh x shin
// is the hinge; at and below kStableAxisBend the take's stable axis is (thigh x shin of a leg bent
// 10 degrees is sin(10) = 0.17 of the bones' product: still a direction, but one that a few
// millimetres of capture noise turn by degrees); smoothstep in between.
constexpr double kStableAxisBend = 10;
constexpr double kFrameAxisBend = 30;
// Frames bent at least this much (degrees) give the take's stable hinge axis.
constexpr double kAxisSampleBend = 20;

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// Parent frame of the knee (the thigh), world rotation.
Quat thigh_rotation(const Skeleton& s, const WorldFrame& w, const LegJoints& leg) {
  const int parent = s.joints[static_cast<std::size_t>(leg.lower)].parent;
  return parent >= 0 ? w.rotation[static_cast<std::size_t>(parent)] : Quat::Identity();
}

}  // namespace

LegJoints leg_joints(const Skeleton& s, Side side) {
  const bool left = side == Side::kLeft;
  LegJoints leg;
  leg.upper = s.find(left ? Role::kLeftUpperLeg : Role::kRightUpperLeg);
  leg.lower = s.find(left ? Role::kLeftLowerLeg : Role::kRightLowerLeg);
  leg.foot = s.find(left ? Role::kLeftFoot : Role::kRightFoot);
  leg.toes = s.find(left ? Role::kLeftToes : Role::kRightToes);
  return leg;
}

double interior_angle_deg(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 u = a - b, v = c - b;
  const double nu = u.norm(), nv = v.norm();
  if (nu == 0 || nv == 0) return 180;
  // atan2 of |u x v| and u.v: accurate near 0 and 180 where acos of the dot product is not.
  return std::atan2(u.cross(v).norm(), u.dot(v)) / kDeg;
}

std::vector<double> knee_angle(const Skeleton& s, const Motion& m, Side side) {
  const LegJoints leg = leg_joints(s, side);
  std::vector<double> out;
  if (!leg.valid()) return out;
  out.resize(m.frames);
  WorldFrame w;
  for (std::size_t f = 0; f < m.frames; ++f) {
    retarget::forward_kinematics(s, m, f, w);
    out[f] = interior_angle_deg(w.position[static_cast<std::size_t>(leg.upper)],
                                w.position[static_cast<std::size_t>(leg.lower)],
                                w.position[static_cast<std::size_t>(leg.foot)]);
  }
  return out;
}

KneeExtrema find_extrema(std::span<const double> a, double hysteresis_deg) {
  KneeExtrema e;
  if (a.empty()) return e;
  enum class Trend { kNone, kUp, kDown } trend = Trend::kNone;
  std::size_t hi = 0, lo = 0;  // running candidates since the last confirmed extremum
  for (std::size_t i = 1; i < a.size(); ++i) {
    switch (trend) {
      case Trend::kNone:
        if (a[i] > a[hi]) hi = i;
        if (a[i] < a[lo]) lo = i;
        if (a[i] - a[lo] >= hysteresis_deg) {
          e.minima.push_back(lo);
          trend = Trend::kUp;
          hi = i;
        } else if (a[hi] - a[i] >= hysteresis_deg) {
          e.maxima.push_back(hi);
          trend = Trend::kDown;
          lo = i;
        }
        break;
      case Trend::kUp:
        if (a[i] > a[hi]) {
          hi = i;
        } else if (a[hi] - a[i] >= hysteresis_deg) {
          e.maxima.push_back(hi);
          trend = Trend::kDown;
          lo = i;
        }
        break;
      case Trend::kDown:
        if (a[i] < a[lo]) {
          lo = i;
        } else if (a[i] - a[lo] >= hysteresis_deg) {
          e.minima.push_back(lo);
          trend = Trend::kUp;
          hi = i;
        }
        break;
    }
  }
  // The take's end is a reversal: the pending candidate is hysteresis_deg or more from the last
  // confirmed extremum by construction (the trend only turned once it was).
  if (trend == Trend::kUp) e.maxima.push_back(hi);
  if (trend == Trend::kDown) e.minima.push_back(lo);
  return e;
}

Vec3 knee_hinge_axis(const Skeleton& s, const Motion& m, const LegJoints& leg) {
  if (!leg.valid()) return Vec3::UnitX();
  Vec3 sum = Vec3::Zero();
  WorldFrame w;
  for (std::size_t f = 0; f < m.frames; ++f) {
    retarget::forward_kinematics(s, m, f, w);
    const Vec3& hip = w.position[static_cast<std::size_t>(leg.upper)];
    const Vec3& knee = w.position[static_cast<std::size_t>(leg.lower)];
    const Vec3& ankle = w.position[static_cast<std::size_t>(leg.foot)];
    if (180 - interior_angle_deg(hip, knee, ankle) < kAxisSampleBend) continue;
    // shin x thigh: a positive rotation about it turns the shin toward the thigh (bends).
    const Vec3 axis = (ankle - knee).cross(hip - knee).normalized();
    sum += thigh_rotation(s, w, leg).conjugate() * axis;
  }
  if (sum.norm() < 1e-9) return Vec3::UnitX();
  return sum.normalized();
}

double set_knee_angle(const Skeleton& s, Motion& m, std::size_t f, const WorldFrame& w,
                      const LegJoints& leg, const Vec3& stable_axis, double target_deg) {
  const Vec3& hip = w.position[static_cast<std::size_t>(leg.upper)];
  const Vec3& knee = w.position[static_cast<std::size_t>(leg.lower)];
  const Vec3& ankle = w.position[static_cast<std::size_t>(leg.foot)];
  const Vec3 u = (hip - knee).normalized(), v = (ankle - knee).normalized();
  const double before = interior_angle_deg(hip, knee, ankle);
  const double target = std::clamp(target_deg, 0.0, 180.0) * kDeg;
  const Quat thigh = thigh_rotation(s, w, leg);

  // The hinge, world: the frame's own where the knee is bent, the take's where it is straight.
  const Vec3 stable = thigh * stable_axis;
  Vec3 axis = stable;
  const double weight = smoothstep((180 - before - kStableAxisBend) / (kFrameAxisBend - kStableAxisBend));
  if (weight > 0) {
    Vec3 own = v.cross(u);
    if (own.norm() > 1e-12) {
      own.normalize();
      if (own.dot(stable) < 0) own = -own;  // a hyperextended knee: keep the take's orientation
      axis = ((1 - weight) * stable + weight * own).normalized();
    }
  }

  // Rotating v about the axis by phi: cos(interior) = A + B cos(phi) + C sin(phi).
  const Vec3 along = axis.dot(v) * axis, across = v - along;
  const double a = u.dot(along), b = u.dot(across), c = u.dot(axis.cross(v));
  const double reach = std::hypot(b, c);
  if (reach < 1e-12) return before;  // the shin lies on the axis: no rotation changes the angle
  const double psi = std::atan2(c, b);
  const double x = std::clamp((std::cos(target) - a) / reach, -1.0, 1.0);
  // Two rotations reach the angle: one bends the knee forward of the thigh line, one back. Take
  // the one nearest the flexion wanted, measured about the axis in its plane (signed: positive =
  // flexed), so a leg passing through straight never flips to the hyperextended solution.
  const Vec3 up = u - axis.dot(u) * axis, vp = v - axis.dot(v) * axis;
  const double bend_now = std::atan2(axis.dot((-up).cross(vp)), (-up).dot(vp));
  const double wanted = (kPi - target) - bend_now;
  auto wrap = [](double t) { return std::remainder(t, 2 * kPi); };
  const double p1 = wrap(psi + std::acos(x)), p2 = wrap(psi - std::acos(x));
  const double phi = std::abs(wrap(p1 - wanted)) <= std::abs(wrap(p2 - wanted)) ? p1 : p2;

  // Rotation about the world axis through the knee = left-multiplying the knee's local rotation
  // by the same rotation expressed in the thigh's frame.
  Quat& local = m.rotation(f, static_cast<std::size_t>(leg.lower));
  local = (Quat(Eigen::AngleAxisd(phi, thigh.conjugate() * axis)) * local).normalized();
  const Vec3 v_new = Eigen::AngleAxisd(phi, axis) * v;
  return interior_angle_deg(u, Vec3::Zero(), v_new);
}

void apply_knee_filter(const Skeleton& s, Motion& m, double ratio, double strength,
                       KneeReport* report, const KneeOptions& options) {
  const double effective = 1 + strength * (ratio - 1);
  std::array<LegJoints, 2> legs = {leg_joints(s, Side::kLeft), leg_joints(s, Side::kRight)};
  std::array<std::vector<double>, 2> target_ratio;
  std::array<std::vector<double>, 2> before;
  std::array<KneeExtrema, 2> extrema;
  std::array<Vec3, 2> axis = {Vec3::UnitX(), Vec3::UnitX()};

  for (std::size_t k = 0; k < 2; ++k) {
    if (!legs[k].valid()) continue;
    before[k] = knee_angle(s, m, k == 0 ? Side::kLeft : Side::kRight);
    extrema[k] = find_extrema(before[k], options.hysteresis_deg);
    axis[k] = knee_hinge_axis(s, m, legs[k]);
    // Extrema in time order with their ratio; then linear in frame count between them.
    std::vector<std::pair<std::size_t, double>> keys;
    for (std::size_t f : extrema[k].minima) keys.emplace_back(f, effective);
    for (std::size_t f : extrema[k].maxima) keys.emplace_back(f, 1.0);
    std::sort(keys.begin(), keys.end());
    std::vector<double>& r = target_ratio[k];
    r.assign(m.frames, 1.0);
    if (!keys.empty()) {
      for (std::size_t f = 0; f < m.frames; ++f) {
        if (f <= keys.front().first) {
          r[f] = keys.front().second;
        } else if (f >= keys.back().first) {
          r[f] = keys.back().second;
        } else {
          const auto next = std::upper_bound(keys.begin(), keys.end(), f,
                                             [](std::size_t x, const auto& key) { return x < key.first; });
          const auto prev = next - 1;
          const double t = static_cast<double>(f - prev->first) /
                           static_cast<double>(next->first - prev->first);
          r[f] = prev->second + t * (next->second - prev->second);
        }
      }
    }
  }

  // strength 0 (or ratio 1): the motion is not touched at all, bit for bit.
  const bool identity = effective == 1.0;
  std::array<double, 2> max_error = {0, 0};
  if (!identity) {
    WorldFrame w;
    for (std::size_t f = 0; f < m.frames; ++f) {
      bool any = false;
      for (std::size_t k = 0; k < 2; ++k) any = any || (legs[k].valid() && target_ratio[k][f] != 1.0);
      if (!any) continue;
      // The knees' subtrees are disjoint: one FK of the input frame serves both.
      retarget::forward_kinematics(s, m, f, w);
      for (std::size_t k = 0; k < 2; ++k) {
        if (!legs[k].valid() || target_ratio[k][f] == 1.0) continue;
        const double target = target_ratio[k][f] * before[k][f];
        const double reached = set_knee_angle(s, m, f, w, legs[k], axis[k], target);
        max_error[k] = std::max(max_error[k], std::abs(reached - std::clamp(target, 0.0, 180.0)));
      }
    }
    // Sign continuity of the changed tracks (the rotation added is under 180 degrees, but keep
    // the invariant explicitly).
    for (const LegJoints& leg : legs) {
      if (!leg.valid()) continue;
      const auto j = static_cast<std::size_t>(leg.lower);
      for (std::size_t f = 1; f < m.frames; ++f) {
        Quat& q = m.rotation(f, j);
        if (q.dot(m.rotation(f - 1, j)) < 0) q.coeffs() = -q.coeffs();
      }
    }
  }

  if (report == nullptr) return;
  report->ratio = effective;
  report->hysteresis_deg = options.hysteresis_deg;
  for (std::size_t k = 0; k < 2; ++k) {
    KneeSideReport& r = report->side[k];
    r = KneeSideReport{};
    r.present = legs[k].valid();
    if (!r.present) continue;
    r.before_deg = before[k];
    r.after_deg = identity ? before[k] : knee_angle(s, m, k == 0 ? Side::kLeft : Side::kRight);
    r.target_ratio = target_ratio[k];
    r.extrema = extrema[k];
    r.hinge_axis = axis[k];
    r.max_error_deg = max_error[k];
  }
}

}  // namespace odoru::expressive
