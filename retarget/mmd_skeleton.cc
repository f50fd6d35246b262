// MmdSkeleton from PMX / PMD models, and odoru's own default standard skeleton.
#include "retarget/mmd_skeleton.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <string_view>

#include "formats/pmd.h"
#include "formats/pmx.h"
#include "formats/text.h"

namespace odoru::retarget {
namespace {

Vec3 to_vec(const std::array<float, 3>& v) { return Vec3(v[0], v[1], v[2]); }

std::string cp932_of(std::string_view utf8) { return formats::text::utf8_to_cp932(utf8).bytes; }

bool finite(const Vec3& v) { return v.allFinite(); }

// MMD's implicit knee limit (PMD has none stored; MMD, three.js's MMDLoader and MMDAgent bend a
// PMD link called ...ひざ only backwards about X): X in [-180 deg, -0.5 deg] in MMD's own axes
// (a negative X turn swings the shin backwards, towards +Z).
IkLink knee_link(int bone) {
  IkLink link;
  link.bone = bone;
  link.limited = true;
  link.min = Vec3(-std::numbers::pi, 0, 0);
  link.max = Vec3(-0.5 * std::numbers::pi / 180.0, 0, 0);
  return link;
}

}  // namespace

Quat inherit_power(const Quat& q, double ratio) {
  // slerp(1, q, ratio) = the turn about q's axis by ratio x q's angle, on q's shortest arc
  // (w >= 0, angle <= 180 deg), as three.js's GrantSolver (Quaternion.slerp extrapolates for a
  // negative t) and MMDAgent (the inverse for a negative ratio) compute it.
  if (ratio == 1.0) return q;
  if (ratio == 0.0) return Quat::Identity();
  Quat p = q;
  if (p.w() < 0) p.coeffs() = -p.coeffs();
  if (ratio == -1.0) return p.conjugate();
  const double s = p.vec().norm();
  if (!(s > 1e-15)) return Quat::Identity();  // no turn (also NaN)
  const double angle = 2.0 * std::atan2(s, p.w());
  return Quat(Eigen::AngleAxisd(ratio * angle, p.vec() / s));
}

int MmdSkeleton::find(std::string_view name) const {
  for (std::size_t i = 0; i < bones.size(); ++i)
    if (bones[i].name == name) return static_cast<int>(i);
  return -1;
}

std::vector<int> MmdSkeleton::evaluation_order() const {
  std::vector<int> order(bones.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [this](int a, int b) {
    const MmdBone& x = bones[a];
    const MmdBone& y = bones[b];
    if (x.after_physics != y.after_physics) return !x.after_physics;
    return x.layer < y.layer;  // stable: index order within a layer
  });
  return order;
}

Vec3 MmdSkeleton::tail_position(int bone) const {
  if (bone < 0 || bone >= static_cast<int>(bones.size())) return Vec3::Zero();
  const MmdBone& b = bones[bone];
  if (b.tail_bone >= 0 && b.tail_bone < static_cast<int>(bones.size()))
    return bones[b.tail_bone].position;
  return b.position + b.tail_offset;
}

MmdSkeleton skeleton_from_pmx(const formats::PmxModel& model) {
  using formats::PmxBone;
  MmdSkeleton s;
  s.model_name = model.name;
  const int n = static_cast<int>(model.bones.size());
  auto valid = [n](std::int32_t i) { return i >= 0 && i < n; };
  s.bones.resize(model.bones.size());
  for (int i = 0; i < n; ++i) {
    const PmxBone& p = model.bones[i];
    MmdBone& b = s.bones[i];
    b.name = p.name;
    b.name_cp932 = cp932_of(p.name);
    // A parent out of range or the bone itself (damaged files) makes a root.
    b.parent = valid(p.parent) && p.parent != i ? p.parent : -1;
    b.position = to_vec(p.position);
    if (!finite(b.position)) b.position = Vec3::Zero();
    b.layer = p.layer;
    b.after_physics = p.has(PmxBone::kAfterPhysics);
    b.rotatable = p.has(PmxBone::kRotatable);
    b.movable = p.has(PmxBone::kMovable);
    b.inherit_rotation = p.has(PmxBone::kInheritRotation);
    b.inherit_translation = p.has(PmxBone::kInheritTranslation);
    b.inherit_local = p.has(PmxBone::kLocalInherit);
    if ((b.inherit_rotation || b.inherit_translation) && valid(p.inherit_parent) &&
        p.inherit_parent != i && std::isfinite(p.inherit_ratio)) {
      b.inherit_parent = p.inherit_parent;
      b.inherit_ratio = p.inherit_ratio;
    } else {
      b.inherit_rotation = b.inherit_translation = false;
    }
    if (p.has(PmxBone::kFixedAxis)) {
      const Vec3 axis = to_vec(p.fixed_axis);
      // A zero (or broken) axis allows no rotation at all; keep it as zero.
      b.fixed_axis = finite(axis) && axis.norm() > 1e-12 ? axis.normalized() : Vec3::Zero();
    }
    if (p.has(PmxBone::kTailIsBone)) {
      b.tail_bone = valid(p.tail_bone) ? p.tail_bone : -1;
    } else {
      b.tail_offset = to_vec(p.tail_offset);
      if (!finite(b.tail_offset)) b.tail_offset = Vec3::Zero();
    }
    if (p.has(PmxBone::kIk)) {
      IkChain chain;
      chain.target = valid(p.ik.target) ? p.ik.target : -1;
      chain.loops = std::max<std::int32_t>(p.ik.loop_count, 0);
      chain.limit_angle = std::isfinite(p.ik.limit_angle) ? p.ik.limit_angle : 0.0;
      for (const formats::PmxIkLink& l : p.ik.links) {
        if (!valid(l.bone)) continue;
        IkLink link;
        link.bone = l.bone;
        link.limited = l.has_limit != 0;
        if (link.limited) {
          const Vec3 a = to_vec(l.limit_min), c = to_vec(l.limit_max);
          // Some editors write min > max; the range is what matters (babylon-mmd does the same).
          link.min = a.cwiseMin(c);
          link.max = a.cwiseMax(c);
          if (!finite(link.min) || !finite(link.max)) link.limited = false;
        }
        chain.links.push_back(link);
      }
      b.ik = std::move(chain);
    }
  }
  return s;
}

MmdSkeleton skeleton_from_pmd(const formats::PmdModel& model) {
  MmdSkeleton s;
  s.model_name = model.name;
  const int n = static_cast<int>(model.bones.size());
  auto valid = [n](int i) { return i >= 0 && i < n; };
  s.bones.resize(model.bones.size());
  for (int i = 0; i < n; ++i) {
    const formats::PmdBone& p = model.bones[i];
    MmdBone& b = s.bones[i];
    b.name = p.name;
    // The raw field up to its NUL: exactly the bytes MMD compares (a PMD name is already cut to
    // 20 bytes, possibly inside a character, which a UTF-8 round trip would lose).
    const auto raw = formats::text::until_nul(p.name_raw);
    b.name_cp932.assign(reinterpret_cast<const char*>(raw.data()), raw.size());
    b.parent = p.parent != formats::kPmdNoBone && valid(p.parent) && p.parent != i ? p.parent : -1;
    b.position = to_vec(p.position);
    if (!finite(b.position)) b.position = Vec3::Zero();
    // PMD has no deform layers: everything is layer 0, evaluated in index order (MMD solves PMD
    // IK chains in the IK list's order; models list them in bone order in practice).
    b.layer = 0;
    b.rotatable = true;
    // Types: 0 rotate, 1 rotate + move, 2 IK, 3 unknown, 4 under IK, 5 rotation influenced,
    // 6 IK target, 7 invisible, 8 twist, 9 rotation follower.
    b.movable = p.type == 1 || p.type == 2;
    const int tail = p.tail != formats::kPmdNoBone && p.tail != 0 && valid(p.tail) ? p.tail : -1;
    b.tail_bone = tail;
    switch (p.type) {
      case 5:
        // 回転影響下: the rotation comes from the bone in the IK-parent field (MMDAgent's
        // UNDER_ROTATE replaces the rotation; as an inherit of ratio 1 it composes with the
        // bone's own key, which such bones do not have in practice).
        if (valid(p.ik_parent) && p.ik_parent != i) {
          b.inherit_parent = p.ik_parent;
          b.inherit_ratio = 1.0;
          b.inherit_rotation = true;
        }
        break;
      case 9:
        // 回転連動: follows the `tail` bone's rotation by a signed percentage stored in the
        // IK-parent field (glasses.pmd: 100 and 65436 = -100). The tail field is then no
        // display tail.
        if (valid(p.tail) && p.tail != i) {
          b.inherit_parent = p.tail;
          b.inherit_ratio = static_cast<std::int16_t>(p.ik_parent) / 100.0;
          b.inherit_rotation = true;
          b.tail_bone = -1;
        }
        break;
      case 8:
        // 捩り: turns only about the bone's own direction (PMXEditor's conversion gives it that
        // fixed axis).
        if (tail >= 0) {
          const Vec3 d = to_vec(model.bones[tail].position) - b.position;
          if (finite(d) && d.norm() > 1e-9) b.fixed_axis = d.normalized();
        }
        break;
      default:
        break;
    }
  }
  for (const formats::PmdIk& ik : model.iks) {
    if (!valid(ik.bone)) continue;
    IkChain chain;
    chain.target = valid(ik.target) ? ik.target : -1;
    chain.loops = ik.iterations;
    const float limit = ik.limit_radians();  // stored in units of 4 radians
    chain.limit_angle = std::isfinite(limit) ? limit : 0.0;
    for (std::uint16_t l : ik.chain) {
      if (!valid(l)) continue;
      if (s.bones[l].name.find("ひざ") != std::string::npos) {
        chain.links.push_back(knee_link(l));
      } else {
        IkLink link;
        link.bone = l;
        chain.links.push_back(link);
      }
    }
    s.bones[ik.bone].ik = std::move(chain);  // a second chain on one bone replaces the first
  }
  return s;
}

// ---- the default skeleton --------------------------------------------------------------------
//
// odoru's own proportions for a ~1.6 m figure (1 unit = 8 cm): top of the head at 20 units,
// hip joints (足) at 10.4, knees at 5.7 (0.15 ahead), ankles 1.0 above the floor, toes 1.9 in front (-Z) of
// the ankle on the floor. A-pose: the upper arm and forearm point 37 deg below horizontal.
// Every layer is 0; roots at the origin.
namespace {

struct Builder {
  MmdSkeleton s;

  int add(std::string_view name, std::string_view parent, Vec3 pos, bool movable = false) {
    MmdBone b;
    b.name = std::string(name);
    b.name_cp932 = cp932_of(name);
    b.parent = parent.empty() ? -1 : s.find(parent);
    b.position = pos;
    b.movable = movable;
    s.bones.push_back(std::move(b));
    return static_cast<int>(s.bones.size()) - 1;
  }
  MmdBone& at(std::string_view name) { return s.bones[s.find(name)]; }
  void tail(std::string_view name, std::string_view to) { at(name).tail_bone = s.find(to); }
  void tail(std::string_view name, Vec3 offset) { at(name).tail_offset = offset; }
};

MmdSkeleton build_default() {
  constexpr double kPi = std::numbers::pi;
  Builder k;
  k.s.model_name = "odoru standard";
  k.add("全ての親", "", Vec3(0, 0, 0), true);
  k.add("センター", "全ての親", Vec3(0, 8.0, 0), true);
  k.add("グルーブ", "センター", Vec3(0, 8.2, 0), true);
  k.add("腰", "グルーブ", Vec3(0, 11.2, 0.3));
  k.add("上半身", "腰", Vec3(0, 11.6, 0.2));
  k.add("上半身2", "上半身", Vec3(0, 13.2, 0.2));
  k.add("首", "上半身2", Vec3(0, 16.0, 0.4));
  k.add("頭", "首", Vec3(0, 16.9, 0.2));
  k.add("両目", "頭", Vec3(0, 18.3, -0.9));
  k.add("下半身", "腰", Vec3(0, 11.6, 0.2));

  // Arms: 37 deg below horizontal; the upper arm 3.2 units, the forearm 2.9.
  const double a = 37.0 * kPi / 180.0;
  const Vec3 down_out(std::cos(a), -std::sin(a), 0);  // left arm (+X); mirrored for the right
  for (int side = 0; side < 2; ++side) {
    const std::string lr = side == 0 ? "左" : "右";
    const Vec3 m(side == 0 ? 1 : -1, 1, 1);  // mirror X
    const Vec3 dir = down_out.cwiseProduct(m);
    const Vec3 shoulder = Vec3(0.35, 15.4, 0.3).cwiseProduct(m);
    const Vec3 arm = Vec3(1.5, 15.1, 0.4).cwiseProduct(m);
    const Vec3 elbow = arm + 3.2 * dir;
    const Vec3 wrist = elbow + 2.9 * dir;
    k.add(lr + "肩", "上半身2", shoulder);
    k.add(lr + "腕", lr + "肩", arm);
    k.add(lr + "ひじ", lr + "腕", elbow);
    k.add(lr + "手首", lr + "ひじ", wrist);
    k.tail(lr + "肩", lr + "腕");
    k.tail(lr + "腕", lr + "ひじ");
    k.tail(lr + "ひじ", lr + "手首");
    k.tail(lr + "手首", Vec3(0.9 * dir));
  }
  // Legs, straight down but for a knee 0.6 deg ahead of the hip-ankle line (1.2 deg kinked at
  // rest): enough to tell IK which way the knee bends, little enough that MMD's knee limit
  // (-0.5 deg from rest) still lets the leg be as straight as a dancer's; the toe ahead.
  for (int side = 0; side < 2; ++side) {
    const std::string lr = side == 0 ? "左" : "右";
    const double x = side == 0 ? 0.9 : -0.9;
    k.add(lr + "足", "下半身", Vec3(x, 10.4, 0.2));
    k.add(lr + "ひざ", lr + "足", Vec3(x, 5.7, 0.15));
    k.add(lr + "足首", lr + "ひざ", Vec3(x, 1.0, 0.2));
    k.add(lr + "つま先", lr + "足首", Vec3(x, 0.0, -1.6));
    k.tail(lr + "足", lr + "ひざ");
    k.tail(lr + "ひざ", lr + "足首");
    k.tail(lr + "足首", lr + "つま先");
    // つま先: no tail (zero offset).
  }
  // IK: 足ＩＫ on the ankle, つま先ＩＫ (its child) on the toe; children of 全ての親.
  for (int side = 0; side < 2; ++side) {
    const std::string lr = side == 0 ? "左" : "右";
    const int leg_ik = k.add(lr + "足ＩＫ", "全ての親", k.at(lr + "足首").position, true);
    const int toe_ik = k.add(lr + "つま先ＩＫ", lr + "足ＩＫ", k.at(lr + "つま先").position, true);
    IkChain leg;
    leg.target = k.s.find(lr + "足首");
    leg.loops = 40;
    leg.limit_angle = 2.0;
    IkLink knee;
    knee.bone = k.s.find(lr + "ひざ");
    knee.limited = true;
    knee.min = Vec3(-kPi, 0, 0);
    knee.max = Vec3(-0.5 * kPi / 180.0, 0, 0);
    leg.links.push_back(knee);
    IkLink thigh;
    thigh.bone = k.s.find(lr + "足");
    leg.links.push_back(thigh);
    k.s.bones[leg_ik].ik = leg;
    k.s.bones[leg_ik].tail_offset = Vec3(0, 0, 1.3);
    IkChain toe;
    toe.target = k.s.find(lr + "つま先");
    toe.loops = 3;
    toe.limit_angle = 4.0;
    IkLink ankle;
    ankle.bone = k.s.find(lr + "足首");
    toe.links.push_back(ankle);
    k.s.bones[toe_ik].ik = toe;
    k.s.bones[toe_ik].tail_offset = Vec3(0, -1.0, 0);
  }
  k.tail("全ての親", Vec3(0, 1.5, 0));
  k.tail("センター", Vec3(0, -1.0, 0));
  k.tail("グルーブ", Vec3(0, 0.8, 0));
  k.tail("腰", Vec3(0, -0.8, 0));
  k.tail("上半身", "上半身2");
  k.tail("上半身2", "首");
  k.tail("首", "頭");
  k.tail("頭", Vec3(0, 3.1, 0));  // top of the head at 20.0
  k.tail("両目", Vec3(0, 0, -0.6));
  k.tail("下半身", Vec3(0, -1.2, 0));
  return k.s;
}

}  // namespace

const MmdSkeleton& default_skeleton() {
  static const MmdSkeleton skeleton = build_default();
  return skeleton;
}

}  // namespace odoru::retarget
