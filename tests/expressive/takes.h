// What the expressive tests share: a small synthetic humanoid (metres, T-pose facing +Z, the
// character's left on +X, every joint with its humanoid role), a joint adder for hand-made
// skeletons, and a BVH file loaded and resampled to 30 fps as the product converts it.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <utility>

#include "formats/bvh.h"
#include "retarget/bone_map.h"
#include "retarget/bvh_source.h"
#include "retarget/canonical.h"
#include "test_data.h"

namespace odoru::test {

// Appends a joint; returns its index.
inline int add_joint(retarget::Skeleton& s, const char* name, int parent, const retarget::Vec3& offset,
                     retarget::Role role) {
  retarget::Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  j.role = role;
  s.joints.push_back(j);
  return static_cast<int>(s.joints.size()) - 1;
}

struct Body {
  retarget::Skeleton skeleton;
  int hips, spine, chest, neck, head;
  int upper_arm[2], lower_arm[2], hand[2];  // [0] left, [1] right
  int upper_leg[2], lower_leg[2], foot[2];
};

// Hips 0.95 m up; spine 0.12, chest 0.15, neck 0.22, head 0.10; arms 0.28 + 0.25 from the chest
// (0.18 out, 0.18 up); thighs and shins 0.42 each from hip joints 0.09 out, 0.05 down.
inline Body make_body() {
  namespace r = retarget;
  Body b;
  auto add = [&](const char* name, int parent, r::Vec3 offset, r::Role role) {
    return add_joint(b.skeleton, name, parent, offset, role);
  };
  b.hips = add("hips", -1, {0, 0.95, 0}, r::Role::kHips);
  b.spine = add("spine", b.hips, {0, 0.12, 0}, r::Role::kSpine);
  b.chest = add("chest", b.spine, {0, 0.15, 0}, r::Role::kChest);
  b.neck = add("neck", b.chest, {0, 0.22, 0}, r::Role::kNeck);
  b.head = add("head", b.neck, {0, 0.10, 0}, r::Role::kHead);
  const r::Role arm[2][3] = {{r::Role::kLeftUpperArm, r::Role::kLeftLowerArm, r::Role::kLeftHand},
                             {r::Role::kRightUpperArm, r::Role::kRightLowerArm, r::Role::kRightHand}};
  const r::Role leg[2][3] = {{r::Role::kLeftUpperLeg, r::Role::kLeftLowerLeg, r::Role::kLeftFoot},
                             {r::Role::kRightUpperLeg, r::Role::kRightLowerLeg, r::Role::kRightFoot}};
  for (int s = 0; s < 2; ++s) {
    const double x = s == 0 ? 1.0 : -1.0;
    b.upper_arm[s] = add(s == 0 ? "l_arm" : "r_arm", b.chest, {0.18 * x, 0.18, 0}, arm[s][0]);
    b.lower_arm[s] = add(s == 0 ? "l_elbow" : "r_elbow", b.upper_arm[s], {0.28 * x, 0, 0}, arm[s][1]);
    b.hand[s] = add(s == 0 ? "l_hand" : "r_hand", b.lower_arm[s], {0.25 * x, 0, 0}, arm[s][2]);
    b.upper_leg[s] = add(s == 0 ? "l_thigh" : "r_thigh", b.hips, {0.09 * x, -0.05, 0}, leg[s][0]);
    b.lower_leg[s] = add(s == 0 ? "l_knee" : "r_knee", b.upper_leg[s], {0, -0.42, 0}, leg[s][1]);
    b.foot[s] = add(s == 0 ? "l_foot" : "r_foot", b.lower_leg[s], {0, -0.42, 0}, leg[s][2]);
  }
  return b;
}

struct LoadedTake {
  formats::BvhMotion bvh;
  retarget::Skeleton skeleton;  // roles assigned
  retarget::Motion raw;         // the file's rate
  retarget::Motion motion;      // 30 fps, as the product converts
  bool ok = false;
};

inline LoadedTake load_bvh_take(const std::filesystem::path& p) {
  LoadedTake out;
  const auto bytes = slurp(p);
  formats::Warnings w;
  auto bvh = formats::read_bvh(bytes, w);
  EXPECT_TRUE(bvh.ok()) << p.string();
  if (!bvh.ok()) return out;
  out.bvh = bvh.value();
  retarget::BvhSource src = retarget::bvh_to_canonical(out.bvh);
  retarget::assign_roles(src.skeleton);
  out.raw = src.motion;
  out.motion = retarget::resample(src.skeleton, src.motion, 30.0);
  out.skeleton = std::move(src.skeleton);
  out.ok = true;
  return out;
}

// Just the skeleton and the 30 fps motion of a BVH file.
struct Take30 {
  retarget::Skeleton skeleton;
  retarget::Motion motion;
};
inline Take30 load_take_30fps(const std::filesystem::path& p) {
  LoadedTake t = load_bvh_take(p);
  return {std::move(t.skeleton), std::move(t.motion)};
}

}  // namespace odoru::test
