// Keeping the feet right after the knee filter (METHOD.md section 4, improved).
//
// Bending the knees more shortens the legs, so the feet rise off the floor and swing; this puts
// them back by moving the body, which also gives Happy's larger up-and-down of the centre of
// gravity. Steps, all on the same skeleton, `before` = the motion the knee filter was given:
//  1. Toe point per foot: the toes joint's End Site, else the toes joint, else the foot's End
//     Site, else the foot joint.
//  2. Floor: the lowest toe height of `before` over the take (so `before` never penetrates it).
//     Contact per foot on `before`: toe within `contact_height_m` of the floor and horizontal
//     toe speed (central difference) below `contact_speed_mps`; runs and gaps shorter than
//     `min_run_frames` are absorbed by their neighbours.
//  3. Each foot keeps its world orientation from `before` (the knee filter turned it with the
//     shin; a flat foot stays flat), so the toe sits where the ankle puts it.
//  4. Body offset (added to the root translation), per frame. A contact leg, its knee at the
//     filtered angle, reaches its ankle target (where `before` had the ankle) when
//     |hip + t - target| = the filtered hip->ankle distance (a sphere of offsets t):
//     - one foot in contact: the smallest t on its sphere (mostly vertical);
//     - both: the point of the two spheres' circle nearest the mean of the two single-support
//       offsets; when the spheres do not meet or that point lies more than 10 cm horizontally
//       from the mean, one leg keeps its knee and the other's changes (step 5): the choice
//       with the least change weighted by (0.75 + the changed knee's flexion in radians), so a
//       deep bend (the filter's work) is kept and a straighter support leg gives;
//     - no foot in contact (the paper's rule): the lower toe (in `before`) goes back to its
//       position in `before`; the two feet are weighted by exp(-height difference / 1 cm).
//     At each change of the contact set the step is replaced by a smoothstep ramp over
//     2 x `blend_frames` frames: before the change when a foot lands, after it when one leaves,
//     centred otherwise; each frame's offset is then projected back onto its contact set's
//     spheres, so the body never pops and contact legs keep their knees through the ramps.
//  5. A contact foot whose hip->target distance is the filtered leg's only swings its thigh (the
//     smallest rotation pointing hip->ankle at the target; the knee is untouched); otherwise its
//     knee is set by the law of cosines first. Over `blend_frames` before and after a contact the
//     foot's target blends from where it swings freely to its `before` position, reached by
//     swinging the thigh alone (the knee keeps the filter's angle). The foot's world orientation
//     is kept. A foot that would go below the floor is lifted onto it with hip and knee.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <vector>

#include "expressive/knee_filter.h"
#include "retarget/canonical.h"

namespace odoru::expressive {

struct FeetOptions {
  // Metres above the floor a toe may be and still stand: a flat foot's toe tip sits 0-2 cm
  // above the lowest captured point and markers jitter by about 1 cm.
  double contact_height_m = 0.03;
  // m/s of horizontal toe speed below which a low foot stands: a planted foot's capture noise is
  // a few cm/s at 30 fps, a foot in a step moves at 0.5-2 m/s.
  double contact_speed_mps = 0.3;
  // Contact runs and gaps shorter than this (frames) are noise, not steps (2 frames = 67 ms).
  std::size_t min_run_frames = 2;
  // Frames over which the body offset and the IK weight ramp at a contact change: 4 at 30 fps
  // (0.13 s) hides the change without lagging behind a quick step.
  std::size_t blend_frames = 4;
  // Floor height, metres; unset = the lowest toe of `before`.
  std::optional<double> floor_height;
  // Keep each foot's world orientation from `before` (step 3).
  bool keep_foot_orientation = true;
};

struct FeetMeasure {
  double penetration_max_cm = 0;     // deepest toe below the floor
  double sliding_cm_per_s = 0;       // mean horizontal toe speed over frame pairs in contact
  double root_height_range_cm = 0;   // max - min root height: the up-and-down of the body
};

struct FeetReport {
  double floor_m = 0;
  std::array<std::vector<bool>, 2> contact;  // per side ([Side]) per frame, on `before`
  std::array<std::size_t, 2> contact_frames = {0, 0};
  FeetMeasure before, after;
  double max_offset_cm = 0;    // largest body offset applied
  double max_ik_miss_cm = 0;   // largest distance between an IK target and the toe reached
};

// Toe point of a foot (step 1), world, from frame f's FK.
retarget::Vec3 toe_point(const retarget::Skeleton& s, const retarget::WorldFrame& w,
                         const LegJoints& leg);

// The steps above on `after`; `before` and `after` must have the same frames and joints.
// `report` may be null.
void fix_feet(const retarget::Skeleton& s, const retarget::Motion& before, retarget::Motion& after,
              const FeetOptions& options, FeetReport* report);

}  // namespace odoru::expressive
