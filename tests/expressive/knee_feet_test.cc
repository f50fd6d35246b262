// The knee filter and the feet: hand-made legs of known geometry, the Perfume capture (30 fps as
// the product resamples it) and the project's ground truth (samples/natural.bvh and happy.bvh,
// made by make_samples.cc with known parameters). Every figure checked here is measured by this
// file's own FK, toe point and contact detection, not by the code's report.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "expressive/ground.h"
#include "expressive/knee_filter.h"
#include "formats/bvh.h"
#include "retarget/bone_map.h"
#include "retarget/bvh_source.h"
#include "takes.h"
#include "test_data.h"

namespace odoru::expressive {
namespace {

namespace r = odoru::retarget;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

// ---- this test's own measures -----------------------------------------------------------

// World positions of every joint and of every End Site (appended after the joints), by walking
// the hierarchy with rotation matrices (independent of retarget::forward_kinematics).
struct Pose {
  std::vector<Eigen::Vector3d> joint;
  std::vector<Eigen::Matrix3d> frame;
  std::vector<Eigen::Vector3d> end;  // per joint; NaN-free only where the joint has an End Site
};

Pose pose(const r::Skeleton& s, const r::Motion& m, std::size_t f) {
  Pose p;
  const std::size_t n = s.joints.size();
  p.joint.resize(n);
  p.frame.resize(n);
  p.end.assign(n, Eigen::Vector3d::Zero());
  for (std::size_t j = 0; j < n; ++j) {
    const r::Joint& joint = s.joints[j];
    const Eigen::Matrix3d local = m.rotation(f, j).normalized().toRotationMatrix();
    if (joint.parent < 0) {
      p.joint[j] = m.root_position(f, j);
      p.frame[j] = local;
    } else {
      const auto q = static_cast<std::size_t>(joint.parent);
      const Eigen::Vector3d offset = joint.animated_offset ? m.root_position(f, j) : joint.offset;
      p.joint[j] = p.joint[q] + p.frame[q] * offset;
      p.frame[j] = p.frame[q] * local;
    }
    if (joint.end_site) p.end[j] = p.joint[j] + p.frame[j] * *joint.end_site;
  }
  return p;
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d u = (a - b).normalized(), v = (c - b).normalized();
  return std::acos(std::clamp(u.dot(v), -1.0, 1.0)) / kDeg;
}

struct Leg {
  int hip, knee, ankle, toe;
};
Leg leg(const r::Skeleton& s, int side) {
  using R = r::Role;
  return side == 0 ? Leg{s.find(R::kLeftUpperLeg), s.find(R::kLeftLowerLeg), s.find(R::kLeftFoot), s.find(R::kLeftToes)}
                   : Leg{s.find(R::kRightUpperLeg), s.find(R::kRightLowerLeg), s.find(R::kRightFoot), s.find(R::kRightToes)};
}

std::vector<double> my_knee_angle(const r::Skeleton& s, const r::Motion& m, int side) {
  const Leg l = leg(s, side);
  std::vector<double> out(m.frames);
  for (std::size_t f = 0; f < m.frames; ++f) {
    const Pose p = pose(s, m, f);
    out[f] = angle_deg(p.joint[static_cast<std::size_t>(l.hip)], p.joint[static_cast<std::size_t>(l.knee)],
                       p.joint[static_cast<std::size_t>(l.ankle)]);
  }
  return out;
}

// Signed flexion of the knee in frame f, degrees, measured here: the angle from the thigh line
// (hip->knee continued) to the shin about `hinge` (thigh frame, as the report gives it), in the
// plane perpendicular to it: > 0 bent forward, < 0 hyperextended.
double my_flexion(const r::Skeleton& s, const r::Motion& m, std::size_t f, int side, const r::Vec3& hinge) {
  const Leg l = leg(s, side);
  const Pose p = pose(s, m, f);
  const auto k = static_cast<std::size_t>(l.knee);
  const Eigen::Vector3d axis = p.frame[static_cast<std::size_t>(s.joints[k].parent)] * hinge;
  const Eigen::Vector3d knee = p.joint[k];
  Eigen::Vector3d thigh = knee - p.joint[static_cast<std::size_t>(l.hip)];
  Eigen::Vector3d shin = p.joint[static_cast<std::size_t>(l.ankle)] - knee;
  thigh -= axis.dot(thigh) * axis;
  shin -= axis.dot(shin) * axis;
  return std::atan2(axis.dot(thigh.cross(shin)), thigh.dot(shin)) / kDeg;
}

// This file's signed knee angle theta = 180 - flexion per frame, degrees, about `hinge` (thigh
// frame): the interior angle for an in-plane forward bend, above 180 for a knee bent backwards.
std::vector<double> my_signed_angle(const r::Skeleton& s, const r::Motion& m, int side, const r::Vec3& hinge) {
  std::vector<double> out(m.frames);
  for (std::size_t f = 0; f < m.frames; ++f) out[f] = 180 - my_flexion(s, m, f, side, hinge);
  return out;
}

// Angle between two rotations, degrees.
double turn_deg(const r::Quat& a, const r::Quat& b) {
  return 2 * std::acos(std::min(1.0, std::abs(a.normalized().dot(b.normalized())))) / kDeg;
}

// The toe tip: the toes joint's End Site (both test skeletons have one).
Eigen::Vector3d toe(const r::Skeleton& s, const Pose& p, int side) {
  const auto t = static_cast<std::size_t>(leg(s, side).toe);
  return s.joints[t].end_site ? p.end[t] : p.joint[t];
}

// Bone lengths: every joint to its parent and every End Site to its joint, metres.
std::vector<double> bone_lengths(const r::Skeleton& s, const Pose& p) {
  std::vector<double> out;
  for (std::size_t j = 0; j < s.joints.size(); ++j) {
    if (s.joints[j].parent >= 0)
      out.push_back((p.joint[j] - p.joint[static_cast<std::size_t>(s.joints[j].parent)]).norm());
    if (s.joints[j].end_site) out.push_back((p.end[j] - p.joint[j]).norm());
  }
  return out;
}

double max_bone_length_change(const r::Skeleton& s, const r::Motion& a, const r::Motion& b) {
  double worst = 0;
  for (std::size_t f = 0; f < a.frames; ++f) {
    const auto la = bone_lengths(s, pose(s, a, f)), lb = bone_lengths(s, pose(s, b, f));
    for (std::size_t i = 0; i < la.size(); ++i) worst = std::max(worst, std::abs(la[i] - lb[i]));
  }
  return worst;
}

// Feet, measured here: floor = the lowest toe tip of the input; a foot stands when its toe tip
// is within 3 cm of that floor and moves horizontally slower than 0.3 m/s (central difference);
// sliding = mean horizontal toe speed over frame pairs where it stands in both (input contact).
struct Feet {
  double floor = 0;
  std::array<std::vector<bool>, 2> contact;
};

Feet detect(const r::Skeleton& s, const r::Motion& m) {
  Feet out;
  std::array<std::vector<Eigen::Vector3d>, 2> t;
  out.floor = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < m.frames; ++f) {
    const Pose p = pose(s, m, f);
    for (int k = 0; k < 2; ++k) {
      t[static_cast<std::size_t>(k)].push_back(toe(s, p, k));
      out.floor = std::min(out.floor, t[static_cast<std::size_t>(k)].back().y());
    }
  }
  for (std::size_t k = 0; k < 2; ++k) {
    out.contact[k].assign(m.frames, false);
    for (std::size_t f = 1; f + 1 < m.frames; ++f) {
      const Eigen::Vector3d d = t[k][f + 1] - t[k][f - 1];
      const double speed = std::hypot(d.x(), d.z()) * m.fps / 2;
      out.contact[k][f] = t[k][f].y() - out.floor <= 0.03 && speed < 0.3;
    }
  }
  return out;
}

struct FeetFigures {
  double penetration_cm = 0, sliding_cm_s = 0, root_range_cm = 0;
};

FeetFigures feet_figures(const r::Skeleton& s, const r::Motion& m, const Feet& feet) {
  FeetFigures out;
  double slide = 0, low = 1e9, high = -1e9;
  std::size_t pairs = 0;
  std::array<Eigen::Vector3d, 2> last = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  for (std::size_t f = 0; f < m.frames; ++f) {
    const Pose p = pose(s, m, f);
    low = std::min(low, p.joint[0].y());
    high = std::max(high, p.joint[0].y());
    for (std::size_t k = 0; k < 2; ++k) {
      const Eigen::Vector3d t = toe(s, p, static_cast<int>(k));
      out.penetration_cm = std::max(out.penetration_cm, (feet.floor - t.y()) * 100);
      if (f > 0 && feet.contact[k][f] && feet.contact[k][f - 1]) {
        slide += std::hypot(t.x() - last[k].x(), t.z() - last[k].z());
        ++pairs;
      }
      last[k] = t;
    }
  }
  out.sliding_cm_s = pairs ? slide * 100 * m.fps / static_cast<double>(pairs) : 0;
  out.root_range_cm = (high - low) * 100;
  return out;
}

// ---- loading ------------------------------------------------------------------------------

using Loaded = odoru::test::Take30;  // 30 fps
Loaded load_bvh(const std::filesystem::path& p) { return odoru::test::load_take_30fps(p); }

// ---- a hand-made leg ----------------------------------------------------------------------

struct HandLeg {
  r::Skeleton s;
  r::Motion m;
};

// Hips at 1 m, left thigh 0.4 m and shin 0.5 m straight down; the right leg mirrored.
HandLeg hand_leg(std::size_t frames) {
  HandLeg h;
  auto add = [&](const char* name, int parent, r::Vec3 offset, r::Role role) {
    return odoru::test::add_joint(h.s, name, parent, offset, role);
  };
  const int hips = add("hips", -1, {0, 0, 0}, r::Role::kHips);
  for (int side = 0; side < 2; ++side) {
    const double x = side == 0 ? 0.1 : -0.1;
    const int u = add("thigh", hips, {x, 0, 0}, side == 0 ? r::Role::kLeftUpperLeg : r::Role::kRightUpperLeg);
    const int k = add("knee", u, {0, -0.4, 0}, side == 0 ? r::Role::kLeftLowerLeg : r::Role::kRightLowerLeg);
    const int a = add("ankle", k, {0, -0.5, 0}, side == 0 ? r::Role::kLeftFoot : r::Role::kRightFoot);
    const int t = add("toe", a, {0, -0.05, 0.12}, side == 0 ? r::Role::kLeftToes : r::Role::kRightToes);
    h.s.joints[static_cast<std::size_t>(t)].end_site = r::Vec3(0, 0, 0.05);
  }
  h.m.fps = 30;
  h.m.resize(frames, h.s.joints.size());
  for (std::size_t f = 0; f < frames; ++f) h.m.root_position(f, 0) = r::Vec3(0, 1, 0);
  return h;
}

TEST(knee_feet_test, knee_angle_of_hand_made_legs) {
  HandLeg h = hand_leg(5);
  const std::size_t lk = 2, rk = 6, lt = 1;  // left knee, right knee, left thigh
  // Frame 0: straight: 180. Frame 1: left knee 60 degrees about X: 120.
  h.m.rotation(1, lk) = r::Quat(Eigen::AngleAxisd(60 * kDeg, r::Vec3::UnitX()));
  // Frame 2: left knee 90 degrees about (1,1,0)/sqrt2, 45 degrees off the shin: the shin turns
  // by 2 asin(sin 45 sin 45) = 60 degrees, so 120; the right knee 30 about Z: 150.
  h.m.rotation(2, lk) = r::Quat(Eigen::AngleAxisd(90 * kDeg, r::Vec3(1, 1, 0).normalized()));
  h.m.rotation(2, rk) = r::Quat(Eigen::AngleAxisd(30 * kDeg, r::Vec3::UnitZ()));
  // Frame 3: the whole left leg turned by an arbitrary rotation and the knee by 100: 80.
  h.m.rotation(3, lt) = r::Quat(Eigen::AngleAxisd(1.1, r::Vec3(0.3, -0.5, 0.8).normalized()));
  h.m.rotation(3, lk) = r::Quat(Eigen::AngleAxisd(100 * kDeg, r::Vec3::UnitX()));
  // Frame 4: twist of the shin about its own axis does not bend: 180.
  h.m.rotation(4, lk) = r::Quat(Eigen::AngleAxisd(70 * kDeg, r::Vec3::UnitY()));
  const auto left = knee_angle(h.s, h.m, Side::kLeft);
  const auto right = knee_angle(h.s, h.m, Side::kRight);
  ASSERT_EQ(left.size(), 5u);
  const double want_left[] = {180, 120, 120, 80, 180};
  const double want_right[] = {180, 180, 150, 180, 180};
  for (std::size_t f = 0; f < 5; ++f) {
    EXPECT_NEAR(left[f], want_left[f], 1e-9) << "frame " << f;
    EXPECT_NEAR(right[f], want_right[f], 1e-9) << "frame " << f;
  }
  std::printf("  hand-made legs: left %.6f %.6f %.6f %.6f %.6f, right %.6f %.6f\n", left[0], left[1],
              left[2], left[3], left[4], right[1], right[2]);
  // A leg whose rest pose is already bent: hip (0,1,0), knee (0,0.7,0.4), ankle (0,0.3,0.1):
  // knee->hip (0,0.3,-0.4) and knee->ankle (0,-0.4,-0.3) are perpendicular: 90.
  HandLeg g = hand_leg(1);
  g.s.joints[2].offset = r::Vec3(0, -0.3, 0.4);
  g.s.joints[3].offset = r::Vec3(0, -0.4, -0.3);
  EXPECT_NEAR(knee_angle(g.s, g.m, Side::kLeft)[0], 90.0, 1e-9);
}

TEST(knee_feet_test, extrema_with_hysteresis) {
  // 3 degrees of wiggle (< 5) make no extrema; the swings of 40 do.
  const std::vector<double> a = {170, 160, 150, 140, 143, 141, 150, 165, 172, 169, 171, 160, 131, 135, 150};
  const KneeExtrema e = find_extrema(a, 5.0);
  EXPECT_EQ(e.maxima, (std::vector<std::size_t>{0, 8, 14}));  // 14: the take ends rising
  EXPECT_EQ(e.minima, (std::vector<std::size_t>{3, 12}));
  // The start and the end are reversals: frame 0 (10 above the next minimum) and the last frame
  // of the final rise are maxima.
  const std::vector<double> b = {150, 140, 150, 160};
  const KneeExtrema eb = find_extrema(b, 5.0);
  EXPECT_EQ(eb.minima, (std::vector<std::size_t>{1}));
  EXPECT_EQ(eb.maxima, (std::vector<std::size_t>{0, 3}));
  EXPECT_TRUE(find_extrema(std::vector<double>{150, 152, 149, 151}, 5.0).minima.empty());
}

// The filter alone: ratio at every reported extremum (measured here), extrema that are the real
// extremes between their neighbours, bone lengths, and the report's curve equal to ours.
void check_knee_filter(const Loaded& in, const char* what) {
  r::Motion out = in.motion;
  KneeReport report;
  apply_knee_filter(in.skeleton, out, 0.88, 1.0, &report);
  for (int side = 0; side < 2; ++side) {
    const KneeSideReport& rs = report.side[static_cast<std::size_t>(side)];
    ASSERT_TRUE(rs.present);
    const auto a = my_knee_angle(in.skeleton, in.motion, side);
    const auto b = my_knee_angle(in.skeleton, out, side);
    ASSERT_GE(rs.extrema.minima.size(), 2u);
    // The filter's signed angle against this file's: where the knee is bent by 30 degrees or more
    // its hinge is the frame's own (theta = the interior angle, the knee bent forward); within 10
    // of straight it is the take's axis alone (theta = 180 - this file's flexion about it).
    const auto theta = my_signed_angle(in.skeleton, in.motion, side, rs.hinge_axis);
    ASSERT_EQ(rs.before_signed_deg.size(), a.size());
    double signed_far = 0, signed_near = 0;
    for (std::size_t f = 0; f < a.size(); ++f) {
      if (a[f] <= 150 && theta[f] < 180) signed_far = std::max(signed_far, std::abs(rs.before_signed_deg[f] - a[f]));
      if (a[f] >= 170) signed_near = std::max(signed_near, std::abs(rs.before_signed_deg[f] - theta[f]));
    }
    EXPECT_LT(signed_far, 1e-6) << what;
    EXPECT_LT(signed_near, 1e-6) << what;
    double worst_min = 0, worst_max = 0, lo = 1e9, hi = -1e9;
    // Minima of theta are bends: every one bent forward, at 0.88 x its angle.
    const int knee = leg(in.skeleton, side).knee;
    std::size_t unbent = 0;
    for (std::size_t f : rs.extrema.minima) {
      const double phi = my_flexion(in.skeleton, in.motion, f, side, rs.hinge_axis);
      if (theta[f] > 180 - report.hysteresis_deg) {
        // Not a bend (within 5 degrees of straight or bent backwards): keyed 1, not touched.
        ++unbent;
        EXPECT_EQ(rs.target_ratio[f], 1.0) << what << " side " << side << " frame " << f;
        EXPECT_EQ(out.rotation(f, static_cast<std::size_t>(knee)).coeffs(),
                  in.motion.rotation(f, static_cast<std::size_t>(knee)).coeffs()) << what << " frame " << f;
        continue;
      }
      EXPECT_GT(phi, 0.0) << what << " side " << side << " minimum at frame " << f << " bent backwards";
      const double q = b[f] / a[f];
      worst_min = std::max(worst_min, std::abs(q - 0.88));
      lo = std::min(lo, a[f]);
      EXPECT_NEAR(q, 0.88, 0.005) << what << " side " << side << " minimum at frame " << f;
    }
    // Maxima keep their angle; a hyperextended one (flexion < 0: theta above 180) is not touched.
    std::size_t hyper = 0;
    double hyper_lo = 0;
    for (std::size_t f : rs.extrema.maxima) {
      const double q = b[f] / a[f];
      worst_max = std::max(worst_max, std::abs(q - 1));
      hi = std::max(hi, a[f]);
      EXPECT_NEAR(q, 1.0, 0.005) << what << " side " << side << " maximum at frame " << f;
      EXPECT_EQ(rs.target_ratio[f], 1.0) << what << " side " << side << " maximum at frame " << f;
      const double phi = my_flexion(in.skeleton, in.motion, f, side, rs.hinge_axis);
      if (phi < 0) {
        ++hyper;
        hyper_lo = std::min(hyper_lo, phi);
        EXPECT_EQ(out.rotation(f, static_cast<std::size_t>(knee)).coeffs(),
                  in.motion.rotation(f, static_cast<std::size_t>(knee)).coeffs())
            << what << " side " << side << " hyperextended maximum at frame " << f;
      }
    }
    // Elsewhere, frames bent backwards follow theta' = r theta: rotated forward about the hinge by
    // (1 - r)(180 - flexion). 0.05: beyond 10 degrees of bend the filter's hinge blends in the
    // frame's own thigh x shin, this file measures the flexion about the take's stable axis alone.
    std::size_t hyper_frames = 0;
    double worst_hyper = 0;
    for (std::size_t f = 0; f < a.size(); ++f) {
      const double phi = 180 - theta[f];
      if (phi >= 0 || rs.target_ratio[f] == 1.0) continue;
      ++hyper_frames;
      const double turn = turn_deg(out.rotation(f, static_cast<std::size_t>(knee)),
                                   in.motion.rotation(f, static_cast<std::size_t>(knee)));
      const double want = (1 - rs.target_ratio[f]) * (180 - phi);
      worst_hyper = std::max(worst_hyper, std::abs(turn - want));
      EXPECT_NEAR(turn, want, 0.05) << what << " side " << side << " hyperextended frame " << f;
    }
    EXPECT_EQ(unbent, rs.unbent_minima) << what;
    std::printf("  %s %s knee: %zu minima, %zu of them not bends (theta > 175: unchanged), the others bent "
                "forward; %zu of %zu maxima hyperextended (flexion down "
                "to %.1f deg), unchanged; %zu other hyperextended frames at ratio < 1 (deepest ratio "
                "%.4f), turned by (1 - r)(180 - flexion) within %.2e deg; theta = interior within %.1e "
                "(bent 30+), = 180 - flexion about the take's axis within %.1e (within 10 of straight)\n",
                what, side == 0 ? "left" : "right", rs.extrema.minima.size(), unbent, hyper, rs.extrema.maxima.size(),
                hyper_lo, hyper_frames, [&] {
                  double d = 1;
                  for (std::size_t f = 0; f < a.size(); ++f)
                    if (theta[f] > 180) d = std::min(d, rs.target_ratio[f]);
                  return d;
                }(), worst_hyper, signed_far, signed_near);
    // Each minimum is the lowest theta between the maxima around it, and vice versa.
    const std::vector<double>& t = rs.before_signed_deg;
    std::vector<std::pair<std::size_t, int>> all;
    for (std::size_t f : rs.extrema.minima) all.emplace_back(f, -1);
    for (std::size_t f : rs.extrema.maxima) all.emplace_back(f, +1);
    std::sort(all.begin(), all.end());
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (i > 0) {
        EXPECT_NE(all[i].second, all[i - 1].second) << "extrema alternate";
      }
      const std::size_t from = i > 0 ? all[i - 1].first : 0;
      const std::size_t to = i + 1 < all.size() ? all[i + 1].first : a.size() - 1;
      for (std::size_t f = from; f <= to; ++f) {
        if (all[i].second < 0) {
          EXPECT_GE(t[f], t[all[i].first]) << what << " frame " << f;
        } else {
          EXPECT_LE(t[f], t[all[i].first]) << what << " frame " << f;
        }
      }
    }
    double curve = 0;
    for (std::size_t f = 0; f < a.size(); ++f) curve = std::max(curve, std::abs(rs.after_deg[f] - b[f]));
    EXPECT_LT(curve, 1e-6);
    std::printf("  %s %s knee: %zu minima (input %.1f deg at the deepest), %zu maxima (up to %.1f): "
                "|after/before - 0.88| <= %.2e at minima, |after/before - 1| <= %.2e at maxima\n",
                what, side == 0 ? "left" : "right", rs.extrema.minima.size(), lo,
                rs.extrema.maxima.size(), hi, worst_min, worst_max);
  }
  const double bones = max_bone_length_change(in.skeleton, in.motion, out);
  std::printf("  %s: bone lengths change by %.2e m at most\n", what, bones);
  EXPECT_LT(bones, 1e-5);
  // Only the knees turned: every other joint and the root translation are bit for bit the same.
  const int knees[2] = {leg(in.skeleton, 0).knee, leg(in.skeleton, 1).knee};
  for (std::size_t f = 0; f < out.frames; ++f) {
    for (std::size_t j = 0; j < out.joints; ++j) {
      if (static_cast<int>(j) == knees[0] || static_cast<int>(j) == knees[1]) continue;
      ASSERT_EQ(out.rotation(f, j).coeffs(), in.motion.rotation(f, j).coeffs());
    }
  }
  EXPECT_EQ(out.root_positions, in.motion.root_positions);
  // Sign-continuous tracks.
  for (std::size_t f = 1; f < out.frames; ++f)
    for (int k : knees)
      EXPECT_GE(out.rotation(f, static_cast<std::size_t>(k)).dot(out.rotation(f - 1, static_cast<std::size_t>(k))), 0);
}

TEST(knee_feet_test, knee_filter_on_perfume) {
  ODORU_REAL_FILE(path, "bvh/perfume_A_test.bvh");
  const Loaded l = load_bvh(path);
  ASSERT_EQ(l.motion.frames, 975u);
  check_knee_filter(l, "perfume_A_test");
}

TEST(knee_feet_test, knee_filter_on_natural_sample) {
  const Loaded l = load_bvh(odoru::test::source_dir() / "samples" / "natural.bvh");
  ASSERT_EQ(l.motion.frames, 241u);
  check_knee_filter(l, "natural.bvh");
  // make_samples.cc: the left knee is most bent on even beats, straightest on odd ones (15
  // frames a beat); the right the other way.
  KneeReport report;
  r::Motion out = l.motion;
  apply_knee_filter(l.skeleton, out, 0.88, 1.0, &report);
  std::vector<std::size_t> even, odd;
  for (std::size_t f = 0; f <= 240; f += 30) even.push_back(f);
  for (std::size_t f = 15; f <= 240; f += 30) odd.push_back(f);
  EXPECT_EQ(report.side[0].extrema.minima, even);
  EXPECT_EQ(report.side[0].extrema.maxima, odd);
  EXPECT_EQ(report.side[1].extrema.minima, odd);
  EXPECT_EQ(report.side[1].extrema.maxima, even);
}

TEST(knee_feet_test, strength_zero_is_identity) {
  ODORU_REAL_FILE(path, "bvh/perfume_A_test.bvh");
  const Loaded l = load_bvh(path);
  r::Motion out = l.motion;
  KneeReport report;
  apply_knee_filter(l.skeleton, out, 0.88, 0.0, &report);
  ASSERT_EQ(out.rotations.size(), l.motion.rotations.size());
  EXPECT_EQ(0, std::memcmp(out.rotations.data(), l.motion.rotations.data(),
                           out.rotations.size() * sizeof(r::Quat)));
  EXPECT_EQ(0, std::memcmp(out.root_positions.data(), l.motion.root_positions.data(),
                           out.root_positions.size() * sizeof(r::Vec3)));
  EXPECT_EQ(report.ratio, 1.0);
  // Half strength: 0.94 at the minima.
  r::Motion half = l.motion;
  apply_knee_filter(l.skeleton, half, 0.88, 0.5, &report);
  const auto a = my_knee_angle(l.skeleton, l.motion, 0), b = my_knee_angle(l.skeleton, half, 0);
  const auto knee = static_cast<std::size_t>(leg(l.skeleton, 0).knee);
  for (std::size_t f : report.side[0].extrema.minima) {
    if (report.side[0].before_signed_deg[f] > 175) {  // not a bend: unchanged
      EXPECT_EQ(half.rotation(f, knee).coeffs(), l.motion.rotation(f, knee).coeffs()) << f;
      continue;
    }
    EXPECT_GT(my_flexion(l.skeleton, l.motion, f, 0, report.side[0].hinge_axis), 0.0) << f;
    EXPECT_NEAR(b[f] / a[f], 0.94, 1e-6) << f;
  }
  for (std::size_t f : report.side[0].extrema.maxima)
    EXPECT_EQ(half.rotation(f, knee).coeffs(), l.motion.rotation(f, knee).coeffs()) << f;
}

// ---- a straight leg between far-apart extrema ---------------------------------------------

// The frames of each standing maximum's run as this file measures it: the contiguous frames
// around the maximum whose input angle stays above (maximum - hysteresis), never reaching a
// neighbouring minimum, when they are `min_frames` or more. Returns per frame: true inside one.
std::vector<bool> maximum_runs(const std::vector<double>& a, const KneeExtrema& e, double hysteresis,
                               std::size_t min_frames) {
  std::vector<bool> in(a.size(), false);
  for (std::size_t m : e.maxima) {
    const auto prev = std::lower_bound(e.minima.begin(), e.minima.end(), m);
    const std::size_t lo = prev == e.minima.begin() ? 0 : *(prev - 1) + 1;
    const std::size_t hi = prev == e.minima.end() ? a.size() - 1 : *prev - 1;
    const double edge = a[m] - hysteresis;
    std::size_t s = m, t = m;
    while (s > lo && a[s - 1] > edge) --s;
    while (t < hi && a[t + 1] > edge) ++t;
    if (t - s + 1 < min_frames) continue;
    for (std::size_t f = s; f <= t; ++f) in[f] = true;
  }
  return in;
}

// The rule before maximum runs, for comparison: 1 at the maximum's frame alone (the first of a
// flat run), `ratio` at minima, linear between, held at the ends.
std::vector<double> point_maximum_ratio(std::size_t frames, const KneeExtrema& e, double ratio) {
  std::vector<std::pair<std::size_t, double>> keys;
  for (std::size_t f : e.minima) keys.emplace_back(f, ratio);
  for (std::size_t f : e.maxima) keys.emplace_back(f, 1.0);
  std::sort(keys.begin(), keys.end());
  std::vector<double> r(frames, 1.0);
  if (keys.empty()) return r;
  for (std::size_t f = 0; f < frames; ++f) {
    if (f <= keys.front().first) {
      r[f] = keys.front().second;
    } else if (f >= keys.back().first) {
      r[f] = keys.back().second;
    } else {
      std::size_t i = 0;
      while (keys[i + 1].first < f) ++i;
      const double t = static_cast<double>(f - keys[i].first) /
                       static_cast<double>(keys[i + 1].first - keys[i].first);
      r[f] = keys[i].second + t * (keys[i + 1].second - keys[i].second);
    }
  }
  return r;
}

TEST(knee_feet_test, straight_leg_between_far_extrema) {
  // Left knee: 178 degrees for frames 0-59, down to 120 at frame 90 and back to 178 at frame 120
  // (half cosines), 178 to the end (frame 149). The right leg stays straight.
  constexpr std::size_t kFrames = 150;
  HandLeg h = hand_leg(kFrames);
  const std::size_t lk = 2;
  std::vector<double> want(kFrames, 178.0);
  for (std::size_t f = 60; f <= 120; ++f)
    want[f] = 178 - 58 * (1 - std::cos(kPi * static_cast<double>(f - 60) / 30)) / 2;
  for (std::size_t f = 0; f < kFrames; ++f)
    h.m.rotation(f, lk) = r::Quat(Eigen::AngleAxisd((180 - want[f]) * kDeg, r::Vec3::UnitX()));
  const auto a = my_knee_angle(h.s, h.m, 0);
  r::Motion out = h.m;
  KneeReport report;
  apply_knee_filter(h.s, out, 0.88, 1.0, &report);
  const auto b = my_knee_angle(h.s, out, 0);
  const KneeSideReport& rs = report.side[0];
  EXPECT_EQ(rs.extrema.minima, (std::vector<std::size_t>{90}));
  EXPECT_EQ(rs.extrema.maxima, (std::vector<std::size_t>{0, 120}));
  double worst_straight = 0;
  for (std::size_t f = 0; f < 60; ++f) {
    EXPECT_NEAR(a[f], 178.0, 1e-9) << "frame " << f;
    EXPECT_NEAR(rs.target_ratio[f], 1.0, 1e-9) << "frame " << f;
    EXPECT_NEAR(b[f], a[f], 1e-9) << "frame " << f;
    worst_straight = std::max(worst_straight, std::abs(b[f] - a[f]));
  }
  for (std::size_t f = 120; f < kFrames; ++f) EXPECT_NEAR(b[f], a[f], 1e-9) << "frame " << f;
  EXPECT_NEAR(a[90], 120.0, 1e-9);
  EXPECT_NEAR(b[90], 0.88 * 120.0, 1e-9);
  // Between the run's end and the minimum the ratio falls monotonically from 1 to 0.88.
  for (std::size_t f = 60; f < 90; ++f) EXPECT_GE(rs.target_ratio[f], rs.target_ratio[f + 1]) << f;
  const std::vector<double> old = point_maximum_ratio(kFrames, rs.extrema, 0.88);
  double old_worst = 0;
  for (std::size_t f = 0; f < 60; ++f) old_worst = std::max(old_worst, std::abs(old[f] - 1) * a[f]);
  std::printf("  straight hand-made leg (178 deg for 60 frames, then 120 at frame 90): straight frames "
              "changed by %.2e deg at most (point-maximum ramp: %.2f deg); minimum %.6f -> %.6f "
              "(0.88 x 120 = %.6f)\n",
              worst_straight, old_worst, a[90], b[90], 0.88 * 120);
}

// Only a maximum whose run lasts standing_seconds (0.5 s = 15 frames) is held at ratio 1.
TEST(knee_feet_test, short_maximum_runs_keep_the_single_frame_rule) {
  for (const std::size_t flat : {std::size_t{8}, std::size_t{12}}) {
    // Left knee 178 for `flat` frames, down to 120 over 30 frames (half cosine), back over 30,
    // then 178 for 30 more. The run of the maximum at frame 0: the flat frames and the first 5
    // of the descent (above 173), so 13 frames (0.43 s) or 17 (0.57 s).
    const std::size_t frames = flat + 90;
    HandLeg h = hand_leg(frames);
    std::vector<double> want(frames, 178.0);
    for (std::size_t f = flat; f <= flat + 60; ++f)
      want[f] = 178 - 58 * (1 - std::cos(kPi * static_cast<double>(f - flat + 1) / 30)) / 2;
    for (std::size_t f = 0; f < frames; ++f)
      h.m.rotation(f, 2) = r::Quat(Eigen::AngleAxisd((180 - want[f]) * kDeg, r::Vec3::UnitX()));
    const auto a = my_knee_angle(h.s, h.m, 0);
    r::Motion out = h.m;
    KneeReport report;
    apply_knee_filter(h.s, out, 0.88, 1.0, &report);
    const KneeSideReport& rs = report.side[0];
    ASSERT_EQ(rs.extrema.maxima.front(), 0u);
    std::size_t run = 0;
    while (a[run] > a[0] - 5) ++run;
    const std::vector<double> point = point_maximum_ratio(frames, rs.extrema, 0.88);
    double held = 0;
    for (std::size_t f = 0; f < run; ++f) held = std::max(held, std::abs(rs.target_ratio[f] - 1));
    if (run >= 15) {
      EXPECT_EQ(held, 0.0) << flat;
    } else {
      for (std::size_t f = 0; f < run; ++f) EXPECT_NEAR(rs.target_ratio[f], point[f], 1e-12) << flat << " " << f;
      EXPECT_LT(rs.target_ratio[run - 1], 1.0);
    }
    std::printf("  maximum run of %zu frames (%.2f s): ratio across it within %.4f of 1 (%s)\n", run,
                static_cast<double>(run) / 30, held, run >= 15 ? "standing" : "single-frame rule");
  }
}

// A hyperextended knee is turned forward by (1 - ratio) x (180 - flexion), not swung through
// straight to the forward solution of ratio x angle.
TEST(knee_feet_test, hyperextended_knee_turns_by_the_continued_formula) {
  HandLeg h = hand_leg(1);
  const std::size_t lk = 2;
  // -8 degrees about +X: the shin swings forward (+Z, the canonical model faces +Z): bent
  // backwards by 8, interior 172.
  h.m.rotation(0, lk) = r::Quat(Eigen::AngleAxisd(-8 * kDeg, r::Vec3::UnitX()));
  const LegJoints lj = leg_joints(h.s, Side::kLeft);
  const r::Vec3 hinge = knee_hinge_axis(h.s, h.m, lj);
  EXPECT_NEAR((hinge - r::Vec3::UnitX()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(my_flexion(h.s, h.m, 0, 0, hinge), -8.0, 1e-9);
  r::Motion out = h.m;
  r::WorldFrame w;
  r::forward_kinematics(h.s, out, 0, w);
  const double ratio = 0.9978;
  const KneeScaled k = scale_knee_angle(h.s, out, 0, w, lj, hinge, ratio);
  const double want = (1 - ratio) * 188;  // 0.41 degrees
  const double turn = turn_deg(out.rotation(0, lk), h.m.rotation(0, lk));
  const double phi_after = my_flexion(h.s, out, 0, 0, hinge);
  EXPECT_TRUE(k.hyperextended);
  EXPECT_NEAR(k.flexion_deg, -8.0, 1e-9);
  EXPECT_NEAR(turn, want, 0.01);
  EXPECT_NEAR(phi_after, -8.0 + want, 0.01);
  EXPECT_NEAR(my_knee_angle(h.s, out, 0)[0], 172.0 + want, 0.01);
  EXPECT_NEAR(k.reached_deg, 172.0 + want, 0.01);
  // In the signed angle: theta = 180 - phi = 188 becomes ratio x 188, the library's and this file's.
  EXPECT_NEAR(signed_knee_angle(h.s, h.m, Side::kLeft, hinge)[0], 188.0, 1e-9);
  EXPECT_NEAR(signed_knee_angle(h.s, out, Side::kLeft, hinge)[0], ratio * 188, 1e-9);
  EXPECT_NEAR(180 - phi_after, ratio * 188, 1e-9);
  // The exact solve, for comparison: ratio x 172 on the forward side, a swing through straight.
  r::Motion exact = h.m;
  set_knee_angle(h.s, exact, 0, w, lj, hinge, ratio * 172);
  const double exact_turn = turn_deg(exact.rotation(0, lk), h.m.rotation(0, lk));
  EXPECT_GT(exact_turn, 15.0);
  std::printf("  knee hyperextended by 8 deg, ratio %.4f: turned %.4f deg (want (1 - ratio) x 188 = "
              "%.4f), flexion -8 -> %.4f; the exact solve would turn it %.2f deg\n",
              ratio, turn, want, phi_after, exact_turn);

  // A bent-forward knee keeps the exact solve: interior = ratio x original.
  HandLeg g = hand_leg(1);
  g.m.rotation(0, lk) = r::Quat(Eigen::AngleAxisd(8 * kDeg, r::Vec3::UnitX()));
  r::forward_kinematics(g.s, g.m, 0, w);
  const KneeScaled kg = scale_knee_angle(g.s, g.m, 0, w, lj, hinge, ratio);
  EXPECT_FALSE(kg.hyperextended);
  EXPECT_NEAR(my_knee_angle(g.s, g.m, 0)[0], ratio * 172, 1e-9);
}

// Left knee bouncing between bent backwards by 8 degrees (theta 188: the maxima) and bent forward
// by 60 (theta 120: the minima), 80 frames a cycle: a maximum's run (within 5 degrees of 188) is
// 13 frames, shorter than standing, so the ratio ramps from 1 at each maximum to 0.95 at each
// minimum and the frames around a maximum, bent backwards, are at a ratio just under 1.
// At the maxima the knee is not touched; on every frame theta' = r theta (this file's signed
// angle), the forward frames' interior angle r x its input; no frame-to-frame jump in the knee's
// rotation beyond the input's own + 0.5 degrees, where the exact solve of r x interior on the
// frames bent backwards would snap.
TEST(knee_feet_test, hyperextended_knee_follows_the_signed_angle_without_a_snap) {
  constexpr std::size_t kFrames = 321;
  HandLeg h = hand_leg(kFrames);
  const std::size_t lk = 2;
  for (std::size_t f = 0; f < kFrames; ++f) {
    const double phi = 26 - 34 * std::cos(2 * kPi * static_cast<double>(f) / 80);
    h.m.rotation(f, lk) = r::Quat(Eigen::AngleAxisd(phi * kDeg, r::Vec3::UnitX()));
  }
  const double ratio = 0.95;
  r::Motion out = h.m;
  KneeReport report;
  apply_knee_filter(h.s, out, ratio, 1.0, &report);
  const KneeSideReport& rs = report.side[0];
  EXPECT_EQ(rs.extrema.minima, (std::vector<std::size_t>{40, 120, 200, 280}));
  EXPECT_EQ(rs.extrema.maxima, (std::vector<std::size_t>{0, 80, 160, 240, 320}));
  EXPECT_NEAR((rs.hinge_axis - r::Vec3::UnitX()).norm(), 0.0, 1e-9);
  const auto a = my_knee_angle(h.s, h.m, 0), b = my_knee_angle(h.s, out, 0);
  const auto ta = my_signed_angle(h.s, h.m, 0, rs.hinge_axis), tb = my_signed_angle(h.s, out, 0, rs.hinge_axis);
  // Maxima: hyperextended, not touched.
  for (std::size_t f : rs.extrema.maxima) {
    EXPECT_NEAR(ta[f], 188.0, 1e-9) << f;
    EXPECT_EQ(out.rotation(f, lk).coeffs(), h.m.rotation(f, lk).coeffs()) << f;
  }
  // Minima: 0.95 x 120.
  for (std::size_t f : rs.extrema.minima) EXPECT_NEAR(b[f], ratio * a[f], 1e-9) << f;
  double worst_signed = 0, worst_interior = 0, lowest_hyper_ratio = 1;
  std::size_t hyper = 0;
  for (std::size_t f = 0; f < kFrames; ++f) {
    const double rf = rs.target_ratio[f];
    worst_signed = std::max(worst_signed, std::abs(tb[f] - rf * ta[f]));
    EXPECT_NEAR(tb[f], rf * ta[f], 1e-9) << f;
    EXPECT_NEAR(rs.after_signed_deg[f], tb[f], 1e-9) << f;
    if (ta[f] > 180) {
      if (rf < 1) ++hyper;
      lowest_hyper_ratio = std::min(lowest_hyper_ratio, rf);
    } else {
      worst_interior = std::max(worst_interior, std::abs(b[f] - rf * a[f]));
    }
  }
  EXPECT_EQ(hyper, rs.hyperextended_frames);
  EXPECT_GT(hyper, 0u);
  // The exact solve of ratio x interior on the same frames, for comparison.
  r::Motion exact = h.m;
  const LegJoints lj = leg_joints(h.s, Side::kLeft);
  r::WorldFrame w;
  for (std::size_t f = 0; f < kFrames; ++f) {
    if (rs.target_ratio[f] == 1.0) continue;
    r::forward_kinematics(h.s, exact, f, w);
    set_knee_angle(h.s, exact, f, w, lj, rs.hinge_axis, rs.target_ratio[f] * rs.before_deg[f]);
  }
  double input_jump = 0, jump = 0, exact_jump = 0;
  std::size_t at = 0;
  for (std::size_t f = 1; f < kFrames; ++f) {
    input_jump = std::max(input_jump, turn_deg(h.m.rotation(f, lk), h.m.rotation(f - 1, lk)));
    const double j = turn_deg(out.rotation(f, lk), out.rotation(f - 1, lk));
    if (j > jump) {
      jump = j;
      at = f;
    }
    exact_jump = std::max(exact_jump, turn_deg(exact.rotation(f, lk), exact.rotation(f - 1, lk)));
  }
  EXPECT_LE(jump, input_jump + 0.5);
  EXPECT_GT(exact_jump, input_jump + 0.5);  // the test sees the snap the exact solve makes
  std::printf("  knee bouncing between -8 (theta 188, maxima: unchanged) and +60 deg of flexion, ratio %.2f: "
              "|theta' - r theta| <= %.2e deg on every frame, forward frames |after - r before| <= %.2e; %zu "
              "frames bent backwards at r < 1 (lowest r %.4f); largest frame-to-frame knee turn %.3f deg (frame "
              "%zu; input's own %.3f); the exact solve of r x interior %.3f\n",
              ratio, worst_signed, worst_interior, hyper, lowest_hyper_ratio, jump, at, input_jump, exact_jump);
}

TEST(knee_feet_test, straight_perfume_legs_stay_straight) {
  ODORU_REAL_FILE(path, "bvh/perfume_A_test.bvh");
  const Loaded l = load_bvh(path);
  r::Motion out = l.motion;
  KneeReport report;
  apply_knee_filter(l.skeleton, out, 0.88, 1.0, &report);
  std::size_t straight_total = 0, before_total = 0, after_total = 0;
  for (int side = 0; side < 2; ++side) {
    const KneeSideReport& rs = report.side[static_cast<std::size_t>(side)];
    ASSERT_TRUE(rs.present);
    const auto a = my_knee_angle(l.skeleton, l.motion, side);
    const auto b = my_knee_angle(l.skeleton, out, side);
    // Standing: 0.5 s (KneeOptions' default) = 15 frames at 30 fps.
    ASSERT_EQ(l.motion.fps, 30.0);
    // The runs are of the signed angle theta, as the extrema (this file's, about the take's axis:
    // within 5 degrees of a straight maximum the filter's hinge is that axis).
    const std::vector<bool> run = maximum_runs(my_signed_angle(l.skeleton, l.motion, side, rs.hinge_axis),
                                               rs.extrema, report.hysteresis_deg, 15);
    const std::vector<double> old = point_maximum_ratio(a.size(), rs.extrema, report.ratio);
    std::size_t straight = 0, before = 0, after = 0, in_runs = 0;
    double old_worst = 0, after_worst = 0;
    for (std::size_t f = 0; f < a.size(); ++f) {
      if (run[f]) {
        ++in_runs;
        EXPECT_EQ(rs.target_ratio[f], 1.0) << "side " << side << " frame " << f;
        EXPECT_NEAR(b[f], a[f], 1e-9) << "side " << side << " frame " << f;
      }
      if (a[f] < 175) continue;
      ++straight;
      const double old_change = std::abs(old[f] - 1) * a[f];  // the target reached exactly
      const double new_change = std::abs(b[f] - a[f]);
      old_worst = std::max(old_worst, old_change);
      after_worst = std::max(after_worst, new_change);
      if (old_change > 1) ++before;
      if (new_change > 1) ++after;
    }
    straight_total += straight;
    before_total += before;
    after_total += after;
    std::printf("  perfume_A_test %s knee: %zu frames at >= 175 deg, changed by > 1 deg: %zu with the "
                "point-maximum ramp (up to %.2f deg), %zu with standing runs (up to %.2f deg); %zu "
                "frames in standing runs (>= 0.5 s), all unchanged\n",
                side == 0 ? "left" : "right", straight, before, old_worst, after, after_worst, in_runs);
  }
  std::printf("  perfume_A_test both knees: %zu of %zu straight frames changed by > 1 deg before, %zu "
              "after\n", before_total, straight_total, after_total);
  EXPECT_LT(after_total, before_total);
}

// Knee filter, then the feet.
void check_feet(const Loaded& in, const char* what) {
  r::Motion knees = in.motion;
  apply_knee_filter(in.skeleton, knees, 0.88, 1.0, nullptr);
  r::Motion out = knees;
  FeetReport report;
  fix_feet(in.skeleton, in.motion, out, FeetOptions{}, &report);
  const Feet feet = detect(in.skeleton, in.motion);
  const FeetFigures b = feet_figures(in.skeleton, in.motion, feet);
  const FeetFigures k = feet_figures(in.skeleton, knees, feet);
  const FeetFigures a = feet_figures(in.skeleton, out, feet);
  std::size_t contact[2] = {0, 0};
  for (std::size_t s = 0; s < 2; ++s) contact[s] = static_cast<std::size_t>(std::count(feet.contact[s].begin(), feet.contact[s].end(), true));
  // The body offset's largest change in a frame and its largest second difference (a pop is a
  // spike in the second), against the input root's own second difference.
  double speed = 0, pop = 0, input_accel = 0;
  auto offset = [&](std::size_t f) { return r::Vec3(out.root_position(f, 0) - in.motion.root_position(f, 0)); };
  for (std::size_t f = 1; f < out.frames; ++f) {
    speed = std::max(speed, (offset(f) - offset(f - 1)).norm() * 100);
    if (f + 1 < out.frames) {
      pop = std::max(pop, (offset(f + 1) - 2 * offset(f) + offset(f - 1)).norm() * 100);
      input_accel = std::max(input_accel, (in.motion.root_position(f + 1, 0) - 2 * in.motion.root_position(f, 0) +
                                           in.motion.root_position(f - 1, 0)).norm() * 100);
    }
  }
  std::printf("  %s (%zu frames; contact frames L %zu R %zu here, %zu %zu in the report):\n"
              "    penetration max: input %.3f cm, knee filter only %.3f cm, after fix_feet %.3f cm\n"
              "    toe sliding in contact: input %.3f cm/s, knee filter only %.3f cm/s, after %.3f cm/s\n"
              "    root height range: input %.2f cm, after %.2f cm; body offset max %.2f cm, its largest "
              "change in a frame %.3f cm, largest second difference %.3f cm (input root's own: %.3f cm); "
              "IK miss max %.4f cm\n"
              "    report: penetration %.3f -> %.3f cm, sliding %.3f -> %.3f cm/s\n",
              what, out.frames, contact[0], contact[1], report.contact_frames[0], report.contact_frames[1],
              b.penetration_cm, k.penetration_cm, a.penetration_cm, b.sliding_cm_s, k.sliding_cm_s,
              a.sliding_cm_s, b.root_range_cm, a.root_range_cm, report.max_offset_cm, speed, pop, input_accel,
              report.max_ik_miss_cm, report.before.penetration_max_cm, report.after.penetration_max_cm,
              report.before.sliding_cm_per_s, report.after.sliding_cm_per_s);
  EXPECT_LE(a.penetration_cm, 0.5) << what;
  EXPECT_LE(a.sliding_cm_s, b.sliding_cm_s + 0.2) << what;
  EXPECT_GE(a.root_range_cm, b.root_range_cm) << what << ": the body should move up and down more";
  EXPECT_LT(max_bone_length_change(in.skeleton, in.motion, out), 1e-5) << what;
  // No pop: the offset's second difference stays within the input root's own plus 0.5 cm.
  EXPECT_LE(pop, input_accel + 0.5) << what;
}

TEST(knee_feet_test, feet_after_knee_filter_on_perfume) {
  ODORU_REAL_FILE(path, "bvh/perfume_A_test.bvh");
  check_feet(load_bvh(path), "perfume_A_test");
}

TEST(knee_feet_test, feet_after_knee_filter_on_natural_sample) {
  check_feet(load_bvh(odoru::test::source_dir() / "samples" / "natural.bvh"), "natural.bvh");
}

// The warp make_samples.cc documents: Happy frame f shows Natural time w(f).
double happy_source_time(std::size_t frame) {
  const std::size_t segment = std::min<std::size_t>(frame / 15, 15);
  const double x = static_cast<double>(frame - 15 * segment) / 15;
  const double bump = 729.0 / 16.0 * x * x * std::pow(1 - x, 4);
  return static_cast<double>(frame) + (segment % 2 == 0 ? 2.0 : -2.0) * bump;
}

double rms(const std::vector<double>& a, const std::vector<double>& b) {
  double sum = 0;
  for (std::size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(sum / static_cast<double>(a.size()));
}

TEST(knee_feet_test, ground_truth_natural_to_happy) {
  const Loaded natural = load_bvh(odoru::test::source_dir() / "samples" / "natural.bvh");
  const Loaded happy = load_bvh(odoru::test::source_dir() / "samples" / "happy.bvh");
  ASSERT_EQ(natural.motion.frames, happy.motion.frames);
  r::Motion filtered = natural.motion;
  KneeReport report;
  apply_knee_filter(natural.skeleton, filtered, 0.88, 1.0, &report);
  for (int side = 0; side < 2; ++side) {
    const auto n = my_knee_angle(natural.skeleton, natural.motion, side);
    const auto f = my_knee_angle(natural.skeleton, filtered, side);
    const auto h = my_knee_angle(happy.skeleton, happy.motion, side);
    // (1) At the extrema: the timing warp keeps the beats, where both takes have their extrema,
    // so the curves can be compared frame for frame there.
    std::vector<double> ne, fe, he;
    for (const auto* list : {&report.side[static_cast<std::size_t>(side)].extrema.minima,
                             &report.side[static_cast<std::size_t>(side)].extrema.maxima}) {
      for (std::size_t x : *list) {
        ne.push_back(n[x]);
        fe.push_back(f[x]);
        he.push_back(h[x]);
      }
    }
    // (2) Whole curve, aligned: Happy frame g against the curve at Natural time w(g) (linear
    // interpolation between frames), w the documented warp.
    auto at = [](const std::vector<double>& c, double t) {
      const auto i = std::min(static_cast<std::size_t>(std::floor(t)), c.size() - 2);
      const double a = t - static_cast<double>(i);
      return (1 - a) * c[i] + a * c[i + 1];
    };
    std::vector<double> na, fa;
    for (std::size_t g = 0; g < h.size(); ++g) {
      na.push_back(at(n, happy_source_time(g)));
      fa.push_back(at(f, happy_source_time(g)));
    }
    // (3) Not aligned at all, for information: the timing differs, so the filter alone cannot
    // close this gap.
    const double e1n = rms(ne, he), e1f = rms(fe, he);
    const double e2n = rms(na, h), e2f = rms(fa, h);
    const double e3n = rms(n, h), e3f = rms(f, h);
    std::printf("  ground truth, %s knee: RMS vs happy.bvh at the %zu extrema %.3f -> %.3f deg "
                "(-%.1f %%); aligned by the known warp %.3f -> %.3f deg (-%.1f %%); unaligned "
                "%.3f -> %.3f deg (-%.1f %%)\n",
                side == 0 ? "left" : "right", ne.size(), e1n, e1f, 100 * (1 - e1f / e1n), e2n, e2f,
                100 * (1 - e2f / e2n), e3n, e3f, 100 * (1 - e3f / e3n));
    EXPECT_LE(e1f, 0.5 * e1n);
    EXPECT_LE(e2f, 0.5 * e2n);
    // happy.bvh was made with the single-frame rule at maxima (a bounce's runs are shorter than
    // standing_seconds): reproduced to a tenth of a degree once aligned.
    EXPECT_LE(e2f, 0.1);
  }
}

}  // namespace
}  // namespace odoru::expressive
