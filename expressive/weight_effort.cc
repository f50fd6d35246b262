#include "expressive/weight_effort.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <complex>

#include "expressive/tempo.h"

namespace odoru::expressive {
namespace {

using retarget::Quat;
using retarget::Role;
using retarget::Vec3;

constexpr double kPi = std::numbers::pi;
constexpr double kDegPerRad = 180.0 / kPi;

int axis_index(Axis a) { return static_cast<int>(a); }

// +1 when (i, j, k) is a cyclic permutation of (x, y, z), -1 otherwise.
int parity(EulerOrder o) {
  const int i = axis_index(o[0]), j = axis_index(o[1]);
  return (j == (i + 1) % 3) ? 1 : -1;
}

bool is_tait_bryan(EulerOrder o) { return o[0] != o[1] && o[1] != o[2] && o[0] != o[2]; }

Eigen::Matrix3d axis_rotation(int axis, double radians) {
  const Vec3 unit = Vec3::Unit(axis);
  return Eigen::AngleAxisd(radians, unit).toRotationMatrix();
}

// Euler angles (radians) of M = R_i(a) R_j(b) R_k(c). When the middle angle is at +-90 degrees
// only a +- c is defined; then c = c_hint and a follows.
std::array<double, 3> decompose(const Eigen::Matrix3d& m, EulerOrder o, double c_hint) {
  const int i = axis_index(o[0]), j = axis_index(o[1]), k = axis_index(o[2]);
  const double e = parity(o);
  const double sb = std::clamp(e * m(i, k), -1.0, 1.0);
  const double b = std::asin(sb);
  // cos b from the other two entries of the row/column: more accurate than sqrt(1 - sb^2).
  const double cb = std::hypot(m(i, i), m(i, j));
  if (cb > 1e-9) {
    return {std::atan2(-e * m(j, k), m(k, k)), b, std::atan2(-e * m(i, j), m(i, i))};
  }
  // Gimbal lock: N = M R_k(-c) = R_i(a) R_j(b); column j of N is R_i(a) e_j.
  const Eigen::Matrix3d n = m * axis_rotation(k, -c_hint);
  return {std::atan2(e * n(k, j), n(j, j)), b, c_hint};
}

// `v` plus the multiple of 360 degrees that brings it nearest `ref`.
double unwrap_to(double v, double ref) { return v - 360.0 * std::round((v - ref) / 360.0); }

double weight(std::span<const double> gamma, std::size_t j) { return j < gamma.size() ? gamma[j] : 0.0; }

double rotation_angle_degrees(const Quat& a, const Quat& b) {
  return retarget::rotation_angle(a.conjugate() * b) * kDegPerRad;  // the shortest way round
}

bool in_part(Role r, BodyPart part) {
  switch (part) {
    case BodyPart::kLegs:
      return r == Role::kLeftUpperLeg || r == Role::kLeftLowerLeg || r == Role::kLeftFoot ||
             r == Role::kRightUpperLeg || r == Role::kRightLowerLeg || r == Role::kRightFoot;
    case BodyPart::kArms:
      return r == Role::kLeftShoulder || r == Role::kLeftUpperArm || r == Role::kLeftLowerArm ||
             r == Role::kLeftHand || r == Role::kRightShoulder || r == Role::kRightUpperArm ||
             r == Role::kRightLowerArm || r == Role::kRightHand;
    case BodyPart::kTrunk:
      return r == Role::kHips || r == Role::kSpine || r == Role::kChest || r == Role::kUpperChest ||
             r == Role::kNeck || r == Role::kHead;
  }
  return false;
}

}  // namespace

std::vector<EulerOrder> bvh_euler_orders(const formats::BvhMotion& bvh) {
  std::vector<EulerOrder> out(bvh.joints.size(), kDefaultEulerOrder);
  for (std::size_t j = 0; j < bvh.joints.size(); ++j) {
    EulerOrder o{};
    int n = 0;
    for (formats::BvhChannel c : bvh.joints[j].channels) {
      Axis a;
      switch (c) {
        case formats::BvhChannel::kXrotation: a = Axis::kX; break;
        case formats::BvhChannel::kYrotation: a = Axis::kY; break;
        case formats::BvhChannel::kZrotation: a = Axis::kZ; break;
        default: continue;
      }
      if (n < 3) o[static_cast<std::size_t>(n)] = a;
      ++n;
    }
    if (n == 3 && is_tait_bryan(o)) out[j] = o;
  }
  return out;
}

std::array<double, 3> euler_degrees(const Quat& q, EulerOrder order) {
  if (!is_tait_bryan(order)) order = kDefaultEulerOrder;
  const std::array<double, 3> r = decompose(q.normalized().toRotationMatrix(), order, 0.0);
  return {r[0] * kDegPerRad, r[1] * kDegPerRad, r[2] * kDegPerRad};
}

std::vector<double> euler_track(const retarget::Motion& motion, std::size_t joint, EulerOrder order) {
  if (!is_tait_bryan(order)) order = kDefaultEulerOrder;
  std::vector<double> out(motion.frames * 3, 0.0);
  if (joint >= motion.joints) return out;
  std::array<double, 3> prev{};
  for (std::size_t f = 0; f < motion.frames; ++f) {
    const Eigen::Matrix3d m = motion.rotation(f, joint).normalized().toRotationMatrix();
    std::array<double, 3> r = decompose(m, order, f == 0 ? 0.0 : prev[2] / kDegPerRad);
    for (double& v : r) v *= kDegPerRad;
    std::array<double, 3> pick = r;
    if (f > 0) {
      // The two triples of the same rotation; each unwrapped to the previous frame.
      std::array<double, 3> first = r;
      std::array<double, 3> second = {r[0] + 180.0, 180.0 - r[1], r[2] + 180.0};
      double d1 = 0, d2 = 0;
      for (std::size_t a = 0; a < 3; ++a) {
        first[a] = unwrap_to(first[a], prev[a]);
        second[a] = unwrap_to(second[a], prev[a]);
        d1 += std::abs(first[a] - prev[a]);
        d2 += std::abs(second[a] - prev[a]);
      }
      pick = d2 < d1 ? second : first;
    }
    for (std::size_t a = 0; a < 3; ++a) out[f * 3 + a] = pick[a];
    prev = pick;
  }
  return out;
}

std::vector<double> weight_effort_euler(const retarget::Skeleton& skeleton, const retarget::Motion& motion,
                                        std::span<const double> gamma, std::span<const EulerOrder> orders) {
  std::vector<double> w(motion.frames, 0.0);
  const std::size_t joints = std::min(skeleton.joints.size(), motion.joints);
  for (std::size_t j = 0; j < joints; ++j) {
    const double g = weight(gamma, j);
    if (g == 0.0) continue;
    const EulerOrder order = j < orders.size() ? orders[j] : kDefaultEulerOrder;
    const std::vector<double> theta = euler_track(motion, j, order);
    for (std::size_t f = 1; f < motion.frames; ++f) {
      double sum = 0;
      for (std::size_t a = 0; a < 3; ++a) sum += std::abs(theta[f * 3 + a] - theta[(f - 1) * 3 + a]);
      w[f] += g * sum;
    }
  }
  return w;
}

std::vector<double> weight_effort_speed(const retarget::Skeleton& skeleton, const retarget::Motion& motion,
                                        std::span<const double> gamma) {
  std::vector<double> w(motion.frames, 0.0);
  const std::size_t joints = std::min(skeleton.joints.size(), motion.joints);
  for (std::size_t j = 0; j < joints; ++j) {
    const double g = weight(gamma, j);
    if (g == 0.0) continue;
    for (std::size_t f = 1; f < motion.frames; ++f)
      w[f] += g * rotation_angle_degrees(motion.rotation(f - 1, j), motion.rotation(f, j));
  }
  return w;
}

std::vector<double> paper_weights(const retarget::Skeleton& skeleton) {
  std::vector<double> g(skeleton.joints.size(), 0.0);
  for (std::size_t j = 0; j < g.size(); ++j) {
    const Role r = skeleton.joints[j].role;
    if (r == Role::kRightUpperLeg || r == Role::kRightLowerLeg || r == Role::kRightFoot) g[j] = 1.0;
  }
  return g;
}

const char* body_part_name(BodyPart part) {
  switch (part) {
    case BodyPart::kLegs: return "legs";
    case BodyPart::kArms: return "arms";
    case BodyPart::kTrunk: return "trunk";
  }
  return "?";
}

std::vector<double> part_weights(const retarget::Skeleton& skeleton, BodyPart part) {
  std::vector<double> g(skeleton.joints.size(), 0.0);
  for (std::size_t j = 0; j < g.size(); ++j) g[j] = in_part(skeleton.joints[j].role, part) ? 1.0 : 0.0;
  return g;
}

double beat_strength(const retarget::Skeleton& skeleton, const retarget::Motion& motion, BodyPart part,
                     double bpm) {
  if (!(bpm > 0) || !(motion.fps > 0)) return 0.0;
  const double beat_frames = 60.0 * motion.fps / bpm;
  // W(0) = 0 is not a measurement: leave it out.
  if (motion.frames < 2 || static_cast<double>(motion.frames - 1) < 2 * beat_frames) return 0.0;
  const std::vector<double> gamma = part_weights(skeleton, part);
  const std::vector<double> w_all = weight_effort_speed(skeleton, motion, gamma);
  const std::span<const double> w(w_all.data() + 1, w_all.size() - 1);
  const double n = static_cast<double>(w.size());
  double mean = 0;
  for (double v : w) mean += v;
  mean /= n;
  double variance_sum = 0;  // sum of squared deviations, (degrees per frame)^2
  for (double v : w) variance_sum += (v - mean) * (v - mean);
  if (!(variance_sum > 1e-18 * n)) return 0.0;
  double on_beat = 0;
  for (double h : {0.5, 1.0, 1.5, 2.0}) {
    const double omega = 2 * kPi * h / beat_frames;  // radians per frame
    if (omega >= kPi) continue;                       // above Nyquist at this rate
    std::complex<double> x = 0;
    for (std::size_t f = 0; f < w.size(); ++f)
      x += (w[f] - mean) * std::polar(1.0, -omega * static_cast<double>(f));
    on_beat += std::norm(x) * 2.0 / n;
  }
  return std::clamp(on_beat / variance_sum, 0.0, 1.0);
}

BodyPart choose_part(const retarget::Skeleton& skeleton, const retarget::Motion& motion, double bpm,
                     std::array<double, 3>* strengths) {
  if (!(bpm > 0)) bpm = estimate_tempo(skeleton, motion).bpm;
  std::array<double, 3> s{};
  for (std::size_t p = 0; p < kBodyParts.size(); ++p) s[p] = beat_strength(skeleton, motion, kBodyParts[p], bpm);
  if (strengths) *strengths = s;
  BodyPart best = BodyPart::kLegs;
  double best_strength = s[0] * 1.1;  // the legs' 10 % head start
  for (std::size_t p = 1; p < kBodyParts.size(); ++p) {
    if (s[p] > best_strength) {
      best = kBodyParts[p];
      best_strength = s[p];
    }
  }
  return best;
}

}  // namespace odoru::expressive
