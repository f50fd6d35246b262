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
  double contact = 0;   // 0..1: how firmly the source's foot stands
  Vec3 planted;         // where the source puts the model's ankle (its ankle scaled)
  Vec3 by_direction;    // where the model's ankle is with every leg bone on the source's direction
  Vec3 source_ankle;    // the source's ankle, metres
};

// Gaussian low-pass of a per-frame track (sigma in frames) by a Gaussian-weighted local linear
// fit: inside the take it is the plain Gaussian mean (the weights are symmetric), and near the
// ends, where only one side's samples exist, a steady trend (a body that drifts by the same
// amount at every step, as when the model's stride differs from the source's) is kept whole
// instead of being pulled toward the take's interior. Short takes (a 3 s walk against a 1.5 s
// sigma) are mostly "near the ends".
std::vector<Vec3> low_pass(const std::vector<Vec3>& x, double sigma);

// Fills gaps (frames where `known` is false) linearly between the known frames on either side,
// holding the first / last known value at the ends.
void fill_between(std::vector<double>& v, const std::vector<std::uint8_t>& known);

// Where the body goes (an offset added to the root, per frame) and where each planted ankle
// goes, for legs whose proportions differ from the dancer's. With every leg bone on the
// source's direction, a foot the source keeps still moves on the model (other thigh/shin
// ratio, hip width, ankle height); pulling it back by bending the leg costs degrees of
// direction, moving the whole body costs none. So:
// - horizontally, while feet are down, the body moves so that they move as the source's feet
//   do: velocities, not places (where a foot lands is the model's own, so two feet down at
//   different bends need nothing until they start to drift apart); each frame the offset
//   changes by the contact-weighted mean of (source step - model step), and what that leaves
//   of each foot's own step is carried as that foot's drift, which its leg takes up;
// - vertically, the body goes down (or up) by what the lowest-reaching foot on the floor lacks,
//   so no foot sinks; the others may stand up to kHover above the floor before their leg bends;
// - the body offset is low-passed (sigma kBodySigma): the body's own sway stays the source's
//   and only slow drift goes into it; the legs take the quick rest.
// A source foot that moves faster than kStepSpeed while down (contact above 0: a take's T-pose
// frame before the dance, a slide) neither moves the body nor is held where it was, nor are the
// other feet that frame. A foot in the air (contact 0) moving fast is a step, not a slide: it
// does not count, or the standing foot would be let go at every step of a walk (Xia's toes slid
// 4-6.5 times the source's on every model for it). Only the feet down count, but all of them
// let go together: letting go of the fast foot alone, and holding the others through every
// lift-off and landing, halves the slides again but bends the standing legs past the plant
// bound on Xia (4.4-6.5 degrees p99) and walk.vmd's on the model it is put on (1.13-1.62 degrees
// against VmdOntoAnotherModel's 1.0), because the body, low-passed, does not follow.
// `samples` holds frames x legs FootSamples (frame-major); body_offset gets `frames` entries and
// foot_goal frames x legs, both MMD units, world.
void plan_body_offset(std::size_t legs, std::size_t frames, double fps, const std::vector<FootSample>& samples,
                      std::vector<Vec3>& body_offset, std::vector<Vec3>& foot_goal);

}  // namespace odoru::retarget::detail
