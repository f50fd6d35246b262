#include "expressive/knee_filter.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

namespace odoru::expressive {
namespace {

using retarget::Motion;
using retarget::Quat;
using retarget::Role;
using retarget::Skeleton;
using retarget::Vec3;
using retarget::WorldFrame;

constexpr double kPi = std::numbers::pi;
constexpr double kRadPerDeg = kPi / 180;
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

std::pair<std::size_t, std::size_t> maximum_run(std::span<const double> a,
                                                std::span<const std::size_t> minima,
                                                std::size_t maximum, double hysteresis_deg) {
  // Kept strictly between the neighbouring minima (which lie hysteresis or more below).
  const auto next_min = std::lower_bound(minima.begin(), minima.end(), maximum);
  const std::size_t lo = next_min == minima.begin() ? 0 : *(next_min - 1) + 1;
  const std::size_t hi = next_min == minima.end() ? a.size() - 1 : *next_min - 1;
  const double edge = a[maximum] - hysteresis_deg;
  std::size_t first = maximum, last = maximum;
  while (first > lo && a[first - 1] > edge) --first;
  while (last < hi && a[last + 1] > edge) ++last;
  return {first, last};
}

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
  return std::atan2(u.cross(v).norm(), u.dot(v)) / kRadPerDeg;
}

namespace {
// The world pose of every frame: the filter reads the input's angles, hinge axis and signed
// angles from one FK pass.
std::vector<WorldFrame> world_poses(const Skeleton& s, const Motion& m) {
  std::vector<WorldFrame> out(m.frames);
  for (std::size_t f = 0; f < m.frames; ++f) retarget::forward_kinematics(s, m, f, out[f]);
  return out;
}

double leg_interior_deg(const WorldFrame& w, const LegJoints& leg) {
  return interior_angle_deg(w.position[static_cast<std::size_t>(leg.upper)],
                            w.position[static_cast<std::size_t>(leg.lower)],
                            w.position[static_cast<std::size_t>(leg.foot)]);
}

std::vector<double> interior_angles(std::span<const WorldFrame> world, const LegJoints& leg) {
  std::vector<double> out(world.size());
  for (std::size_t f = 0; f < world.size(); ++f) out[f] = leg_interior_deg(world[f], leg);
  return out;
}
}  // namespace

std::vector<double> knee_angle(const Skeleton& s, const Motion& m, Side side) {
  const LegJoints leg = leg_joints(s, side);
  if (!leg.valid()) return {};
  return interior_angles(world_poses(s, m), leg);
}

KneeExtrema find_extrema(std::span<const double> a, double hysteresis_deg) {
  KneeExtrema e;
  if (a.empty()) return e;
  enum class Trend { kNone, kUp, kDown } trend = Trend::kNone;
  std::size_t hi = 0, lo = 0;  // running candidates since the last confirmed extremum
  for (std::size_t i = 1; i < a.size(); ++i) {
    // Rising (or not yet known): follow the high; falling (or not yet known): follow the low.
    if (trend != Trend::kDown && a[i] > a[hi]) hi = i;
    if (trend != Trend::kUp && a[i] < a[lo]) lo = i;
    if (trend != Trend::kUp && a[i] - a[lo] >= hysteresis_deg) {
      e.minima.push_back(lo);
      trend = Trend::kUp;
      hi = i;
    } else if (trend != Trend::kDown && a[hi] - a[i] >= hysteresis_deg) {
      e.maxima.push_back(hi);
      trend = Trend::kDown;
      lo = i;
    }
  }
  // The take's end is a reversal: the pending candidate is hysteresis_deg or more from the last
  // confirmed extremum by construction (the trend only turned once it was).
  if (trend == Trend::kUp) e.maxima.push_back(hi);
  if (trend == Trend::kDown) e.minima.push_back(lo);
  return e;
}

namespace {
Vec3 hinge_axis(const Skeleton& s, std::span<const WorldFrame> world, const LegJoints& leg) {
  Vec3 sum = Vec3::Zero();
  for (const WorldFrame& w : world) {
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
}  // namespace

Vec3 knee_hinge_axis(const Skeleton& s, const Motion& m, const LegJoints& leg) {
  if (!leg.valid()) return Vec3::UnitX();
  return hinge_axis(s, world_poses(s, m), leg);
}

namespace {

// Frame f's knee: unit knee->hip `u` and knee->ankle `v` (world), the interior angle, the hinge
// (world, per frame / stable blend) and the signed flexion about it.
struct KneeHinge {
  Vec3 u, v, axis;
  Quat thigh;
  double before_deg = 180;
  double flexion = 0;  // radians, about `axis` in its plane: > 0 forward, < 0 hyperextended
};

KneeHinge knee_hinge(const Skeleton& s, const WorldFrame& w, const LegJoints& leg,
                     const Vec3& stable_axis) {
  KneeHinge h;
  const Vec3& hip = w.position[static_cast<std::size_t>(leg.upper)];
  const Vec3& knee = w.position[static_cast<std::size_t>(leg.lower)];
  const Vec3& ankle = w.position[static_cast<std::size_t>(leg.foot)];
  h.u = (hip - knee).normalized();
  h.v = (ankle - knee).normalized();
  h.before_deg = interior_angle_deg(hip, knee, ankle);
  h.thigh = thigh_rotation(s, w, leg);

  // The hinge, world: the frame's own where the knee is bent, the take's where it is straight.
  const Vec3 stable = h.thigh * stable_axis;
  h.axis = stable;
  const double weight =
      smoothstep((180 - h.before_deg - kStableAxisBend) / (kFrameAxisBend - kStableAxisBend));
  if (weight > 0) {
    Vec3 own = h.v.cross(h.u);
    if (own.norm() > 1e-12) {
      own.normalize();
      if (own.dot(stable) < 0) own = -own;  // a hyperextended knee: keep the take's orientation
      h.axis = ((1 - weight) * stable + weight * own).normalized();
    }
  }
  // Flexion: the angle from the thigh line (-u) to the shin, measured about the axis in its plane.
  const Vec3 up = h.u - h.axis.dot(h.u) * h.axis, vp = h.v - h.axis.dot(h.v) * h.axis;
  h.flexion = std::atan2(h.axis.dot((-up).cross(vp)), (-up).dot(vp));
  return h;
}

// Rotates the shin about the hinge by `angle` (radians, positive bends): left-multiplying the
// knee's local rotation by the same rotation expressed in the thigh's frame. Returns the interior
// angle reached, degrees.
double rotate_knee(Motion& m, std::size_t f, const LegJoints& leg, const KneeHinge& h, double angle) {
  Quat& local = m.rotation(f, static_cast<std::size_t>(leg.lower));
  local = (Quat(Eigen::AngleAxisd(angle, h.thigh.conjugate() * h.axis)) * local).normalized();
  const Vec3 v_new = Eigen::AngleAxisd(angle, h.axis) * h.v;
  return interior_angle_deg(h.u, Vec3::Zero(), v_new);
}

// The exact solve of set_knee_angle on a prepared hinge.
double solve_knee_angle(Motion& m, std::size_t f, const LegJoints& leg, const KneeHinge& h,
                        double target_deg) {
  const double target = std::clamp(target_deg, 0.0, 180.0) * kRadPerDeg;
  const Vec3& axis = h.axis;
  // Rotating v about the axis by phi: cos(interior) = A + B cos(phi) + C sin(phi).
  const Vec3 along = axis.dot(h.v) * axis, across = h.v - along;
  const double a = h.u.dot(along), b = h.u.dot(across), c = h.u.dot(axis.cross(h.v));
  const double reach = std::hypot(b, c);
  if (reach < 1e-12) return h.before_deg;  // the shin lies on the axis: no rotation changes it
  const double psi = std::atan2(c, b);
  const double x = std::clamp((std::cos(target) - a) / reach, -1.0, 1.0);
  // Two rotations reach the angle: one bends the knee forward of the thigh line, one back. Take
  // the one nearest the flexion wanted, measured about the axis in its plane (signed: positive =
  // flexed), so a leg passing through straight never flips to the hyperextended solution.
  const double wanted = (kPi - target) - h.flexion;
  auto wrap = [](double t) { return std::remainder(t, 2 * kPi); };
  const double p1 = wrap(psi + std::acos(x)), p2 = wrap(psi - std::acos(x));
  const double phi = std::abs(wrap(p1 - wanted)) <= std::abs(wrap(p2 - wanted)) ? p1 : p2;
  return rotate_knee(m, f, leg, h, phi);
}

}  // namespace

namespace {
std::vector<double> signed_angles(const Skeleton& s, std::span<const WorldFrame> world,
                                  const LegJoints& leg, const Vec3& stable_axis) {
  std::vector<double> out(world.size());
  for (std::size_t f = 0; f < world.size(); ++f)
    out[f] = 180 - knee_hinge(s, world[f], leg, stable_axis).flexion / kRadPerDeg;
  return out;
}
}  // namespace

std::vector<double> signed_knee_angle(const Skeleton& s, const Motion& m, Side side,
                                      const Vec3& stable_axis) {
  const LegJoints leg = leg_joints(s, side);
  if (!leg.valid()) return {};
  return signed_angles(s, world_poses(s, m), leg, stable_axis);
}

std::vector<double> signed_knee_angle(const Skeleton& s, const Motion& m, Side side) {
  const LegJoints leg = leg_joints(s, side);
  if (!leg.valid()) return {};
  const std::vector<WorldFrame> world = world_poses(s, m);
  return signed_angles(s, world, leg, hinge_axis(s, world, leg));
}

double set_knee_angle(const Skeleton& s, Motion& m, std::size_t f, const WorldFrame& w,
                      const LegJoints& leg, const Vec3& stable_axis, double target_deg) {
  return solve_knee_angle(m, f, leg, knee_hinge(s, w, leg, stable_axis), target_deg);
}

KneeScaled scale_knee_angle(const Skeleton& s, Motion& m, std::size_t f, const WorldFrame& w,
                            const LegJoints& leg, const Vec3& stable_axis, double ratio) {
  const KneeHinge h = knee_hinge(s, w, leg, stable_axis);
  KneeScaled out;
  out.flexion_deg = h.flexion / kRadPerDeg;
  if (h.flexion >= 0) {
    out.reached_deg = solve_knee_angle(m, f, leg, h, ratio * h.before_deg);
  } else {
    // Hyperextended: the in-plane forward formula, (1 - ratio) (180 - flexion), continued below
    // 0 so the rotation is continuous through straight and vanishes as the ratio reaches 1.
    out.hyperextended = true;
    out.reached_deg = rotate_knee(m, f, leg, h, (1 - ratio) * (kPi - h.flexion));
  }
  return out;
}

void apply_knee_filter(const Skeleton& s, Motion& m, double ratio, double strength,
                       KneeReport* report, const KneeOptions& options) {
  const double effective = 1 + strength * (ratio - 1);
  std::array<LegJoints, 2> legs = {leg_joints(s, Side::kLeft), leg_joints(s, Side::kRight)};
  std::array<std::vector<double>, 2> target_ratio;
  std::array<std::vector<double>, 2> before, theta;
  std::array<KneeExtrema, 2> extrema;
  std::array<Vec3, 2> axis = {Vec3::UnitX(), Vec3::UnitX()};
  std::array<std::size_t, 2> unbent = {0, 0};

  const std::vector<WorldFrame> world = world_poses(s, m);  // the input's
  for (std::size_t k = 0; k < 2; ++k) {
    if (!legs[k].valid()) continue;
    before[k] = interior_angles(world, legs[k]);
    axis[k] = hinge_axis(s, world, legs[k]);
    // Extrema and standing runs of the signed angle: a knee bent backwards is straighter than
    // straight (above 180), so it lies at or near a maximum, never at a minimum.
    theta[k] = signed_angles(s, world, legs[k], axis[k]);
    extrema[k] = find_extrema(theta[k], options.hysteresis_deg);
    // Keys in time order with their ratio; then linear in frame count between them. A minimum is
    // one key; a maximum is its frame, or, when its run lasts standing_seconds or more, the run
    // keyed 1 at both ends, so the ratio is exactly 1 across it.
    const std::vector<double>& a = theta[k];
    const std::vector<std::size_t>& minima = extrema[k].minima;
    std::vector<std::pair<std::size_t, double>> keys;
    // A minimum of theta above 180 - hysteresis_deg is not a bend (a dip between backward bends,
    // the knee relaxing from hyperextended toward straight, or a straight take start): keyed 1,
    // so nothing bends a straight leg there.
    for (std::size_t f : minima) {
      const bool bend = a[f] <= 180 - options.hysteresis_deg;
      const double here = f < options.strength_curve.size() ? 1 + options.strength_curve[f] * (ratio - 1) : effective;
      keys.emplace_back(f, bend ? here : 1.0);
      if (!bend) ++unbent[k];
    }
    // Standing runs on the angle clamped at 180: a leg straight or bent backwards stands,
    // however far backwards (a run on the signed angle would drop the frames just short of a
    // backward peak and ramp a straight leg there).
    std::vector<double> upright(a.size());
    for (std::size_t f = 0; f < a.size(); ++f) upright[f] = std::min(a[f], 180.0);
    for (std::size_t f : extrema[k].maxima) {
      const auto [first, last] = maximum_run(upright, minima, f, options.hysteresis_deg);
      const double seconds = static_cast<double>(last - first + 1) / m.fps;
      if (last != first && seconds >= options.standing_seconds) {
        keys.emplace_back(first, 1.0);
        keys.emplace_back(last, 1.0);
      } else {
        keys.emplace_back(f, 1.0);
      }
    }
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
  const bool identity = effective == 1.0 && (options.strength_curve.empty() || ratio == 1.0);
  std::array<double, 2> max_error = {0, 0};
  std::array<std::size_t, 2> hyperextended = {0, 0};
  if (!identity) {
    for (std::size_t f = 0; f < m.frames; ++f) {
      // The knees' subtrees are disjoint: the input frame's pose serves both.
      const WorldFrame& w = world[f];
      for (std::size_t k = 0; k < 2; ++k) {
        if (!legs[k].valid() || target_ratio[k][f] == 1.0) continue;
        const KneeScaled done = scale_knee_angle(s, m, f, w, legs[k], axis[k], target_ratio[k][f]);
        if (done.hyperextended) {
          ++hyperextended[k];
          continue;  // not aimed at ratio x before (see scale_knee_angle)
        }
        const double target = std::clamp(target_ratio[k][f] * before[k][f], 0.0, 180.0);
        max_error[k] = std::max(max_error[k], std::abs(done.reached_deg - target));
      }
    }
    // Sign continuity of the changed tracks (the rotation added is under 180 degrees, but keep
    // the invariant explicitly).
    for (const LegJoints& leg : legs)
      if (leg.valid()) retarget::make_sign_continuous(m, static_cast<std::size_t>(leg.lower));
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
    const Side side = k == 0 ? Side::kLeft : Side::kRight;
    r.after_deg = identity ? before[k] : knee_angle(s, m, side);
    r.before_signed_deg = theta[k];
    r.after_signed_deg = identity ? theta[k] : signed_knee_angle(s, m, side, axis[k]);
    r.target_ratio = target_ratio[k];
    r.extrema = extrema[k];
    r.hinge_axis = axis[k];
    r.max_error_deg = max_error[k];
    r.hyperextended_frames = hyperextended[k];
    r.unbent_minima = unbent[k];
  }
}

}  // namespace odoru::expressive
