// An MMD dance as a canonical source: a VMD played on the model it was made for (inherit, IK,
// show/IK as MMD plays them), turned into a canonical Skeleton + Motion, so that retarget() can
// put it on another model's proportions (arm stance, hip height, leg lengths) exactly as it does
// a motion capture. Bones the humanoid roles do not cover (fingers, hair, skirts, eyes) are
// carried over by name with pass_through().
#pragma once

#include <utility>

#include "formats/vmd.h"
#include "retarget/canonical.h"
#include "retarget/key_reduction.h"
#include "retarget/mmd_skeleton.h"
#include "retarget/retarget.h"

namespace odoru::retarget {

struct MmdSource {
  Skeleton skeleton;  // one joint per bone, parents first; roles from MMD's standard names
  Motion motion;      // 30 fps, every joint's offset per frame (so FK reproduces MMD exactly)
  std::vector<int> bone_of_joint;  // joint index -> source model bone index
  RetargetResult baked;            // the VMD baked on its own model (keys as played)
};

MmdSource mmd_to_canonical(const formats::VmdMotion& vmd, const MmdSkeleton& source_model);

// Keys for the target's bones that `result` leaves unkeyed but the source model has by name:
// the source's played local rotation, and its translation scaled by result.scale / the source's
// units (both MMD units here, so only the proportions' ratio).
void pass_through(const MmdSource& source, const MmdSkeleton& source_model,
                  const MmdSkeleton& target, double length_ratio, RetargetResult& result);


// ---- The animator's own keys (issue 16) ---------------------------------------------------------
// For VMD input the input's bone keys are the starting point of the output's:
//  - plain conversion onto the dance's own model (no --source-model, no style, IK on): the keys
//    themselves, byte for byte (keep_input_keys);
//  - sizing or a style: bones the retarget does not key (no humanoid role: hair, skirt, fingers,
//    eyes, physics bones, and the IK bones whose chain holds no role bone) pass through by name,
//    each key's frame moved by the timing warp and its translation scaled by the proportions'
//    ratio, rotation and curve bytes (the physics switch included) unchanged (pass_by_name); the
//    retargeted bones are reduced with the input's warped key frames as mandatory keys
//    (seed_reduction, key_reduction.h); IK links pass through by name like the bones without a
//    role (their keys seed the solver; the IK bones' keys carry the motion), and an IK link the
//    input did not key gets none;
//  - a style's timing warp leaves the passages where a key switches physics off unwarped
//    (physics_off_spans, StyleOptions::held_timing), so every physics switch, and every key the
//    animator set against the body while physics was off, stays at its frame.
namespace input_keys {

// The bytes of a VMD key's name field up to its first NUL.
std::string key_name(const formats::BoneKey& key);
// The name a model bone has in a VMD key (CP932 cut to 15 bytes).
std::string vmd_name(const MmdBone& bone);

struct Kept {
  std::vector<formats::BoneKey> keys;    // in the input's order
  std::vector<std::string> dropped;      // UTF-8 names of the input's bones the model lacks
  std::size_t dropped_keys = 0;
  std::vector<std::string> by_name;      // UTF-8 names of kept bones odoru has no role for
  std::size_t bones = 0;                 // distinct bones kept
};

// The input's bone keys unchanged, for the bones `model` has; every bone when `keep_all` (no
// --model: the VMD is for the dancer's own model, whose bones odoru cannot know). `by_name` lists
// the kept bones that odoru's built-in skeleton lacks (odoru has no role for them).
Kept keep_input_keys(const formats::VmdMotion& vmd, const MmdSkeleton& model, bool keep_all);

// Input frame -> output frame through a timing warp (warp[t]: the input time shown at output
// frame t, monotone); the frame itself when `warp` is empty. Rounds to the nearest output frame.
std::uint32_t warp_frame(const std::vector<double>& warp, std::uint32_t frame);

// The frame spans [first, last] in which a bone of `vmd` has physics off: from each key whose
// physics-off bytes (63 0F) are set up to that bone's next key (the switch back, or a key in the
// same state), and to `last_frame` after its last key. Overlapping spans are merged. A styled
// conversion keeps the timing of these passages (StyleOptions::held_timing), so every physics
// switch stays at its frame and no key of the span moves against the others.
std::vector<std::pair<int, int>> physics_off_spans(const formats::VmdMotion& vmd, std::uint32_t last_frame);

struct PassedByName {
  std::vector<formats::BoneKey> keys;
  std::vector<std::string> names;  // UTF-8, bones without a role
  std::vector<std::string> links;  // UTF-8, IK links (the input's keys seed the solve)
  std::vector<std::string> dropped;
  std::size_t dropped_keys = 0;
};

// The keys of the input's bones that `result` leaves to the input (see above), warped and scaled;
// IK bones whose chain has no role bone are taken out of `result` (their chain passes through),
// and so is every IK link (with IK on): its keys pass through when the input has any, otherwise
// it stays unkeyed (`unkeyed_links` gets its UTF-8 name).
// With `keep_all` (no --model) bones the target lacks pass through too; otherwise they drop.
PassedByName pass_by_name(const formats::VmdMotion& vmd, const MmdSkeleton& target, bool keep_all,
                          const std::vector<double>& warp, double length_ratio, RetargetResult& result,
                          std::vector<std::string>& unkeyed_links);

// Seeds for reduce_keys from the input's keys, per bone `result` keys: the input's key frames
// (warped) become mandatory keys (ReductionOptions::seed_frames); the spans after a key with
// physics off (ReductionOptions::physics_off) carry the switch onto every key added inside them.
void seed_reduction(const formats::VmdMotion& vmd, const MmdSkeleton& target, const std::vector<double>& warp,
                    const RetargetResult& result, ReductionOptions& options);

}  // namespace input_keys

}  // namespace odoru::retarget
