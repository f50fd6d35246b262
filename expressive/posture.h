// Posture filters (issue 15): the terms beyond the paper's knee that make styles differ, each a
// ratio learned by `odoru learn` (learn.h) and applied here the way the knee filter applies its
// own (knee_filter.h): 1 changes nothing, strength s gives the effective ratio 1 + s (r - 1).
//
// Every measure is on world positions by FK (metres, degrees; +Y up, as in retarget/canonical.h):
//  * up-down: the hips' (root's) height minus its baseline, the centred moving mean of the height
//    over `baseline_seconds` (so a take walking up a slope or crouching slowly keeps its drift).
//    Filter: height' = baseline + r (height - baseline), on the root translation only: the whole
//    body moves, so the bounce gets r times bigger (the feet go with it; the feet filter of
//    ground.h has run before and is not run again).
//  * arm extension: the interior elbow angle (upperArm - lowerArm - hand), per arm. Filter: the
//    knee filter's rule on the elbow: the ratio r at each minimum of the angle (most bent, a
//    minimum at or below 180 - hysteresis), 1 at each maximum (straightest), linear in frame count
//    between, reached by rotating the lowerArm's local rotation about the elbow's hinge
//    (scale_knee_angle: bone lengths kept, the result drives a character directly).
//  * spine lean: the tilt from vertical of the line from the spine's lowest joint (spine role,
//    else chest) to the neck, degrees (unsigned: forward, back and sideways alike). Filter: every
//    frame's tilt x r, by rotating that spine joint about the horizontal axis perpendicular to
//    the line: everything above it turns rigidly, so the tilt reached is exact.
//  * head height: the height of the head's top (the head joint's End Site, else the head joint)
//    above the neck joint, metres. Filter: every frame's height x r (clamped to the neck-to-top
//    length), by rotating the neck about the horizontal axis perpendicular to the neck-to-top
//    line: the head rises (r > 1) or drops (r < 1) without changing its own pose.
// A term whose joints are missing is skipped (reported absent). Lean and head are ratios of
// whole-take postures, so they act on every frame; the elbow has bends and straight extremes like
// the knee, so it is keyed at its extremes like the knee.
#pragma once

#include <array>
#include <vector>

#include "retarget/canonical.h"

namespace odoru::expressive {

struct PostureRatios {
  double up_down = 1;  // hips' height deviation from its baseline
  double arm = 1;      // interior elbow angle at its minima
  double lean = 1;     // spine tilt from vertical
  double head = 1;     // head top's height above the neck
  bool identity() const { return up_down == 1.0 && arm == 1.0 && lean == 1.0 && head == 1.0; }
};

struct PostureOptions {
  double baseline_seconds = 1.0;  // the up-down baseline's moving-mean window (centred)
  double hysteresis_deg = 5.0;    // elbow extrema, as the knee filter's
};

// The joints each measure uses (-1: absent).
struct PostureJoints {
  int hips = -1;
  std::array<int, 3> left_arm = {-1, -1, -1};   // upperArm, lowerArm, hand
  std::array<int, 3> right_arm = {-1, -1, -1};
  int spine = -1;  // the lean's pivot (spine, else chest)
  int neck = -1;
  int head = -1;
};
PostureJoints posture_joints(const retarget::Skeleton& s);

// Per-frame measures (empty when the joints are missing).
struct PostureCurves {
  std::vector<double> hips_height;       // metres
  std::vector<double> hips_baseline;     // metres
  std::array<std::vector<double>, 2> elbow_deg;  // left, right: interior angle
  std::vector<double> lean_deg;          // spine tilt from vertical
  std::vector<double> head_height;       // head top above neck, metres
};
PostureCurves posture_curves(const retarget::Skeleton& s, const retarget::Motion& m,
                             const PostureOptions& options = {});

// Centred moving mean over `window` frames (shrunk symmetrically at the ends), as the baseline.
std::vector<double> moving_mean(const std::vector<double>& v, int window);

struct PostureReport {
  PostureRatios effective;  // 1 + strength (r - 1)
  bool up_down = false, arm = false, lean = false, head = false;  // applied (joints present, r != 1)
  std::size_t elbow_bends = 0;  // minima keyed with the ratio, both arms
};

// Applies the ratios to `m` in place (order: arms, lean, head, up-down). s = 0 or all ratios 1:
// `m` untouched, bit for bit.
void apply_posture_filter(const retarget::Skeleton& s, retarget::Motion& m, const PostureRatios& ratios,
                          double strength, PostureReport* report = nullptr, const PostureOptions& options = {});

}  // namespace odoru::expressive
