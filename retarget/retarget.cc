#include "retarget/retarget.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <numbers>
#include <utility>

#include "formats/text.h"
#include "retarget/bone_map.h"
#include "retarget/mmd_eval.h"
#include "retarget/parallel.h"
#include "retarget/planting.h"

namespace odoru::retarget {
namespace {

constexpr double kEps = 1e-9;
constexpr double kKneeMax = -0.5 * std::numbers::pi / 180;  // MMD's knee limit, radians
constexpr double kPi = std::numbers::pi;

// Rotation taking the orthonormal frame built from (u, v) onto the one built from (a, b):
// maps u onto a exactly and v into the plane of a and b.
Quat frame_align(const Vec3& u, const Vec3& v, const Vec3& a, const Vec3& b) {
  auto frame = [](const Vec3& x, const Vec3& y) {
    Eigen::Matrix3d m;
    const Vec3 e1 = x.normalized();
    const Vec3 e2 = (y - y.dot(e1) * e1).normalized();
    m.col(0) = e1;
    m.col(1) = e2;
    m.col(2) = e1.cross(e2);
    return m;
  };
  const Eigen::Matrix3d r = frame(a, b) * frame(u, v).transpose();
  return Quat(r).normalized();
}

bool degenerate(const Vec3& v) { return v.squaredNorm() < 1e-12; }

// The smallest rotation taking direction `from` onto `to` applied after `r`.
Quat swing_to(const Quat& r, const Vec3& rest_dir, const Vec3& want) {
  const Vec3 now = r * rest_dir;
  if (degenerate(now) || degenerate(want)) return r;
  return (Quat::FromTwoVectors(now, want) * r).normalized();
}


Vec3 end_point(const Skeleton& s, const WorldFrame& w, int joint, int end) {
  if (end >= 0) return w.position[end];
  const Joint& j = s.joints[joint];
  if (j.end_site) return w.position[joint] + w.rotation[joint] * dir_to_mmd(*j.end_site);
  for (std::size_t c = 0; c < s.joints.size(); ++c)
    if (s.joints[c].parent == joint) return w.position[c];
  return w.position[joint];
}

struct Segment {  // a generic mapped bone
  int target = -1, target_end = -1;  // target_end -1: tail
  int source = -1, source_end = -1;  // source_end -1: End Site / first child
  Vec3 rest_dir = Vec3::Zero();      // target, MMD axes
  Quat align = Quat::Identity();     // target rest direction -> source rest direction
  // Feet: follow the source's rotation from its rest pose, aligned by heading only, so a flat
  // source foot is a flat model foot whatever the two feet's rest pitch (matching the ankle->toe
  // direction instead would lift the model's toes or sink its heels).
  bool rest_delta = false;
};

struct SpineBone {
  int target = -1;
  double from = 0, to = 1;  // fractions of the source chain's rest length
  int twist_joint = -1;     // source joint whose rotation gives the twist
  Vec3 rest_dir = Vec3::Zero();
  Quat align = Quat::Identity();
};

struct Leg {
  int thigh = -1, knee = -1, ankle = -1;      // target
  int s_thigh = -1, s_knee = -1, s_ankle = -1; // source
  int s_toe = -1;                               // source toes joint, -1 without
  Vec3 u1, u2;                                  // target rest thigh / shin directions
  double thigh_length = 0, shin_length = 0;     // target, MMD units
  double model_ankle_height = 0;   // rest ankle over the rest toe, MMD units
  int foot_segment = -1;           // index into the segments of the ankle -> toe bone
  // Planting aims the foot at the source's toe only where the two feet's rest pitches are within
  // 45 degrees: a broken source foot (a toe far below its ankle) would stand the model on tiptoe.
  bool aim_toe = false;
  double source_ankle_height = 0;  // standing ankle over the source's floor, metres (measure_ground)
  double leg_scale = 1;            // model thigh + shin over the source's: MMD units per source metre
  Quat align_thigh = Quat::Identity();
};

// Knee angle theta (about X; negative bends, MMD stops it at -0.5 degrees) that makes
// u1 . Rx(theta) u2 = c; the least bent solution when two exist, the limit when none does.
double hinge_angle(const Vec3& u1, const Vec3& u2, double c) {
  const double A = u1.x() * u2.x();
  const double B = u1.y() * u2.y() + u1.z() * u2.z();
  const double C = u1.z() * u2.y() - u1.y() * u2.z();
  const double rr = std::hypot(B, C);
  if (rr < kEps) return kKneeMax;
  const double phase = std::atan2(C, B);
  const double alpha = std::acos(std::clamp((c - A) / rr, -1.0, 1.0));
  auto wrap = [](double x) { return std::remainder(x, 2 * kPi); };
  const double t1 = wrap(phase + alpha), t2 = wrap(phase - alpha);
  const bool ok1 = t1 <= kKneeMax, ok2 = t2 <= kKneeMax;
  if (ok1 && ok2) return std::max(t1, t2);
  if (ok1) return t1;
  if (ok2) return t2;
  // Out of range (wanting the knee straighter than MMD allows, or folded past itself): the end
  // of the range nearest to a solution.
  const double to_straight = std::min(std::abs(wrap(t1 - kKneeMax)), std::abs(wrap(t2 - kKneeMax)));
  const double to_folded = std::min(std::abs(wrap(t1 + kPi)), std::abs(wrap(t2 + kPi)));
  return to_straight <= to_folded ? kKneeMax : -kPi;
}

struct LegPose {
  Quat thigh;  // world
  Quat knee;   // world
};

// The knee angle theta (about X, within MMD's range) whose shin Rx(theta) u2 comes closest to
// the direction `want` (both in the thigh's frame): maximises want . Rx(theta) u2.
double best_hinge_angle(const Vec3& u2, const Vec3& want) {
  // want . Rx(t) u2 = want.x u2.x + B cos t + C sin t
  const double B = want.y() * u2.y() + want.z() * u2.z();
  const double C = want.z() * u2.y() - want.y() * u2.z();
  if (std::hypot(B, C) < kEps) return kKneeMax;
  const double t = std::atan2(C, B);
  if (t <= kKneeMax) return t;
  // Past the straight limit: the nearer end of the range (the objective is unimodal on the circle).
  auto score = [&](double x) { return B * std::cos(x) + C * std::sin(x); };
  return score(kKneeMax) >= score(-kPi) ? kKneeMax : -kPi;
}

// The turn about the source's thigh direction `a` (radians, in (-pi, pi]) that takes the
// thigh's own twist (the source thigh's rotation, `source_twist`) to the one putting the knee's
// hinge plane on the source's bend plane (thigh a, shin b), and how much that plane is worth
// trusting at this frame alone: 0 up to a 1-degree bend, 1 from 6 degrees (on a straighter leg
// the plane is noise). `sideways` (--feet follow): a plane up to a quarter turn from the thigh's
// own facing is trusted as much as one straight ahead (see the end).
struct KneeTwist {
  double angle = 0;   // radians about a
  double weight = 0;  // 0..1
};
KneeTwist bend_plane_twist(const Leg& leg, const Vec3& a, const Vec3& b, const Quat& source_twist,
                           bool sideways) {
  const double want_bend = std::atan2(a.cross(b).norm(), a.dot(b));  // radians
  const double wgt = std::clamp((want_bend - 0.0175) / 0.0875, 0.0, 1.0);
  if (wgt <= 0) return {};
  const Quat own = swing_to(source_twist, leg.u1, a);
  // The hinge's own plane, on the side a bend swings the shin to (the thigh's direction turned
  // about the hinge axis as a 29-degree bend would turn it), not the plane of the model's rest
  // thigh and shin: a rest kink across the hinge (hatsune_miku's 3.96 deg, 0.41 of it about the
  // hinge axis) makes that plane lie sideways on a straight leg, and matching it turned the thigh
  // as far as the knee pointed 60-130 deg off the source's bend (Bandai's walk: the knee 39-44
  // deg off the hips at p99, turning 27 deg a frame; 8-15 and 5-8 since). The kink then stays
  // the model's own, as the legs' bounds allow ((kink + 0.5) / 2).
  const Vec3 bend_side = Quat(Eigen::AngleAxisd(-0.5, Vec3::UnitX())) * leg.u1;
  const Quat turn = (frame_align(leg.u1, bend_side, a, b) * own.conjugate()).normalized();  // about a
  double angle = 2 * std::atan2(turn.vec().dot(a), turn.w());
  if (angle > kPi) angle -= 2 * kPi;
  if (angle <= -kPi) angle += 2 * kPi;
  // A turn past a quarter would face the knee away from where the thigh faces: the source bends
  // backwards (hyper-extends: Perfume's left leg up to 17 degrees for seconds, Xia's right at
  // heel strike), which the hinge cannot; matching it turned the whole leg round (the knee
  // facing backwards, 552 of Perfume's 975 frames). Such a plane is not trusted at all, and the
  // trust fades towards a quarter turn (cos), so the knee keeps the thigh's own facing there.
  // In follow mode (leg directions as close as the hinge allows) a plane up to a quarter turn
  // sideways is followed in full, the trust fading only from 90 to 115 degrees: Xia's knees bend
  // 3-3.8 degrees towards the side (83-89 degrees off the hips' front) across hatsune_miku's rest
  // kink, and with the knee kept ahead thigh+shin stayed (kink + sideways bend) / 2 off, p99
  // 3.36 / 3.68 degrees against the bound's 3.23; followed, 3.04 / 3.06, the knee facing 62
  // degrees off the hips at p99 there (CMU's deep bends: 88) and turning up to 39 degrees a frame
  // on a leg bent 3 degrees. Fading from 60 or 45 degrees instead: 3.17 / 3.39, 3.23 / 3.47.
  if (sideways) {
    constexpr double kFull = kPi / 2, kNone = 2.0;  // radians off the thigh's own facing
    return {angle, wgt * std::clamp((kNone - std::abs(angle)) / (kNone - kFull), 0.0, 1.0)};
  }
  return {angle, wgt * std::max(0.0, std::cos(angle))};
}

// Thigh and shin of the model along the source's thigh and shin (unit a, b), with the knee a
// pure hinge about X (the only knee MMD's IK keeps):
// 1. the thigh along a, its twist the source thigh's own turned by `twist` (radians about a:
//    plan_knee_twist's, which puts the knee's hinge plane on the source's bend plane where the
//    source's knee is bent);
// 2. the knee angle that brings the shin closest to b (exact when the model can make the
//    source's bend; MMD stops the knee at -0.5 degrees, and real models' rest knees are kinked,
//    so a straight or hyper-extended source leg is out of reach);
// 3. the whole leg swung so its hip->ankle line is l1 a + l2 b, the source's directions on the
//    model's lengths: that changes nothing when step 2 was exact and otherwise shares what is
//    left between thigh and shin instead of leaving it all on the shin.
LegPose solve_leg(const Leg& leg, const Vec3& a, const Vec3& b, const Quat& source_twist, double twist) {
  Quat thigh = swing_to(source_twist, leg.u1, a);
  if (twist != 0) thigh = (Quat(Eigen::AngleAxisd(twist, a)) * thigh).normalized();
  const double theta = best_hinge_angle(leg.u2, thigh.conjugate() * b);
  const Quat knee_local(Eigen::AngleAxisd(theta, Vec3::UnitX()));
  const Vec3 reach_model = leg.thigh_length * leg.u1 + leg.shin_length * (knee_local * leg.u2);
  thigh = swing_to(thigh, reach_model, leg.thigh_length * a + leg.shin_length * b);
  return {thigh, (thigh * knee_local).normalized()};
}

// The same leg with its ankle put on `goal` (as near as the leg reaches): the knee angle from
// the distance, the knee in the plane of `thigh_dir` (the direction solve's thigh), the twist of
// `direction` (that solve's result) where the plane is undefined.
LegPose place_leg(const Leg& leg, const Vec3& hip, const Vec3& goal, const LegPose& direction) {
  const double l1 = leg.thigh_length, l2 = leg.shin_length;
  const Vec3 reach = goal - hip;
  const double d = std::clamp(reach.norm(), std::abs(l1 - l2) + 1e-9, l1 + l2);
  const double theta = hinge_angle(leg.u1, leg.u2, (d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2));
  const Quat knee_local(Eigen::AngleAxisd(theta, Vec3::UnitX()));
  const Vec3 reach_model = l1 * leg.u1 + l2 * (knee_local * leg.u2);
  const Vec3 thigh_dir = direction.thigh * leg.u1;
  Quat thigh = swing_to(direction.thigh, reach_model, reach);
  const double plane = reach.normalized().cross(thigh_dir).norm();
  if (plane > 1e-4) {
    double wgt = std::clamp((plane - 0.01) / 0.05, 0.0, 1.0);
    // Only as far as the model's own thigh stands off its hip-ankle line in the hinge's plane
    // (the squared cosine): a rest kink across the hinge (hatsune_miku's 3.96 deg, 0.41 of it
    // about the hinge axis) puts a straight leg's thigh off that line sideways, and aligning that
    // with the source's bend turned the thigh up to 62 deg in a frame as the leg straightened at
    // a heel strike (Bandai's walk: the knee's turn per frame p99 50-55 deg, 26-27 since).
    const Vec3 rm = reach_model.normalized();
    const Vec3 off = leg.u1 - leg.u1.dot(rm) * rm;
    const double n2 = off.squaredNorm();
    if (n2 > 1e-12) wgt *= (off.y() * off.y() + off.z() * off.z()) / n2;
    thigh = thigh.slerp(wgt, frame_align(reach_model, leg.u1, reach, thigh_dir)).normalized();
  }
  return {thigh, (thigh * knee_local).normalized()};
}

// A point on the source spine polyline at a fraction of its rest length.
Vec3 polyline_point(const std::vector<Vec3>& points, const std::vector<double>& fractions,
                    double t) {
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    if (t <= fractions[i + 1] || i + 2 == points.size()) {
      const double span = fractions[i + 1] - fractions[i];
      const double a = span > kEps ? std::clamp((t - fractions[i]) / span, 0.0, 1.0) : 0.0;
      return (1 - a) * points[i] + a * points[i + 1];
    }
  }
  return points.empty() ? Vec3::Zero() : points.back();
}

std::vector<double> rest_fractions(const std::vector<Vec3>& points) {
  std::vector<double> f(points.size(), 0.0);
  for (std::size_t i = 1; i < points.size(); ++i) f[i] = f[i - 1] + (points[i] - points[i - 1]).norm();
  const double total = f.empty() ? 0 : f.back();
  for (double& x : f) x = total > kEps ? x / total : 0;
  return f;
}

bool is_ancestor(const MmdSkeleton& t, int ancestor, int bone) {
  for (int b = bone; b >= 0; b = t.bones[b].parent)
    if (b == ancestor) return true;
  return false;
}

std::vector<int> parent_first_order(const MmdSkeleton& t) {
  std::vector<int> depth(t.bones.size(), 0);
  for (std::size_t b = 0; b < t.bones.size(); ++b) {
    int d = 0;
    for (int p = t.bones[b].parent; p >= 0 && d <= static_cast<int>(t.bones.size()); p = t.bones[p].parent) ++d;
    depth[b] = d;
  }
  std::vector<int> order(t.bones.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return depth[a] < depth[b]; });
  return order;
}

}  // namespace

namespace {

// The bones key_ik_bones poses: the IK bones and every bone they hang from (an IK bone's position
// depends on nothing else). Per model bone its column in the `effective` rotations it reads, -1
// for the others; `count` columns. A 5-minute dance's effective rotations of every bone were
// 34 MB of the conversion's peak; of these (hatsune_miku: the 7 IK bones and 1 parent), 2.2 MB.
struct IkAncestry {
  std::vector<int> column;
  std::size_t count = 0;
};
IkAncestry ik_ancestry(const MmdSkeleton& tgt, const std::vector<int>& ik_bones) {
  const std::size_t nb = tgt.bones.size();
  IkAncestry a;
  a.column.assign(nb, -1);
  std::vector<std::uint8_t> needed(nb, 0);
  for (int b : ik_bones)
    for (int q = b, steps = 0; q >= 0 && q < static_cast<int>(nb) && steps <= static_cast<int>(nb);
         q = tgt.bones[q].parent, ++steps)
      needed[q] = 1;
  for (std::size_t b = 0; b < nb; ++b)
    if (needed[b]) a.column[b] = static_cast<int>(a.count++);
  return a;
}

// Keys every IK bone so that it sits on its chain target's FK position at every frame: goals[k]
// holds the world positions for ik_bones[k]. `effective` is the local rotation after inherit,
// frames x ancestry.count, of the bones of `ancestry` (the IK bones and what they hang from,
// the only bones whose poses an IK bone's key depends on); IK bones are moved parents first
// (つま先ＩＫ hangs from 足ＩＫ).
void key_ik_bones(const MmdSkeleton& tgt, const std::vector<int>& order, const IkAncestry& ancestry,
                  const std::vector<Quat>& effective, const std::vector<int>& ik_bones,
                  const std::vector<std::vector<Vec3>>& goals, MmdTrack& track, std::size_t workers) {
  const std::size_t nb = tgt.bones.size();
  const std::size_t nc = ancestry.count;
  std::vector<int> goal_of(nb, -1);
  for (std::size_t k = 0; k < ik_bones.size(); ++k) goal_of[ik_bones[k]] = static_cast<int>(k);
  std::vector<int> posed;  // `order` restricted to the ancestry, parents first still
  for (int b : order)
    if (ancestry.column[b] >= 0) posed.push_back(b);
  detail::parallel_blocks(track.frames, workers, 64, [&](std::size_t first, std::size_t last, std::size_t) {
    std::vector<Quat> world_rot(nb);
    std::vector<Vec3> world_pos(nb);
    for (std::size_t f = first; f < last; ++f) {
      for (int b : posed) {
        const MmdBone& bone = tgt.bones[b];
        const int p = bone.parent;
        const Quat parent_rot = p >= 0 ? world_rot[p] : Quat::Identity();
        const Vec3 parent_pos = p >= 0 ? world_pos[p] : Vec3::Zero();
        const Vec3 rest_rel = bone.position - (p >= 0 ? tgt.bones[p].position : Vec3::Zero());
        world_rot[b] = parent_rot * effective[f * nc + ancestry.column[b]];
        if (goal_of[b] >= 0) {
          const Vec3& goal = goals[goal_of[b]][f];
          track.pos(f, b) = parent_rot.conjugate() * (goal - parent_pos) - rest_rel;
          world_pos[b] = goal;
        } else {
          world_pos[b] = parent_pos + parent_rot * (rest_rel + std::as_const(track).pos(f, b));
        }
      }
    }
  });
  for (int b : ik_bones) track.keyed[b] = 1;
}

}  // namespace

void MmdTrack::resize(std::size_t frame_count, std::size_t bone_count) {
  frames = frame_count;
  bones = bone_count;
  column.clear();
  columns = bone_count;
  rotation.assign(frame_count * bone_count, Quat::Identity());
  translation.assign(frame_count * bone_count, Vec3::Zero());
  keyed.assign(bone_count, 0);
}

void MmdTrack::resize(std::size_t frame_count, std::size_t bone_count,
                      const std::vector<std::uint8_t>& stored) {
  frames = frame_count;
  bones = bone_count;
  column.assign(bone_count, -1);
  columns = 0;
  for (std::size_t b = 0; b < bone_count; ++b)
    if (b < stored.size() && stored[b]) column[b] = static_cast<int>(columns++);
  rotation.assign(frame_count * columns, Quat::Identity());
  translation.assign(frame_count * columns, Vec3::Zero());
  keyed.assign(bone_count, 0);
}

void MmdTrack::store_every_bone() {
  if (column.empty()) return;
  std::vector<Quat> rot_all(frames * bones, Quat::Identity());
  std::vector<Vec3> pos_all(frames * bones, Vec3::Zero());
  for (std::size_t f = 0; f < frames; ++f)
    for (std::size_t b = 0; b < bones; ++b) {
      if (column[b] < 0) continue;
      rot_all[f * bones + b] = rotation[f * columns + column[b]];
      pos_all[f * bones + b] = translation[f * columns + column[b]];
    }
  rotation = std::move(rot_all);
  translation = std::move(pos_all);
  column.clear();
  columns = bones;
}

RetargetResult bake_vmd(const formats::VmdMotion& vmd, const MmdSkeleton& model,
                        const RetargetOptions& options) {
  RetargetResult out;
  out.ik = options.ik;
  out.scale = 1 / kMetresPerMmdUnit;
  const VmdPlayer player(vmd, model);
  const MmdEvaluator eval(model);
  const std::size_t nb = model.bones.size();
  const std::size_t frames = static_cast<std::size_t>(player.last_frame()) + 1;
  MmdTrack& track = out.track;
  track.resize(frames, nb);
  for (const std::string& name : player.unmatched_bone_names())
    out.notes.push_back({NoteCode::kKeysKeptOut, {name}});

  std::vector<int> ik_bones;
  std::vector<std::uint8_t> is_link(nb, 0);
  for (std::size_t b = 0; b < nb; ++b) {
    const MmdBone& bone = model.bones[b];
    if (!bone.ik || bone.ik->target < 0) continue;
    ik_bones.push_back(static_cast<int>(b));
    for (const IkLink& l : bone.ik->links) is_link[l.bone] = 1;
  }
  std::vector<std::vector<Vec3>> goals(ik_bones.size(), std::vector<Vec3>(frames));
  const IkAncestry ancestry = ik_ancestry(model, ik_bones);
  std::vector<Quat> effective(frames * ancestry.count);
  std::vector<BonePose> local;
  std::vector<std::uint8_t> ik_enabled;
  WorldPose pose;
  for (std::size_t f = 0; f < frames; ++f) {
    player.sample(static_cast<double>(f), local, ik_enabled);
    eval.evaluate(local, ik_enabled, pose);
    const std::vector<Quat>& eff = eval.last_local_rotations();
    for (std::size_t b = 0; b < nb; ++b) {
      const MmdBone& bone = model.bones[b];
      if (ancestry.column[b] >= 0) effective[f * ancestry.count + ancestry.column[b]] = eff[b];
      // The key that reproduces the played rotation: the inherited part comes back in MMD.
      Quat key = eff[b];
      if (bone.inherit_rotation && bone.inherit_parent >= 0)
        key = (eff[b] * inherit_power(eff[bone.inherit_parent], bone.inherit_ratio).conjugate()).normalized();
      if (f > 0 && key.dot(track.rot(f - 1, b)) < 0) key.coeffs() = -key.coeffs();
      track.rot(f, b) = key;
      track.pos(f, b) = local[b].translation;
      const bool moves = std::abs(key.w()) < 1 - 1e-12 || !local[b].translation.isZero();
      if (moves || is_link[b]) track.keyed[b] = 1;
    }
    for (std::size_t k = 0; k < ik_bones.size(); ++k) goals[k][f] = pose.position[model.bones[ik_bones[k]].ik->target];
  }
  if (options.ik && !ik_bones.empty()) {
    key_ik_bones(model, parent_first_order(model), ancestry, effective, ik_bones, goals, track,
                 detail::worker_count(options.threads));
  } else {
    for (int b : ik_bones) track.keyed[b] = 0;
  }
  return out;
}

namespace {

// ---- Stage 1: source world poses and facing (see retarget.h "Facing and the reference pose") ----

// A direction between two roles' joints in `w`, zero when either is missing.
Vec3 role_direction(const Skeleton& src, const WorldFrame& w, Role from, Role to) {
  const int a = src.find(from), b = src.find(to);
  if (a < 0 || b < 0) return Vec3::Zero();
  return w.position[b] - w.position[a];
}

// The bones whose directions tell a standing figure: thighs and shins (down), hips -> neck (up),
// upper arms (not raised past 45 degrees), and the left-right line of the thighs (horizontal).
struct StandingBones {
  std::vector<Vec3> down, up, arms;
  Vec3 hips_line = Vec3::Zero();  // left thigh - right thigh
};
StandingBones standing_bones(const Skeleton& src, const WorldFrame& w) {
  StandingBones b;
  for (auto [from, to] : {std::pair{Role::kLeftUpperLeg, Role::kLeftLowerLeg},
                          std::pair{Role::kLeftLowerLeg, Role::kLeftFoot},
                          std::pair{Role::kRightUpperLeg, Role::kRightLowerLeg},
                          std::pair{Role::kRightLowerLeg, Role::kRightFoot}}) {
    const Vec3 d = role_direction(src, w, from, to);
    if (!degenerate(d)) b.down.push_back(d.normalized());
  }
  Vec3 spine = role_direction(src, w, Role::kHips, Role::kNeck);
  if (degenerate(spine)) spine = role_direction(src, w, Role::kHips, Role::kHead);
  if (!degenerate(spine)) b.up.push_back(spine.normalized());
  for (auto [from, to] : {std::pair{Role::kLeftUpperArm, Role::kLeftLowerArm},
                          std::pair{Role::kRightUpperArm, Role::kRightLowerArm}}) {
    const Vec3 d = role_direction(src, w, from, to);
    if (!degenerate(d)) b.arms.push_back(d.normalized());
  }
  b.hips_line = role_direction(src, w, Role::kRightUpperLeg, Role::kLeftUpperLeg);
  return b;
}

// Why the pose `w` is no pose to align on (a key of NoteCode::kReferenceFrame: leg, spine, arm,
// hips), or empty when it is one. Thresholds: legs within 37
// degrees of straight down, the spine within 37 degrees of straight up, upper arms below 45
// degrees above horizontal, the thighs' left-right line within 30 degrees of horizontal. Real
// rest poses (T, A, arms hanging) pass with room to spare; Bandai Namco's zero pose (every bone
// along a joint's local X: spine and legs sideways) and Vicon's (arms straight up) do not.
std::string pose_problem(const Skeleton& src, const WorldFrame& w) {
  const StandingBones b = standing_bones(src, w);
  for (const Vec3& d : b.down)
    if (d.y() > -0.8) return "leg";
  for (const Vec3& d : b.up)
    if (d.y() < 0.8) return "spine";
  for (const Vec3& d : b.arms)
    if (d.y() > 0.7071) return "arm";
  if (!degenerate(b.hips_line)) {
    const Vec3 flat(b.hips_line.x(), 0, b.hips_line.z());
    if (flat.norm() < 0.866 * b.hips_line.norm()) return "hips";
  }
  return {};
}

// How far `w` is from standing: 0 for straight legs down, the spine up and arms down; each bone
// adds 1 - cos of its angle from there (arms only count when raised above horizontal).
double standing_distance(const Skeleton& src, const WorldFrame& w) {
  const StandingBones b = standing_bones(src, w);
  double d = 0;
  for (const Vec3& v : b.down) d += 1 + v.y();
  for (const Vec3& v : b.up) d += 1 - v.y();
  for (const Vec3& v : b.arms) d += std::max(0.0, v.y());
  return d;
}

// The turn about the vertical that brings the pose's left (left thigh - right thigh, else left
// arm - right arm, flattened) onto +X: the reference faces the front. Identity without either.
Quat turn_to_front(const Skeleton& src, const WorldFrame& w) {
  for (auto [l, r] : {std::pair{Role::kLeftUpperLeg, Role::kRightUpperLeg},
                      std::pair{Role::kLeftUpperArm, Role::kRightUpperArm}}) {
    Vec3 d = role_direction(src, w, r, l);
    d.y() = 0;
    if (!degenerate(d) && d.norm() > 1e-6) return Quat::FromTwoVectors(d.normalized(), Vec3::UnitX());
  }
  return Quat::Identity();
}

struct SourceWorld {
  std::vector<WorldFrame> frames;  // FK per frame: positions (metres) and rotations, MMD axes
  WorldFrame rest;                 // the reference pose, turned to face the front, MMD axes
  std::vector<Quat> rest_inverse;  // per joint: rest.rotation^-1
  std::optional<std::size_t> reference_frame;  // the motion frame the reference is, if any
};

// Every frame's FK in MMD axes with the dancer's own world facing (BVH +Z front -> MMD front:
// no turn), and the reference pose the bones are aligned on (retarget.h).
SourceWorld source_world(const Skeleton& src, const Motion& motion, const RetargetOptions& options,
                         std::vector<Note>& notes) {
  const std::size_t nj = src.joints.size();
  SourceWorld sw;
  sw.frames.resize(motion.frames);
  auto to_mmd_axes = [&](WorldFrame& w) {
    for (std::size_t j = 0; j < nj; ++j) {
      w.position[j] = dir_to_mmd(w.position[j]);
      w.rotation[j] = rot_to_mmd(w.rotation[j]);
    }
  };
  detail::parallel_blocks(motion.frames, detail::worker_count(options.threads), 64,
                          [&](std::size_t first, std::size_t last, std::size_t) {
                            for (std::size_t f = first; f < last; ++f) {
                              forward_kinematics(src, motion, f, sw.frames[f]);
                              to_mmd_axes(sw.frames[f]);
                            }
                          });
  // The zero-rotation pose (every joint at its OFFSET), canonical axes.
  WorldFrame zero;
  {
    Motion rest_motion;
    rest_motion.fps = motion.fps;
    rest_motion.resize(1, nj);
    for (std::size_t j = 0; j < nj; ++j) rest_motion.root_position(0, j) = src.joints[j].offset;
    forward_kinematics(src, rest_motion, 0, zero);
  }
  // The canonical pose is tested (axes do not matter to the test: only heights and lengths).
  const std::string problem = options.rest_frame ? std::string() : pose_problem(src, zero);
  if (options.rest_frame && *options.rest_frame < motion.frames) {
    sw.reference_frame = *options.rest_frame;
  } else if (!problem.empty() && motion.frames > 0) {
    std::size_t best = 0;
    double best_d = std::numeric_limits<double>::max();
    for (std::size_t f = 0; f < motion.frames; ++f) {
      const double d = standing_distance(src, sw.frames[f]);  // heights and lengths: MMD axes do
      if (d < best_d) {
        best_d = d;
        best = f;
      }
    }
    sw.reference_frame = best;
    notes.push_back({NoteCode::kReferenceFrame, {problem, std::to_string(best)}});
  }
  if (sw.reference_frame) {
    sw.rest = sw.frames[*sw.reference_frame];
  } else {
    sw.rest = zero;
    to_mmd_axes(sw.rest);
  }
  // Facing the front: the reference turned about the vertical (through the origin; only its
  // directions, heights and lengths are used), so bones align on a front-facing pose and the
  // motion's own facing comes through every frame's delta from it.
  const Quat turn = turn_to_front(src, sw.rest);
  for (std::size_t j = 0; j < nj; ++j) {
    sw.rest.position[j] = turn * sw.rest.position[j];
    sw.rest.rotation[j] = (turn * sw.rest.rotation[j]).normalized();
  }
  sw.rest_inverse.resize(nj);
  for (std::size_t j = 0; j < nj; ++j) sw.rest_inverse[j] = sw.rest.rotation[j].conjugate();
  return sw;
}

// The model bone of a role (-1: none).
int role_bone(const MmdSkeleton& tgt, Role r) { return tgt.find(mmd_name(r)); }

// ---- Stage 2: the plan of segments (which model bone follows which source joints) ----
// Where a bone with no end role (a hand, the head) points to when its first child or End Site
// sits on the joint itself (CMU's lhand and Xia's LeftFingerBase, both at offset zero): the
// first joint below it, breadth first, away from it at rest, a thumb only when nothing else is
// (the hand's line runs to the fingers). -1 when end_point's rule finds a direction, or nothing
// does. Before, such a hand had no direction to follow and kept its own rest offset from the
// forearm: CMU's and Xia's hands bent 29-61 degrees from the dancer's at the wrist, every frame.
int far_descendant(const Skeleton& s, const WorldFrame& rest, int joint) {
  if (!degenerate(end_point(s, rest, joint, -1) - rest.position[joint])) return -1;
  int thumb = -1;
  std::vector<int> queue{joint};
  for (std::size_t i = 0; i < queue.size(); ++i) {
    for (std::size_t c = 0; c < s.joints.size(); ++c) {
      if (s.joints[c].parent != queue[i]) continue;
      queue.push_back(static_cast<int>(c));
      if (degenerate(rest.position[c] - rest.position[joint])) continue;
      std::string name = s.joints[c].name;
      for (char& ch : name) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (name.find("thumb") == std::string::npos) return static_cast<int>(c);
      if (thumb < 0) thumb = static_cast<int>(c);
    }
  }
  return thumb;
}

// Generic bones (arms, neck, head; feet and hands follow rotations): each a Segment, and a
// BonePair for every bone matched by direction.
std::vector<Segment> plan_segments(const Skeleton& src, const MmdSkeleton& tgt, const SourceWorld& sw,
                                   RetargetResult& out) {
  const std::size_t nb = tgt.bones.size();
  auto tbone = [&](Role r) { return role_bone(tgt, r); };
  auto tail_dir = [&](int b) {
    Vec3 d = tgt.tail_position(b) - tgt.bones[b].position;
    if (degenerate(d) && tgt.bones[b].parent >= 0)
      d = tgt.bones[b].position - tgt.bones[tgt.bones[b].parent].position;
    return d;
  };
  std::vector<Segment> segments;
  auto add_segment = [&](Role role, std::optional<Role> end_role, bool rest_delta = false) {
    const int t = tbone(role), s = src.find(role);
    if (t < 0 || s < 0) {
      if (t >= 0 || s >= 0)
        out.notes.push_back({NoteCode::kRoleNotMapped, {std::string(role_name(role)), t < 0 ? "model" : "source"}});
      return;
    }
    Segment seg;
    seg.target = t;
    seg.source = s;
    if (end_role) {
      seg.target_end = tbone(*end_role);
      seg.source_end = src.find(*end_role);
      if (seg.target_end < 0 || seg.source_end < 0) seg.target_end = seg.source_end = -1;
    } else if (!rest_delta) {
      seg.source_end = far_descendant(src, sw.rest, s);
    }
    if (seg.target_end < 0 && degenerate(Vec3(tgt.tail_position(t) - tgt.bones[t].position))) {
      // No tail (sample models' 手首): measure toward the middle finger, else the first child.
      const char* finger = role == Role::kLeftHand ? "左中指１" : role == Role::kRightHand ? "右中指１" : "";
      seg.target_end = *finger ? tgt.find(finger) : -1;
      for (std::size_t c = 0; c < nb && seg.target_end < 0; ++c)
        if (tgt.bones[c].parent == t) seg.target_end = static_cast<int>(c);
    }
    seg.rest_dir = seg.target_end >= 0 ? Vec3(tgt.bones[seg.target_end].position - tgt.bones[t].position)
                                       : tail_dir(t);
    const Vec3 s_dir = end_point(src, sw.rest, s, seg.source_end) - sw.rest.position[s];
    seg.rest_delta = rest_delta;
    const Vec3 flat_t(seg.rest_dir.x(), 0, seg.rest_dir.z()), flat_s(s_dir.x(), 0, s_dir.z());
    if (rest_delta) {
      seg.align = degenerate(flat_t) || degenerate(flat_s) ? Quat::Identity()
                                                           : Quat::FromTwoVectors(flat_t, flat_s);
    } else if (degenerate(seg.rest_dir) || degenerate(s_dir)) {
      seg.align = Quat::Identity();
    } else {
      seg.align = Quat::FromTwoVectors(seg.rest_dir, s_dir);
    }
    segments.push_back(seg);
    if (rest_delta) return;  // not a direction pair: it follows rotations, not directions
    out.pairs.push_back({seg.target, seg.target_end, seg.source, seg.source_end,
                         fmt::format("{} <- {}", tgt.bones[t].name, src.joints[s].name)});
  };
  for (auto [a, b] : {std::pair{Role::kLeftShoulder, Role::kLeftUpperArm},
                      std::pair{Role::kRightShoulder, Role::kRightUpperArm},
                      std::pair{Role::kLeftUpperArm, Role::kLeftLowerArm},
                      std::pair{Role::kRightUpperArm, Role::kRightLowerArm},
                      std::pair{Role::kLeftLowerArm, Role::kLeftHand},
                      std::pair{Role::kRightLowerArm, Role::kRightHand},
                      std::pair{Role::kNeck, Role::kHead}}) {
    add_segment(a, b);
  }
  add_segment(Role::kLeftFoot, Role::kLeftToes, true);
  add_segment(Role::kRightFoot, Role::kRightToes, true);
  add_segment(Role::kLeftHand, std::nullopt);
  add_segment(Role::kRightHand, std::nullopt);
  add_segment(Role::kHead, std::nullopt);
  return segments;
}

// Legs: hinge knees (solve_leg), the thigh's twist alignment, and two BonePairs each.
std::vector<Leg> plan_legs(const Skeleton& src, const MmdSkeleton& tgt, const SourceWorld& sw, RetargetResult& out) {
  auto tbone = [&](Role r) { return role_bone(tgt, r); };
  std::vector<Leg> legs;
  for (auto [th, kn, an] : {std::tuple{Role::kLeftUpperLeg, Role::kLeftLowerLeg, Role::kLeftFoot},
                            std::tuple{Role::kRightUpperLeg, Role::kRightLowerLeg, Role::kRightFoot}}) {
    Leg leg{tbone(th), tbone(kn), tbone(an), src.find(th), src.find(kn), src.find(an), {}, {}, {}};
    leg.s_toe = src.find(th == Role::kLeftUpperLeg ? Role::kLeftToes : Role::kRightToes);
    if (leg.thigh < 0 || leg.knee < 0 || leg.ankle < 0 || leg.s_thigh < 0 || leg.s_knee < 0 ||
        leg.s_ankle < 0 || tgt.bones[leg.knee].parent != leg.thigh) {
      out.notes.push_back({NoteCode::kLegNotMapped, {std::string(role_name(th))}});
      continue;
    }
    leg.thigh_length = (tgt.bones[leg.knee].position - tgt.bones[leg.thigh].position).norm();
    leg.shin_length = (tgt.bones[leg.ankle].position - tgt.bones[leg.knee].position).norm();
    leg.u1 = (tgt.bones[leg.knee].position - tgt.bones[leg.thigh].position).normalized();
    leg.u2 = (tgt.bones[leg.ankle].position - tgt.bones[leg.knee].position).normalized();
    const Vec3 s1 = sw.rest.position[leg.s_knee] - sw.rest.position[leg.s_thigh];
    const double s_length = s1.norm() + (sw.rest.position[leg.s_ankle] - sw.rest.position[leg.s_knee]).norm();
    leg.leg_scale = s_length > kEps ? (leg.thigh_length + leg.shin_length) / s_length : 1 / kMetresPerMmdUnit;
    leg.align_thigh = degenerate(s1) ? Quat::Identity() : Quat::FromTwoVectors(leg.u1, s1);
    legs.push_back(leg);
    out.pairs.push_back({leg.thigh, leg.knee, leg.s_thigh, leg.s_knee,
                         fmt::format("{} <- {}", tgt.bones[leg.thigh].name, src.joints[leg.s_thigh].name)});
    out.pairs.push_back({leg.knee, leg.ankle, leg.s_knee, leg.s_ankle,
                         fmt::format("{} <- {}", tgt.bones[leg.knee].name, src.joints[leg.s_knee].name)});
  }
  return legs;
}

// The hips: 下半身 onto the source's pelvis frame, and the thigh lines that correct it.
struct HipsPlan {
  int t_hips = -1, s_hips = -1;
  Quat hips_align = Quat::Identity();
  bool hips_lines = false;          // both thighs mapped on both sides
  Vec3 t_hips_line = Vec3::Zero();  // model: left thigh - right thigh at rest
  int s_hips_l = -1, s_hips_r = -1;
};
HipsPlan plan_hips(const Skeleton& src, const MmdSkeleton& tgt, const SourceWorld& sw, RetargetResult& out) {
  auto tbone = [&](Role r) { return role_bone(tgt, r); };
  HipsPlan h;
  const int t_hips = h.t_hips = tbone(Role::kHips), s_hips = h.s_hips = src.find(Role::kHips);
  if (t_hips >= 0 && s_hips >= 0) {
    const int tl = tbone(Role::kLeftUpperLeg), tr = tbone(Role::kRightUpperLeg);
    const int sl = src.find(Role::kLeftUpperLeg), sr = src.find(Role::kRightUpperLeg);
    if (tl >= 0 && tr >= 0 && sl >= 0 && sr >= 0) {
      h.t_hips_line = tgt.bones[tl].position - tgt.bones[tr].position;
      h.hips_align = frame_align(h.t_hips_line, Vec3::UnitY(), Vec3(sw.rest.position[sl] - sw.rest.position[sr]),
                               Vec3::UnitY());
      h.hips_lines = !degenerate(h.t_hips_line);
      h.s_hips_l = sl;
      h.s_hips_r = sr;
    }
  } else {
    out.notes.push_back({NoteCode::kHipsNotMapped});
  }
  return h;
}

// The spine: each model bone from 首's parent down follows the chord of the source's spine
// polyline between the same fractions of rest length.
struct SpinePlan {
  std::vector<SpineBone> spine;
  std::vector<int> s_chain;  // source joints from the first spine joint up to the neck
  std::vector<Vec3> s_rest_points;
  std::vector<double> s_fractions;
};
SpinePlan plan_spine(const Skeleton& src, const MmdSkeleton& tgt, const SourceWorld& sw, int t_hips, int s_hips,
                     RetargetResult& out) {
  auto tbone = [&](Role r) { return role_bone(tgt, r); };
  SpinePlan sp;
  std::vector<SpineBone>& spine = sp.spine;
  std::vector<int>& s_chain = sp.s_chain;
  std::vector<Vec3>& s_rest_points = sp.s_rest_points;
  std::vector<double>& s_fractions = sp.s_fractions;
  {
    const int t_neck = tbone(Role::kNeck), s_neck = src.find(Role::kNeck);
    if (t_neck >= 0 && s_neck >= 0 && t_hips >= 0 && s_hips >= 0) {
      std::vector<int> t_chain;  // bottom-up
      for (int b = tgt.bones[t_neck].parent; b >= 0 && !is_ancestor(tgt, b, t_hips); b = tgt.bones[b].parent)
        t_chain.insert(t_chain.begin(), b);
      // Up from the neck to the hips, or to where the hips' own chain joins (an MMD source's
      // 上半身 and 下半身 are siblings under 腰).
      auto source_ancestor = [&](int a, int j) {
        for (int k = j; k >= 0; k = src.joints[k].parent)
          if (k == a) return true;
        return false;
      };
      for (int j = src.joints[s_neck].parent; j >= 0 && j != s_hips && !source_ancestor(j, s_hips);
           j = src.joints[j].parent)
        s_chain.insert(s_chain.begin(), j);
      if (s_chain.empty()) s_chain.push_back(s_hips);
      s_chain.push_back(s_neck);
      for (int j : s_chain) s_rest_points.push_back(sw.rest.position[j]);
      s_fractions = rest_fractions(s_rest_points);
      std::vector<Vec3> t_points;
      for (int b : t_chain) t_points.push_back(tgt.bones[b].position);
      t_points.push_back(tgt.bones[t_neck].position);
      const std::vector<double> t_fractions = rest_fractions(t_points);
      for (std::size_t i = 0; i < t_chain.size(); ++i) {
        SpineBone sb;
        sb.target = t_chain[i];
        sb.from = t_fractions[i];
        sb.to = t_fractions[i + 1];
        const double mid = 0.5 * (sb.from + sb.to);
        sb.twist_joint = s_chain.front();
        for (std::size_t k = 0; k + 1 < s_chain.size(); ++k)
          if (mid >= s_fractions[k]) sb.twist_joint = s_chain[k];
        sb.rest_dir = t_points[i + 1] - t_points[i];
        const Vec3 s_dir = polyline_point(s_rest_points, s_fractions, sb.to) -
                           polyline_point(s_rest_points, s_fractions, sb.from);
        sb.align = degenerate(sb.rest_dir) || degenerate(s_dir) ? Quat::Identity()
                                                                : Quat::FromTwoVectors(sb.rest_dir, s_dir);
        spine.push_back(sb);
      }
    } else {
      out.notes.push_back({NoteCode::kSpineNotMapped});
    }
  }
  return sp;
}

// ---- Stage 3: scale, floor and root bones ----
// The scale (MMD units per source metre: the hip-height ratio), both floors, each leg's ankle
// heights and foot, and the bones the root translation goes on.
struct Ground {
  double t_toe_y = 0;      // the model's rest toe height (its floor), MMD units
  std::vector<int> t_toes; // the model bones measured for the floor (toes, else ankles)
  double s_floor = 0;      // the source's floor, metres
  int groove = -1;         // グルーブ under 下半身's chain: takes the height
  int root_mover = -1;     // センター, else 下半身: takes the root translation
};
Ground measure_ground(const Skeleton& src, const MmdSkeleton& tgt, const SourceWorld& sw, const RetargetOptions& options,
                      int t_hips, const std::vector<Segment>& segments, std::vector<Leg>& legs, RetargetResult& out) {
  const std::size_t nj = src.joints.size();
  auto tbone = [&](Role r) { return role_bone(tgt, r); };
  Ground g;
  auto hip_height = [](double hip_y, double toe_y) { return hip_y - toe_y; };
  double t_hip_y = 0;
  double& t_toe_y = g.t_toe_y;
  t_toe_y = std::numeric_limits<double>::max();
  double s_hip_y = 0, s_toe_y = std::numeric_limits<double>::max();
  int legs_seen = 0;
  for (const Leg& leg : legs) {
    t_hip_y += tgt.bones[leg.thigh].position.y();
    s_hip_y += sw.rest.position[leg.s_thigh].y();
    ++legs_seen;
  }
  std::vector<int>& t_toes = g.t_toes;
  for (Role r : {Role::kLeftToes, Role::kRightToes}) {
    const int t = tbone(r);
    if (t >= 0) {
      t_toes.push_back(t);
      t_toe_y = std::min(t_toe_y, tgt.bones[t].position.y());
    }
  }
  if (t_toes.empty()) {
    for (Role r : {Role::kLeftFoot, Role::kRightFoot}) {
      const int t = tbone(r);
      if (t >= 0) {
        t_toes.push_back(t);
        t_toe_y = std::min(t_toe_y, tgt.bones[t].position.y());
      }
    }
  }
  // The source's rest floor: its toe joints when it is an MMD model (heel and toe-tip helper
  // bones such as かかと and 足先EX sit lower than つま先, the point the model's side is measured
  // at, so the same model would not come out at scale 1); otherwise its lowest joint or End Site.
  const bool mmd_source = options.source_on_mmd_ground;
  for (Role r : {Role::kLeftToes, Role::kRightToes}) {
    const int j = src.find(r);
    if (mmd_source && j >= 0) s_toe_y = std::min(s_toe_y, sw.rest.position[j].y());
  }
  const bool toes_found = s_toe_y < std::numeric_limits<double>::max();
  for (std::size_t j = 0; j < nj && !toes_found; ++j) {
    s_toe_y = std::min(s_toe_y, sw.rest.position[j].y());
    if (src.joints[j].end_site) s_toe_y = std::min(s_toe_y, end_point(src, sw.rest, static_cast<int>(j), -1).y());
  }
  if (legs_seen > 0 && t_toe_y < std::numeric_limits<double>::max()) {
    t_hip_y /= legs_seen;
    s_hip_y /= legs_seen;
    const double hs = hip_height(s_hip_y, s_toe_y);
    out.scale = hs > kEps ? hip_height(t_hip_y, t_toe_y) / hs : 1 / kMetresPerMmdUnit;
  } else {
    out.scale = 1 / kMetresPerMmdUnit;
    out.notes.push_back({NoteCode::kNoLegsToScale});
    if (t_toe_y == std::numeric_limits<double>::max()) t_toe_y = 0;
  }
  // The source's floor: a capture's is wherever its feet were, its lowest toe over the take. An
  // MMD dance already stands on MMD's ground: heights are measured from its model's rest toe
  // height, as the model's own are, and the take is not lifted or lowered (a VMD put back on its
  // own model plays as it did, toes that dip below the ground included).
  double& s_floor = g.s_floor;
  s_floor = std::numeric_limits<double>::max();
  if (mmd_source) {
    s_floor = s_toe_y;
  } else {
    std::vector<int> s_toes;
    for (Role r : {Role::kLeftToes, Role::kRightToes, Role::kLeftFoot, Role::kRightFoot}) {
      const int j = src.find(r);
      if (j >= 0 && (s_toes.empty() || r == Role::kRightToes || (r == Role::kLeftFoot && s_toes.empty())))
        s_toes.push_back(j);
    }
    for (const WorldFrame& w : sw.frames)
      for (int j : s_toes) s_floor = std::min(s_floor, w.position[j].y());
    if (s_floor == std::numeric_limits<double>::max()) s_floor = s_toe_y;
  }
  for (Leg& leg : legs) {
    for (std::size_t k = 0; k < segments.size(); ++k)
      if (segments[k].target == leg.ankle && segments[k].source_end >= 0) leg.foot_segment = static_cast<int>(k);
    if (leg.foot_segment >= 0) {
      const Segment& fs = segments[leg.foot_segment];
      const Vec3 s_foot = end_point(src, sw.rest, fs.source, fs.source_end) - sw.rest.position[fs.source];
      auto pitch = [](const Vec3& d) { return std::asin(std::clamp(d.y() / d.norm(), -1.0, 1.0)); };
      leg.aim_toe = !degenerate(s_foot) && !degenerate(fs.rest_dir) &&
                    std::abs(pitch(s_foot) - pitch(fs.rest_dir)) < 45 * kPi / 180;
    }
    leg.model_ankle_height = tgt.bones[leg.ankle].position.y() - t_toe_y;
    // The source's standing ankle height: the reference pose's where it is the zero pose (a
    // standing pose, the feet flat). A reference taken from the motion (Bandai Namco, Vicon) may
    // have a foot anywhere in its step: Bandai happy's frame 157 has both ankles 17 cm up
    // against 7.7 cm standing, and every step then counted as standing, the feet let go at every
    // frame (toes sliding 2-2.5 times the source's, legs 7-8 degrees off). There the ankle's
    // lowest height over the take is taken, the foot flat on the floor.
    leg.source_ankle_height = sw.rest.position[leg.s_ankle].y() - s_toe_y;
    if (sw.reference_frame && !mmd_source) {
      double lowest = std::numeric_limits<double>::max();
      for (const WorldFrame& w : sw.frames) lowest = std::min(lowest, w.position[leg.s_ankle].y());
      leg.source_ankle_height = lowest - s_floor;
    }
  }
  const int center = tgt.find("センター");
  g.groove = tgt.find("グルーブ");
  if (g.groove >= 0 && (t_hips < 0 || !is_ancestor(tgt, g.groove, t_hips))) g.groove = -1;
  g.root_mover = center >= 0 ? center : (t_hips >= 0 ? t_hips : -1);
  if (center < 0) out.notes.push_back({NoteCode::kNoCenter});
  return g;
}

}  // namespace

// ---- Stage 5: planting, the body offset (plan_body_offset and its helpers) ----
// Declared, with what each does, its units and why, in retarget/planting.h (tested alone there).
namespace detail {

std::vector<Vec3> low_pass(const std::vector<Vec3>& x, double sigma) {
  const int r = static_cast<int>(std::ceil(3 * sigma));
  const auto n = static_cast<std::ptrdiff_t>(x.size());
  std::vector<Vec3> out(x.size(), Vec3::Zero());
  for (std::ptrdiff_t f = 0; f < n; ++f) {
    double s0 = 0, s1 = 0, s2 = 0;
    Vec3 m0 = Vec3::Zero(), m1 = Vec3::Zero();
    for (std::ptrdiff_t g = std::max<std::ptrdiff_t>(0, f - r); g <= std::min(n - 1, f + r); ++g) {
      const double k = static_cast<double>(g - f);
      const double wk = std::exp(-0.5 * k * k / (sigma * sigma));
      s0 += wk;
      s1 += wk * k;
      s2 += wk * k * k;
      m0 += wk * x[g];
      m1 += wk * k * x[g];
    }
    const double det = s0 * s2 - s1 * s1;
    out[f] = det > 1e-9 * s0 * s0 ? Vec3((s2 * m0 - s1 * m1) / det) : Vec3(m0 / s0);
  }
  return out;
}

void fill_between(std::vector<double>& v, const std::vector<std::uint8_t>& known) {
  const auto n = static_cast<std::ptrdiff_t>(v.size());
  std::ptrdiff_t last = -1;
  for (std::ptrdiff_t f = 0; f <= n; ++f) {
    if (f < n && !known[f]) continue;
    if (last < 0 && f == n) return;  // nothing known: leave as is
    for (std::ptrdiff_t g = last + 1; g < f; ++g) {
      if (last < 0) v[g] = v[f];
      else if (f == n) v[g] = v[last];
      else v[g] = v[last] + (v[f] - v[last]) * static_cast<double>(g - last) / static_cast<double>(f - last);
    }
    last = f;
  }
}

double standing_weight(double contact, double speed) {
  return contact * std::clamp((kStillBelow + kStillBand - speed) / kStillBand, 0.0, 1.0);
}

void plan_body_offset(std::size_t legs, std::size_t frames, double fps, const std::vector<FootSample>& s,
                      double max_drift, std::vector<Vec3>& body_offset, std::vector<Vec3>& foot_goal,
                      std::vector<double>* stance) {
  constexpr double kBodySigma = 0.1;   // seconds
  constexpr double kRelax = 0.1;       // seconds: the body takes a leg's drift back at this time constant
  constexpr double kHover = 0.125;     // MMD units (1 cm)
  const double relax = 1 - std::exp(-1 / (kRelax * fps));  // of the drift, per frame
  auto horizontal = [](Vec3 v) { v.y() = 0; return v; };
  auto at = [&](std::size_t f, std::size_t i) -> const FootSample& { return s[f * legs + i]; };
  // The lowest a foot's ankle may stand without its foot sinking: where the source puts it, but
  // a foot on its toe (pivot) may lower its heel down to standing flat.
  auto lowest = [](const FootSample& x) {
    return x.planted.y() - x.pivot * std::max(0.0, x.planted.y() - x.standing_y);
  };
  std::vector<double> weight(s.size());
  for (std::size_t k = 0; k < s.size(); ++k) weight[k] = standing_weight(s[k].contact, s[k].source_speed);
  // A stance shorter than kMinStance is no stance: a foot sliding all along (an MMD walk made
  // in place, the standing foot carried back at walking speed) is slow only for the frame it
  // turns, and planting it there jerks the leg off its direction for nothing (walk.vmd onto
  // hatsune_miku: legs 3.5 degrees off).
  const auto min_stance = static_cast<std::size_t>(std::lround(kMinStance * fps));
  for (std::size_t i = 0; i < legs; ++i) {
    for (std::size_t f = 0; f < frames;) {
      if (weight[f * legs + i] <= 0) {
        ++f;
        continue;
      }
      std::size_t end = f;
      while (end < frames && weight[end * legs + i] > 0) ++end;
      if (end - f < min_stance)
        for (std::size_t g = f; g < end; ++g) weight[g * legs + i] = 0;
      f = end;
    }
  }
  if (stance) *stance = weight;

  std::vector<Vec3> raw(frames, Vec3::Zero());
  std::vector<double> vertical(frames, 0.0);
  std::vector<std::uint8_t> down(frames, 0);
  std::vector<Vec3> drift(legs, Vec3::Zero());
  for (std::size_t f = 0; f < frames; ++f) {
    // Vertically every foot near the floor counts, moving or not: the body goes to where the
    // lowest-reaching foot stands as the source's (lack), but no higher than lets every foot
    // reach down to kHover over its place (reach: a foot left above its goal by a straight leg
    // swings with the body), and no lower than keeps every foot from sinking (floor: a foot on
    // its toe may lower its heel for that).
    double lack = -std::numeric_limits<double>::max();
    double floor = -std::numeric_limits<double>::max(), reach = std::numeric_limits<double>::max();
    bool near_floor = false;
    for (std::size_t i = 0; i < legs; ++i) {
      const FootSample& x = at(f, i);
      if (x.contact > 0) {
        lack = std::max(lack, x.planted.y() - x.by_direction.y());
        floor = std::max(floor, lowest(x) - x.by_direction.y());
        if (weight[f * legs + i] > 0) reach = std::min(reach, x.planted.y() + kHover - x.by_direction.y());
        near_floor = true;
      }
    }
    if (near_floor) {
      vertical[f] = std::max(floor, std::min(lack, reach));
      down[f] = 1;
    }
    // The step the source's foot asks of the model's ankle beyond what the directions give it.
    // Standing on its toe (pivot 1), the toe is what must move as the source's: the ankle's step
    // plus what the two feet's turns move their toes differently (feet of other lengths).
    auto own_step = [&](std::size_t i) {
      const FootSample& x = at(f, i);
      const FootSample& p = at(f - 1, i);
      const double on_toe = 0.5 * (std::max(x.pivot, x.toe_anchor) + std::max(p.pivot, p.toe_anchor));
      const Vec3 roll = on_toe * ((x.source_foot - p.source_foot) - (x.model_foot - p.model_foot));
      return horizontal((x.planted - p.planted) + roll - (x.by_direction - p.by_direction));
    };
    // A foot's step from the frame before counts as far as it stood at both ends: the last
    // frame of a swing into a landing is still the swing, the model's foot landing where its
    // own leg puts it (counted as a standing step, Xia's right foot landing at 0.7 m/s moved the
    // body 0.17 units in one frame, and the left foot, standing on its toe, slid 0.12 for it).
    auto held = [&](std::size_t i) { return f > 0 ? std::min(weight[f * legs + i], weight[(f - 1) * legs + i]) : 0.0; };
    Vec3 step = Vec3::Zero();
    double held_total = 0;
    for (std::size_t i = 0; i < legs; ++i) held_total += held(i);
    if (held_total > 0) {
      for (std::size_t i = 0; i < legs; ++i) step += held(i) * (own_step(i) + relax * drift[i]);
      step /= held_total;
    }
    raw[f] = (f > 0 ? raw[f - 1] : Vec3::Zero()) + step;
    for (std::size_t i = 0; i < legs; ++i) {
      if (held(i) <= 0) drift[i] = Vec3::Zero();
      else drift[i] += own_step(i) - step;
      const double d = drift[i].norm();
      if (d > max_drift) drift[i] *= max_drift / d;  // the foot slides by the rest
      foot_goal[f * legs + i] = at(f, i).by_direction + raw[f] + drift[i];
    }
  }
  fill_between(vertical, down);
  for (std::size_t f = 0; f < frames; ++f) raw[f].y() = vertical[f];
  body_offset = low_pass(raw, kBodySigma * fps);
  for (std::size_t f = 0; f < frames; ++f) {
    for (std::size_t i = 0; i < legs; ++i) {
      const FootSample& x = at(f, i);
      const double floor = lowest(x);
      foot_goal[f * legs + i].y() = std::clamp(x.by_direction.y() + body_offset[f].y(), floor, x.planted.y() + kHover);
    }
  }
}

}  // namespace detail

namespace {

using detail::FootSample;

// Everything stages 2 and 3 decided, read-only from here on: which model bone follows which
// source joints, the scale (MMD units per source metre), both floors and the root bones.
struct Plan {
  std::vector<Segment> segments;
  std::vector<Leg> legs;
  HipsPlan hips;
  SpinePlan spine;
  Ground ground;
  double scale = 1;                     // MMD units per source metre
  std::vector<std::uint8_t> is_mapped;  // per model bone: its world rotation is solved
  std::vector<int> order;               // model bones, parents first
  std::vector<int> ik_bones;            // model bones with an IK chain (keyed on their targets)
  IkAncestry ancestry;                  // the bones whose effective rotations key_ik_bones reads
  std::vector<double> knee_twist;       // frames x legs: solve_leg's thigh twist (plan_knee_twist)
};

// The model bones the solve writes: the mapped ones, the root mover and グルーブ.
std::vector<std::uint8_t> mapped_bones(const Plan& p, std::size_t nb) {
  std::vector<std::uint8_t> is_mapped(nb, 0);
  for (const Segment& s : p.segments) is_mapped[s.target] = 1;
  for (const SpineBone& s : p.spine.spine) is_mapped[s.target] = 1;
  for (const Leg& l : p.legs) is_mapped[l.thigh] = is_mapped[l.knee] = 1;
  if (p.hips.t_hips >= 0 && p.hips.s_hips >= 0) is_mapped[p.hips.t_hips] = 1;
  return is_mapped;
}

// ---- Stage 4 (before the solve): each knee's hinge plane over the take ----
// The thigh twist solve_leg gives each leg, per frame x leg (radians about the source's thigh
// direction, from the source thigh's own twist): bend_plane_twist's where the frame's own bend
// makes its plane trustworthy (weight 1, from 6 degrees), and elsewhere, by how little the
// frame trusts its own, what the frames around it agree on (the mean over a Gaussian window,
// sigma kTwistSigma, of their unit twist vectors, each weighted by its trust), the resulting
// vector's angle scaled by its length. With the frame's own weight alone the thigh turned as
// fast as the knee bent (entering or leaving a bent stretch, bends of 1 to 6 degrees, some 30
// degrees per degree of bend). The surrounding frames count only as far as their plane agrees
// with the frame's own (the cosine between them, none past 90 degrees), the more so the more
// the frame trusts its own (`sideways`: follow mode trusts a plane to the side as well,
// bend_plane_twist). A backward bend (the source's knee hyper-extended: Perfume's left
// leg up to 17 degrees for seconds, Xia's right by up to 8 at heel strikes) is not followed at
// all: its plane asks the thigh to turn half round, which put the knee facing backwards (552 of
// Perfume's 975 frames on the default skeleton) and made it spin between frames (Xia: up to 176
// degrees); bend_plane_twist's trust fades by the cosine of the turn, none past a quarter, so
// the knee keeps the thigh's own facing and the hinge stops straight, the backward bend out of
// reach (half of it on thigh and shin each: tests/retarget/retarget_test.cc, the legs' bounds).
constexpr double kTwistSigma = 0.2;  // seconds
std::vector<double> plan_knee_twist(const SourceWorld& sw, const std::vector<Leg>& legs, double fps,
                                    bool sideways) {
  const std::size_t frames = sw.frames.size(), nl = legs.size();
  std::vector<KneeTwist> own(frames * nl);
  for (std::size_t f = 0; f < frames; ++f) {
    const WorldFrame& w = sw.frames[f];
    for (std::size_t i = 0; i < nl; ++i) {
      const Leg& leg = legs[i];
      const Quat source_twist = (w.rotation[leg.s_thigh] * sw.rest_inverse[leg.s_thigh] * leg.align_thigh).normalized();
      own[f * nl + i] = bend_plane_twist(leg, (w.position[leg.s_knee] - w.position[leg.s_thigh]).normalized(),
                                         (w.position[leg.s_ankle] - w.position[leg.s_knee]).normalized(), source_twist,
                                         sideways);
    }
  }
  const double sigma = kTwistSigma * fps;  // frames
  const auto r = static_cast<std::ptrdiff_t>(std::ceil(3 * sigma));
  const auto n = static_cast<std::ptrdiff_t>(frames);
  auto unit = [](double angle) { return Eigen::Vector2d(std::cos(angle), std::sin(angle)); };
  std::vector<double> gauss(static_cast<std::size_t>(r + 1));  // by distance in frames
  for (std::ptrdiff_t d = 0; d <= r; ++d)
    gauss[static_cast<std::size_t>(d)] = std::exp(-0.5 * static_cast<double>(d * d) / (sigma * sigma));
  std::vector<double> twist(frames * nl, 0.0);
  for (std::size_t i = 0; i < nl; ++i) {
    for (std::ptrdiff_t f = 0; f < n; ++f) {
      const KneeTwist& k = own[f * nl + i];
      Eigen::Vector2d around = Eigen::Vector2d::Zero();
      double total = 0;
      for (std::ptrdiff_t g = std::max<std::ptrdiff_t>(0, f - r); g <= std::min(n - 1, f + r); ++g) {
        const double w = gauss[static_cast<std::size_t>(std::abs(g - f))];
        const KneeTwist& kg = own[g * nl + i];
        around += w * kg.weight * unit(kg.angle);
        total += w;
      }
      around /= total;
      const double agree = around.norm() > 1e-9 ? std::max(0.0, unit(k.angle).dot(around.normalized())) : 1.0;
      const Eigen::Vector2d u = k.weight * unit(k.angle) + (1 - k.weight) * (1 - k.weight * (1 - agree)) * around;
      const double length = u.norm();
      twist[f * nl + i] = length > 1e-9 ? std::atan2(u.y(), u.x()) * std::min(1.0, length) : 0.0;
    }
  }
  return twist;
}

// ---- Stage 5 (used by stage 4): contact and where a planted ankle goes ----
// Contact: how firmly each source foot stands, per frame (1 with the ankle within 2 cm of its
// standing height, 0 from 8 cm up), and where the model's ankle goes then: the source's ankle
// scaled, its height above the floor scaled from the model's standing ankle height.
// A foot on tiptoe (heel up, toes down) stands too: full weight with the toes within 2 cm of
// the floor, none from 4 cm. A foot low but moving fast does not stand (planting.h,
// standing_weight): Xia's swinging foot passes within 8 cm of its standing ankle height at 4 m/s.
struct ContactRule {
  double s_floor = 0;  // the source's floor, metres
  double t_toe_y = 0;  // the model's floor (rest toe height), MMD units
  double scale = 1;    // MMD units per source metre
  const std::vector<WorldFrame>* frames = nullptr;  // the source's world poses
  double fps = 30;
  // How far the source's ankle is above its standing height, metres (negative below it).
  double ankle_lift(const Leg& leg, const WorldFrame& w) const {
    return w.position[leg.s_ankle].y() - s_floor - leg.source_ankle_height;
  }
  // The height rule alone, 0..1.
  double height_weight(const Leg& leg, const WorldFrame& w) const {
    const double lift = ankle_lift(leg, w);
    double c = std::clamp((0.08 - lift) / 0.06, 0.0, 1.0);
    return std::max(c, toe_down(leg, w));
  }
  // The foot's horizontal speed at frame f (m/s, over the frames either side): the slower of its
  // ankle and its toe, so a foot rolling on its toe or its heel counts as still.
  double speed(const Leg& leg, std::size_t f) const {
    const std::size_t a = f > 0 ? f - 1 : f, b = std::min(f + 1, frames->size() - 1);
    if (a == b) return 0;
    auto flat = [](Vec3 v) { v.y() = 0; return v.norm(); };
    const WorldFrame& wa = (*frames)[a];
    const WorldFrame& wb = (*frames)[b];
    double d = flat(wb.position[leg.s_ankle] - wa.position[leg.s_ankle]);
    if (leg.s_toe >= 0) d = std::min(d, flat(wb.position[leg.s_toe] - wa.position[leg.s_toe]));
    return d * fps / static_cast<double>(b - a);
  }
  // How firmly the foot stands at frame f, 0..1: the height rule and the speed rule together.
  double weight(const Leg& leg, std::size_t f) const {
    return detail::standing_weight(height_weight(leg, (*frames)[f]), speed(leg, f));
  }
  // How much the foot stands on its toe rather than its heel, 0..1: from the ankle at its
  // standing height up to 2 cm above it (a heel lifting off, the toe still down).
  double pivot(const Leg& leg, const WorldFrame& w) const {
    if (leg.s_toe < 0) return 0;
    const double lift = ankle_lift(leg, w);
    return std::clamp(lift / 0.02, 0.0, 1.0);
  }
  // How near the floor the source's toe is, 0..1: 1 within 2 cm, 0 from 4 cm (the toe's part
  // of the height rule).
  double toe_down(const Leg& leg, const WorldFrame& w) const {
    if (leg.s_toe < 0) return 0;
    return std::clamp((0.04 - (w.position[leg.s_toe].y() - s_floor)) / 0.02, 0.0, 1.0);
  }
  // Where along the source's foot (0 its ankle, 1 its toe) its still point is at frame f, from
  // the two's horizontal speeds over the frames either side: ankle / (ankle + toe), 1 with the
  // toe still and the ankle moving (the foot rolling over its toe before the heel has risen
  // 2 cm: Bandai's happy walk, ankle 0.3 leg lengths/s over a toe at 0.08), 0 the other way
  // (a heel strike), 0.5 with both still. The planner moves that point of the model's foot as
  // the source's: a foot standing flat while it turns a little (Xia's, toes at 0.02 leg
  // lengths/s) then keeps its toe nearer the source's than its ankle alone did.
  // And a foot whose heel has begun to rise, its toe down, stands on its toe: fully once the
  // ankle is kHeelUp over its standing height (pivot reaches 1 only at 2 cm). On a heel
  // rising slowly the toe can move faster than the ankle (Xia, right foot, frames 49-55: the
  // still point by the speeds 0.1-0.5), and the model's foot, 0.29 leg lengths on hatsune_miku
  // against Xia's 0.16, turned as the source's about a point short of its toe, moved its toe
  // 1.2-1.3 times the source's (1.11 over the take). Not for a flat foot: turned about its
  // toe, the synthetic dance's mid-foot turn cost the key reduction 44 keys (474 -> 518).
  static constexpr double kHeelUp = 0.01;  // metres
  double toe_anchor(const Leg& leg, std::size_t f) const {
    if (leg.s_toe < 0) return 0;
    const std::size_t a = f > 0 ? f - 1 : f, b = std::min(f + 1, frames->size() - 1);
    if (a == b) return 0;
    const WorldFrame& w = (*frames)[f];
    const double lift = ankle_lift(leg, w);
    const double on_toe = toe_down(leg, w) * std::clamp(lift / kHeelUp, 0.0, 1.0);
    auto flat = [](Vec3 v) { v.y() = 0; return v.norm(); };
    const double per = fps / static_cast<double>(b - a);
    const double ankle = flat((*frames)[b].position[leg.s_ankle] - (*frames)[a].position[leg.s_ankle]) * per;
    const double toe = flat((*frames)[b].position[leg.s_toe] - (*frames)[a].position[leg.s_toe]) * per;
    return std::max(on_toe, ankle + toe > 1e-9 ? ankle / (ankle + toe) : 0.5);
  }
  Vec3 planted_ankle(const Leg& leg, const WorldFrame& w) const {
    const Vec3& sa = w.position[leg.s_ankle];
    const double lift = ankle_lift(leg, w);
    Vec3 placed = scale * sa;
    placed.y() = t_toe_y + leg.model_ankle_height + scale * lift;
    return placed;
  }
};

// The planting's plan (stage 5), read by the per-frame solve. Body offset (MMD units, world)
// added to the root per frame. Legs of other proportions than the dancer's put a planted foot
// elsewhere than the source's foot, frame by frame; moving the whole body by that difference
// keeps the foot planted and every bone direction exact, where bending the leg onto the foot
// would cost degrees. With both feet down, the body takes their contact-weighted mean and each
// leg bends only for what is left; off the floor, the offset runs linearly between the
// contacts on either side.
struct Planting {
  Planting(std::size_t frames, std::size_t legs)
      : body_offset(frames, Vec3::Zero()), ankle_by_direction(frames * legs), model_foot(frames * legs, Vec3::Zero()),
        foot_goal(frames * legs) {}
  std::vector<Vec3> body_offset;         // per frame, MMD units
  std::vector<Vec3> ankle_by_direction;  // per frame x leg: the ankle with the legs on direction
  std::vector<Vec3> model_foot;          // per frame x leg: ankle -> toe as planted, MMD units, world
  std::vector<Vec3> foot_goal;           // per frame x leg: where a planted ankle goes
  std::vector<double> stance;            // per frame x leg: the planner's standing weight, 0..1
  bool planned = false;                  // stance and foot_goal hold the planner's
  bool measuring = false;  // the first pass: record ankle_by_direction, plant nothing
};

// ---- Stage 4: the per-frame solve ----
// One frame's working pose: each thread has its own (a frame reads none of another's).
struct FramePose {
  explicit FramePose(std::size_t bones)
      : world_rot(bones), world_pos(bones), mapped_rot(bones), effective(bones, Quat::Identity()) {}
  std::vector<Quat> world_rot;
  std::vector<Vec3> world_pos;   // MMD units
  std::vector<Quat> mapped_rot;  // world rotations of the mapped bones
  std::vector<Quat> effective;   // local rotation after inherit
  double lowest_toe = std::numeric_limits<double>::max();  // MMD units, over this pose's frames
};

// Poses one frame of the model from the source's frame: every mapped bone's world rotation
// (stage 2's segments, spine and hips), the root on the source's hips (scaled, plus the
// planting's body offset), the legs along the source's directions, then, in plant mode, the
// standing feet put where the source's are. Writes the frame's keys (rotations, root
// translation), its effective local rotations and its IK targets' positions. Frames are
// independent: any thread may solve any frame.
class FrameSolver {
 public:
  FrameSolver(const Skeleton& src, const SourceWorld& sw, const MmdSkeleton& tgt, const Plan& plan,
              const RetargetOptions& options, Planting& planting, MmdTrack& track, std::vector<Quat>& eff_all,
              std::vector<std::vector<Vec3>>& ik_goal)
      : src_(src), sw_(sw), tgt_(tgt), p_(plan), options_(options), planting_(planting), track_(track),
        eff_all_(eff_all), ik_goal_(ik_goal),
        contact_{plan.ground.s_floor, plan.ground.t_toe_y, plan.scale, &sw.frames, 30.0} {}

  void solve(std::size_t f, FramePose& fp) const {
    const WorldFrame& w = sw_.frames[f];
    rotate_mapped(f, w, fp);
    place_root(f, w, fp);
    // Legs, first along the source's directions; then, while the source's foot is on its
    // floor, with the ankle put where the source's ankle is (scaled): a planted source foot
    // stays planted on the model whatever the two legs' proportions. The blend goes from full
    // placement with the ankle within 2 cm of its standing height to none 8 cm higher.
    std::vector<LegPose> by_direction(p_.legs.size());
    for (std::size_t i = 0; i < p_.legs.size(); ++i) {
      const Leg& leg = p_.legs[i];
      by_direction[i] = solve_leg(leg, (w.position[leg.s_knee] - w.position[leg.s_thigh]).normalized(),
                                  (w.position[leg.s_ankle] - w.position[leg.s_knee]).normalized(),
                                  (delta(f, leg.s_thigh) * leg.align_thigh).normalized(),
                                  p_.knee_twist[f * p_.legs.size() + i]);
      fp.mapped_rot[leg.thigh] = by_direction[i].thigh;
      fp.mapped_rot[leg.knee] = by_direction[i].knee;
    }
    pose_pass(f, fp);
    if (planting_.measuring) {
      for (std::size_t i = 0; i < p_.legs.size(); ++i) {
        const Leg& leg = p_.legs[i];
        planting_.ankle_by_direction[f * p_.legs.size() + i] = fp.world_pos[leg.ankle];
        if (leg.foot_segment >= 0) {
          const Segment& fs = p_.segments[leg.foot_segment];
          planting_.model_foot[f * p_.legs.size() + i] =
              foot_rotation(leg, w, fp.mapped_rot[leg.ankle], contact_.height_weight(leg, w)) * fs.rest_dir;
        }
      }
      return;
    }
    if (options_.plant_feet && !p_.legs.empty() && plant_feet(f, w, by_direction, fp)) pose_pass(f, fp);
    for (int t : p_.ground.t_toes) fp.lowest_toe = std::min(fp.lowest_toe, fp.world_pos[t].y());
    for (std::size_t k = 0; k < p_.ik_bones.size(); ++k)
      ik_goal_[k][f] = fp.world_pos[tgt_.bones[p_.ik_bones[k]].ik->target];
  }

 private:
  Quat delta(std::size_t f, int j) const { return sw_.frames[f].rotation[j] * sw_.rest_inverse[j]; }

  // World rotations of the mapped bones but the legs (independent of the model hierarchy).
  void rotate_mapped(std::size_t f, const WorldFrame& w, FramePose& fp) const {
    std::vector<Quat>& mapped_rot = fp.mapped_rot;
    for (const Segment& s : p_.segments) {
      const Quat r0 = (delta(f, s.source) * s.align).normalized();
      if (s.rest_delta) {
        mapped_rot[s.target] = r0;
        continue;
      }
      const Vec3 want = end_point(src_, w, s.source, s.source_end) - w.position[s.source];
      mapped_rot[s.target] = swing_to(r0, s.rest_dir, want);
    }
    const SpinePlan& sp = p_.spine;
    if (!sp.spine.empty()) {
      std::vector<Vec3> pts;
      pts.reserve(sp.s_chain.size());
      for (int j : sp.s_chain) pts.push_back(w.position[j]);
      for (const SpineBone& sb : sp.spine) {
        const Quat r0 = (delta(f, sb.twist_joint) * sb.align).normalized();
        const Vec3 want = polyline_point(pts, sp.s_fractions, sb.to) - polyline_point(pts, sp.s_fractions, sb.from);
        mapped_rot[sb.target] = swing_to(r0, sb.rest_dir, want);
      }
    }
    const HipsPlan& h = p_.hips;
    if (h.t_hips >= 0 && h.s_hips >= 0) {
      // The hips' rotation, then swung so the model's thigh line lies along the source's: in
      // CMU-style files a hip joint (LHipJoint) between the hips and the thigh moves the
      // thighs, so the hips joint's rotation alone misses their line by degrees (3.4 on Xia).
      mapped_rot[h.t_hips] = (delta(f, h.s_hips) * h.hips_align).normalized();
      if (h.hips_lines)
        mapped_rot[h.t_hips] =
            swing_to(mapped_rot[h.t_hips], h.t_hips_line, w.position[h.s_hips_l] - w.position[h.s_hips_r]);
    }
  }

  // Locals through the hierarchy. A mapped bone's effective local rotation is whatever puts
  // it at its world rotation; an unmapped bone's is identity, or what its inherit (付与)
  // gives it (足D follows 足). The key of a mapped bone that also inherits (上半身3 taking 0.4
  // of 上半身2) is its effective rotation with the inherited part taken out, because MMD
  // multiplies it back in: effective = key * power(inherit parent's effective, ratio).
  void pose_pass(std::size_t f, FramePose& fp) const {
    for (int b : p_.order) {
      const MmdBone& bone = tgt_.bones[b];
      const int p = bone.parent;
      const Quat parent_rot = p >= 0 ? fp.world_rot[p] : Quat::Identity();
      const bool inherits = bone.inherit_rotation && bone.inherit_parent >= 0;
      const Quat inherited = inherits ? inherit_power(fp.effective[bone.inherit_parent], bone.inherit_ratio)
                                      : Quat::Identity();
      Quat key = Quat::Identity();
      if (p_.is_mapped[b]) {
        fp.effective[b] = (parent_rot.conjugate() * fp.mapped_rot[b]).normalized();
        key = (fp.effective[b] * inherited.conjugate()).normalized();
      } else {
        fp.effective[b] = inherited;
      }
      fp.world_rot[b] = (parent_rot * fp.effective[b]).normalized();
      if (p_.ancestry.column[b] >= 0) eff_all_[f * p_.ancestry.count + p_.ancestry.column[b]] = fp.effective[b];
      // Its sign made continuous once every frame is posed. A bone the track does not store is
      // not mapped: its key is the identity, which the track reads for it.
      if (track_.stored(b)) track_.rot(f, b) = key;
      const Vec3 rel =
          bone.position - (p >= 0 ? tgt_.bones[p].position : Vec3::Zero()) + std::as_const(track_).pos(f, b);
      fp.world_pos[b] = p >= 0 ? Vec3(fp.world_pos[p] + fp.world_rot[p] * rel) : rel;
    }
  }

  // Root: the model's 下半身 follows the source hips, scaled, heights measured from the
  // source's floor (its lowest toe over the take) up from the model's rest toe height.
  // Anchored between the thighs, where the legs hang from, so the model's legs reach as far
  // as the source's whatever the height of 下半身 above them.
  void place_root(std::size_t f, const WorldFrame& w, FramePose& fp) const {
    const int t_hips = p_.hips.t_hips, s_hips = p_.hips.s_hips;
    const int root_mover = p_.ground.root_mover, groove = p_.ground.groove;
    if (root_mover < 0 || s_hips < 0 || t_hips < 0) return;
    const std::vector<Leg>& legs = p_.legs;
    Vec3 s_anchor = w.position[s_hips];
    Vec3 t_offset = Vec3::Zero();  // model anchor from 下半身, at this frame's pelvis rotation
    if (legs.size() == 2) {
      s_anchor = 0.5 * (w.position[legs[0].s_thigh] + w.position[legs[1].s_thigh]);
      const Vec3 mid = 0.5 * (tgt_.bones[legs[0].thigh].position + tgt_.bones[legs[1].thigh].position);
      t_offset = fp.mapped_rot[t_hips] * (mid - tgt_.bones[t_hips].position);
    }
    Vec3 want = p_.scale * s_anchor;
    want.y() = p_.ground.t_toe_y + p_.scale * (s_anchor.y() - p_.ground.s_floor);
    const Vec3 move = want - t_offset - tgt_.bones[t_hips].position;
    const Vec3 moved = move + planting_.body_offset[f];
    if (groove >= 0) {
      track_.pos(f, root_mover) = Vec3(moved.x(), 0, moved.z());
      track_.pos(f, groove) = Vec3(0, moved.y(), 0);
    } else {
      track_.pos(f, root_mover) = moved;
    }
  }

  // Plant mode: each standing leg's ankle onto its goal (the planting's, or the source's ankle
  // scaled when no root moves), blended by contact weight from the ankle the directions gave;
  // and the toe where the source's toe is from its ankle (both scaled, the planted ankle's
  // way), so the foot does not slide as it rolls. Relative to the ankle: the ankle's goal is
  // not the source's scaled ankle wherever the body or the foot's drift moved it, and aiming at
  // the source's toe there would swing the foot about. The foot is aimed by the height rule
  // alone (ContactRule::height_weight), not by the standing weight: that one drops from 1 to 0
  // within a frame as the source's foot speeds up to lift off, its toe still on the floor, and
  // the foot swung back to the source's rotation then (the rest poses' pitches differ) threw
  // the toe forward (Bandai's normal walk on hatsune_miku, toe-off: 0.47 units in a frame
  // against the source's 0.17). The measuring pass aims it alike, so the planner's model_foot is
  // the foot this pass poses. True when a leg moved (pose again).
  bool plant_feet(std::size_t f, const WorldFrame& w, const std::vector<LegPose>& by_direction,
                  FramePose& fp) const {
    bool moved = false;
    const std::vector<Leg>& legs = p_.legs;
    for (std::size_t i = 0; i < legs.size(); ++i) {
      const Leg& leg = legs[i];
      const double wgt = planting_.planned ? planting_.stance[f * legs.size() + i] : contact_.weight(leg, f);
      const double aim = contact_.height_weight(leg, w);
      if (wgt <= 0) {
        if (aim > 0) {
          fp.mapped_rot[leg.ankle] = foot_rotation(leg, w, fp.mapped_rot[leg.ankle], aim);
          moved = true;
        }
        continue;
      }
      const Vec3 placed =
          p_.ground.root_mover >= 0 ? planting_.foot_goal[f * legs.size() + i] : contact_.planted_ankle(leg, w);
      const Vec3 goal = (1 - wgt) * fp.world_pos[leg.ankle] + wgt * placed;
      const LegPose lp = place_leg(leg, fp.world_pos[leg.thigh], goal, by_direction[i]);
      fp.mapped_rot[leg.thigh] = lp.thigh;
      fp.mapped_rot[leg.knee] = lp.knee;
      fp.mapped_rot[leg.ankle] = foot_rotation(leg, w, fp.mapped_rot[leg.ankle], aim);
      moved = true;
    }
    return moved;
  }

  // The foot's world rotation in plant mode: `unaimed` (the source's rotation, stage 2) swung,
  // by the weight `wgt` (0..1), so the foot points from the planted ankle at the source's toe
  // (both scaled), where the leg aims its toe.
  Quat foot_rotation(const Leg& leg, const WorldFrame& w, const Quat& unaimed, double wgt) const {
    if (leg.foot_segment < 0 || !leg.aim_toe || wgt <= 0) return unaimed;
    const Segment& fs = p_.segments[leg.foot_segment];
    const Vec3& st = w.position[fs.source_end >= 0 ? fs.source_end : fs.source];
    Vec3 toe = p_.scale * st;
    toe.y() = p_.ground.t_toe_y + p_.scale * (st.y() - p_.ground.s_floor);
    const Quat aimed = swing_to(unaimed, fs.rest_dir, toe - contact_.planted_ankle(leg, w));
    return unaimed.slerp(wgt, aimed).normalized();
  }

  const Skeleton& src_;
  const SourceWorld& sw_;
  const MmdSkeleton& tgt_;
  const Plan& p_;
  const RetargetOptions& options_;
  Planting& planting_;  // read, and written by the measuring pass
  MmdTrack& track_;
  std::vector<Quat>& eff_all_;
  std::vector<std::vector<Vec3>>& ik_goal_;
  ContactRule contact_;
};

// Every frame solved, in contiguous blocks on the threads; returns the lowest toe (MMD units),
// the least of the blocks' (a minimum does not depend on the order it is taken in).
double solve_frames(const FrameSolver& solver, std::size_t frames, std::size_t bones, std::size_t workers) {
  std::vector<double> block_lowest;
  std::mutex lowest_mutex;
  detail::parallel_blocks(frames, workers, 64, [&](std::size_t first, std::size_t last, std::size_t) {
    FramePose fp(bones);
    for (std::size_t f = first; f < last; ++f) solver.solve(f, fp);
    const std::lock_guard<std::mutex> lock(lowest_mutex);
    block_lowest.push_back(fp.lowest_toe);
  });
  double lowest_toe = std::numeric_limits<double>::max();
  for (double low : block_lowest) lowest_toe = std::min(lowest_toe, low);
  return lowest_toe;
}

// ---- Stage 5: planting (plant mode with a root bone) ----
// The most a standing leg is bent off the source's directions to keep its foot where the
// source's is, in leg lengths (thigh + shin): 1.1 %, 0.103 units on a 9.4-unit leg. With both
// feet down the body can only follow their mean, and what the two feet ask apart grows for as
// long as both stay down (Perfume's long stances: 0.2 units a leg, the thigh 7 degrees off the
// source's on sample_model); past this the foot slides instead. At 1.25 % Perfume's left leg on
// the default skeleton, hyper-extended 17 degrees by the source, was bent 7 degrees forward to
// hold its foot (p99 off the source 4.015 deg, the plant bound 3.860; 3.809 at 1.1 %), while the
// feet's slide ratios moved by 0.005 at most (the largest 1.044 against the bound 1.05). At 1 %
// (3.632) three.js played the reduced VMD's knees 0.0014 units past the tolerance at two frames
// where odoru's evaluator met it (ThreeJs.PlaysTheReducedVmd..., key_reduction_accept): the
// runtimes' knee IK differ there, and the figure is not worth the disagreement.
constexpr double kMaxDrift = 0.011;

// A first pass of the solve with every leg bone on the source's direction records where each
// model ankle then is; plan_body_offset turns that and the source's contacts into the body
// offset and the planted ankles' goals, which the second (real) pass uses.
void plan_planting(const FrameSolver& solver, const SourceWorld& sw, const Plan& p, const Motion& motion,
                   std::size_t nb, std::size_t workers, Planting& planting) {
  const std::size_t frames = motion.frames;
  const ContactRule contact{p.ground.s_floor, p.ground.t_toe_y, p.scale, &sw.frames, motion.fps};
  planting.measuring = true;
  solve_frames(solver, frames, nb, workers);
  planting.measuring = false;
  const std::size_t legs = p.legs.size();
  // Horizontally the source's feet move on the model by the smaller of the hip-height ratio and
  // the legs' (thigh + shin): a foot that slides or turns on the floor then slides no further
  // than the source's by either measure (hip heights differ by the ankle and foot below the
  // leg: CMU's and Xia's legs scaled by the hip-height ratio come out 12-19 % longer than the
  // models', and their feet slid 1.1-1.2 times the source's in leg lengths for it alone).
  std::vector<FootSample> samples(frames * legs);
  double max_drift = 0;  // MMD units
  for (const Leg& leg : p.legs)
    max_drift += kMaxDrift * (leg.thigh_length + leg.shin_length) / static_cast<double>(legs);
  for (std::size_t f = 0; f < frames; ++f) {
    const WorldFrame& w = sw.frames[f];
    for (std::size_t i = 0; i < legs; ++i) {
      const Leg& leg = p.legs[i];
      const Vec3& sa = w.position[leg.s_ankle];
      FootSample& x = samples[f * legs + i];
      x.contact = contact.height_weight(leg, w);
      x.source_speed = contact.speed(leg, f);
      x.planted = contact.planted_ankle(leg, w);
      const double fs_scale = std::min(p.scale, leg.leg_scale);
      x.planted.x() = fs_scale * sa.x();
      x.planted.z() = fs_scale * sa.z();
      x.by_direction = planting.ankle_by_direction[f * legs + i];
      x.model_foot = planting.model_foot[f * legs + i];
      if (leg.foot_segment >= 0) {
        const Segment& fs = p.segments[leg.foot_segment];
        x.source_foot = fs_scale * (w.position[fs.source_end >= 0 ? fs.source_end : fs.source] - sa);
        x.pivot = contact.pivot(leg, w);
        x.toe_anchor = contact.toe_anchor(leg, f);
        x.standing_y = p.ground.t_toe_y + leg.model_ankle_height;
      }
    }
  }
  detail::plan_body_offset(legs, frames, motion.fps, samples, max_drift, planting.body_offset, planting.foot_goal,
                           &planting.stance);
  planting.planned = true;
}

// ---- Stage 6: the keys finished: signs, floor, IK bones ----
// Keys' signs continuous (each key on the same side as the one before it, as MMD interpolates);
// a capture's take put on the model's floor (its lowest toe, MMD units, on the model's rest toe
// height; an MMD source already stands on MMD's ground); every IK bone keyed on its chain
// target's FK position, so the written VMD plays with IK on as the solve posed it.
void finish_keys(const MmdSkeleton& tgt, const Plan& p, const RetargetOptions& options, double lowest_toe,
                 const std::vector<Quat>& eff_all, std::vector<std::vector<Vec3>>& ik_goal, std::size_t workers,
                 RetargetResult& out) {
  MmdTrack& track = out.track;
  const std::size_t frames = track.frames, nb = track.bones;
  for (std::size_t f = 1; f < frames; ++f)
    for (std::size_t b = 0; b < nb; ++b)
      if (track.stored(b) && track.rot(f, b).dot(track.rot(f - 1, b)) < 0)
        track.rot(f, b).coeffs() = -track.rot(f, b).coeffs();

  const bool mmd_source = options.source_on_mmd_ground;
  out.floor_shift = !mmd_source && frames > 0 && !p.ground.t_toes.empty() ? p.ground.t_toe_y - lowest_toe : 0;
  const int height_bone = p.ground.groove >= 0 ? p.ground.groove : p.ground.root_mover;
  if (height_bone >= 0) {
    for (std::size_t f = 0; f < frames; ++f) track.pos(f, height_bone).y() += out.floor_shift;
  }
  for (auto& goals : ik_goal)
    for (Vec3& g : goals) g.y() += out.floor_shift;

  if (options.ik && !p.ik_bones.empty())
    key_ik_bones(tgt, p.order, p.ancestry, eff_all, p.ik_bones, ik_goal, track, workers);
}

}  // namespace

RetargetResult retarget(const Skeleton& src, const Motion& motion, const MmdSkeleton& tgt,
                        const RetargetOptions& options) {
  RetargetResult out;
  out.ik = options.ik;
  const std::size_t frames = motion.frames;
  const std::size_t nb = tgt.bones.size();
  const std::size_t workers = detail::worker_count(options.threads);

  // Stage 1: the source's world poses (the dancer's own facing) and the reference pose.
  const SourceWorld sw = source_world(src, motion, options, out.notes);
  out.reference_frame = sw.reference_frame;

  // Stage 2: which model bone follows which source joints; stage 3: scale, floors, root bones.
  Plan p;
  p.segments = plan_segments(src, tgt, sw, out);
  p.legs = plan_legs(src, tgt, sw, out);
  p.hips = plan_hips(src, tgt, sw, out);
  p.spine = plan_spine(src, tgt, sw, p.hips.t_hips, p.hips.s_hips, out);
  p.knee_twist = plan_knee_twist(sw, p.legs, motion.fps, /*sideways=*/!options.plant_feet);
  p.ground = measure_ground(src, tgt, sw, options, p.hips.t_hips, p.segments, p.legs, out);
  p.scale = out.scale;
  p.is_mapped = mapped_bones(p, nb);
  p.order = parent_first_order(tgt);
  for (std::size_t b = 0; b < nb; ++b)
    if (tgt.bones[b].ik && tgt.bones[b].ik->target >= 0) p.ik_bones.push_back(static_cast<int>(b));
  p.ancestry = ik_ancestry(tgt, p.ik_bones);

  MmdTrack& track = out.track;
  // Stored: the bones the solve writes (mapped, root mover, グルーブ) and the IK bones.
  std::vector<std::uint8_t> stored = p.is_mapped;
  stored.resize(nb, 0);
  if (p.ground.root_mover >= 0) stored[p.ground.root_mover] = 1;
  if (p.ground.groove >= 0) stored[p.ground.groove] = 1;
  for (int b : p.ik_bones) stored[b] = 1;
  track.resize(frames, nb, stored);
  for (std::size_t b = 0; b < nb; ++b) track.keyed[b] = static_cast<std::uint8_t>(p.is_mapped[b]);
  if (p.ground.root_mover >= 0) track.keyed[p.ground.root_mover] = 1;
  if (p.ground.groove >= 0) track.keyed[p.ground.groove] = 1;

  // Stages 4 and 5: every frame solved, in plant mode after a first pass that plans the body's
  // offset and the planted ankles.
  std::vector<Quat> eff_all(frames * p.ancestry.count);  // local rotations after inherit (ancestry)
  std::vector<std::vector<Vec3>> ik_goal(p.ik_bones.size(), std::vector<Vec3>(frames));
  Planting planting(frames, p.legs.size());
  const FrameSolver solver(src, sw, tgt, p, options, planting, track, eff_all, ik_goal);
  if (options.plant_feet && !p.legs.empty() && p.ground.root_mover >= 0)
    plan_planting(solver, sw, p, motion, nb, workers, planting);
  const double lowest_toe = solve_frames(solver, frames, nb, workers);

  // Stage 6: signs, floor, IK keys.
  finish_keys(tgt, p, options, lowest_toe, eff_all, ik_goal, workers, out);
  return out;
}

std::string english(const Note& n) {
  auto arg = [&](std::size_t i) { return i < n.args.size() ? n.args[i] : std::string(); };
  auto why = [](const std::string& key) -> std::string {
    if (key == "leg") return "a leg does not point down";
    if (key == "spine") return "the spine is not upright";
    if (key == "arm") return "an arm is raised";
    if (key == "hips") return "the hips' left-right line is not horizontal";
    return key;
  };
  switch (n.code) {
    case NoteCode::kText: return arg(0);
    case NoteCode::kKeysKeptOut: return fmt::format("keys for \"{}\" kept out: the model has no such bone", arg(0));
    case NoteCode::kReferenceFrame:
      return fmt::format("the source's zero-rotation pose is not a standing pose ({}): bones aligned on frame {} (30 "
                         "fps), the one closest to standing",
                         why(arg(0)), arg(1));
    case NoteCode::kRoleNotMapped: return fmt::format("{} not mapped: the {} has no such bone", arg(0), arg(1));
    case NoteCode::kLegNotMapped: return fmt::format("{} leg not mapped (missing bones)", arg(0));
    case NoteCode::kHipsNotMapped: return "hips not mapped: no 下半身 on the model or no hips in the source";
    case NoteCode::kSpineNotMapped: return "spine not mapped: 首 or the source's neck is missing";
    case NoteCode::kNoLegsToScale: return "no legs to measure: scale is 1:1 in metres";
    case NoteCode::kNoCenter: return "no センター on the model: the root translation goes on 下半身";
  }
  return arg(0);
}

formats::VmdMotion to_vmd(const RetargetResult& r, const MmdSkeleton& tgt) {
  namespace text = formats::text;
  formats::VmdMotion vmd;
  vmd.model_name = text::to_field<20>(text::utf8_to_cp932(tgt.model_name).bytes);
  const MmdTrack& t = r.track;
  const auto linear = formats::BoneInterpolation::make(
      {formats::kLinearBezier, formats::kLinearBezier, formats::kLinearBezier, formats::kLinearBezier});
  // One key per keyed bone and frame, the array sized once (a 5-minute dance's is 25 MB: grown
  // by doubling it was copied over and over, and briefly held twice).
  std::size_t keyed = 0;
  for (std::size_t b = 0; b < t.bones; ++b) keyed += t.keyed[b] ? 1 : 0;
  vmd.bones.reserve(keyed * t.frames);
  for (std::size_t b = 0; b < t.bones; ++b) {
    if (!t.keyed[b]) continue;
    const auto name = text::to_field<15>(tgt.bones[b].name_cp932);
    for (std::size_t f = 0; f < t.frames; ++f) {
      formats::BoneKey k;
      k.name = name;
      k.frame = static_cast<std::uint32_t>(f);
      const Vec3& p = t.pos(f, b);
      const Quat& q = t.rot(f, b);
      k.position = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
      k.rotation = {static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()),
                    static_cast<float>(q.w())};
      k.interpolation = linear;
      vmd.bones.push_back(k);
    }
  }
  if (!r.ik) {
    formats::ShowIkKey key;
    key.frame = 0;
    for (const MmdBone& bone : tgt.bones) {
      if (!bone.ik) continue;
      formats::IkState s;
      s.name = text::to_field<20>(bone.name_cp932);
      s.enabled = 0;
      key.ik.push_back(s);
    }
    if (!key.ik.empty()) vmd.show_ik.push_back(key);
  }
  return vmd;
}

}  // namespace odoru::retarget
