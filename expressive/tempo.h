// Tempo estimation from the motion alone (no BPM given): the beat the body marks, in BPM, with a
// confidence and the frame of the first beat.
//
// Method (tempo.cc has the details):
//  1. Three signals. Every joint is weighted by its humanoid role so the parts where dancers mark
//     the beat lead: legs and hips 1, spine, chest and arms 1/2, neck, head, shoulders, hands and
//     toes 1/4, joints without a role 0 (all 1 when the skeleton has no roles at all).
//     - Weight Effort W(f) = sum_i g_i * angle(q_i(f-s), q_i(f+s)) * fps / 2s, rad/s, with
//       s = max(1, round(fps / 30)) frames: METHOD.md eq. (1) with the quaternion's geodesic
//       angle in place of the sum of Euler differences (no unwrapping, no dependence on the
//       rotation order), centred so W(f) belongs to frame f, over +-1/30 s so a high-rate
//       capture's jitter does not swamp it; plus the hips' vertical speed in leg lengths/second;
//     - pose: each joint's rotation about its own running mean (a rotation vector), with each
//       left/right pair folded into left + mirror(right), so movements in opposition (arms
//       swinging, legs stepping in turn) cancel and a step on every beat reads as a beat, not as
//       a two-beat cycle of each leg;
//     - bob: the hips' height in leg lengths.
//     Each is high-passed (running mean, sigma = half the slowest beat, removed: turns and drifts
//     are not rhythm) and frames beyond twice the 98th percentile are scaled down to it (a
//     calibration T-pose at frame 0 is one huge jump). Above 60 fps, k frames are averaged first.
//  2. Per signal, its autocorrelation rho (normalised to 1 at lag 0, read at fractional lags by
//     cubic interpolation: a beat at 30 fps is 1800/B frames, rarely whole) gives for each
//     candidate B on a 0.1 BPM grid a salience F(B) * A(B): A = mean of rho at 1..4 beats (a comb,
//     which also likes B/2, B/3: their lags are beat multiples too) times F = the power density
//     at B itself (Blackman-Tukey from rho, which also likes 2B, 3B when the signal has
//     harmonics). Only the signal's own fundamental pleases both.
//  3. The signals vote: score = (effort + pose / 2 + bob) / 2.5. They err in opposite directions
//     and so correct each other: a knee bounce's speed pulses twice a beat (down and up), its pose
//     and its bob once; arms swinging over two beats repeat their pose every two beats but their
//     speed once a beat. The pose votes half because choreography also repeats poses over bars
//     and phrases.
//  4. Octave guard: the candidate with the highest score x prior wins, which weighs B against
//     B/2 and 2B (and everything else). The prior is flat over 90-150 BPM and a Gaussian in
//     log2(BPM) with sigma = 3/4 octave outside (0.74 at 60 BPM, 0.96 at 175, 0.86 at 200): it
//     decides near ties only (a pure knee bounce's effort and bob can vote about equally).
//  5. Sub-frame refinement: the period maximising the signals' power on the harmonics
//     h = 1/2, 1, 3/2, 2, 5/2, 3 of the beat frequency over the whole take (a harmonic
//     periodogram), searched within +-0.75 % of the comb's pick.
//  6. Beat offset: where the legs' Weight Effort (legs, hips and the hips' vertical speed; the
//     whole body's when the legs hardly move on the beat) folded over the beat period is lowest:
//     the Weight Effort's minima are where dancers "take the beat" (METHOD.md, section 1). When
//     several minima are within a quarter of the profile's range of the lowest (a bounce stops
//     both at its bottom and at its top), the one where the hips are lowest wins: the bottom of
//     the bounce, where the body's weight is caught.
#pragma once

#include "retarget/canonical.h"

namespace odoru::expressive {

struct TempoEstimate {
  double bpm = 0;  // beats per minute; 0 when no tempo could be estimated (see estimate_tempo)
  // 0..1: periodicity x octave margin.
  //  - periodicity: the share of the signals' variance (the vote's weighted mean over effort,
  //    pose and bob) on the frequencies h * bpm / 60, h = 1/2, 1, ..., 3: 1 when the take repeats
  //    exactly every two beats, near 0 for noise or a tempo that wanders;
  //  - octave margin: 1 - (score at 2B or B/2, the larger, x its prior) / (score at B x its
  //    prior): 1 when nothing pulses at the double or the half, 0 for a tie.
  // The tests' synthetic dances give 0.4-0.98 (a 90 BPM knee bounce about 0.5: its knees' speed
  // also pulses at 180); a real capture whose choreography changes every few bars gives much
  // less (the Perfume sample: 0.05), a take of capture noise alone about 0.01.
  double confidence = 0;
  // Frame (at motion.fps, fractional) of the first beat, in [0, 60 * fps / bpm): the phase where
  // the legs' Weight Effort is lowest (step 6 above). The beat grid is
  // beat_offset + k * 60 * fps / bpm.
  double beat_offset = 0;
};

// Estimates the tempo of `motion` (played on `skeleton`, whose roles steer the joint weights)
// between min_bpm and max_bpm. Returns bpm = 0 (and confidence 0) when 0 < min_bpm < max_bpm
// does not hold, when a beat at max_bpm is shorter than 2 frames, when the motion is shorter
// than two beats at min_bpm (plus a frame), or when nothing moves.
// Cost: joints x frames x (frames per slowest beat, at most 60 fps); about 6 ms for 975 frames
// of 23 joints at 30 fps (a 32.5 s take), no allocation per lag or per candidate.
TempoEstimate estimate_tempo(const retarget::Skeleton& skeleton, const retarget::Motion& motion,
                             double min_bpm = 60, double max_bpm = 200);

}  // namespace odoru::expressive

#include "retarget/beat_grid.h"

namespace odoru::expressive {

// Issue 12, item 5: when the tempo from the motion may place keys (without a song or --bpm).
// The estimator must agree with itself on one piece of music: the take's first and second
// halves are estimated on their own, and the whole take's estimate is trusted only when
//  - its confidence is at least kTrustedConfidence, and
//  - both halves' estimates lie within +-2 % of it (an octave error, B/2 or 2B, is an error); a
//    half too short to give an estimate at all (samples/dance.bvh's first 2 s) cannot contradict
//    the whole and is passed over, but at least one half must confirm it.
// kTrustedConfidence = 0.15: the tests' synthetic dances give 0.4-0.98 and the samples/ dances
// more than 0.2; real captures whose choreography changes every few bars give under 0.05 (the
// Perfume takes 0.036-0.047), capture noise about 0.01.
inline constexpr double kTrustedConfidence = 0.15;
struct TempoTrust {
  TempoEstimate whole, first_half, second_half;
  bool halves_agree = false;  // each half within +-2 % of the whole or without an estimate, not both without
  bool trusted = false;       // halves_agree and whole.confidence >= kTrustedConfidence
};
// The whole and the halves are estimated side by side on up to `threads` threads (0: the
// machine's), the answer the same whatever the count.
TempoTrust check_tempo(const retarget::Skeleton& skeleton, const retarget::Motion& motion,
                       double min_bpm = 60, double max_bpm = 200, std::size_t threads = 0);

// The motion estimate as a beat grid (constant; frames at 30 fps from the motion's fps).
retarget::BeatGrid motion_grid(const TempoEstimate& t, double fps);

}  // namespace odoru::expressive
