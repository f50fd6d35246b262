#include "expressive/ground.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <limits>

namespace odoru::expressive {
namespace {

using retarget::Motion;
using retarget::Quat;
using retarget::Skeleton;
using retarget::Vec3;
using retarget::WorldFrame;

constexpr double kPi = std::numbers::pi;
constexpr double kFootChoiceScale = 0.01;  // metres: the lower-toe weighting of the paper's rule
// Metres: the largest horizontal body offset double support may use to keep both knees.
constexpr double kMaxHorizontalOffset = 0.10;
// Radians added to a knee's flexion when weighing what changing it costs (see the double support).
constexpr double kFlexionCostOffset = 0.75;
// Metres: a contact leg whose hip->target distance is the filtered leg's within this keeps its knee.
constexpr double kKneeKeptTolerance = 1e-6;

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

// 2-bone IK: hip (and, with change_knee, the knee) so that the toe reaches `target` with the
// foot's world orientation unchanged; without change_knee the thigh only swings to point
// hip->ankle at the target. `w` is the frame's current FK and is refreshed. Returns the miss,
// metres.
double reach(const Skeleton& s, Motion& m, std::size_t f, WorldFrame& w, const LegJoints& leg,
             const Vec3& stable_axis, const Vec3& target, bool change_knee) {
  const Vec3 hip = w.position[idx(leg.upper)];
  const Vec3 knee = w.position[idx(leg.lower)];
  const Vec3 ankle = w.position[idx(leg.foot)];
  const Quat foot = w.rotation[idx(leg.foot)];
  const Vec3 ankle_target = target - (toe_point(s, w, leg) - ankle);
  if (change_knee) {
    const double l1 = (knee - hip).norm(), l2 = (ankle - knee).norm();
    // The law of cosines for the hip-ankle distance wanted (clamped to what the leg can span).
    const double d = std::clamp((ankle_target - hip).norm(), std::abs(l1 - l2) + 1e-9, l1 + l2);
    const double c = std::clamp((l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2), -1.0, 1.0);
    set_knee_angle(s, m, f, w, leg, stable_axis, std::acos(c) * 180 / kPi);
    retarget::forward_kinematics(s, m, f, w);
  }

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

// ---- Steps 1 and 2: `before` measured ----
// `before`'s toe points (metres, world), foot orientations and the feet's parents' (the
// shins'), per side per frame, and the floor (metres): the lowest toe over the take unless the
// options give it.
struct BeforeFeet {
  std::array<std::vector<Vec3>, 2> toe;
  std::array<std::vector<Quat>, 2> foot, shin;
  double floor = 0;
};
BeforeFeet measure_before(const Skeleton& s, const Motion& before, const std::array<LegJoints, 2>& legs,
                          const FeetOptions& options) {
  const std::size_t n = before.frames;
  BeforeFeet b;
  WorldFrame w;
  for (std::size_t k = 0; k < 2; ++k) {
    b.toe[k].resize(n);
    b.foot[k].resize(n);
    b.shin[k].resize(n);
  }
  double lowest = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < n; ++f) {
    retarget::forward_kinematics(s, before, f, w);
    for (std::size_t k = 0; k < 2; ++k) {
      if (!legs[k].valid()) continue;
      b.toe[k][f] = toe_point(s, w, legs[k]);
      b.foot[k][f] = w.rotation[idx(legs[k].foot)];
      b.shin[k][f] = parent_rotation(s, w, legs[k].foot);
      lowest = std::min(lowest, b.toe[k][f].y());
    }
  }
  b.floor = options.floor_height.value_or(lowest);
  return b;
}

// Contact per side per frame on `before`: the toe within contact_height_m (metres) of the
// floor and its horizontal speed (central difference, m/s) under contact_speed_mps; gaps, then
// runs, shorter than min_run_frames absorbed (capture noise, not steps).
std::array<std::vector<bool>, 2> find_contact(const BeforeFeet& b, const std::array<LegJoints, 2>& legs, double fps,
                                              const FeetOptions& options) {
  const std::size_t n = b.toe[0].size();
  std::array<std::vector<bool>, 2> contact;
  for (std::size_t k = 0; k < 2; ++k) {
    contact[k].assign(n, false);
    if (!legs[k].valid()) continue;
    for (std::size_t f = 0; f < n; ++f) {
      const std::size_t a = f > 0 ? f - 1 : f, c = std::min(f + 1, n - 1);
      const Vec3 step = b.toe[k][c] - b.toe[k][a];
      const double speed = c > a ? std::hypot(step.x(), step.z()) * fps / static_cast<double>(c - a) : 0;
      contact[k][f] = b.toe[k][f].y() - b.floor <= options.contact_height_m && speed < options.contact_speed_mps;
    }
    absorb_short_runs(contact[k], false, options.min_run_frames);  // fill short gaps first
    absorb_short_runs(contact[k], true, options.min_run_frames);
  }
  return contact;
}

// ---- Step 3: the feet keep their world orientation from `before` ----
// Only where the shin turned, so untouched frames stay bit for bit.
void keep_foot_orientation(const Skeleton& s, Motion& after, const std::array<LegJoints, 2>& legs,
                           const BeforeFeet& b) {
  WorldFrame w;
  for (std::size_t f = 0; f < after.frames; ++f) {
    retarget::forward_kinematics(s, after, f, w);
    for (std::size_t k = 0; k < 2; ++k) {
      if (!legs[k].valid()) continue;
      const Quat pa = parent_rotation(s, w, legs[k].foot), pb = b.shin[k][f];
      if (pa.coeffs() == pb.coeffs()) continue;
      after.rotation(f, idx(legs[k].foot)) = (pa.conjugate() * b.foot[k][f]).normalized();
    }
  }
}

// ---- Step 4: the body offset ----
// Per frame and leg, in the space of the offset t (metres, added to the root translation, so it
// moves the hip rigidly): the leg, its knee at the filtered angle, reaches its ankle target
// (where `before` had the ankle, less the foot's toe offset) exactly when |t - centre| = radius,
// centre = ankle target - hip, radius = the filtered hip->ankle distance.
struct Sphere {
  Vec3 centre = Vec3::Zero();
  double radius = 0;
  double thigh = 0, shin = 0;  // bone lengths, for the knee angle a distance needs
};
// Double support: the circle where both spheres meet, or, when they do not meet (or only with
// the body more than kMaxHorizontalOffset off its horizontal path), the leg that keeps its knee
// (the other's knee changes by the least).
struct Both {
  bool meet = false;
  Vec3 centre = Vec3::Zero(), normal = Vec3::UnitX();
  double radius = 0;
  std::size_t keep = 0;  // when !meet: the leg that keeps its knee
  Vec3 fallback = Vec3::Zero();
};

// The offsets that keep the contact feet on their targets, frame by frame, and the rules
// (steps 4's bullets in ground.h) that pick one for each contact set.
class BodyOffset {
 public:
  BodyOffset(const Skeleton& s, const Motion& after, const std::array<LegJoints, 2>& legs, const BeforeFeet& b,
             const std::array<std::vector<bool>, 2>& contact)
      : legs_(legs), b_(b), contact_(contact) {
    measure_spheres(s, after);
    solve_double_support();
  }

  // The offset per frame (metres): each frame's rule, with smoothstep ramps of 2 blend_frames at
  // the contact changes on the side where fewer feet stand (a foot lands with the body already
  // where its contact needs it, and leaves before the body moves on; a change that only swaps
  // feet is ramped centred on it), each frame then projected back onto its contact set's spheres.
  std::vector<Vec3> offsets(std::size_t blend_frames) const {
    const std::size_t n = b_.toe[0].size();
    std::vector<Vec3> offset(n);
    for (std::size_t f = 0; f < n; ++f) offset[f] = rule(contact_set(f), f);
    const auto k_blend = static_cast<std::ptrdiff_t>(blend_frames);
    if (k_blend <= 0) return offset;
    const auto nn = static_cast<std::ptrdiff_t>(n);
    const double span = static_cast<double>(2 * k_blend + 1);
    for (std::size_t c = 1; c < n; ++c) {
      const unsigned was = contact_set(c - 1), is = contact_set(c);
      if (was == is) continue;
      const Vec3 jump = rule(is, c) - rule(was, c - 1);
      const auto cc = static_cast<std::ptrdiff_t>(c);
      std::ptrdiff_t first = cc - k_blend;  // the ramp's frames: [first, first + 2 k_blend)
      if ((was & is) == was) first = cc - 2 * k_blend;  // a foot lands: ramp before
      else if ((was & is) == is) first = cc;            // a foot leaves: ramp after
      for (std::ptrdiff_t g = first; g < first + 2 * k_blend; ++g) {
        if (g < 0 || g >= nn) continue;
        const double ramp = smoothstep(static_cast<double>(g - first + 1) / span);
        const double step = g >= cc ? 1.0 : 0.0;
        offset[static_cast<std::size_t>(g)] += (ramp - step) * jump;
      }
    }
    for (std::size_t f = 0; f < n; ++f) offset[f] = project(contact_set(f), f, offset[f]);
    return offset;
  }

 private:
  // The spheres of step 4 and the gap (toe in `before` - toe now) per side per frame.
  void measure_spheres(const Skeleton& s, const Motion& after) {
    const std::size_t n = after.frames;
    WorldFrame w;
    for (std::size_t k = 0; k < 2; ++k) {
      gap_[k].assign(n, Vec3::Zero());
      sphere_[k].assign(n, Sphere{});
    }
    for (std::size_t f = 0; f < n; ++f) {
      retarget::forward_kinematics(s, after, f, w);
      for (std::size_t k = 0; k < 2; ++k) {
        if (!legs_[k].valid()) continue;
        const Vec3 hip = w.position[idx(legs_[k].upper)], knee = w.position[idx(legs_[k].lower)];
        const Vec3 ankle = w.position[idx(legs_[k].foot)];
        const Vec3 toe = toe_point(s, w, legs_[k]);
        gap_[k][f] = b_.toe[k][f] - toe;
        Vec3 target = b_.toe[k][f];
        target.y() = std::max(target.y(), b_.floor);
        Sphere& sp = sphere_[k][f];
        sp.centre = target - (toe - ankle) - hip;
        sp.radius = (ankle - hip).norm();
        sp.thigh = (knee - hip).norm();
        sp.shin = (ankle - knee).norm();
      }
    }
  }

  // Both feet down: the circle of the two spheres, its point nearest the mean of the two
  // single-support offsets; or, where the spheres do not meet or that point lies more than
  // kMaxHorizontalOffset from the mean, one leg keeps its knee and the other's changes (step 5).
  // The cost of changing a knee is the change times (kFlexionCostOffset + its flexion, radians):
  // a bend is what the knee filter made, so a deeply bent leg keeps it and a straighter support
  // leg gives; the offset keeps the choice from flipping between frames where both are about as
  // bent (Perfume and the natural sample keep every bend and no pop anywhere from 0.5 to 1).
  void solve_double_support() {
    const std::size_t n = sphere_[0].size();
    both_.assign(n, Both{});
    for (std::size_t f = 0; f < n; ++f) {
      if (!legs_[0].valid() || !legs_[1].valid()) continue;
      Both& b = both_[f];
      const Sphere &s0 = sphere_[0][f], &s1 = sphere_[1][f];
      const Vec3 start = mean_single(f);
      const Vec3 between = s1.centre - s0.centre;
      const double d = between.norm();
      if (d > 1e-12) {
        b.normal = between / d;
        const double a = (d * d + s0.radius * s0.radius - s1.radius * s1.radius) / (2 * d);
        const double h2 = s0.radius * s0.radius - a * a;
        if (h2 >= 0) {
          b.centre = s0.centre + a * b.normal;
          b.radius = std::sqrt(h2);
          const Vec3 t = circle_point(b, start);
          b.meet = std::hypot(t.x() - start.x(), t.z() - start.z()) <= kMaxHorizontalOffset;
        }
      }
      if (b.meet) continue;
      double cost[2];
      for (std::size_t j = 0; j < 2; ++j) {
        const Sphere& sk = sphere_[1 - j][f];
        const Vec3 t = onto_sphere(j, f, start);
        const double flexion = kPi - knee_for(sk, sk.radius);
        cost[j] =
            std::abs(knee_for(sk, (t - sk.centre).norm()) - knee_for(sk, sk.radius)) * (kFlexionCostOffset + flexion);
      }
      b.keep = cost[0] <= cost[1] ? 0 : 1;
      b.fallback = onto_sphere(b.keep, f, start);
    }
  }

  // The point of sphere (k, f) nearest to t (the hip straight above the ankle when t is its centre).
  Vec3 onto_sphere(std::size_t k, std::size_t f, const Vec3& t) const {
    const Sphere& sp = sphere_[k][f];
    const Vec3 d = t - sp.centre;
    const double dn = d.norm();
    return sp.centre + sp.radius * (dn > 1e-12 ? Vec3(d / dn) : Vec3::UnitY());
  }
  static Vec3 circle_point(const Both& b, const Vec3& t) {
    Vec3 u = t - b.centre;
    u -= u.dot(b.normal) * b.normal;
    if (u.norm() < 1e-12) {
      u = Vec3::UnitY() - b.normal.y() * b.normal;
      if (u.norm() < 1e-12) u = b.normal.unitOrthogonal();
    }
    return b.centre + b.radius * u.normalized();
  }
  static double knee_for(const Sphere& sp, double distance) {  // interior angle (rad) for a distance
    const double l1 = sp.thigh, l2 = sp.shin;
    if (l1 < 1e-12 || l2 < 1e-12) return kPi;
    const double d = std::clamp(distance, std::abs(l1 - l2), l1 + l2);
    return std::acos(std::clamp((l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2), -1.0, 1.0));
  }
  Vec3 single(std::size_t k, std::size_t f) const { return onto_sphere(k, f, Vec3::Zero()); }
  // The start of double support's solve: the mean of the two single-support offsets (each leg's
  // smallest), about the old vertical drop averaged over the feet.
  Vec3 mean_single(std::size_t f) const { return Vec3(0.5 * (single(0, f) + single(1, f))); }
  unsigned contact_set(std::size_t f) const { return (contact_[0][f] ? 1u : 0u) | (contact_[1][f] ? 2u : 0u); }

  // The offset that puts the contact feet of `set` on their targets with their knees kept: the
  // smallest one; none in contact (the paper's rule): the lower toe back where `before` had it.
  Vec3 rule(unsigned set, std::size_t f) const {
    if (set == 1u || set == 2u) return single(set == 1u ? 0 : 1, f);
    if (set == 3u) return both_[f].meet ? circle_point(both_[f], mean_single(f)) : both_[f].fallback;
    Vec3 sum = Vec3::Zero();
    double weight = 0;
    double low = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < 2; ++k)
      if (legs_[k].valid()) low = std::min(low, b_.toe[k][f].y());
    for (std::size_t k = 0; k < 2; ++k) {
      if (!legs_[k].valid()) continue;
      const double wk = std::exp(-(b_.toe[k][f].y() - low) / kFootChoiceScale);
      sum += wk * gap_[k][f];
      weight += wk;
    }
    return weight > 0 ? Vec3(sum / weight) : Vec3::Zero();
  }
  // The offset nearest t that keeps the contact feet of `set` on their targets.
  Vec3 project(unsigned set, std::size_t f, const Vec3& t) const {
    if (set == 1u || set == 2u) return onto_sphere(set == 1u ? 0 : 1, f, t);
    if (set == 3u) return both_[f].meet ? circle_point(both_[f], t) : onto_sphere(both_[f].keep, f, t);
    return t;
  }

  const std::array<LegJoints, 2>& legs_;
  const BeforeFeet& b_;
  const std::array<std::vector<bool>, 2>& contact_;
  std::array<std::vector<Sphere>, 2> sphere_;
  std::array<std::vector<Vec3>, 2> gap_;  // toe in `before` - toe now, metres
  std::vector<Both> both_;
};

// ---- Step 5: the legs ----
// How much each foot is pulled to its `before` position (0..1) per side per frame: 1 in
// contact, a smoothstep falling over blend_frames before and after each contact.
std::array<std::vector<double>, 2> reach_weights(const std::array<LegJoints, 2>& legs,
                                                 const std::array<std::vector<bool>, 2>& contact,
                                                 std::size_t reach_frames) {
  std::array<std::vector<double>, 2> ik_weight;
  for (std::size_t k = 0; k < 2; ++k) {
    const std::size_t n = contact[k].size();
    ik_weight[k].assign(n, 0.0);
    if (!legs[k].valid()) continue;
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
  return ik_weight;
}

// A contact foot whose hip->target distance is the filtered leg's (every contact frame the
// offset solves) only swings the thigh; otherwise its knee changes too. Around a contact the
// foot's target blends from where it swings freely to its `before` position, reached by
// swinging the thigh alone. A foot below the floor is lifted onto it with hip and knee.
// Returns the largest miss of a contact or floor target, metres.
double place_feet(const Skeleton& s, Motion& after, const std::array<LegJoints, 2>& legs, const BeforeFeet& b,
                  const std::array<std::vector<bool>, 2>& contact, const FeetOptions& options) {
  const std::array<std::vector<double>, 2> ik_weight = reach_weights(legs, contact, options.blend_frames);
  std::array<Vec3, 2> axis = {Vec3::UnitX(), Vec3::UnitX()};
  for (std::size_t k = 0; k < 2; ++k)
    if (legs[k].valid()) axis[k] = knee_hinge_axis(s, after, legs[k]);
  double max_miss = 0;
  WorldFrame w;
  for (std::size_t f = 0; f < after.frames; ++f) {
    retarget::forward_kinematics(s, after, f, w);
    for (std::size_t k = 0; k < 2; ++k) {
      if (!legs[k].valid()) continue;
      const LegJoints& leg = legs[k];
      const Vec3 free = toe_point(s, w, leg);
      if (contact[k][f]) {
        Vec3 target = b.toe[k][f];
        target.y() = std::max(target.y(), b.floor);
        const Vec3 hip = w.position[idx(leg.upper)], ankle = w.position[idx(leg.foot)];
        const double wanted = (target - (free - ankle) - hip).norm();
        const bool keep_knee = std::abs(wanted - (ankle - hip).norm()) <= kKneeKeptTolerance;
        if ((target - free).norm() < 1e-12) continue;
        max_miss = std::max(max_miss, reach(s, after, f, w, leg, axis[k], target, !keep_knee));
        continue;
      }
      if (ik_weight[k][f] > 0) {
        const Vec3 target = free + ik_weight[k][f] * (b.toe[k][f] - free);
        if ((target - free).norm() > 1e-12) reach(s, after, f, w, leg, axis[k], target, false);
      }
      const Vec3 toe = toe_point(s, w, leg);
      if (toe.y() < b.floor) {
        max_miss = std::max(max_miss, reach(s, after, f, w, leg, axis[k], Vec3(toe.x(), b.floor, toe.z()), true));
      }
    }
  }
  for (const LegJoints& leg : legs) {
    if (!leg.valid()) continue;
    for (int j : {leg.upper, leg.lower, leg.foot}) retarget::make_sign_continuous(after, idx(j));
  }
  return max_miss;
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

// The steps of ground.h in order, each a function above.
void fix_feet(const Skeleton& s, const Motion& before, Motion& after, const FeetOptions& options,
              FeetReport* report) {
  const std::array<LegJoints, 2> legs = {leg_joints(s, Side::kLeft), leg_joints(s, Side::kRight)};
  if (!legs[0].valid() && !legs[1].valid()) return;
  if (before.frames != after.frames || before.joints != after.joints || before.frames == 0) return;
  const std::size_t n = before.frames;
  const int root = root_of(s, legs[0].valid() ? legs[0].upper : legs[1].upper);

  const BeforeFeet b = measure_before(s, before, legs, options);                              // steps 1, 2
  const std::array<std::vector<bool>, 2> contact = find_contact(b, legs, before.fps, options);  // step 2
  if (options.keep_foot_orientation) keep_foot_orientation(s, after, legs, b);              // step 3
  const std::vector<Vec3> offset = BodyOffset(s, after, legs, b, contact).offsets(options.blend_frames);  // step 4
  double max_offset = 0;
  for (std::size_t f = 0; f < n; ++f) {
    after.root_position(f, idx(root)) += offset[f];
    max_offset = std::max(max_offset, offset[f].norm());
  }
  const double max_miss = place_feet(s, after, legs, b, contact, options);  // step 5

  if (report == nullptr) return;
  report->floor_m = b.floor;
  report->contact = contact;
  for (std::size_t k = 0; k < 2; ++k)
    report->contact_frames[k] = static_cast<std::size_t>(std::count(contact[k].begin(), contact[k].end(), true));
  report->before = measure(s, before, legs, b.floor, contact, root);
  report->after = measure(s, after, legs, b.floor, contact, root);
  report->max_offset_cm = max_offset * 100;
  report->max_ik_miss_cm = max_miss * 100;
}

}  // namespace odoru::expressive
