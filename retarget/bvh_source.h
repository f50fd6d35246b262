// BVH -> canonical Skeleton + Motion, at the file's own frame rate.
//
// - Rotations: each joint's Euler channels in the joint's own order, R = R(c1) R(c2) R(c3)
//   (degrees), as quaternions made sign-continuous (so ±360° jumps vanish).
// - Translations: root position channels; a non-root joint's position channels replace its
//   OFFSET (Bandai Namco, Vicon), so those joints carry a per-frame translation.
// - Units: detected from the standing height at frame 0 (the file's units are cm, m, mm, inches
//   or, failing all, scaled so the figure is 1.65 m tall); the choice is reported.
#pragma once

#include <string>

#include "formats/bvh.h"
#include "retarget/canonical.h"

namespace odoru::retarget {

struct BvhSource {
  Skeleton skeleton;  // metres; End Sites kept as Joint::end_site
  Motion motion;      // at 1 / frame_time fps
  double metres_per_unit = 0.01;
  std::string unit;   // "cm", "m", "mm", "inch", "scaled"
  double height = 0;  // metres, frame 0, joints and End Sites
};

BvhSource bvh_to_canonical(const formats::BvhMotion& bvh);

}  // namespace odoru::retarget
