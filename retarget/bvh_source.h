// BVH -> canonical Skeleton + Motion, at the file's own frame rate.
//
// - Rotations: each joint's Euler channels in the joint's own order, R = R(c1) R(c2) R(c3)
//   (degrees), as quaternions made sign-continuous (so ±360° jumps vanish).
// - Translations: root position channels; a non-root joint's position channels replace its
//   OFFSET (Bandai Namco, Vicon), so those joints carry a per-frame translation.
// - Units: detected from the standing height at frame 0, or from the take's median height when
//   no unit fits frame 0 (a take opening lying down); the file's units are cm, m, mm, inches or,
//   failing all, scaled so the figure is 1.65 m tall; the choice is reported.
// - Up: BVH's world is Y up, but exporters from Z-up tools (3ds Max, Blender, Unreal) can write
//   their own axes, and such a take converted as it is lies on the floor. stand_upright (after
//   assign_roles: it reads the spine) finds the dancer's up from the motion and turns the world.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "formats/bvh.h"
#include "retarget/canonical.h"

namespace odoru::retarget {

struct BvhSource {
  Skeleton skeleton;  // metres; End Sites kept as Joint::end_site
  Motion motion;      // at 1 / frame_time fps
  double metres_per_unit = 0.01;
  std::string unit;   // "cm", "m", "mm", "inch", "scaled"
  double height = 0;  // metres, frame 0 (or the take's median), joints and End Sites
  bool units_from_take = false;  // no unit fitted frame 0's height: the median's decided
  std::string up = "+Y";  // the file's axis the dancer stood along (stand_upright), "+Y" as BVH's
};

BvhSource bvh_to_canonical(const formats::BvhMotion& bvh);

// The dancer's up, from the motion: the mean over the take (at most 2000 frames sampled evenly)
// of the unit direction from the hips to the highest mapped spine joint (head, neck, upper chest,
// chest, spine). When it lies more than 60 degrees from +Y and within 30 degrees of another axis
// of the file (+-X, +-Z), with the mean's length at least 0.5 (the dancer upright along it for
// most of the take, not turning over), the file is taken as written in that axis convention and
// every root's world rotation and position are turned by the quarter (or half) turn taking that
// axis to +Y: +Z up (3ds Max, Blender) by -90 degrees about X, which takes their front, -Y, to
// BVH's +Z front; -Z by +90 about X; +-X up about Z, keeping +Z front. A take upside down all
// along is taken as a headstand, not turned. `up_axis` (convert --up): "auto" as above, "+Y"
// keeps the file's axes, "+Z", "-Z", "+X", "-X", "-Y" (a half turn about Z) turn from that axis. The joints' own
// rotations stay the file's (so does the style's reading of their Euler channels); a rest pose
// written in the other axes then is no standing pose, and the retarget aligns on the motion's
// frame closest to standing as for any such file. The units are then decided again from the
// standing height (bvh_to_canonical read it along the file's Y). source.up says the axis turned
// from ("+Z", ...), "+Y" when the take already stands along +Y or no axis is clear. Needs the
// hips and one spine joint mapped; otherwise does nothing.
void stand_upright(BvhSource& source, std::string_view up_axis = "auto");
// The values up_axis takes (convert --up, `up =` in odoru.toml).
inline constexpr std::array<std::string_view, 7> kUpAxes = {"auto", "+Y", "+Z", "-Z", "+X", "-X", "-Y"};

}  // namespace odoru::retarget
