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
//  5. The preset's timing (issue 15, the default kProfile): amount_seconds = the median of the
//     per-segment amounts / fps; peak_fraction = the peak of the mean displacement profile (each
//     used segment's d over x = 0..1, signed by its own letter, averaged; the peak refined by a
//     parabola): on the ground truth the median of the per-segment argmaxes reads the
//     generator's 1/3 as 0.29-0.31 (one segment's argmax is noisy where the knee hardly moves),
//     the mean profile as 0.324-0.325. start_with as below. Then the check: the preset's own warp
//     (timing_warp) against the measured one over the used segments; if it is no closer than no
//     warp at all (a take whose segments do not alternate A, B, A, ..., as a walk), the
//     least-squares fit takes over: for each first letter and peak (0.05..0.95 in 0.01 steps,
//     refined by a parabola) the best amount is closed-form, the displacement being linear in it
//     below the per-segment clamp; the smallest residual wins (amount 0 when none beats the
//     identity), so the amount is what the alternation can explain, not the size of the largest
//     per-segment wobble. Last, a warp explaining less than `min_timing_explained` of the
//     measured displacement's variance gets amount 0: reported, not applied.
//     The paper's reading (timing_fit = kMedians): amount_seconds = the median amount / fps; peak_fraction = the median
//     peak position (clamped to the preset's 0.05..0.95); start_with: the letter sequence is
//     compared with A,B,A,... and with B,A,B,...; the one more segments agree with wins (that is
//     the majority of the even segments' letters together with the odd ones' opposite), a tie
//     takes the first segment's letter. Segments whose knee hardly moves (range below
//     `min_range_deg` in either take) cannot be aligned: their warp is the identity and they are
//     left out of the fits (`used` false, letter by alternation).
//  5b. (issue 15) The whole body's timing chooses: the paper reads timing off the right knee
//     alone, and a styled knee of another shape (a bouncier walk's) reads as timing there. The
//     measure, timing_residual: the Natural (played by a candidate) against the styled take as
//     recorded, by a whole-body DTW (role_pose_features of every joint both have but the hips,
//     the step-0 upsampling and band, Sakoe and Chiba's slope limit P = 1, no smoothing); the
//     time map's RMS distance from its least-squares line over the middle 80 % of the overlap,
//     in frames (the overall speed and start taken out, what is left is timing). Not a frame-by-
//     frame pose distance after step 0's alignment: that is blind to timing a smoothed time map
//     has left in (on the walk pair it preferred B on every segment, which this DTW and the
//     tests' own find further). Candidates: the knee-read alternation (step 5's first letter),
//     the other alternation, the same letter on every segment, A and B (TimingPattern::kSame),
//     each at step 5's fitted amount (before its variance gate) and at 0.5, 1, ..., 3 frames,
//     all at step 5's peak where its fit passed the variance gate, else the paper's 1/3: 28 warps
//     (24 when the fit's amount is 0). The knee's own reading stands when its residual is within
//     5 % of the least (the whole body tells patterns apart by 20-100 %, amounts only by 0.3-4 %:
//     the least sits at 2.5 frames on the synthetic pair made with 2, where the knee reads 2.05);
//     else the smallest amount within 1 % of the least; and only when that is 2 % below the
//     Natural's own residual, otherwise the amount is 0 (reported, not applied). Figures
//     (learn_data_test, cli_test): on the ground truth the knee's reading, ABAB... at 2.05 frames
//     (residual 1.474 -> 0.957 frames); on Bandai's walk pair A on every segment at 2.5 frames,
//     peak 1/3 (1.981 -> 1.868), which the tests' own DTWs (positions, slope-limited) see as
//     closer too (1.499 -> 1.265 frames).
//  6. The knee ratio (section 3): after time alignment (the Styled angle read at the Styled time
//     whose w is the Natural frame, linear between frames), the mean over both knees' Natural
//     minima (find_extrema with `hysteresis_deg`, interior angle <= `bend_max_deg`) of
//     styled / natural interior angle.
//
// Takes of different lengths (issue 15: the style data people have, Bandai Namco's and Xia's, is
// the same content in another style, not the same choreography to the same song):
//  0. A global alignment first (align_takes): DTW of the whole body's pose (every joint's local
//     rotation but the hips', whose heading differs between takes), both takes upsampled
//     x `global_upsample` by the cubic spline, a band of `global_band_seconds` around the
//     diagonal, the stall rule on the right knee as in step 3; the path's time map (styled time
//     per Natural frame) is then smoothed with a triangular kernel of half-width
//     `global_smooth_seconds`, so only the slow drift between the takes is removed and the timing
//     inside a beat is left for step 2 to learn. Where one take starts earlier or ends later
//     (the path's runs at the first / last frame of the other) the Natural frames are outside
//     the overlap: no segment or bend there is used. The styled take is resampled on the
//     Natural's frames by the smoothed map (apply_time_warp) and steps 1-6 run on that pair.
//     The overall speed change (styled duration / Natural duration over the overlap) is
//     reported and written to the provenance, never applied to a dance (the tempo is kept).
//     Same-length takes are taken as the paper's setting (same song) and not aligned, unless
//     `align` says so.
//  7. The posture terms (posture.h), each a ratio of the aligned styled take to the Natural over
//     the overlap, with its spread over segments (bends for the arm):
//     up-down: the standard deviation of the hips' height about its baseline, the Natural's
//     measured after the learned knee ratio and the feet filter (so the term is only what the
//     knees do not already explain); arm: styled / Natural elbow angle at the Natural's elbow
//     bends (as the knee ratio); lean and head: the mean spine tilt and head height over the
//     overlap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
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
  // Step 0 (issue 15): the global alignment.
  enum class Align : std::uint8_t { kWhenLengthsDiffer, kAlways, kNever };
  Align align = Align::kWhenLengthsDiffer;
  int global_upsample = 4;              // cubic-spline factor for the whole-take DTW
  double global_band_seconds = 1.0;     // its band (widened by DTW to the length difference)
  double global_smooth_seconds = 1.0;   // half-width of the time map's triangular smoothing
  double min_overlap_seconds = 1.0;     // the takes must share this much
  double max_speed_ratio = 2.0;         // and differ in overall speed by at most this factor
  bool learn_posture = true;            // step 7
  // Step 5's timing (see the top of this file): kProfile (the default) the median amount and the
  // mean profile's peak, with the least-squares fit taking over when they do not beat the
  // identity; kLeastSquares the fit alone; kMedians the paper's medians alone.
  enum class TimingFit : std::uint8_t { kProfile, kLeastSquares, kMedians };
  TimingFit timing_fit = TimingFit::kProfile;
  // The preset's warp must explain this share of the measured warp's variance over the used
  // segments (1 - (rms_fit / rms_identity)^2), or the amount is 0 (kProfile and kLeastSquares).
  // The ground truth: 0.78-0.81; the Bandai walk pair: 0.07 (its segments go B, B, B, ...,
  // which no alternation of A and B can follow).
  double min_timing_explained = 0.25;
  // Step 5b: the timing must bring the whole body's timing closer to the styled take's (by DTW),
  // or its amount is 0.
  bool confirm_timing_by_dtw = true;
};

// Step 0's result.
struct GlobalAlignment {
  bool done = false;                 // false: the takes were used as they are
  std::vector<double> styled_time;   // per Natural frame: the styled time shown (smoothed), frames
  std::vector<double> raw_time;      // the DTW's, before smoothing
  std::size_t first = 0, last = 0;   // the Natural frames inside the overlap
  double speed_ratio = 1;            // styled duration / Natural duration over the overlap
  double cost = 0;                   // DTW cost (pose feature units)
  std::size_t stalls = 0;
  int factor = 1;                    // upsampling used
};

// Step 0 on its own. Error when the takes share less than `min_overlap_seconds`.
formats::Result<GlobalAlignment> align_takes(const retarget::Skeleton& natural_skel, const retarget::Motion& natural,
                                             const retarget::Skeleton& styled_skel, const retarget::Motion& styled,
                                             const LearnOptions& options);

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
  double median_amount_frames = 0;        // step 5's medians (the fit's start; kMedians' result)
  double median_peak_fraction = 0;
  double profile_peak_fraction = 0;       // the peak of the mean displacement profile
  double timing_rms_identity = 0;         // RMS of measured warp - t over the used segments, frames
  double timing_rms_fit = 0;              // RMS of measured warp - the preset's warp, frames
  bool timing_fallback = false;           // kProfile lost to the identity: the fit was used
  double timing_explained = 0;            // 1 - (timing_rms_fit / timing_rms_identity)^2
  GlobalAlignment global;                 // step 0
  PostureRatios posture;                  // step 7
  std::size_t arm_bends = 0;              // elbow minima measured (both arms)
  double knee_amount_frames = 0;          // step 5's fitted amount before its variance gate
  TimingParams knee_timing;               // the timing as step 5 (the knee) left it, before 5b
  // Step 5b: the whole body's timing against the styled take's (timing_residual: RMS frames of
  // the DTW time map about its line) for the Natural as it is, played by the measured
  // per-segment warp, and played by the timing step 5b chose; confirmed: a candidate came closer
  // than the Natural as it is (false: amount 0).
  double timing_residual_plain = 0, timing_residual_measured = 0, timing_residual_chosen = 0;
  bool timing_confirmed = true;
  struct TimingCandidate {
    TimingParams timing;
    double residual = 0;  // frames
  };
  std::vector<TimingCandidate> timing_candidates;  // every one step 5b tried, in order
  // Spread of each term (standard deviation over segments, bends for knee and arm; amount in
  // seconds): "knee", "amount_seconds", "arm", "up_down", "lean", "head".
  std::vector<std::pair<std::string, double>> spread;
};

// Several pairs averaged (issue 15): every ratio and timing number is the mean over `presets`,
// start_with the majority (a tie takes the first's), the provenance's pairs concatenated and its
// spread the standard deviation over the presets. `consistency` gets, per term, the spread over
// pairs divided by the mean's distance from the identity (1 for ratios; the amount itself), that
// distance taken as at least 0.05 for a ratio and half a frame (1/60 s) for the amount: below
// 0.5 the pairs agree on the term's direction and size, above 1 they do not.
StylePreset average_presets(std::span<const StylePreset> presets, const std::string& name,
                            std::vector<std::pair<std::string, double>>* consistency = nullptr);

// Errors (section "learn"): fps not 30, too little overlap after step 0, fewer than 2 frames, missing leg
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
