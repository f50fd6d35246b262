#include "retarget/mmd_source.h"

#include <algorithm>
#include <map>
#include <set>

#include "formats/text.h"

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
  t.store_every_bone();  // the bones passed through were not the retarget's to store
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


// ---- the animator's own keys (issue 16) ---------------------------------------------------------

namespace input_keys {
namespace {

namespace text = formats::text;

std::string utf8_of(const std::string& cp932) {
  return text::cp932_to_utf8(formats::Bytes(reinterpret_cast<const std::uint8_t*>(cp932.data()), cp932.size()));
}

// Key indices of the input per key name (bytes up to the NUL), in file order.
std::map<std::string, std::vector<std::size_t>> keys_by_name(const formats::VmdMotion& vmd) {
  std::map<std::string, std::vector<std::size_t>> out;
  for (std::size_t i = 0; i < vmd.bones.size(); ++i) out[key_name(vmd.bones[i])].push_back(i);
  return out;
}

// Model bone per VMD name (the first bone of that name, as MMD binds keys).
std::map<std::string, int> bones_by_name(const MmdSkeleton& model) {
  std::map<std::string, int> out;
  for (std::size_t b = 0; b < model.bones.size(); ++b) out.emplace(vmd_name(model.bones[b]), static_cast<int>(b));
  return out;
}

// Bones a humanoid role or the legs' IK concern: an IK bone whose target or links include a bone
// with a role (足ＩＫ, つま先ＩＫ), as opposed to hair, necktie and skirt IKs.
bool role_ik(const MmdSkeleton& model, const MmdBone& bone) {
  if (!bone.ik) return false;
  auto has_role = [&](int b) { return b >= 0 && mmd_role(model.bones[b].name) != Role::kNone; };
  if (has_role(bone.ik->target)) return true;
  for (const IkLink& l : bone.ik->links)
    if (has_role(l.bone)) return true;
  return false;
}

}  // namespace

std::string key_name(const formats::BoneKey& key) {
  const formats::Bytes n = text::until_nul(formats::Bytes(key.name.data(), key.name.size()));
  return std::string(reinterpret_cast<const char*>(n.data()), n.size());
}

std::string vmd_name(const MmdBone& bone) {
  return std::string(text::truncate_raw(bone.name_cp932, 15));
}

Kept keep_input_keys(const formats::VmdMotion& vmd, const MmdSkeleton& model, bool keep_all) {
  Kept out;
  const auto bones = bones_by_name(model);
  const auto builtin = bones_by_name(default_skeleton());
  std::set<std::string> kept, dropped;
  for (const formats::BoneKey& k : vmd.bones) {
    const std::string name = key_name(k);
    if (keep_all || bones.count(name)) {
      out.keys.push_back(k);
      if (kept.insert(name).second && !builtin.count(name)) out.by_name.push_back(utf8_of(name));
    } else {
      ++out.dropped_keys;
      if (dropped.insert(name).second) out.dropped.push_back(utf8_of(name));
    }
  }
  out.bones = kept.size();
  return out;
}

std::uint32_t warp_frame(const std::vector<double>& warp, std::uint32_t frame) {
  if (warp.empty()) return frame;
  const double f = static_cast<double>(frame);
  const auto it = std::lower_bound(warp.begin(), warp.end(), f);
  if (it == warp.end()) return static_cast<std::uint32_t>(warp.size() - 1);
  const std::size_t t = static_cast<std::size_t>(it - warp.begin());
  if (t > 0 && f - warp[t - 1] < *it - f) return static_cast<std::uint32_t>(t - 1);
  return static_cast<std::uint32_t>(t);
}

namespace {

// One bone's keys (their indices in vmd.bones) as (frame, physics off), in frame order.
std::vector<std::pair<std::uint32_t, bool>> frames_and_physics(const formats::VmdMotion& vmd,
                                                               const std::vector<std::size_t>& indices) {
  std::vector<std::pair<std::uint32_t, bool>> frames;
  for (std::size_t i : indices) frames.emplace_back(vmd.bones[i].frame, vmd.bones[i].interpolation.physics_off());
  std::sort(frames.begin(), frames.end());
  return frames;
}

}  // namespace

std::vector<std::pair<int, int>> physics_off_spans(const formats::VmdMotion& vmd, std::uint32_t last_frame) {
  std::vector<std::pair<int, int>> spans;
  for (const auto& [name, indices] : keys_by_name(vmd)) {
    const auto frames = frames_and_physics(vmd, indices);
    for (std::size_t i = 0; i < frames.size(); ++i) {
      if (!frames[i].second) continue;
      const std::uint32_t to = i + 1 < frames.size() ? frames[i + 1].first : std::max(last_frame, frames[i].first);
      spans.emplace_back(static_cast<int>(frames[i].first), static_cast<int>(to));
    }
  }
  std::sort(spans.begin(), spans.end());
  std::vector<std::pair<int, int>> merged;
  for (const auto& sp : spans) {
    if (!merged.empty() && sp.first <= merged.back().second) merged.back().second = std::max(merged.back().second, sp.second);
    else merged.push_back(sp);
  }
  return merged;
}

PassedByName pass_by_name(const formats::VmdMotion& vmd, const MmdSkeleton& target, bool keep_all,
                          const std::vector<double>& warp, double length_ratio, RetargetResult& result,
                          std::vector<std::string>& unkeyed_links) {
  PassedByName out;
  MmdTrack& t = result.track;
  const auto keys = keys_by_name(vmd);
  std::set<std::string> links;  // VMD names of the IK links taken out
  for (std::size_t b = 0; b < target.bones.size() && b < t.keyed.size(); ++b) {
    const MmdBone& bone = target.bones[b];
    if (!bone.ik) continue;
    // IK bones of chains without a role bone pass through with their chains.
    if (!role_ik(target, bone)) t.keyed[b] = 0;
    if (!result.ik) continue;
    for (const IkLink& l : bone.ik->links) {
      if (l.bone < 0 || static_cast<std::size_t>(l.bone) >= t.keyed.size() || !t.keyed[l.bone]) continue;
      t.keyed[l.bone] = 0;
      links.insert(vmd_name(target.bones[l.bone]));
      if (!keys.count(vmd_name(target.bones[l.bone]))) unkeyed_links.push_back(target.bones[l.bone].name);
    }
  }
  const auto bones = bones_by_name(target);
  for (const auto& [name, indices] : keys) {
    const auto it = bones.find(name);
    if (it == bones.end() && !keep_all) {
      out.dropped.push_back(utf8_of(name));
      out.dropped_keys += indices.size();
      continue;
    }
    if (it != bones.end() && static_cast<std::size_t>(it->second) < t.keyed.size() && t.keyed[it->second]) continue;
    (links.count(name) ? out.links : out.names).push_back(utf8_of(name));
    // Warped frames; two keys landing on one frame keep the later (MMD would too: one key per
    // frame and bone).
    std::map<std::uint32_t, formats::BoneKey> by_frame;
    for (std::size_t i : indices) {
      formats::BoneKey k = vmd.bones[i];
      k.frame = warp_frame(warp, k.frame);
      if (length_ratio != 1.0)
        for (float& p : k.position) p = static_cast<float>(length_ratio * p);
      by_frame[k.frame] = k;
    }
    for (const auto& [frame, k] : by_frame) out.keys.push_back(k);
  }
  return out;
}

void seed_reduction(const formats::VmdMotion& vmd, const MmdSkeleton& target, const std::vector<double>& warp,
                    const RetargetResult& result, ReductionOptions& options) {
  const std::size_t nb = target.bones.size();
  const MmdTrack& t = result.track;
  options.seed_frames.assign(nb, {});
  options.physics_off.assign(nb, {});
  const auto keys = keys_by_name(vmd);
  for (std::size_t b = 0; b < nb && b < t.keyed.size(); ++b) {
    if (!t.keyed[b]) continue;
    const auto it = keys.find(vmd_name(target.bones[b]));
    if (it == keys.end()) continue;
    const auto frames = frames_and_physics(vmd, it->second);  // input frame, physics off
    std::vector<std::uint32_t>& seeds = options.seed_frames[b];
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const std::uint32_t at = warp_frame(warp, frames[i].first);
      if (at < t.frames) seeds.push_back(at);
      // Physics off from this key up to the bone's next key (to the end after the last).
      if (frames[i].second) {
        const std::uint32_t to = i + 1 < frames.size() ? warp_frame(warp, frames[i + 1].first)
                                                       : static_cast<std::uint32_t>(t.frames);
        options.physics_off[b].emplace_back(at, std::max(to, at + 1));
      }
    }
    std::sort(seeds.begin(), seeds.end());
    seeds.erase(std::unique(seeds.begin(), seeds.end()), seeds.end());
  }
}

}  // namespace input_keys

}  // namespace odoru::retarget
