#include "retarget/mmd_source.h"

#include <algorithm>

#include "retarget/bone_map.h"
#include "retarget/mmd_eval.h"

namespace odoru::retarget {

MmdSource mmd_to_canonical(const formats::VmdMotion& vmd, const MmdSkeleton& model) {
  MmdSource out;
  out.baked = bake_vmd(vmd, model);
  const std::size_t nb = model.bones.size();
  const std::size_t frames = out.baked.track.frames;

  // Parents first.
  std::vector<int> depth(nb, 0);
  for (std::size_t b = 0; b < nb; ++b) {
    int d = 0;
    for (int p = model.bones[b].parent; p >= 0 && d <= static_cast<int>(nb); p = model.bones[p].parent) ++d;
    depth[b] = d;
  }
  std::vector<int> order(nb);
  for (std::size_t i = 0; i < nb; ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return depth[a] < depth[b]; });
  std::vector<int> joint_of_bone(nb, -1);
  for (std::size_t j = 0; j < nb; ++j) joint_of_bone[order[j]] = static_cast<int>(j);
  out.bone_of_joint = order;

  Skeleton& s = out.skeleton;
  s.joints.resize(nb);
  for (std::size_t j = 0; j < nb; ++j) {
    const MmdBone& bone = model.bones[order[j]];
    Joint& joint = s.joints[j];
    joint.name = bone.name;
    joint.parent = bone.parent >= 0 ? joint_of_bone[bone.parent] : -1;
    joint.offset = from_mmd(bone.position - (bone.parent >= 0 ? model.bones[bone.parent].position : Vec3::Zero()));
    joint.animated_offset = joint.parent >= 0;
    joint.role = mmd_role(bone.name);
    const Vec3 tail = model.tail_position(order[j]) - bone.position;
    if (model.bones[order[j]].tail_bone < 0 && tail.squaredNorm() > 1e-12) {
      joint.end_site = from_mmd(tail);
    } else if (tail.squaredNorm() <= 1e-12 && (joint.role == Role::kLeftHand || joint.role == Role::kRightHand)) {
      // A hand without a tail (sample models' 手首) points at its middle finger, as the target's.
      const int finger = model.find(joint.role == Role::kLeftHand ? "左中指１" : "右中指１");
      if (finger >= 0) joint.end_site = from_mmd(model.bones[finger].position - bone.position);
    }
  }

  // Play the baked keys (IK already in them) and read the world transforms back as locals.
  const formats::VmdMotion baked_vmd = to_vmd(out.baked, model);
  const VmdPlayer player(baked_vmd, model);
  const MmdEvaluator eval(model);
  const std::vector<std::uint8_t> ik_off(nb, 0);
  std::vector<BonePose> local;
  std::vector<std::uint8_t> ik;
  WorldPose pose;
  Motion& m = out.motion;
  m.fps = 30;
  m.resize(frames, nb);
  for (std::size_t f = 0; f < frames; ++f) {
    player.sample(static_cast<double>(f), local, ik);
    eval.evaluate(local, ik_off, pose);
    for (std::size_t j = 0; j < nb; ++j) {
      const int b = order[j];
      const int p = model.bones[b].parent;
      const Quat world = rot_from_mmd(pose.rotation[b]);
      const Vec3 pos = from_mmd(pose.position[b]);
      if (p < 0) {
        m.rotation(f, j) = world;
        m.root_position(f, j) = pos;
      } else {
        const Quat parent = rot_from_mmd(pose.rotation[p]);
        m.rotation(f, j) = (parent.conjugate() * world).normalized();
        m.root_position(f, j) = parent.conjugate() * (pos - from_mmd(pose.position[p]));
      }
    }
  }
  make_sign_continuous(m);
  return out;
}

void pass_through(const MmdSource& source, const MmdSkeleton& source_model,
                  const MmdSkeleton& target, double length_ratio, RetargetResult& result) {
  MmdTrack& t = result.track;
  const MmdTrack& s = source.baked.track;
  const std::size_t frames = std::min(t.frames, s.frames);
  for (std::size_t b = 0; b < target.bones.size(); ++b) {
    if (t.keyed[b] || target.bones[b].ik) continue;
    const int sb = source_model.find(target.bones[b].name);
    if (sb < 0 || !s.keyed[sb]) continue;
    for (std::size_t f = 0; f < frames; ++f) {
      t.rot(f, b) = s.rot(f, sb);
      t.pos(f, b) = length_ratio * s.pos(f, sb);
    }
    t.keyed[b] = 1;
  }
}

}  // namespace odoru::retarget
