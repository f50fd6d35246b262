// The MMD evaluator (FK, inherit, CCD IK), the VMD sampler and the skeleton builders. Expected
// values are worked out by hand in the tests (exact 90-degree turns, the law of cosines, a
// dense sampling of the Bézier curve), never taken from the code's own output.
#include "retarget/mmd_eval.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "formats/pmd.h"
#include "formats/pmx.h"
#include "formats/text.h"
#include "formats/vmd.h"
#include "retarget/mmd_skeleton.h"
#include "test_data.h"

namespace odoru::retarget {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

Quat rot(double angle, const Vec3& axis) {
  return Quat(Eigen::AngleAxisd(angle, axis.normalized()));
}
double angle_between(const Quat& a, const Quat& b) { return a.angularDistance(b); }

MmdBone make_bone(const std::string& name, int parent, const Vec3& pos, int layer = 0) {
  MmdBone b;
  b.name = name;
  b.name_cp932 = formats::text::utf8_to_cp932(name).bytes;
  b.parent = parent;
  b.position = pos;
  b.layer = layer;
  return b;
}

// The X angle of a pure X rotation.
double x_angle(const Quat& q) { return 2.0 * std::atan2(q.x(), q.w()); }

// ---- skeletons built by hand -------------------------------------------------------------------

// A leg: 左足 at (1, 11, 0), 左ひざ 5 units below, 左足首 5 below that; 左足ＩＫ on the ankle with
// the knee a hinge about X in [-180, -0.5] deg; D bones (layer 1) inheriting the leg with 1.0.
enum LegBones { kRoot, kLeg, kKnee, kAnkle, kLegIk, kLegD, kKneeD, kAnkleD, kLegBoneCount };

MmdSkeleton leg_skeleton() {
  MmdSkeleton s;
  s.bones.push_back(make_bone("全ての親", -1, Vec3(0, 0, 0)));
  s.bones.push_back(make_bone("左足", kRoot, Vec3(1, 11, 0)));
  s.bones.push_back(make_bone("左ひざ", kLeg, Vec3(1, 6, 0)));
  s.bones.push_back(make_bone("左足首", kKnee, Vec3(1, 1, 0)));
  s.bones.push_back(make_bone("左足ＩＫ", kRoot, Vec3(1, 1, 0)));
  s.bones.push_back(make_bone("左足D", kRoot, Vec3(1, 11, 0), 1));
  s.bones.push_back(make_bone("左ひざD", kLegD, Vec3(1, 6, 0), 1));
  s.bones.push_back(make_bone("左足首D", kKneeD, Vec3(1, 1, 0), 1));
  IkChain ik;
  ik.target = kAnkle;
  ik.loops = 40;
  ik.limit_angle = 2.0;
  IkLink knee;
  knee.bone = kKnee;
  knee.limited = true;
  knee.min = Vec3(-kPi, 0, 0);
  knee.max = Vec3(-0.5 * kDeg, 0, 0);
  IkLink thigh;
  thigh.bone = kLeg;
  ik.links = {knee, thigh};
  s.bones[kLegIk].ik = ik;
  s.bones[kLegIk].movable = true;
  for (int d : {kLegD, kKneeD, kAnkleD}) {
    s.bones[d].inherit_parent = d - (kLegD - kLeg);
    s.bones[d].inherit_ratio = 1.0;
    s.bones[d].inherit_rotation = true;
  }
  return s;
}

struct Evaluated {
  WorldPose world;
  std::vector<Quat> local;
};

Evaluated run(const MmdSkeleton& s, const std::vector<BonePose>& local,
              const std::vector<std::uint8_t>& ik = {}, EvalOptions options = {}) {
  MmdEvaluator e(s);
  Evaluated r;
  e.evaluate(local, ik, r.world, options);
  r.local = e.last_local_rotations();
  return r;
}

// ---- FK ----------------------------------------------------------------------------------------

TEST(MmdEval, ForwardKinematicsByHand) {
  // A 3-bone chain up the Y axis: A (0,0,0) -> B (0,2,0) -> C (0,4,0).
  MmdSkeleton s;
  s.bones.push_back(make_bone("A", -1, Vec3(0, 0, 0)));
  s.bones.push_back(make_bone("B", 0, Vec3(0, 2, 0)));
  s.bones.push_back(make_bone("C", 1, Vec3(0, 4, 0)));
  std::vector<BonePose> local(3);
  local[0].translation = Vec3(1, 0, 0);
  local[0].rotation = rot(kPi / 2, Vec3::UnitZ());  // (0,2,0) -> (-2,0,0)
  local[1].rotation = rot(kPi / 2, Vec3::UnitZ());  // B's world turn: 180 deg about Z
  local[2].translation = Vec3(0, 1, 0);             // in B's axes: C sits 3 up B's axis
  const Evaluated r = run(s, local);
  // A = (0,0,0) + (1,0,0). B = A + Rz90 (0,2,0) = (1,0,0) + (-2,0,0) = (-1,0,0).
  // C = B + Rz180 ((0,2,0) + (0,1,0)) = (-1,0,0) + (0,-3,0).
  EXPECT_LT((r.world.position[0] - Vec3(1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((r.world.position[1] - Vec3(-1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((r.world.position[2] - Vec3(-1, -3, 0)).norm(), 1e-12);
  EXPECT_LT(angle_between(r.world.rotation[2], rot(kPi, Vec3::UnitZ())), 1e-12);
}

TEST(MmdEval, RestPoseIsRestPositions) {
  const MmdSkeleton& s = default_skeleton();
  const Evaluated r = run(s, {});
  for (std::size_t i = 0; i < s.bones.size(); ++i) {
    EXPECT_LT((r.world.position[i] - s.bones[i].position).norm(), 1e-12) << s.bones[i].name;
    EXPECT_LT(angle_between(r.world.rotation[i], Quat::Identity()), 1e-12);
  }
}

TEST(MmdSkeleton, EvaluationOrderAfterPhysicsThenLayerThenIndex) {
  MmdSkeleton s;
  s.bones.push_back(make_bone("a", -1, Vec3::Zero(), 1));
  s.bones.push_back(make_bone("b", -1, Vec3::Zero(), 0));
  s.bones.push_back(make_bone("c", -1, Vec3::Zero(), 5));
  s.bones.push_back(make_bone("d", -1, Vec3::Zero(), 0));
  s.bones.push_back(make_bone("e", -1, Vec3::Zero(), -1));
  s.bones[1].after_physics = true;
  EXPECT_EQ(s.evaluation_order(), (std::vector<int>{4, 3, 0, 2, 1}));
  EXPECT_EQ(s.find("c"), 2);
  EXPECT_EQ(s.find("z"), -1);
}

TEST(MmdEval, ParentLaterInTheOrderCountsAtRest) {
  // P (layer 1) is evaluated after its child C (layer 0): C sees P at rest, as MMD's deform
  // order makes it (the child does not follow a parent deformed after it).
  MmdSkeleton s;
  s.bones.push_back(make_bone("P", -1, Vec3(0, 1, 0), 1));
  s.bones.push_back(make_bone("C", 0, Vec3(0, 3, 0), 0));
  std::vector<BonePose> local(2);
  local[0].rotation = rot(kPi / 2, Vec3::UnitZ());
  local[0].translation = Vec3(5, 0, 0);
  local[1].translation = Vec3(0, 0, 1);
  const Evaluated r = run(s, local);
  EXPECT_LT((r.world.position[0] - Vec3(5, 1, 0)).norm(), 1e-12);
  EXPECT_LT((r.world.position[1] - Vec3(0, 3, 1)).norm(), 1e-12);
  EXPECT_LT(angle_between(r.world.rotation[1], Quat::Identity()), 1e-12);
  // In index order (same layer) the child follows: P (5,1,0) + Rz90 (0,2,1) = (3,1,1).
  s.bones[0].layer = 0;
  const Evaluated r2 = run(s, local);
  EXPECT_LT((r2.world.position[1] - Vec3(3, 1, 1)).norm(), 1e-12);
}

TEST(MmdEval, FixedAxisKeepsOnlyTheTwist) {
  MmdSkeleton s;
  s.bones.push_back(make_bone("腕捩", -1, Vec3(0, 0, 0)));
  const Vec3 axis = Vec3(1, -1, 0).normalized();
  s.bones[0].fixed_axis = axis;
  std::vector<BonePose> local(1);
  local[0].rotation = rot(0.7, axis);  // about the axis: kept
  EXPECT_LT(angle_between(run(s, local).world.rotation[0], rot(0.7, axis)), 1e-12);
  local[0].rotation = rot(0.7, Vec3(1, 1, 0));  // perpendicular to it: no rotation
  EXPECT_LT(angle_between(run(s, local).world.rotation[0], Quat::Identity()), 1e-12);
  // q = swing * twist with the swing about an axis perpendicular to the fixed axis: only the
  // twist survives (the swing-twist decomposition).
  const Quat twist = rot(0.4, axis);
  const Quat swing = rot(0.3, Vec3(0, 0, 1));  // axis (0,0,1) is perpendicular to `axis`
  local[0].rotation = swing * twist;
  EXPECT_LT(angle_between(run(s, local).world.rotation[0], twist), 1e-12);
}

// ---- inherit (付与)
// -------------------------------------------------------------------------------

TEST(MmdEval, InheritMinusOneCancels) {
  // 腰 -> 下半身 -> 腰キャンセル左 (inherits 腰 with -1) -> 左足.
  MmdSkeleton s;
  s.bones.push_back(make_bone("腰", -1, Vec3(0, 10, 0)));
  s.bones.push_back(make_bone("下半身", 0, Vec3(0, 10, 0)));
  s.bones.push_back(make_bone("腰キャンセル左", 1, Vec3(1, 9, 0)));
  s.bones.push_back(make_bone("左足", 2, Vec3(1, 9, 0)));
  s.bones[2].inherit_parent = 0;
  s.bones[2].inherit_ratio = -1;
  s.bones[2].inherit_rotation = true;
  std::vector<BonePose> local(4);
  const Quat r = rot(0.7, Vec3(1, 2, 3));
  local[0].rotation = r;
  const Evaluated e = run(s, local);
  EXPECT_LT(angle_between(e.world.rotation[2], Quat::Identity()), 1e-12);
  EXPECT_LT(angle_between(e.world.rotation[3], Quat::Identity()), 1e-12);
  // Position: 腰 at (0,10,0), the cancel bone's offset (1,-1,0) turned by 腰's rotation.
  const Vec3 expected = Vec3(0, 10, 0) + r * Vec3(1, -1, 0);
  EXPECT_LT((e.world.position[3] - expected).norm(), 1e-12);
}

TEST(MmdEval, InheritHalfGivesHalfTheAngleAndComposesOwnKeyFirst) {
  MmdSkeleton s;
  s.bones.push_back(make_bone("A", -1, Vec3(0, 0, 0)));
  s.bones.push_back(make_bone("B", -1, Vec3(0, 5, 0)));
  s.bones.push_back(make_bone("C", -1, Vec3(0, 7, 0)));
  s.bones[1].inherit_parent = 0;
  s.bones[1].inherit_ratio = 0.5;
  s.bones[1].inherit_rotation = true;
  s.bones[1].inherit_translation = true;
  // C inherits B (itself an inherit bone) with 1.0: it gets B's own key with B's inherit.
  s.bones[2].inherit_parent = 1;
  s.bones[2].inherit_ratio = 1.0;
  s.bones[2].inherit_rotation = true;
  std::vector<BonePose> local(3);
  local[0].rotation = rot(kPi / 2, Vec3::UnitY());
  local[0].translation = Vec3(2, 0, 0);
  Evaluated e = run(s, local);
  EXPECT_LT(angle_between(e.world.rotation[1], rot(kPi / 4, Vec3::UnitY())), 1e-12);
  EXPECT_LT((e.world.position[1] - Vec3(1, 5, 0)).norm(), 1e-12);  // half of A's move
  // With its own key K: local = K * (A's rotation)^0.5 (three.js GrantSolver's order).
  const Quat k = rot(kPi / 2, Vec3::UnitX());
  local[1].rotation = k;
  local[1].translation = Vec3(0, 1, 0);
  e = run(s, local);
  const Quat expected = k * rot(kPi / 4, Vec3::UnitY());
  EXPECT_LT(angle_between(e.world.rotation[1], expected), 1e-12);
  EXPECT_GT(angle_between(expected, rot(kPi / 4, Vec3::UnitY()) * k), 0.1);  // order matters
  EXPECT_LT((e.world.position[1] - Vec3(1, 6, 0)).norm(), 1e-12);
  EXPECT_LT(angle_between(e.world.rotation[2], expected), 1e-12);
}

TEST(MmdEval, NegativeHalfRatioTurnsBackHalfway) {
  MmdSkeleton s;
  s.bones.push_back(make_bone("A", -1, Vec3(0, 0, 0)));
  s.bones.push_back(make_bone("B", -1, Vec3(0, 5, 0)));
  s.bones[1].inherit_parent = 0;
  s.bones[1].inherit_ratio = -0.5;
  s.bones[1].inherit_rotation = true;
  std::vector<BonePose> local(2);
  // Stored with w < 0 (the same rotation): the shortest arc is used, -60 deg, not +120.
  local[0].rotation = Quat(-rot(2 * kPi / 3, Vec3::UnitZ()).coeffs());
  EXPECT_LT(angle_between(run(s, local).world.rotation[1], rot(-kPi / 3, Vec3::UnitZ())), 1e-12);
}

// ---- IK ----------------------------------------------------------------------------------------

std::vector<BonePose> leg_pose(const Vec3& ik_translation) {
  std::vector<BonePose> local(kLegBoneCount);
  local[kLegIk].translation = ik_translation;
  return local;
}

void expect_hinge_knee(const Quat& knee) {
  // Only about X, and backwards (negative X in MMD's axes swings the shin towards +Z).
  EXPECT_LT(std::abs(knee.y()), 1e-12);
  EXPECT_LT(std::abs(knee.z()), 1e-12);
  const double a = x_angle(knee);
  EXPECT_LE(a, -0.5 * kDeg + 1e-9);  // 1e-9: PMX stores the limit as a float
  EXPECT_GE(a, -kPi - 1e-9);
}

TEST(MmdEval, IkReachesAPlanarTargetWithAHingeKnee) {
  const MmdSkeleton s = leg_skeleton();
  const Vec3 goal = Vec3(1, 4, -1);  // 7.07 from the hip, in front of the hip-ankle line
  const Evaluated e = run(s, leg_pose(goal - s.bones[kLegIk].position));
  EXPECT_LT((e.world.position[kAnkle] - goal).norm(), 1e-3);
  expect_hinge_knee(e.local[kKnee]);
  // The knee angle from the law of cosines: the bend is pi - the thigh-shin interior angle.
  const double d = (goal - s.bones[kLeg].position).norm();
  const double interior = std::acos((25 + 25 - d * d) / (2 * 5 * 5));
  EXPECT_NEAR(x_angle(e.local[kKnee]), -(kPi - interior), 1e-3);
  EXPECT_LT(e.world.position[kKnee].z(), 0);  // the knee comes forward (-Z)
  // The D bones follow the leg after IK (layer 1, inherit 1.0).
  EXPECT_LT((e.world.position[kAnkleD] - e.world.position[kAnkle]).norm(), 1e-9);
  EXPECT_LT(angle_between(e.world.rotation[kAnkleD], e.world.rotation[kAnkle]), 1e-9);
  EXPECT_LT(angle_between(e.world.rotation[kKneeD], e.world.rotation[kKnee]), 1e-9);
}

TEST(MmdEval, IkReachesAnOffPlaneTarget) {
  const MmdSkeleton s = leg_skeleton();
  const Vec3 goal = Vec3(2.5, 3, -2);  // 8.38 from the hip, out to the side
  const Evaluated e = run(s, leg_pose(goal - s.bones[kLegIk].position));
  EXPECT_LT((e.world.position[kAnkle] - goal).norm(), 1e-3);
  expect_hinge_knee(e.local[kKnee]);
  const double d = (goal - s.bones[kLeg].position).norm();
  const double interior = std::acos((25 + 25 - d * d) / (2 * 5 * 5));
  EXPECT_NEAR(x_angle(e.local[kKnee]), -(kPi - interior), 1e-3);
}

TEST(MmdEval, IkFromAStraightLegStraightBelowTheHip) {
  // The degenerate start: hip, knee, ankle and the goal on one vertical line.
  const MmdSkeleton s = leg_skeleton();
  const Vec3 goal = Vec3(1, 4, 0);
  const Evaluated e = run(s, leg_pose(goal - s.bones[kLegIk].position));
  EXPECT_LT((e.world.position[kAnkle] - goal).norm(), 1e-3);
  expect_hinge_knee(e.local[kKnee]);
  EXPECT_NEAR(x_angle(e.local[kKnee]), -(kPi - std::acos((50.0 - 49.0) / 50.0)), 1e-3);
}

TEST(MmdEval, IkLeavesASolvedPoseAlone) {
  const MmdSkeleton s = leg_skeleton();
  std::vector<BonePose> local(kLegBoneCount);
  local[kLeg].rotation = rot(0.4, Vec3::UnitX());
  local[kKnee].rotation = rot(-0.9, Vec3::UnitX());
  // FK by hand: knee = hip + Rx(0.4) (0,-5,0); ankle = knee + Rx(0.4 - 0.9) (0,-5,0).
  const Vec3 knee = Vec3(1, 11, 0) + rot(0.4, Vec3::UnitX()) * Vec3(0, -5, 0);
  const Vec3 ankle = knee + rot(-0.5, Vec3::UnitX()) * Vec3(0, -5, 0);
  local[kLegIk].translation = ankle - s.bones[kLegIk].position;
  const Evaluated e = run(s, local);
  EXPECT_LT(angle_between(e.local[kLeg], local[kLeg].rotation), 1e-6);
  EXPECT_LT(angle_between(e.local[kKnee], local[kKnee].rotation), 1e-6);
  EXPECT_LT((e.world.position[kAnkle] - ankle).norm(), 1e-9);
}

TEST(MmdEval, IkOutOfReachStretchesTheLegTowardsTheTarget) {
  const MmdSkeleton s = leg_skeleton();
  const Vec3 goal = Vec3(1, -5, -3);  // 16.3 from the hip; the leg is 10 long
  const Evaluated e = run(s, leg_pose(goal - s.bones[kLegIk].position));
  expect_hinge_knee(e.local[kKnee]);
  EXPECT_NEAR(x_angle(e.local[kKnee]), -0.5 * kDeg, 1e-9);  // at its limit
  const Vec3 hip = e.world.position[kLeg];
  const Vec3 to_ankle = (e.world.position[kAnkle] - hip).normalized();
  const Vec3 to_goal = (goal - hip).normalized();
  EXPECT_LT(std::acos(std::min(1.0, to_ankle.dot(to_goal))), 1e-4);
}

TEST(MmdEval, IkDisabledGivesForwardKinematics) {
  const MmdSkeleton s = leg_skeleton();
  std::vector<BonePose> local = leg_pose(Vec3(0, 3, -1));
  local[kLeg].rotation = rot(kPi / 2, Vec3::UnitX());  // the whole leg swung forward
  std::vector<std::uint8_t> ik(kLegBoneCount, 1);
  ik[kLegIk] = 0;
  const Evaluated e = run(s, local, ik);
  // Rx(90) (0,-5,0) = (0,0,-5): knee (1,11,-5), ankle (1,11,-10).
  EXPECT_LT((e.world.position[kKnee] - Vec3(1, 11, -5)).norm(), 1e-12);
  EXPECT_LT((e.world.position[kAnkle] - Vec3(1, 11, -10)).norm(), 1e-12);
  EXPECT_LT(angle_between(e.local[kKnee], Quat::Identity()), 1e-12);
  // Enabled, the same pose reaches the IK bone.
  const Evaluated on = run(s, local);
  EXPECT_LT((on.world.position[kAnkle] - Vec3(1, 4, -1)).norm(), 1e-3);
}

TEST(MmdEval, IkLoopScaleConverges) {
  const MmdSkeleton s = leg_skeleton();
  const Vec3 goal = Vec3(1.5, 2.5, 1.0);  // behind the hip line: the knee must swing round
  EvalOptions many;
  many.ik_loop_scale = 25;
  const Evaluated e = run(s, leg_pose(goal - s.bones[kLegIk].position), {}, many);
  EXPECT_LT((e.world.position[kAnkle] - goal).norm(), 1e-4);
  expect_hinge_knee(e.local[kKnee]);
}

TEST(MmdEval, IkOnTheDefaultSkeletonWithToeIk) {
  const MmdSkeleton& s = default_skeleton();
  std::vector<BonePose> local(s.bones.size());
  const int leg_ik = s.find("左足ＩＫ"), toe_ik = s.find("左つま先ＩＫ");
  const int ankle = s.find("左足首"), toe = s.find("左つま先");
  ASSERT_GE(leg_ik, 0);
  ASSERT_GE(toe_ik, 0);
  local[leg_ik].translation = Vec3(0.3, 2.0, -1.5);  // a raised, forward foot
  // The toe goal: the rest ankle->toe vector turned 0.3 rad about X (toe down), so it lies on
  // the sphere the toe can reach around the ankle.
  const Vec3 foot = s.bones[toe].position - s.bones[ankle].position;
  local[toe_ik].translation = rot(-0.3, Vec3::UnitX()) * foot - foot;
  const Evaluated e = run(s, local);
  EXPECT_LT((e.world.position[ankle] - e.world.position[leg_ik]).norm(), 1e-3);
  EXPECT_LT((e.world.position[toe] - e.world.position[toe_ik]).norm(), 1e-3);
  // The foot (ankle -> toe) now points along the turned vector.
  const Vec3 now = e.world.position[toe] - e.world.position[ankle];
  EXPECT_LT((now - rot(-0.3, Vec3::UnitX()) * foot).norm(), 2e-3);
  expect_hinge_knee(e.local[s.find("左ひざ")]);
  // The right leg, untouched, stays at rest.
  EXPECT_LT((e.world.position[s.find("右足首")] - s.bones[s.find("右足首")].position).norm(), 1e-9);
}

TEST(MmdEval, IkEulerLimitsOnABallJoint) {
  // One limited link (not a hinge): X in [-1, 1], Y in [-0.3, 0.3], Z in [-0.2, 0.2] rad.
  MmdSkeleton s;
  s.bones.push_back(make_bone("base", -1, Vec3(0, 5, 0)));
  s.bones.push_back(make_bone("tip", 0, Vec3(0, 0, 0)));
  s.bones.push_back(make_bone("IK", -1, Vec3(0, 0, 0)));
  IkChain c;
  c.target = 1;
  c.loops = 20;
  c.limit_angle = 1.0;
  IkLink l;
  l.bone = 0;
  l.limited = true;
  l.min = Vec3(-1, -0.3, -0.2);
  l.max = Vec3(1, 0.3, 0.2);
  c.links = {l};
  s.bones[2].ik = c;
  const Vec3 down(0, -5, 0);
  std::vector<BonePose> local(3);
  // Inside the limits: reached, the turn is the 0.5 rad about X.
  local[2].translation = Vec3(0, 5, 0) + rot(0.5, Vec3::UnitX()) * down;
  Evaluated e = run(s, local);
  EXPECT_LT((e.world.position[1] - e.world.position[2]).norm(), 1e-3);
  EXPECT_LT(angle_between(e.local[0], rot(0.5, Vec3::UnitX())), 1e-3);
  // Sideways 0.6 rad about Z: Z stops at its 0.2 limit, X and Y stay 0.
  local[2].translation = Vec3(0, 5, 0) + rot(0.6, Vec3::UnitZ()) * down;
  e = run(s, local);
  EXPECT_LT(angle_between(e.local[0], rot(0.2, Vec3::UnitZ())), 1e-6);
  EXPECT_LT((e.world.position[1] - (Vec3(0, 5, 0) + rot(0.2, Vec3::UnitZ()) * down)).norm(), 1e-5);
}

// ---- Bézier ------------------------------------------------------------------------------------

// Independent reference: sample the parametric curve densely and interpolate y at x = s.
double reference_weight(const formats::Bezier& c, double s) {
  constexpr int kN = 200000;
  static std::vector<double> xs(kN + 1), ys(kN + 1);
  const double x1 = c.x1 / 127.0, y1 = c.y1 / 127.0, x2 = c.x2 / 127.0, y2 = c.y2 / 127.0;
  for (int i = 0; i <= kN; ++i) {
    const double u = static_cast<double>(i) / kN, v = 1 - u;
    xs[i] = 3 * v * v * u * x1 + 3 * v * u * u * x2 + u * u * u;
    ys[i] = 3 * v * v * u * y1 + 3 * v * u * u * y2 + u * u * u;
  }
  const auto it = std::lower_bound(xs.begin(), xs.end(), s);
  if (it == xs.begin()) return ys.front();
  if (it == xs.end()) return ys.back();
  const std::size_t i = static_cast<std::size_t>(it - xs.begin());
  const double f = (s - xs[i - 1]) / (xs[i] - xs[i - 1]);
  return ys[i - 1] + f * (ys[i] - ys[i - 1]);
}

TEST(MmdEval, BezierLinearCurvesAreTheIdentity) {
  for (const formats::Bezier c : {formats::kLinearBezier, formats::Bezier{40, 40, 90, 90}}) {
    for (int i = 0; i <= 100; ++i) {
      const double s = i / 100.0;
      EXPECT_DOUBLE_EQ(bezier_weight(c, s), s);
    }
  }
  EXPECT_EQ(bezier_weight(formats::Bezier{64, 0, 64, 127}, -0.5), 0);
  EXPECT_EQ(bezier_weight(formats::Bezier{64, 0, 64, 127}, 1.5), 1);
}

TEST(MmdEval, BezierMatchesADenseSamplingOfTheCurve) {
  const formats::Bezier curves[] = {
      {64, 0, 64, 127}, {100, 10, 20, 117}, {0, 127, 127, 0}, {127, 0, 0, 127}, {10, 90, 30, 120}};
  for (const formats::Bezier& c : curves) {
    for (int i = 1; i < 50; ++i) {
      const double s = i / 50.0;
      EXPECT_NEAR(bezier_weight(c, s), reference_weight(c, s), 2e-6)
          << int(c.x1) << " " << int(c.y1) << " " << int(c.x2) << " " << int(c.y2) << " s=" << s;
    }
  }
}

// ---- VmdPlayer ---------------------------------------------------------------------------------

formats::BoneKey key(const std::string& name, std::uint32_t frame, Vec3 pos = Vec3::Zero(),
                     Quat q = Quat::Identity(),
                     std::array<formats::Bezier, 4> curves = {
                         formats::kLinearBezier, formats::kLinearBezier, formats::kLinearBezier,
                         formats::kLinearBezier}) {
  formats::BoneKey k;
  k.name = formats::text::to_field<15>(formats::text::utf8_to_cp932(name).bytes);
  k.frame = frame;
  k.position = {float(pos.x()), float(pos.y()), float(pos.z())};
  k.rotation = {float(q.x()), float(q.y()), float(q.z()), float(q.w())};
  k.interpolation = formats::BoneInterpolation::make(curves);
  return k;
}

formats::ShowIkKey ik_key(std::uint32_t frame,
                          std::initializer_list<std::pair<const char*, int>> states) {
  formats::ShowIkKey k;
  k.frame = frame;
  for (const auto& [name, on] : states) {
    formats::IkState st;
    st.name = formats::text::to_field<20>(formats::text::utf8_to_cp932(name).bytes);
    st.enabled = static_cast<std::uint8_t>(on);
    k.ik.push_back(st);
  }
  return k;
}

TEST(VmdPlayer, HandBuiltMotion) {
  const MmdSkeleton& s = default_skeleton();
  const formats::Bezier cx{64, 0, 64, 127}, cz{100, 10, 20, 117};
  formats::VmdMotion m;
  m.bones.push_back(key("センター", 30, Vec3(9, 9, 9)));  // replaced by the later duplicate
  m.bones.push_back(key("センター", 0));
  m.bones.push_back(key("左腕", 30, Vec3::Zero(), rot(kPi / 2, Vec3::UnitY())));
  m.bones.push_back(key("センター", 30, Vec3(3, 6, -3), Quat::Identity(),
                        {cx, formats::kLinearBezier, cz, formats::kLinearBezier}));
  m.bones.push_back(key("左腕", 0));
  m.bones.push_back(key("謎のボーン", 5));
  m.show_ik.push_back(ik_key(10, {{"左足ＩＫ", 0}}));
  m.show_ik.push_back(ik_key(0, {{"左足ＩＫ", 1}, {"右足ＩＫ", 1}}));
  m.show_ik.push_back(ik_key(20, {{"左足ＩＫ", 1}}));

  const VmdPlayer p(m, s);
  EXPECT_EQ(p.last_frame(), 30u);
  ASSERT_EQ(p.unmatched_bone_names().size(), 1u);
  EXPECT_EQ(p.unmatched_bone_names()[0], "謎のボーン");
  EXPECT_EQ(p.keyed_bone_count(), 2u);

  const int center = s.find("センター"), arm = s.find("左腕");
  const int lik = s.find("左足ＩＫ"), rik = s.find("右足ＩＫ");
  std::vector<BonePose> local;
  std::vector<std::uint8_t> ik;

  p.sample(15, local, ik);
  ASSERT_EQ(local.size(), s.bones.size());
  // Each channel by its own curve (X: cx, Y: linear, Z: cz), stored on the frame-30 key.
  EXPECT_NEAR(local[center].translation.x(), 3 * reference_weight(cx, 0.5), 1e-5);
  EXPECT_NEAR(local[center].translation.y(), 3.0, 1e-6);
  EXPECT_NEAR(local[center].translation.z(), -3 * reference_weight(cz, 0.5), 1e-5);
  EXPECT_LT(angle_between(local[arm].rotation, rot(kPi / 4, Vec3::UnitY())), 1e-6);
  EXPECT_LT(angle_between(local[s.find("頭")].rotation, Quat::Identity()), 1e-15);
  EXPECT_EQ(local[s.find("頭")].translation, Vec3::Zero());

  p.sample(7.5, local, ik);  // s = 0.25
  EXPECT_NEAR(local[center].translation.x(), 3 * reference_weight(cx, 0.25), 1e-5);
  EXPECT_NEAR(local[center].translation.y(), 1.5, 1e-6);

  p.sample(-5, local, ik);
  EXPECT_LT(local[center].translation.norm(), 1e-12);
  p.sample(40, local, ik);
  EXPECT_LT((local[center].translation - Vec3(3, 6, -3)).norm(), 1e-6);  // not (9,9,9)
  EXPECT_LT(angle_between(local[arm].rotation, rot(kPi / 2, Vec3::UnitY())), 1e-6);

  p.sample(9.99, local, ik);
  EXPECT_EQ(ik[lik], 1);
  p.sample(10, local, ik);
  EXPECT_EQ(ik[lik], 0);
  EXPECT_EQ(ik[rik], 1);
  p.sample(19.5, local, ik);
  EXPECT_EQ(ik[lik], 0);
  p.sample(20, local, ik);
  EXPECT_EQ(ik[lik], 1);
}

TEST(VmdPlayer, NamesMatchOnRawBytesCutTo15) {
  // Two bones whose CP932 names agree in their first 15 bytes (the cut splits a character).
  MmdSkeleton s;
  s.bones.push_back(make_bone("右腕捩れ補助ボーン1", -1, Vec3::Zero()));
  s.bones.push_back(make_bone("右腕捩れ補助ボーン2", -1, Vec3::Zero()));
  s.bones.push_back(make_bone("短い", -1, Vec3::Zero()));
  ASSERT_GT(s.bones[0].name_cp932.size(), 15u);
  formats::VmdMotion m;
  formats::BoneKey k = key("", 0, Vec3(1, 2, 3));
  k.name = formats::text::to_field<15>(s.bones[0].name_cp932);  // 15 bytes, no NUL
  m.bones.push_back(k);
  formats::BoneKey k2 = key("短い", 0, Vec3(4, 5, 6));
  k2.name.fill(0xFD);  // old-MMD padding after the NUL
  const std::string shortname = s.bones[2].name_cp932;
  std::copy(shortname.begin(), shortname.end(), k2.name.begin());
  k2.name[shortname.size()] = 0;
  m.bones.push_back(k2);
  const VmdPlayer p(m, s);
  EXPECT_TRUE(p.unmatched_bone_names().empty());
  EXPECT_EQ(p.ambiguous_bone_names().size(), 1u);
  std::vector<BonePose> local;
  std::vector<std::uint8_t> ik;
  p.sample(0, local, ik);
  EXPECT_LT((local[0].translation - Vec3(1, 2, 3)).norm(), 1e-6);  // the first bone
  EXPECT_EQ(local[1].translation, Vec3::Zero());
  EXPECT_LT((local[2].translation - Vec3(4, 5, 6)).norm(), 1e-6);
}

// ---- default skeleton
// ----------------------------------------------------------------------------

TEST(MmdSkeleton, DefaultSkeleton) {
  const MmdSkeleton& s = default_skeleton();
  double top = -1e9, bottom = 1e9;
  for (std::size_t i = 0; i < s.bones.size(); ++i) {
    top = std::max({top, s.bones[i].position.y(), s.tail_position(static_cast<int>(i)).y()});
    bottom = std::min(bottom, s.bones[i].position.y());
    EXPECT_EQ(s.bones[i].layer, 0);
    EXPECT_EQ(s.bones[i].name_cp932, formats::text::utf8_to_cp932(s.bones[i].name).bytes);
    if (i > 0) {
      EXPECT_GE(s.bones[i].parent, 0) << s.bones[i].name;
    }
    EXPECT_LT(s.bones[i].parent, static_cast<int>(i)) << "parents come first";
  }
  EXPECT_NEAR(top, 20.0, 1.0);
  EXPECT_NEAR(bottom, 0.0, 1e-12);
  EXPECT_EQ(s.find("全ての親"), 0);
  EXPECT_EQ(s.bones[0].parent, -1);
  EXPECT_EQ(s.bones[0].position, Vec3::Zero());
  for (const char* name :
       {"センター", "グルーブ", "腰",       "上半身",       "上半身2",     "首",
        "頭",       "両目",     "下半身",   "左肩",         "左腕",        "左ひじ",
        "左手首",   "右肩",     "右腕",     "右ひじ",       "右手首",      "左足",
        "左ひざ",   "左足首",   "左つま先", "右足",         "右ひざ",      "右足首",
        "右つま先", "左足ＩＫ", "右足ＩＫ", "左つま先ＩＫ", "右つま先ＩＫ"})
    EXPECT_GE(s.find(name), 0) << name;
  EXPECT_NEAR(s.bones[s.find("センター")].position.y(), 8.0, 1.0);
  EXPECT_EQ(s.bones[s.find("腰")].parent, s.find("グルーブ"));
  EXPECT_EQ(s.bones[s.find("グルーブ")].parent, s.find("センター"));
  EXPECT_EQ(s.bones[s.find("左足")].parent, s.find("下半身"));
  EXPECT_EQ(s.bones[s.find("左足ＩＫ")].parent, s.find("全ての親"));
  EXPECT_EQ(s.bones[s.find("左つま先ＩＫ")].parent, s.find("左足ＩＫ"));
  // Legs about half the height; the ankle about 1 unit up; toes forward (-Z) on the floor.
  const double leg = s.bones[s.find("左足")].position.y();
  EXPECT_NEAR(leg / top, 0.5, 0.05);
  EXPECT_NEAR(s.bones[s.find("左足首")].position.y(), 1.0, 0.3);
  EXPECT_LT(s.bones[s.find("左つま先")].position.z(), s.bones[s.find("左足首")].position.z());
  EXPECT_NEAR(s.bones[s.find("左つま先")].position.y(), 0.0, 1e-12);
  EXPECT_GT(s.bones[s.find("左足")].position.x(), 0);  // the model's left is +X
  // Every IK chain's bones exist.
  int chains = 0;
  for (const MmdBone& b : s.bones) {
    if (!b.ik) continue;
    ++chains;
    ASSERT_GE(b.ik->target, 0);
    ASSERT_LT(b.ik->target, static_cast<int>(s.bones.size()));
    ASSERT_FALSE(b.ik->links.empty());
    for (const IkLink& l : b.ik->links) {
      ASSERT_GE(l.bone, 0);
      ASSERT_LT(l.bone, static_cast<int>(s.bones.size()));
    }
  }
  EXPECT_EQ(chains, 4);
  const IkChain& leg_ik = *s.bones[s.find("左足ＩＫ")].ik;
  EXPECT_EQ(leg_ik.target, s.find("左足首"));
  EXPECT_EQ(leg_ik.loops, 40);
  EXPECT_DOUBLE_EQ(leg_ik.limit_angle, 2.0);
  ASSERT_EQ(leg_ik.links.size(), 2u);
  EXPECT_EQ(leg_ik.links[0].bone, s.find("左ひざ"));
  EXPECT_TRUE(leg_ik.links[0].limited);
  EXPECT_NEAR(leg_ik.links[0].min.x(), -kPi, 1e-12);
  EXPECT_NEAR(leg_ik.links[0].max.x(), -0.5 * kDeg, 1e-12);
  EXPECT_EQ(leg_ik.links[1].bone, s.find("左足"));
  const IkChain& toe_ik = *s.bones[s.find("左つま先ＩＫ")].ik;
  EXPECT_EQ(toe_ik.target, s.find("左つま先"));
  EXPECT_EQ(toe_ik.loops, 3);
  EXPECT_DOUBLE_EQ(toe_ik.limit_angle, 4.0);
  ASSERT_EQ(toe_ik.links.size(), 1u);
  EXPECT_EQ(toe_ik.links[0].bone, s.find("左足首"));
  // Upper arms 37 +- 3 deg below horizontal, both sides.
  for (const char* side : {"左", "右"}) {
    const Vec3 d = s.bones[s.find(std::string(side) + "ひじ")].position -
                   s.bones[s.find(std::string(side) + "腕")].position;
    const double below = std::atan2(-d.y(), std::hypot(d.x(), d.z())) / kDeg;
    EXPECT_NEAR(below, 37.0, 3.0) << side;
    EXPECT_EQ(s.bones[s.find(std::string(side) + "腕")].tail_bone,
              s.find(std::string(side) + "ひじ"));
  }
  EXPECT_GT(s.tail_position(s.find("頭")).y(), s.bones[s.find("頭")].position.y());
  EXPECT_EQ(s.tail_position(s.find("左つま先")), s.bones[s.find("左つま先")].position);
}

TEST(MmdSkeleton, FromPmxMapsEveryField) {
  using formats::PmxBone;
  formats::PmxModel m;
  m.name = "テスト";
  auto bone = [&](const char* name, int parent, formats::Vec3f pos, std::uint16_t flags) {
    PmxBone b;
    b.name = name;
    b.parent = parent;
    b.position = pos;
    b.flags = flags;
    m.bones.push_back(b);
    return &m.bones.back();
  };
  constexpr std::uint16_t kRot = PmxBone::kRotatable;
  bone("センター", -1, {0, 8, 0}, kRot | PmxBone::kMovable | PmxBone::kTailIsBone)->tail_bone = 1;
  bone("上半身", 0, {0, 11, 0}, kRot)->tail_offset = {0, 2, 0};
  PmxBone* b2 = bone("付与", 0, {1, 11, 0},
                     kRot | PmxBone::kInheritRotation | PmxBone::kInheritTranslation |
                         PmxBone::kLocalInherit | PmxBone::kAfterPhysics);
  b2->inherit_parent = 1;
  b2->inherit_ratio = 0.25f;
  b2->layer = 3;
  bone("壊れた付与", 0, {1, 11, 0}, kRot | PmxBone::kInheritRotation)->inherit_parent = 99;
  bone("軸", 1, {2, 11, 0}, kRot | PmxBone::kFixedAxis)->fixed_axis = {0, 0, 2};
  bone("零軸", 1, {2, 11, 0}, kRot | PmxBone::kFixedAxis)->fixed_axis = {0, 0, 0};
  PmxBone* ik = bone("IK", -1, {0, 1, 0}, kRot | PmxBone::kMovable | PmxBone::kIk);
  ik->ik.target = 4;
  ik->ik.loop_count = 7;
  ik->ik.limit_angle = 0.5f;
  formats::PmxIkLink l0;
  l0.bone = 1;
  l0.has_limit = 1;
  l0.limit_min = {0.1f, -0.2f, 0.3f};
  l0.limit_max = {-0.1f, 0.2f, 0.4f};  // min > max on X: the range counts
  formats::PmxIkLink l1;
  l1.bone = 42;  // out of range: dropped
  ik->ik.links = {l0, l1};
  bone("親が自分", 7, {0, 0, 0}, kRot);

  const MmdSkeleton s = skeleton_from_pmx(m);
  ASSERT_EQ(s.bones.size(), 8u);
  EXPECT_EQ(s.model_name, "テスト");
  EXPECT_EQ(s.bones[0].name_cp932, formats::text::utf8_to_cp932("センター").bytes);
  EXPECT_TRUE(s.bones[0].movable);
  EXPECT_TRUE(s.bones[0].rotatable);
  EXPECT_FALSE(s.bones[1].movable);
  EXPECT_EQ(s.bones[0].tail_bone, 1);
  EXPECT_EQ(s.tail_position(0), Vec3(0, 11, 0));
  EXPECT_EQ(s.bones[1].tail_bone, -1);
  EXPECT_EQ(s.tail_position(1), Vec3(0, 13, 0));
  EXPECT_EQ(s.bones[1].parent, 0);
  EXPECT_EQ(s.bones[2].inherit_parent, 1);
  EXPECT_DOUBLE_EQ(s.bones[2].inherit_ratio, 0.25);
  EXPECT_TRUE(s.bones[2].inherit_rotation && s.bones[2].inherit_translation &&
              s.bones[2].inherit_local);
  EXPECT_TRUE(s.bones[2].after_physics);
  EXPECT_EQ(s.bones[2].layer, 3);
  EXPECT_FALSE(s.bones[3].inherit_rotation);  // its inherit parent does not exist
  EXPECT_EQ(s.bones[3].inherit_parent, -1);
  ASSERT_TRUE(s.bones[4].fixed_axis.has_value());
  EXPECT_EQ(*s.bones[4].fixed_axis, Vec3(0, 0, 1));
  ASSERT_TRUE(s.bones[5].fixed_axis.has_value());
  EXPECT_EQ(*s.bones[5].fixed_axis, Vec3::Zero());
  ASSERT_TRUE(s.bones[6].ik.has_value());
  EXPECT_EQ(s.bones[6].ik->target, 4);
  EXPECT_EQ(s.bones[6].ik->loops, 7);
  EXPECT_DOUBLE_EQ(s.bones[6].ik->limit_angle, 0.5);
  ASSERT_EQ(s.bones[6].ik->links.size(), 1u);
  EXPECT_TRUE(s.bones[6].ik->links[0].limited);
  EXPECT_NEAR(s.bones[6].ik->links[0].min.x(), -0.1, 1e-7);
  EXPECT_NEAR(s.bones[6].ik->links[0].max.x(), 0.1, 1e-7);
  EXPECT_NEAR(s.bones[6].ik->links[0].max.z(), 0.4, 1e-7);
  EXPECT_EQ(s.bones[7].parent, -1);           // its own parent: made a root
  EXPECT_EQ(s.evaluation_order().back(), 2);  // after physics goes last
  // A zero fixed axis allows no rotation.
  std::vector<BonePose> local(8);
  local[5].rotation = rot(0.5, Vec3::UnitZ());
  EXPECT_LT(angle_between(run(s, local).local[5], Quat::Identity()), 1e-12);
}

TEST(MmdSkeleton, FromPmdBoneTypesAndKneeLimit) {
  formats::PmdModel m;
  m.name = "PMD";
  auto bone = [&](const char* name, int parent, formats::Vec3f pos, std::uint8_t type, int tail = 0,
                  std::uint16_t ik_parent = 0) {
    formats::PmdBone b;
    b.name = name;
    b.name_raw = formats::text::to_field<20>(formats::text::utf8_to_cp932(name).bytes, 0xFD);
    b.parent = parent < 0 ? formats::kPmdNoBone : static_cast<std::uint16_t>(parent);
    b.position = pos;
    b.type = type;
    b.tail = static_cast<std::uint16_t>(tail);
    b.ik_parent = ik_parent;
    m.bones.push_back(b);
  };
  bone("センター", -1, {0, 8, 0}, 1, 1);      // 0
  bone("左足", 0, {1, 10, 0}, 0, 2);          // 1
  bone("左ひざ", 1, {1, 5, 0}, 4, 3, 5);      // 2 (under IK)
  bone("左足首", 2, {1, 1, 0}, 6);            // 3 (IK target)
  bone("左腕捩", 0, {2, 15, 0}, 8, 6);        // 4 (twist: axis towards its tail 左ひじ)
  bone("左足ＩＫ", -1, {1, 1, 0}, 2);         // 5
  bone("左ひじ", 4, {4, 13, 0}, 0);           // 6
  bone("右目", 0, {-0.3f, 18, -1}, 5, 0, 8);  // 7 (rotation influenced by 両目)
  bone("両目", 0, {0, 18, -1}, 0);            // 8
  formats::PmdIk ik;
  ik.bone = 5;
  ik.target = 3;
  ik.iterations = 40;
  ik.limit = 0.5f;  // units of 4 radians: 2 rad
  ik.chain = {2, 1};
  m.iks.push_back(ik);

  const MmdSkeleton s = skeleton_from_pmd(m);
  ASSERT_EQ(s.bones.size(), 9u);
  EXPECT_EQ(s.bones[0].parent, -1);
  EXPECT_TRUE(s.bones[0].movable);
  EXPECT_FALSE(s.bones[1].movable);
  EXPECT_TRUE(s.bones[5].movable);
  EXPECT_EQ(s.bones[1].tail_bone, 2);
  EXPECT_EQ(s.bones[3].tail_bone, -1);  // tail 0: none by convention
  EXPECT_EQ(s.bones[2].name_cp932, formats::text::utf8_to_cp932("左ひざ").bytes);
  ASSERT_TRUE(s.bones[4].fixed_axis.has_value());
  EXPECT_LT((*s.bones[4].fixed_axis - Vec3(1, -1, 0).normalized()).norm(), 1e-7);
  EXPECT_TRUE(s.bones[7].inherit_rotation);
  EXPECT_EQ(s.bones[7].inherit_parent, 8);
  EXPECT_DOUBLE_EQ(s.bones[7].inherit_ratio, 1.0);
  ASSERT_TRUE(s.bones[5].ik.has_value());
  const IkChain& c = *s.bones[5].ik;
  EXPECT_EQ(c.target, 3);
  EXPECT_EQ(c.loops, 40);
  EXPECT_DOUBLE_EQ(c.limit_angle, 2.0);
  ASSERT_EQ(c.links.size(), 2u);
  EXPECT_EQ(c.links[0].bone, 2);
  EXPECT_TRUE(c.links[0].limited);  // MMD's implicit knee hinge
  EXPECT_NEAR(c.links[0].min.x(), -kPi, 1e-12);
  EXPECT_NEAR(c.links[0].max.x(), -0.5 * kDeg, 1e-12);
  EXPECT_EQ(c.links[0].min.y(), 0);
  EXPECT_EQ(c.links[0].max.z(), 0);
  EXPECT_FALSE(c.links[1].limited);
  // The chain solves: 左足ＩＫ raised 3 and forward 1.
  std::vector<BonePose> local(s.bones.size());
  local[5].translation = Vec3(0, 3, -1);
  const Evaluated e = run(s, local);
  EXPECT_LT((e.world.position[3] - Vec3(1, 4, -1)).norm(), 1e-3);
  expect_hinge_knee(e.local[2]);
}

// ---- real files --------------------------------------------------------------------------------

formats::PmxModel load_pmx(const std::filesystem::path& path) {
  const std::vector<std::uint8_t> bytes = test::slurp(path);
  formats::Warnings w;
  auto r = formats::read_pmx(bytes, w);
  EXPECT_TRUE(r.ok());
  return r.ok() ? std::move(r).value() : formats::PmxModel{};
}

formats::VmdMotion load_vmd(const std::filesystem::path& path) {
  const std::vector<std::uint8_t> bytes = test::slurp(path);
  formats::Warnings w;
  auto r = formats::read_vmd(bytes, w);
  EXPECT_TRUE(r.ok());
  return r.ok() ? std::move(r).value() : formats::VmdMotion{};
}

TEST(MmdSkeleton, RealMikuPmx) {
  ODORU_REAL_FILE(path, "mmd/MMD-Blender__blender_mmd_tools__hatsune_miku.pmx");
  const MmdSkeleton s = skeleton_from_pmx(load_pmx(path));
  ASSERT_EQ(s.bones.size(), 122u);
  const int ik = s.find("左足ＩＫ");
  ASSERT_GE(ik, 0);
  ASSERT_TRUE(s.bones[ik].ik.has_value());
  const IkChain& c = *s.bones[ik].ik;
  EXPECT_EQ(c.target, s.find("左足首"));
  EXPECT_EQ(c.loops, 40);
  EXPECT_NEAR(c.limit_angle, 2.0, 1e-6);
  ASSERT_EQ(c.links.size(), 2u);
  EXPECT_EQ(c.links[0].bone, s.find("左ひざ"));
  EXPECT_TRUE(c.links[0].limited);
  EXPECT_LT(c.links[0].max.x(), 0);  // bends backwards only
  EXPECT_EQ(c.links[0].min.y(), 0);
  EXPECT_EQ(c.links[0].max.z(), 0);
  EXPECT_EQ(c.links[1].bone, s.find("左足"));
  EXPECT_FALSE(c.links[1].limited);
  EXPECT_EQ(s.bones[s.find("センター")].parent, -1);
  EXPECT_TRUE(s.bones[s.find("センター")].movable);
  EXPECT_EQ(s.bones[s.find("左足")].name_cp932, formats::text::utf8_to_cp932("左足").bytes);
  // Its IK solves on the model's own loop count for a reachable foot.
  std::vector<BonePose> local(s.bones.size());
  local[ik].translation = Vec3(0.5, 2.0, -1.0);
  MmdEvaluator e(s);
  WorldPose w;
  e.evaluate(local, {}, w);
  EXPECT_LT((w.position[c.target] - w.position[ik]).norm(), 1e-3);
}

TEST(MmdSkeleton, RealSampleModelInheritAndOrder) {
  ODORU_REAL_FILE(path, "mmd/miu200521358__mlib_go__sample_model.pmx");
  const MmdSkeleton s = skeleton_from_pmx(load_pmx(path));
  ASSERT_EQ(s.bones.size(), 160u);
  const int cancel = s.find("腰キャンセル左");
  ASSERT_GE(cancel, 0);
  EXPECT_TRUE(s.bones[cancel].inherit_rotation);
  EXPECT_EQ(s.bones[cancel].inherit_parent, s.find("腰"));
  EXPECT_DOUBLE_EQ(s.bones[cancel].inherit_ratio, -1.0);
  const int leg_d = s.find("左足D");
  ASSERT_GE(leg_d, 0);
  EXPECT_TRUE(s.bones[leg_d].inherit_rotation);
  EXPECT_EQ(s.bones[leg_d].inherit_parent, s.find("左足"));
  EXPECT_DOUBLE_EQ(s.bones[leg_d].inherit_ratio, 1.0);
  EXPECT_EQ(s.bones[leg_d].layer, 1);
  const std::vector<int> order = s.evaluation_order();
  auto at = [&](const char* name) {
    return std::find(order.begin(), order.end(), s.find(name)) - order.begin();
  };
  for (const char* d : {"左足D", "左ひざD", "左足首D", "右足D", "右ひざD", "右足首D"})
    EXPECT_GT(at(d), at("左足ＩＫ")) << d;
  EXPECT_GT(at("左足D"), at("右つま先ＩＫ"));
  int fixed = 0;
  for (const MmdBone& b : s.bones) fixed += b.fixed_axis.has_value();
  EXPECT_GE(fixed, 4);  // 腕捩, 手捩 on both sides
  const int twist = s.find("左腕捩");
  ASSERT_GE(twist, 0);
  ASSERT_TRUE(s.bones[twist].fixed_axis.has_value());
  EXPECT_NEAR(s.bones[twist].fixed_axis->norm(), 1.0, 1e-12);
}

TEST(MmdSkeleton, RealGlassesPmd) {
  ODORU_REAL_FILE(path, "mmd/mmdagent-ex__example__glasses.pmd");
  const std::vector<std::uint8_t> bytes = test::slurp(path);
  formats::Warnings w;
  auto r = formats::read_pmd(bytes, w);
  ASSERT_TRUE(r.ok());
  const MmdSkeleton s = skeleton_from_pmd(r.value());
  ASSERT_EQ(s.bones.size(), 17u);
  EXPECT_EQ(s.bones[0].name, "全ての親");
  EXPECT_EQ(s.bones[0].parent, -1);
  EXPECT_EQ(s.bones[0].name_cp932, formats::text::utf8_to_cp932("全ての親").bytes);
  EXPECT_EQ(s.bones[3].name, "センター");
  EXPECT_EQ(s.bones[3].parent, 2);
  EXPECT_TRUE(s.bones[3].movable);
  // 回転連動 (type 9): 左蝶番 follows 両蝶番 with +100 %, 右蝶番 with -100 %.
  const int both = s.find("両蝶番"), left = s.find("左蝶番"), right = s.find("右蝶番");
  ASSERT_GE(both, 0);
  EXPECT_TRUE(s.bones[left].inherit_rotation);
  EXPECT_EQ(s.bones[left].inherit_parent, both);
  EXPECT_DOUBLE_EQ(s.bones[left].inherit_ratio, 1.0);
  EXPECT_EQ(s.bones[right].inherit_parent, both);
  EXPECT_DOUBLE_EQ(s.bones[right].inherit_ratio, -1.0);
  for (const MmdBone& b : s.bones) EXPECT_FALSE(b.ik.has_value());
  // Turning 両蝶番 turns the hinges: left the same way, right the opposite way.
  std::vector<BonePose> local(s.bones.size());
  local[both].rotation = rot(0.3, Vec3::UnitY());
  MmdEvaluator e(s);
  WorldPose pose;
  e.evaluate(local, {}, pose);
  const Quat parent_l = pose.rotation[s.bones[left].parent];
  const Quat parent_r = pose.rotation[s.bones[right].parent];
  EXPECT_LT(angle_between(parent_l.conjugate() * pose.rotation[left], rot(0.3, Vec3::UnitY())),
            1e-9);
  EXPECT_LT(angle_between(parent_r.conjugate() * pose.rotation[right], rot(-0.3, Vec3::UnitY())),
            1e-9);
}

TEST(VmdPlayer, RealWalkOnTheSampleModel) {
  ODORU_REAL_FILE(model_path, "mmd/miu200521358__mlib_go__sample_model.pmx");
  ODORU_REAL_FILE(motion_path, "mmd/mmdagent-ex__example__walk.vmd");
  const MmdSkeleton s = skeleton_from_pmx(load_pmx(model_path));
  const formats::VmdMotion m = load_vmd(motion_path);
  const VmdPlayer p(m, s);
  std::printf(
      "walk.vmd on the sample model: %zu key names unmatched, %zu bones keyed, last frame %u\n",
      p.unmatched_bone_names().size(), p.keyed_bone_count(), p.last_frame());
  EXPECT_EQ(p.last_frame(), 96u);
  EXPECT_GT(p.keyed_bone_count(), 20u);
  MmdEvaluator e(s);
  std::vector<BonePose> local;
  std::vector<std::uint8_t> ik;
  WorldPose w, converged;
  EvalOptions many;
  many.ik_loop_scale = 25;
  // The walk was made for a longer-legged model ('ジェネ'): on this model the 足ＩＫ goal is
  // out of reach on part of the cycle (frame 0: 9.974 units from the hip, the leg reaches 9.598;
  // three.js r171's own CCD at 4000 iterations leaves the same 0.376-unit gap). Near full
  // stretch CCD straightens a keyed knee slowly, so the model's own 40 loops leave up to ~0.2
  // units there, as three's CCD does (checked below). Converged (loops x 25): where the goal is
  // within reach the ankle lands on it; beyond reach the leg is as long as it can be and points
  // at it.
  int reached = 0, stretched = 0;
  double worst_default = 0;
  for (const char* side : {"左", "右"}) {
    const std::string lr = side;
    const int leg_ik = s.find(lr + "足ＩＫ"), ankle = s.find(lr + "足首"),
              ankle_d = s.find(lr + "足首D");
    const int hip = s.find(lr + "足"), knee = s.find(lr + "ひざ");
    ASSERT_GE(leg_ik, 0);
    ASSERT_GE(ankle, 0);
    ASSERT_GE(ankle_d, 0);
    // The leg's longest reach with the knee a hinge about X inside its limits: the thigh u and
    // shin v (rest vectors; the leg turns rigidly with the hip) and the best knee angle, found by
    // a dense scan (this model's thigh is not perpendicular to the knee axis and its rest knee
    // is bent, so neither "u + v fully stretched" nor "knee at its limit" is the answer).
    const Vec3 u = s.bones[knee].position - s.bones[hip].position;
    const Vec3 v = s.bones[ankle].position - s.bones[knee].position;
    const IkLink& knee_link = s.bones[leg_ik].ik->links[0];
    double leg = 0;
    for (int i = 0; i <= 100000; ++i) {
      const double phi = knee_link.min.x() + (knee_link.max.x() - knee_link.min.x()) * i / 100000.0;
      leg = std::max(leg, (u + rot(phi, Vec3::UnitX()) * v).norm());
    }
    std::printf("%s leg: thigh %.4f + shin %.4f, longest reach %.4f\n", side, u.norm(), v.norm(),
                leg);
    for (double f = 0; f <= 96; f += 0.5) {
      p.sample(f, local, ik);
      ASSERT_EQ(ik[leg_ik], 1);
      e.evaluate(local, ik, w);
      worst_default = std::max(worst_default, (w.position[ankle] - w.position[leg_ik]).norm());
      // 足首D follows 足首 after the IK (D bones: layer 1, inherit 1.0).
      EXPECT_LT((w.position[ankle_d] - w.position[ankle]).norm(), 1e-6) << lr << " frame " << f;
      EXPECT_LT(angle_between(w.rotation[ankle_d], w.rotation[ankle]), 1e-6)
          << lr << " frame " << f;
      expect_hinge_knee(e.last_local_rotations()[knee]);

      e.evaluate(local, ik, converged, many);
      const Vec3 goal = converged.position[leg_ik];
      const Vec3 hip_at = converged.position[hip];
      const double d = (goal - hip_at).norm();
      if (d < leg - 0.05) {
        ++reached;
        EXPECT_LT((converged.position[ankle] - goal).norm(), 1e-3) << lr << " frame " << f;
      } else if (d > leg) {
        ++stretched;
        EXPECT_NEAR((converged.position[ankle] - hip_at).norm(), leg, 2e-4) << lr << " frame " << f;
        const Vec3 to_ankle = (converged.position[ankle] - hip_at).normalized();
        EXPECT_LT((to_ankle - (goal - hip_at).normalized()).norm(), 1e-4) << lr << " frame " << f;
      }
      expect_hinge_knee(e.last_local_rotations()[knee]);
      EXPECT_LT((converged.position[ankle_d] - converged.position[ankle]).norm(), 1e-6);
    }
  }
  std::printf(
      "walk.vmd: %d foot samples within reach (ankle on the IK bone), %d beyond reach; "
      "worst gap with the model's own loops %.4f units\n",
      reached, stretched, worst_default);
  EXPECT_GT(reached, 100);
  EXPECT_GT(stretched, 20);
  // With the model's 40 loops the remaining gap is about three.js r171's CCD's (play.mjs
  // --bezier-own-rows, its default iterations = the model's loop count), never clearly worse.
  const std::pair<double, double> three_gap[] = {{10, 0.17586}, {11, 0.04842}, {12, 0.00551},
                                                 {20, 0.00502}, {21, 0.18185}, {22, 0.06037},
                                                 {29, 0.08341}};
  for (const auto& [f, gap] : three_gap) {
    p.sample(f, local, ik);
    e.evaluate(local, ik, w);
    const double ours = (w.position[s.find("左足首")] - w.position[s.find("左足ＩＫ")]).norm();
    std::printf("  frame %2.0f: gap %.5f (three.js %.5f)\n", f, ours, gap);
    EXPECT_LT(ours, 1.1 * gap + 0.002) << "frame " << f;
  }
  // Frame 16 by three.js r171 (play.mjs --ik-iterations 4000 --bezier-own-rows): 左ひざ at
  // (0.889514, 7.166005, -1.496219), 左足ＩＫ at (0.809363, 3.508683, 2.200101) (three leaves
  // the ankle 2e-4 short of it).
  p.sample(16, local, ik);
  e.evaluate(local, ik, w);
  EXPECT_LT((w.position[s.find("左足ＩＫ")] - Vec3(0.809363, 3.508683, 2.200101)).norm(), 1e-4);
  EXPECT_LT((w.position[s.find("左ひざ")] - Vec3(0.889514, 7.166005, -1.496219)).norm(), 5e-4);
}

}  // namespace
}  // namespace odoru::retarget
