// Laban's Weight Effort per frame (METHOD.md section 1, eq. (1)) and the choice of the body part
// that marks the beat.
//
//   W(f) = sum_i gamma_i sum_{x,y,z} | theta_i(f) - theta_i(f-1) |                         (1)
//
// Two ways to read "theta":
//  - weight_effort_euler: eq. (1) exactly. Each joint's local rotation is decomposed into Euler
//    angles (degrees) in an order R = R(a1) R(a2) R(a3), the BVH convention for the channel
//    order "a1rotation a2rotation a3rotation"; pass the file's orders (bvh_euler_orders) so the
//    angles are the ones the file holds, otherwise kDefaultEulerOrder (ZXY) is used. The angles
//    are made continuous over time before differencing: of the two Euler triples that give the
//    same rotation, (a, b, c) and (a + 180, 180 - b, c + 180), the one nearer the previous frame
//    is taken, and each angle is unwrapped by a multiple of 360 to the previous frame's value. So
//    a track crossing +-180 degrees, or a middle angle passing +-90, counts its true movement, as
//    the raw channels of a continuous capture would.
//  - weight_effort_speed: the robust variant, sum_i gamma_i * angle(q_i(f-1)^-1 q_i(f)), the
//    geodesic angle of the frame-to-frame rotation: independent of any Euler order, no gimbal
//    lock, no unwrapping. For a rotation about one fixed axis both give the same number.
// Both: degrees per frame (at the motion's own rate; divide by the frame time for degrees per
// second), W(0) = 0 (there is no frame before the first), a backward difference, so a minimum of
// the movement's speed at time t shows as the lowest W at frame round(t + 1/2).
// gamma has one weight per joint (index as in the Skeleton); joints beyond gamma.size() weigh 0.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "formats/bvh.h"
#include "retarget/canonical.h"

namespace odoru::expressive {

enum class Axis : std::uint8_t { kX, kY, kZ };
// R = R(order[0]) R(order[1]) R(order[2]), each an active rotation about the joint's local axis.
using EulerOrder = std::array<Axis, 3>;
// ZXY ("Zrotation Xrotation Yrotation", the most common BVH order, CMU's and MotionBuilder's
// joints) when the source order is not known.
inline constexpr EulerOrder kDefaultEulerOrder = {Axis::kZ, Axis::kX, Axis::kY};

// The rotation channel order of each joint of a BVH file, in the file's joint order (which is
// also the order bvh_to_canonical gives the Skeleton). Joints with fewer than three distinct
// rotation channels get kDefaultEulerOrder.
std::vector<EulerOrder> bvh_euler_orders(const formats::BvhMotion& bvh);

// Euler angles (degrees) of one rotation in `order`, the middle angle in [-90, 90].
std::array<double, 3> euler_degrees(const retarget::Quat& q, EulerOrder order);

// One joint's Euler angles over the whole motion, continuous in time as described above:
// frames x 3 values (degrees), frame-major, in the order's own sequence (angle of order[0] first).
std::vector<double> euler_track(const retarget::Motion& motion, std::size_t joint, EulerOrder order);

// Eq. (1). `orders` has one order per joint (bvh_euler_orders); empty = kDefaultEulerOrder for
// all, and joints beyond its size use the default too. Degrees per frame; W(0) = 0.
std::vector<double> weight_effort_euler(const retarget::Skeleton& skeleton, const retarget::Motion& motion,
                                        std::span<const double> gamma,
                                        std::span<const EulerOrder> orders = {});

// The robust variant: sum_i gamma_i * angle of q_i(f-1)^-1 q_i(f). Degrees per frame; W(0) = 0.
std::vector<double> weight_effort_speed(const retarget::Skeleton& skeleton, const retarget::Motion& motion,
                                        std::span<const double> gamma);

// The paper's weights for a stepping dance: 1 on the right leg (upperLeg, lowerLeg and foot
// roles: hip, knee and ankle), 0 elsewhere.
std::vector<double> paper_weights(const retarget::Skeleton& skeleton);

enum class BodyPart : std::uint8_t { kLegs, kArms, kTrunk };
inline constexpr std::array<BodyPart, 3> kBodyParts = {BodyPart::kLegs, BodyPart::kArms, BodyPart::kTrunk};
const char* body_part_name(BodyPart part);  // "legs", "arms", "trunk"

// 1 on the part's joints, 0 elsewhere (joints without a role are in no part):
//  - legs: both upperLeg, lowerLeg, foot (toes are follow-through, left out);
//  - arms: both shoulder, upperArm, lowerArm, hand;
//  - trunk: hips, spine, chest, upperChest, neck, head.
std::vector<double> part_weights(const retarget::Skeleton& skeleton, BodyPart part);

// How clearly a part's Weight Effort (weight_effort_speed with part_weights) pulses with the
// beat: the share of its variance (mean removed) on the frequencies h * bpm / 60 for
// h = 1/2, 1, 3/2, 2 (a movement repeating every beat or every two beats, and its first
// overtone), read from the take's discrete Fourier transform at those exact frequencies and
// scaled so a pure sinusoid at one of them gives 1. 0..1; 0 when the part does not move, when
// bpm <= 0 or the take is shorter than two beats. A part that pulses on the beat has its W minima
// at regular places, which is what segmentation needs; its amplitude does not matter.
double beat_strength(const retarget::Skeleton& skeleton, const retarget::Motion& motion, BodyPart part,
                     double bpm);

// The part with the strongest beat (beat_strength above). bpm <= 0: estimated with
// estimate_tempo (expressive/tempo.h); when that fails too, kLegs (the paper's choice). The legs
// also win unless another part's strength exceeds theirs by more than 10 % (relative): the
// paper's evidence is for the legs, and near ties are noise.
// `strengths`, when given, receives the three strengths in kBodyParts order.
BodyPart choose_part(const retarget::Skeleton& skeleton, const retarget::Motion& motion, double bpm = 0,
                     std::array<double, 3>* strengths = nullptr);

}  // namespace odoru::expressive
