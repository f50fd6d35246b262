// The posture filters (expressive/posture.h) on the hand-made body of takes.h, where every
// expected value is worked out by hand from the rotations set, and the identity cases bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "expressive/knee_filter.h"
#include "expressive/posture.h"
#include "takes.h"

namespace odoru::expressive {
namespace {

namespace r = odoru::retarget;
constexpr double kPi = std::numbers::pi;
constexpr double kRad = kPi / 180;

r::Motion still(const test::Body& b, std::size_t frames) {
  r::Motion m;
  m.fps = 30;
  m.resize(frames, b.skeleton.joints.size());
  for (auto& q : m.rotations) q = r::Quat::Identity();
  for (auto& p : m.root_positions) p = r::Vec3::Zero();
  for (std::size_t f = 0; f < frames; ++f) m.root_position(f, static_cast<std::size_t>(b.hips)) = b.skeleton.joints[0].offset;
  return m;
}

r::Quat about_x(double deg) { return r::Quat(Eigen::AngleAxisd(deg * kRad, r::Vec3::UnitX())); }

TEST(MovingMean, ByHand) {
  // Window 3: the ends shrink to themselves; the middle is the mean of three.
  const std::vector<double> out = moving_mean({1, 2, 3, 4, 10}, 3);
  ASSERT_EQ(out.size(), 5u);
  EXPECT_DOUBLE_EQ(out[0], 1);
  EXPECT_DOUBLE_EQ(out[1], 2);
  EXPECT_DOUBLE_EQ(out[2], 3);
  EXPECT_DOUBLE_EQ(out[3], 17.0 / 3);
  EXPECT_DOUBLE_EQ(out[4], 10);
}

// Spine bent forward 20 degrees (about X): the spine-to-neck line tilts 20 degrees; lean 1.5
// makes it 30 on every frame; the head's local rotation is not touched.
TEST(Posture, LeanScalesTheSpineTilt) {
  const test::Body b = test::make_body();
  r::Motion m = still(b, 10);
  for (std::size_t f = 0; f < 10; ++f) m.rotation(f, static_cast<std::size_t>(b.spine)) = about_x(20);
  const PostureCurves before = posture_curves(b.skeleton, m);
  ASSERT_EQ(before.lean_deg.size(), 10u);
  EXPECT_NEAR(before.lean_deg[3], 20, 1e-9);
  PostureRatios pr;
  pr.lean = 1.5;
  PostureReport rep;
  apply_posture_filter(b.skeleton, m, pr, 1.0, &rep);
  EXPECT_TRUE(rep.lean);
  const PostureCurves after = posture_curves(b.skeleton, m);
  for (double t : after.lean_deg) EXPECT_NEAR(t, 30, 1e-9);
  EXPECT_TRUE(m.rotation(4, static_cast<std::size_t>(b.head)).isApprox(r::Quat::Identity(), 0));
  // strength 0.5: 1 + 0.5 (1.5 - 1) = 1.25, so 25 degrees.
  r::Motion half = still(b, 2);
  for (std::size_t f = 0; f < 2; ++f) half.rotation(f, static_cast<std::size_t>(b.spine)) = about_x(20);
  apply_posture_filter(b.skeleton, half, pr, 0.5);
  EXPECT_NEAR(posture_curves(b.skeleton, half).lean_deg[1], 25, 1e-9);
}

// Neck tilted 40 degrees: the head (no End Site: the head joint, 0.10 m from the neck) stands
// 0.10 cos 40 above the neck; head 0.9 makes it 0.09 cos 40, a tilt of acos(0.9 cos 40) = 46.414
// degrees, with the head joint still 0.10 m from the neck.
TEST(Posture, HeadHeightScalesByTurningTheNeck) {
  const test::Body b = test::make_body();
  r::Motion m = still(b, 3);
  for (std::size_t f = 0; f < 3; ++f) m.rotation(f, static_cast<std::size_t>(b.neck)) = about_x(40);
  EXPECT_NEAR(posture_curves(b.skeleton, m).head_height[0], 0.10 * std::cos(40 * kRad), 1e-12);
  PostureRatios pr;
  pr.head = 0.9;
  apply_posture_filter(b.skeleton, m, pr, 1.0);
  const PostureCurves after = posture_curves(b.skeleton, m);
  EXPECT_NEAR(after.head_height[2], 0.09 * std::cos(40 * kRad), 1e-12);
  r::WorldFrame w;
  r::forward_kinematics(b.skeleton, m, 2, w);
  const r::Vec3 line = w.position[static_cast<std::size_t>(b.head)] - w.position[static_cast<std::size_t>(b.neck)];
  EXPECT_NEAR(line.norm(), 0.10, 1e-12);
  EXPECT_NEAR(std::acos(line.y() / line.norm()) / kRad, 46.4142037, 1e-6);  // acos(0.9 cos 40 deg)
}

// The left elbow bends 0 -> 60 -> 0 degrees over each 30 frames (interior angle 180 -> 120):
// arm 0.9 puts the minima at 108 degrees and leaves the straight frames at 180; the forearm
// keeps its length; the right arm, straight all along, is not touched.
TEST(Posture, ArmRatioAtTheElbowsBends) {
  const test::Body b = test::make_body();
  const std::size_t frames = 61;
  r::Motion m = still(b, frames);
  for (std::size_t f = 0; f < frames; ++f) {
    const double bend = 60 * (1 - std::cos(2 * kPi * static_cast<double>(f) / 30)) / 2;
    // The arm lies along +X; a bend about +Y swings the forearm forward (toward +Z... or back):
    // either way the interior angle is 180 - bend.
    m.rotation(f, static_cast<std::size_t>(b.lower_arm[0])) = r::Quat(Eigen::AngleAxisd(-bend * kRad, r::Vec3::UnitY()));
  }
  const PostureCurves before = posture_curves(b.skeleton, m);
  EXPECT_NEAR(before.elbow_deg[0][15], 120, 1e-9);
  EXPECT_NEAR(before.elbow_deg[0][0], 180, 1e-9);
  PostureRatios pr;
  pr.arm = 0.9;
  PostureReport rep;
  const r::Motion input = m;
  apply_posture_filter(b.skeleton, m, pr, 1.0, &rep);
  EXPECT_EQ(rep.elbow_bends, 2u);  // frames 15 and 45
  const PostureCurves after = posture_curves(b.skeleton, m);
  EXPECT_NEAR(after.elbow_deg[0][15], 108, 1e-6);
  EXPECT_NEAR(after.elbow_deg[0][45], 108, 1e-6);
  EXPECT_NEAR(after.elbow_deg[0][30], 180, 1e-9);
  // Half way from the minimum (frame 15, ratio 0.9) to the maximum (frame 30, ratio 1): frame
  // 22 is 7/15 of the way, ratio 0.9 + 0.1 x 7/15; its input angle 180 - 30 (1 - cos(2 pi 22/30)).
  const double in22 = 180 - 30 * (1 - std::cos(2 * kPi * 22 / 30));
  EXPECT_NEAR(after.elbow_deg[0][22], (0.9 + 0.1 * 7 / 15) * in22, 1e-6);
  for (std::size_t f = 0; f < frames; ++f) {
    r::WorldFrame w;
    r::forward_kinematics(b.skeleton, m, f, w);
    const double forearm = (w.position[static_cast<std::size_t>(b.hand[0])] -
                            w.position[static_cast<std::size_t>(b.lower_arm[0])]).norm();
    EXPECT_NEAR(forearm, 0.25, 1e-12) << f;
    EXPECT_EQ(m.rotation(f, static_cast<std::size_t>(b.lower_arm[1])).coeffs(),
              input.rotation(f, static_cast<std::size_t>(b.lower_arm[1])).coeffs());
  }
}

// The hips bounce 5 cm at 2 Hz over a slow 10 cm rise: up-down 1.5 adds half of each frame's
// deviation from its 1 s baseline (31 frames, the moving mean of the input) to the root's height.
TEST(Posture, UpDownScalesTheBounceAboutItsBaseline) {
  const test::Body b = test::make_body();
  const std::size_t frames = 90;
  r::Motion m = still(b, frames);
  std::vector<double> height(frames);
  for (std::size_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f) / 30;
    height[f] = 0.95 + 0.1 * t / 3 + 0.05 * std::sin(2 * kPi * 2 * t);
    m.root_position(f, static_cast<std::size_t>(b.hips)).y() = height[f];
  }
  const std::vector<double> baseline = moving_mean(height, 30);
  PostureRatios pr;
  pr.up_down = 1.5;
  apply_posture_filter(b.skeleton, m, pr, 1.0);
  for (std::size_t f = 0; f < frames; ++f)
    EXPECT_NEAR(m.root_position(f, static_cast<std::size_t>(b.hips)).y(), height[f] + 0.5 * (height[f] - baseline[f]), 1e-12);
  // In the middle the baseline is the slow rise (a 31-frame mean of the 15-frame sine is not
  // quite 0: 1/31 of one frame's value), so the bounce's peak grows from 5 to 7.5 cm within 0.2 cm.
  const std::size_t peak = 45 + 4;  // sin peaks at t = 1/8 s after each period start (3.75 frames)
  const double rise = 0.95 + 0.1 * static_cast<double>(peak) / 90;
  EXPECT_NEAR(m.root_position(peak, static_cast<std::size_t>(b.hips)).y() - rise,
              1.5 * (height[peak] - rise), 0.002);
}

TEST(Posture, IdentityLeavesTheMotionBitForBit) {
  const test::Body b = test::make_body();
  r::Motion m = still(b, 20);
  for (std::size_t f = 0; f < 20; ++f) {
    m.rotation(f, static_cast<std::size_t>(b.spine)) = about_x(static_cast<double>(f));
    m.rotation(f, static_cast<std::size_t>(b.lower_arm[0])) = r::Quat(Eigen::AngleAxisd(0.05 * static_cast<double>(f), r::Vec3::UnitY()));
  }
  const r::Motion input = m;
  PostureRatios pr{1.3, 0.9, 1.4, 0.95};
  apply_posture_filter(b.skeleton, m, pr, 0.0);
  apply_posture_filter(b.skeleton, m, PostureRatios{}, 1.0);
  ASSERT_EQ(m.rotations.size(), input.rotations.size());
  for (std::size_t i = 0; i < m.rotations.size(); ++i) EXPECT_EQ(m.rotations[i].coeffs(), input.rotations[i].coeffs());
  for (std::size_t i = 0; i < m.root_positions.size(); ++i) EXPECT_EQ(m.root_positions[i], input.root_positions[i]);
}

}  // namespace
}  // namespace odoru::expressive
