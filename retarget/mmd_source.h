// An MMD dance as a canonical source: a VMD played on the model it was made for (inherit, IK,
// show/IK as MMD plays them), turned into a canonical Skeleton + Motion, so that retarget() can
// put it on another model's proportions (arm stance, hip height, leg lengths) exactly as it does
// a motion capture. Bones the humanoid roles do not cover (fingers, hair, skirts, eyes) are
// carried over by name with pass_through().
#pragma once

#include "formats/vmd.h"
#include "retarget/canonical.h"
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

}  // namespace odoru::retarget
