// Learning a style preset from a Natural/Styled pair of the same choreography (METHOD.md
// sections 2-3, DESIGN.md "learn").
//
// Steps:
//  1. Segments: the Natural's Weight Effort (eq. (1), weight_effort_euler with paper_weights, the
//     file's Euler orders when given) cut by find_segments, exactly as apply_style cuts a dance.
//     The boundaries are the beats of both takes (same choreography, same song): each segment is
//     aligned on its own and its boundary frames are fixed (w(first) = first, w(last) = last).
//  2. Per segment, DTW of the Styled take against the Natural on the right knee's interior angle:
//     each take's angle min-max normalised over the segment, upsampled x `upsample` by a natural
//     cubic spline (upsample_cubic), dtw with a Sakoe-Chiba band of `band_seconds`.
//  2b. (odoru's addition) The Styled knee carries the knee filter's ratio, which changes along
//     a segment (the ratio at a bend, 1 at the straightest frame): min-max normalisation removes
//     a constant gain but not that, and DTW reads the changing gain as timing (on the ground
//     truth: +3.3 / -2.9 frames peaking at 0.09 / 0.90 of the beat instead of 2 at 1/3). So after
//     a first alignment the bends' ratios are measured (step 6), the Styled right knee is divided
//     by the ratio profile r(w(t)) (each bend's ratio at its Natural minimum, 1 at the maxima,
//     linear in frame count between) and aligned again, `undo_ratio_iterations` times. That is
//     the paper's shape of a Happy knee, not a copy of odoru's knee filter (no standing runs,
//     the interior angle rather than the signed one): the Styled take may come from anywhere.
//  3. The stall rule (paper): a run of >= `stall_steps` consecutive path steps that keep one take
//     on the same (upsampled) sample is cut. The angular velocity of the other take (the one that
//     advances along the run; its raw knee angle, upsampled) is taken between the sample before
//     the run and the run's `stall_steps`-th sample; if it lies within [stall_min_deg_per_frame,
//     stall_max_deg_per_frame] the stalled take is advanced by one sample after the
//     `stall_steps`-th step, otherwise after the `stall_half`-th (16th). The rest of the run is
//     checked again, so a long stall becomes a staircase; the path stays monotone and connected
//     and rejoins the DTW's own path where the run ends. Velocities are per frame of the
//     paper's 120 fps capture (deg/frame x 120 = deg/s) and compared in deg/s, so the rule means
//     the same at 30 fps; the step counts are upsampled path steps as the paper counts them.
//  4. The per-segment warp output -> input: for each Styled (output) frame t, the Natural (input)
//     time w(t) it shows (measured_warp of the path, in frames). d(t) = w(t) - t.
//     start slope: the secant of w over the segment's first quarter, (w(a + L/4) - a) / (L/4);
//     > 1: filter A (steep start), otherwise B. amount: max |d| (frames); peak: where it is, as a
//     fraction of the segment.
//  5. The preset's timing: amount_seconds = the median amount / fps; peak_fraction = the median
//     peak position (clamped to the preset's 0.05..0.95); start_with: the letter sequence is
//     compared with A,B,A,... and with B,A,B,...; the one more segments agree with wins (that is
//     the majority of the even segments' letters together with the odd ones' opposite), a tie
//     takes the first segment's letter. Segments whose knee hardly moves (range below
//     `min_range_deg` in either take) cannot be aligned: their warp is the identity and they are
//     left out of the fits (`used` false, letter by alternation).
//  6. The knee ratio (section 3): after time alignment (the Styled angle read at the Styled time
//     whose w is the Natural frame, linear between frames), the mean over both knees' Natural
//     minima (find_extrema with `hysteresis_deg`, interior angle <= `bend_max_deg`) of
//     styled / natural interior angle.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "expressive/segments.h"
#include "expressive/style.h"
#include "expressive/weight_effort.h"
#include "formats/diagnostics.h"
#include "retarget/canonical.h"

namespace odoru::expressive {

struct LearnOptions {
  std::string name = "learned";        // the preset's name
  std::string natural_label = "natural";  // file names for the preset's "about"
  std::string styled_label = "styled";
  SegmentOptions segments;             // how the Natural is cut (also written to the preset)
  std::vector<EulerOrder> euler_orders;  // the Natural's Euler orders for eq. (1); empty: ZXY
  int upsample = 10;                   // cubic-spline factor before DTW (paper: x10)
  // Upsampled segments longer than this many samples get a smaller factor (DTW keeps n x m
  // doubles: 3000 samples are 72 MB).
  int max_upsampled = 3000;
  double band_seconds = 0.2;           // DTW band (6 frames at 30 fps)
  int stall_steps = 30;                // the paper's stall rule (see the top of this file)
  int stall_half = 16;
  double stall_min_deg_per_frame = 0.01;  // at the paper's 120 fps
  double stall_max_deg_per_frame = 0.35;
  double paper_fps = 120;
  double min_range_deg = 2.0;          // a segment's knee must move this much to be aligned
  double hysteresis_deg = 5.0;         // extrema of the knee angle (as the knee filter)
  double bend_max_deg = 175.0;         // a minimum counts as a bend at or below this angle
  double fps_tolerance = 1e-6;         // both takes must be at 30 fps within this
  // Rounds of "undo the knee ratio, align again" after the first alignment (see step 2b at the
  // top of this file); 0: the paper's DTW on the styled knee as it is.
  int undo_ratio_iterations = 2;
};

struct LearnSegment {
  Segment segment;
  char letter = 'A';
  bool used = true;            // aligned and counted in the fits
  double amount_frames = 0;    // max |w(t) - t|, frames
  double signed_amount = 0;    // d at that point (> 0: ahead, A; < 0: behind, B)
  double peak_fraction = 0;    // where it is, fraction of the segment
  double start_slope = 1;      // secant of w over the first quarter
  double dtw_cost = 0;
  std::size_t stalls = 0;      // stall-rule cuts made in this segment's path
};

struct LearnBend {
  int side = 0;                // 0 left, 1 right
  std::size_t frame = 0;       // Natural frame of the minimum
  double natural_deg = 0;
  double styled_time = 0;      // Styled (output) time aligned to it, frames
  double styled_deg = 0;
  double ratio = 1;
};

struct LearnReport {
  double fps = 30;
  std::size_t frames = 0;
  std::vector<double> weight_effort;  // the Natural's W
  std::vector<Segment> segments;
  std::string letters;
  std::vector<LearnSegment> per_segment;
  std::vector<double> warp;           // Natural time per Styled frame (the whole take)
  std::vector<LearnBend> bends;
  double amount_frames = 0;           // the fitted amount, frames
  double peak_fraction = 0;
  bool start_with_b = false;
  double knee_ratio = 1;
  std::size_t stalls = 0;
};

// Errors (section "learn"): fps not 30, frame counts differ, fewer than 2 frames, missing leg
// roles (upperLeg/lowerLeg/foot, both sides) in either take, no bends to measure the ratio at.
formats::Result<StylePreset> learn_style(const retarget::Skeleton& natural_skel, const retarget::Motion& natural,
                                         const retarget::Skeleton& styled_skel, const retarget::Motion& styled,
                                         const LearnOptions& options, LearnReport* report = nullptr);

// The stall rule on a DTW path (exposed for tests): `path` pairs samples of a and b; a_angle and
// b_angle are the raw angles (degrees) per sample; `samples_per_second` converts the velocity
// to deg/s. Returns the number of cuts made.
std::size_t apply_stall_rule(std::vector<std::pair<int, int>>& path, const std::vector<double>& a_angle,
                             const std::vector<double>& b_angle, double samples_per_second,
                             const LearnOptions& options);

// A preset as the JSON parse_style reads (every member written), pretty-printed, ending in '\n'.
std::string style_to_json(const StylePreset& preset);

}  // namespace odoru::expressive
