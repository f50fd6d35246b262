// Stage 5 of the retarget (retarget.cc), plant mode's planning: where the body goes and where
// each planted ankle goes, from per-frame foot samples. In a header of its own so that it can
// be tested alone (tests/retarget/planting_test.cc); retarget() is its only caller.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "retarget/canonical.h"

namespace odoru::retarget::detail {

// One foot at one frame, as the body-offset planner sees it (MMD units unless said).
struct FootSample {
  double contact = 0;        // 0..1: how near the floor the source's foot is (the height rule alone)
  Vec3 planted = Vec3::Zero();       // where the source puts the model's ankle: its ankle, scaled
  Vec3 by_direction = Vec3::Zero();  // where the model's ankle is with every leg bone on the source's direction
  double source_speed = 0;   // m/s: the source's foot's horizontal speed (the slower of its ankle and toe)
  Vec3 source_foot = Vec3::Zero();   // the source's ankle -> toe, scaled as `planted`
  Vec3 model_foot = Vec3::Zero();    // the model's ankle -> toe as plant mode poses the foot
  double pivot = 0;          // 0..1: how much the source's foot stands on its toe rather than its heel
  double toe_anchor = 0;     // 0..1: where along the source's foot (ankle 0, toe 1) its still point is (speeds, heel up)
  double standing_y = 0;     // the model's ankle height standing flat (heel on the floor), MMD units
};

// A foot stands fully while it moves at most kStillBelow (m/s, horizontally) and not at all
// from kStillBelow + kStillBand: a foot near the floor but moving fast is stepping, not
// standing (Xia's swinging foot passes within 8 cm of its standing height at up to 4 m/s, and
// counted as standing it let the other foot go, or moved the body with it). A foot that slides
// while down (a take's T-pose frame, a slide) is let go the same way.
inline constexpr double kStillBelow = 0.3;
inline constexpr double kStillBand = 0.3;
// `contact` (the height rule, 0..1) times the speed rule above.
double standing_weight(double contact, double speed);
// The shortest stance the planner holds a foot for, seconds: shorter runs of standing frames
// are not held (see plan_body_offset).
inline constexpr double kMinStance = 0.3;

// Gaussian low-pass of a per-frame track (sigma in frames) by a Gaussian-weighted local linear
// fit: inside the take it is the plain Gaussian mean (the weights are symmetric), and near the
// ends, where only one side's samples exist, a steady trend (a body that drifts by the same
// amount at every step, as when the model's stride differs from the source's) is kept whole
// instead of being pulled toward the take's interior.
std::vector<Vec3> low_pass(const std::vector<Vec3>& x, double sigma);

// Fills gaps (frames where `known` is false) linearly between the known frames on either side,
// holding the first / last known value at the ends.
void fill_between(std::vector<double>& v, const std::vector<std::uint8_t>& known);

// Where the body goes (an offset added to the root, per frame) and where each planted ankle
// goes, for legs whose proportions differ from the dancer's. With every leg bone on the
// source's direction, a foot the source keeps still moves on the model (other thigh/shin
// ratio, hip width, ankle height); pulling it back by bending the leg costs degrees of
// direction, moving the whole body costs none. So, each foot weighted by standing_weight, and
// not at all through a stance shorter than kMinStance (an in-place MMD walk's feet slide all
// along and are slow only at the frame they turn):
// - horizontally, while feet are down, the body moves so that they move as the source's feet
//   do: velocities, not places (where a foot lands is the model's own); each frame the offset
//   changes by the weighted mean of (source step - model step), each foot weighted by the less
//   of its weights at the step's two frames (a landing's first step is still the swing's), and
//   what that leaves of each foot's own step is carried as that foot's drift, which its leg
//   takes up. A foot standing on its toe (pivot, or toe_anchor: the source's toe still while
//   its ankle moves, or its heel rising) moves its toe as the source's toe (toe_anchor between
//   0 and 1: the point that far along the foot), since the feet's lengths differ, and a heel
//   lifting off on the ankle's step alone swings the model's longer toe forward (Xia on
//   hatsune_miku: toes sliding 3.6 times the source's);
// - the body also takes each standing foot's drift back, at the time constant kRelax (0.1 s), so
//   the drift one stance leaves (a landing in double support) is not carried bent through the
//   next; with both feet down it takes their mean, and only their difference stays in the legs,
//   at most `max_drift` (MMD units) each: past it the foot slides;
// - vertically, the body goes down (or up) by what the lowest-reaching foot on the floor lacks,
//   so no foot sinks; the others may stand up to kHover above the floor before their leg bends.
//   But it goes no higher than lets every standing foot reach down to kHover above its place,
//   where a foot on its toe (pivot) may lower its heel down to standing flat to let it: a heel
//   up on the model's legs (other proportions) asks for the body higher than a flat foot's
//   nearly straight leg reaches, and that foot, left hanging from the hip, swung with the body
//   (Perfume on hatsune_miku, frames 285-312: the right ankle's goal 0.18 units out of reach,
//   its toe sliding 2.3 times the source's; the heel-up left leg bent 7 degrees p99 for it);
// - the body offset is low-passed (sigma kBodySigma, 0.1 s) against frame-to-frame jitter only:
//   a longer low-pass (1.5 s before) leaves the legs to take up the body's steps stance by
//   stance, which bent Xia's past the plant bound.
// `samples` holds frames x legs FootSamples (frame-major); body_offset gets `frames` entries and
// foot_goal frames x legs, both MMD units, world; `stance`, when given, the weight each foot
// was held with (frames x legs, 0..1), which the solve blends the foot's placement by.
void plan_body_offset(std::size_t legs, std::size_t frames, double fps, const std::vector<FootSample>& samples,
                      double max_drift, std::vector<Vec3>& body_offset, std::vector<Vec3>& foot_goal,
                      std::vector<double>* stance = nullptr);

}  // namespace odoru::retarget::detail
