// The joint-angle filter (METHOD.md section 3), in rotation space.
//
// Knee angle: the interior angle at the knee between knee->hip and knee->ankle (world positions
// by FK), degrees: 180 = straight, smaller = more bent (the paper's dot-product angle). It does
// not see which way the knee bends: a knee bent backwards by 10 degrees is 170, as one bent
// forward by 10.
//
// Signed knee angle: theta = 180 deg - phi, with phi the knee's signed flexion about the hinge
// (see Hinge axis below), measured in the plane perpendicular to it from the thigh line to the
// shin: positive = bent forward, 0 = straight, negative = bent backwards (hyperextended). theta
// is the paper's dot-product angle on every forward bend (exactly wherever the hinge is the
// frame's own, bent by 30 degrees or more; where the take's axis is used, near straight, the
// shin's small departure from the hinge's plane is left out); it exceeds 180 only for a knee bent
// backwards, a capture artefact, which the paper's unsigned angle would mistake for a bend
// (Perfume: 8 of the left knee's 17 minima of the interior angle, 1 of the right's 13, are such
// knees, phi -7 to -17 degrees).
//
// Filter: per knee, the extrema of the signed angle theta are found with a hysteresis (a zigzag:
// an extremum counts once the curve has moved away from it by `hysteresis_deg`, so capture noise
// of a degree or two makes none; minima and maxima alternate). So minima are the deepest forward
// bends and a hyperextended frame lies at or near a maximum (the straightest). One exception: a
// minimum of theta above 180 - `hysteresis_deg` is not a bend (a dip between two backward bends,
// the knee relaxing from hyperextended toward straight and back, or a straight first frame) and
// is keyed 1 like a maximum. (Perfume: 5 of the left knee's 15 minima and 3 of the right's 14,
// theta 178 to 183; keyed `ratio` they would bend a straight leg forward by about 22 degrees,
// some within 3 frames of a standing run.)
// The target ratio r(t) is `ratio` at each other minimum (most bent) and 1 at each maximum
// (straightest), linear in frame count between them, held before the first and after the last
// key. A maximum is its single frame, unless it is standing: its run (the contiguous frames
// around it whose theta, clamped at 180 (a leg bent backwards stands as much as a straight one:
// on the signed angle the frames just short of a backward peak would drop out of the run and be
// ramped), stays above the maximum's clamped value minus `hysteresis_deg`, never reaching a
// neighbouring minimum, which lies that far or farther below) lasts `standing_seconds` or more;
// then the ratio is exactly 1 across the whole run and the ramps start at its ends. (A flat
// straight stretch reports only its first frame as the maximum; ramping from that frame alone
// would bend a leg that stands straight for seconds between far-apart extrema. A bounce at dance
// tempos passes its straightest point faster than that and keeps the single-frame rule. Frames
// at ratio 1 are not touched at all.) The target is theta' = r(t) x theta on every frame, reached
// by flexing the knee about its hinge axis, rotating only the lowerLeg joint's local rotation:
// bone lengths are unchanged by construction and the result drives a character directly (the
// paper's world-space filter could not be turned back into rotations). Maxima, hyperextended ones
// included, keep r = 1 and are unchanged.
//
// Forward and backward: for phi >= 0 the interior angle is solved exactly to r x original (the
// interior angle is theta there). For phi < 0, theta' = r theta is phi' = phi + (1 - r)(180 deg -
// phi): the shin is rotated forward about the hinge by (1 - r)(180 deg - phi), the forward case's
// rotation continued below 0, so it is continuous through straight (no snap) and vanishes as r
// reaches 1. (Scaling the interior angle of such a knee instead would swing the shin through
// straight to the forward side, 17-24 degrees at a ratio of 0.998, and snap back at r = 1.)
// Such a frame lies between a maximum and a minimum, at a ratio near 1.
//
// Hinge axis: the axis perpendicular to thigh and shin in the frame itself while the knee is
// bent by 30 degrees or more; the take's own flexion axis (the mean over its frames bent by
// 20 degrees or more, expressed in the thigh's frame, so it turns with the thigh) while it is
// bent by 10 degrees or less, where thigh x shin is too short to give a direction; blended in
// between. The rotation angle about that axis is solved exactly (not assumed equal to the angle
// change), so the interior angle hits its target even when the axis is not perpendicular.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "retarget/canonical.h"

namespace odoru::expressive {

enum class Side : std::uint8_t { kLeft, kRight };

// The leg's joints by Role (indices into Skeleton::joints; -1 when the role is absent).
struct LegJoints {
  int upper = -1;  // upperLeg: the hip joint
  int lower = -1;  // lowerLeg: the knee joint
  int foot = -1;   // foot: the ankle joint
  int toes = -1;   // toes (optional)
  bool valid() const { return upper >= 0 && lower >= 0 && foot >= 0; }
};
LegJoints leg_joints(const retarget::Skeleton& s, Side side);

// Interior knee angle per frame, degrees (empty when the side's leg roles are missing).
std::vector<double> knee_angle(const retarget::Skeleton& s, const retarget::Motion& m, Side side);

// Signed knee angle theta = 180 - phi per frame, degrees, in [0, 360) (see the top of this file):
// phi about the hinge the filter uses (the per-frame / stable blend, with `stable_axis` the take's
// axis in the thigh's frame, as knee_hinge_axis gives it). Empty when the leg roles are missing.
std::vector<double> signed_knee_angle(const retarget::Skeleton& s, const retarget::Motion& m, Side side,
                                      const retarget::Vec3& stable_axis);
// The same about the take's own stable axis (knee_hinge_axis of `m`).
std::vector<double> signed_knee_angle(const retarget::Skeleton& s, const retarget::Motion& m, Side side);

// Interior angle at b of the points a-b-c, degrees, in [0, 180]; 180 when a segment is empty.
double interior_angle_deg(const retarget::Vec3& a, const retarget::Vec3& b, const retarget::Vec3& c);

struct KneeExtrema {
  std::vector<std::size_t> minima;  // frames, ascending (most bent)
  std::vector<std::size_t> maxima;  // frames, ascending (straightest)
};
// Zigzag extrema with hysteresis (degrees): an extremum is confirmed when the curve has since
// moved `hysteresis_deg` away from it; the take's ends count as reversals (the last candidate is
// kept when it lies `hysteresis_deg` or more from the last confirmed extremum). Minima and maxima
// alternate; a flat run reports its first frame.
KneeExtrema find_extrema(std::span<const double> angle_deg, double hysteresis_deg);

// The knee's flexion axis in the thigh's (upperLeg joint's) frame, unit, oriented so that a
// positive rotation about it bends the knee: the mean of thigh x shin over the frames bent by
// 20 degrees or more. Without such frames: +X (the canonical model faces +Z, so a knee flexes
// about the thigh's X axis in the rest pose).
retarget::Vec3 knee_hinge_axis(const retarget::Skeleton& s, const retarget::Motion& m,
                               const LegJoints& leg);

// Rotates the lowerLeg's local rotation in frame f about the hinge (per frame / `stable_axis`
// blended as described above) so the interior knee angle becomes `target_deg` (clamped to
// [0, 180]). `w` is frame f's FK of `m`. Returns the interior angle reached, degrees (differs
// from the target only when the target is out of the axis' reach). Does not touch other joints.
double set_knee_angle(const retarget::Skeleton& s, retarget::Motion& m, std::size_t f,
                      const retarget::WorldFrame& w, const LegJoints& leg,
                      const retarget::Vec3& stable_axis, double target_deg);

// The filter's step on one frame, theta' = ratio x theta: with phi the signed flexion about the
// hinge (see the top of this file), phi >= 0: set_knee_angle to ratio x the interior angle; phi < 0: the shin rotated
// forward about the hinge by (1 - ratio) x (180 deg - phi). Does not touch other joints.
struct KneeScaled {
  double reached_deg = 180;    // interior angle reached
  double flexion_deg = 0;      // phi of the input frame, degrees
  bool hyperextended = false;  // phi < 0: the rotation rule was used
};
KneeScaled scale_knee_angle(const retarget::Skeleton& s, retarget::Motion& m, std::size_t f,
                            const retarget::WorldFrame& w, const LegJoints& leg,
                            const retarget::Vec3& stable_axis, double ratio);

// A maximum's run in `angle_deg` (the filter passes min(theta, 180)): the first and last frame
// of the contiguous frames around
// `maximum` with angle > angle[maximum] - hysteresis_deg, kept strictly between the neighbouring
// `minima` (ascending).
std::pair<std::size_t, std::size_t> maximum_run(std::span<const double> angle_deg,
                                                std::span<const std::size_t> minima,
                                                std::size_t maximum, double hysteresis_deg);

struct KneeOptions {
  // Degrees the angle must move away from a candidate before it counts as an extremum. Capture
  // jitter after resampling to 30 fps is well under a degree and a visible bend is 10 degrees or
  // more; 5 keeps a sway of the leg from making pairs of extrema the ratio would pull apart.
  // Also the depth of a maximum's run (frames within this of the maximum).
  double hysteresis_deg = 5.0;
  // A maximum whose run lasts this long or longer (frames in the run / fps) is standing: ratio 1
  // across the run. A leg straight for half a second is standing, not bending; a bounce at dance
  // tempos (Happy: a beat of 0.5 s, its straightest stretch a fraction of that) passes faster.
  double standing_seconds = 0.5;
  // --strength auto (issue 12): the strength at each frame of the motion, replacing `strength`
  // at each bend (the ratio keyed at a minimum f is 1 + strength_curve[f] x (ratio - 1)). Empty:
  // the one strength everywhere.
  std::vector<double> strength_curve;
};

struct KneeSideReport {
  bool present = false;              // the side's leg roles were found
  std::vector<double> before_deg;    // interior angle per frame, input
  std::vector<double> after_deg;     // interior angle per frame, output (FK of the result)
  std::vector<double> before_signed_deg;  // signed angle theta per frame, input (extrema of this)
  std::vector<double> after_signed_deg;   // theta per frame, output, about the input's hinge_axis
  std::vector<double> target_ratio;  // effective ratio per frame (1 = unchanged)
  KneeExtrema extrema;               // of the input's signed angle theta
  retarget::Vec3 hinge_axis = retarget::Vec3::UnitX();  // stable axis, thigh frame
  double max_error_deg = 0;  // max |after - target x before|, frames not hyperextended: > 0
                             // only when out of reach
  std::size_t hyperextended_frames = 0;  // frames changed by the hyperextension rule
  std::size_t unbent_minima = 0;  // minima of theta above 180 - hysteresis, keyed 1 (not bends)
};
struct KneeReport {
  std::array<KneeSideReport, 2> side;  // [Side::kLeft], [Side::kRight]
  double ratio = 1;           // effective ratio at minima: 1 + strength x (ratio - 1)
  double hysteresis_deg = 0;  // the one used
};

// The filter, on both knees. ratio: interior angle at minima x ratio (0.88 for Happy); strength s:
// effective ratio 1 + s (ratio - 1), s = 0 leaves `m` bit for bit unchanged (s > 1 exaggerates).
// Quaternion tracks stay sign-continuous. `report` may be null.
void apply_knee_filter(const retarget::Skeleton& s, retarget::Motion& m, double ratio,
                       double strength, KneeReport* report, const KneeOptions& options = {});

}  // namespace odoru::expressive
