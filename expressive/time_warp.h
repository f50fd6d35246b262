// The timing filters A and B (METHOD.md section 2, paper Fig. 4): per segment a monotone warp
// from output frame to input time that keeps the segment's frames (so the song's tempo is kept
// exactly) but changes the timing inside it.
//
//   A ("kire", a sharp attack): steep start, w' > 1: the first part of the segment plays fast,
//     the input runs up to `amount` ahead, and the advance is paid back (w' < 1) before the end;
//   B ("tame", held anticipation): gentle start, w' < 1: the first part plays slowly, the input
//     falls up to `amount` behind and catches up (w' > 1) before the end.
// Segments take A, B, A, B, ... from the first (or B, A, ... with start_with_b): the paper's
// alternation, which lets the warp be smooth: A ends slow and B starts slow, B ends fast and A
// starts fast. Or (issue 15, TimingPattern::kSame) one letter on every segment, A or B by
// start_with_b: a walk whose every step has the same attack (Bandai's happy walk against its
// normal one, learn_data_test). Where two segments with the same letter meet, the one ends
// paying its advance back (A) while the other starts taking one, so the shared slope is 0 there:
// w' = 1 at that boundary and w stays C1.
//
// Shape. Output frame t in segment [a, b] (length L = b - a frames), w(t) = t + d(t) with the
// displacement d in input frames:
//  - d(a) = d(b) = 0 exactly: boundaries never move;
//  - d peaks at +D (A) or -D (B) at t_p = a + peak_fraction * L, where d' = 0;
//  - [a, t_p] and [t_p, b] are cubic Hermite pieces. The slope at a boundary is shared by the two
//    segments meeting there (so w is C1 across it): its size is the smaller of the two pieces'
//    secants D / length there, its sign that of the attack (A: +, B: -); 0 between two segments
//    with the same letter; at frame 0 and the last frame the piece's own secant. With every end
//    slope between 0 and the piece's secant, |d'| stays below 1.5 x the secant, so
//  - w' >= min_rate everywhere: D is clamped per segment to (1 - min_rate) * (length of the
//    segment's slow piece) / 1.5, which shortens the warp only on short segments (at the defaults
//    and 30 fps, the full 2 frames need 12 frames in a B segment, 6 in an A segment; D = L / 6 and
//    L / 3 below that).
// D = strength * amount_seconds * fps, a fixed amount rather than a share of the segment: segment
// lengths vary, and a proportional warp would lurch on the long ones (METHOD.md section 2).
// strength 0 gives the identity exactly (bit for bit); strength < 0 counts as 0.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "expressive/segments.h"
#include "retarget/canonical.h"

namespace odoru::expressive {

enum class Filter : std::uint8_t { kA, kB };
inline char filter_letter(Filter f) { return f == Filter::kA ? 'A' : 'B'; }

// How the letters run over the segments: alternating from the first letter (the paper's), or the
// same letter on every segment. Preset JSON: timing "pattern": "alternating" (the default, left
// out when written) or "same".
enum class TimingPattern : std::uint8_t { kAlternating, kSame };

// The timing half of a style preset (a JSON preset fills it). Defaults: Happy. The paper reads
// its amounts off hand-drawn curves and prints no numbers: 0.067 s is 2 frames at 30 fps (8 at
// the paper's 120 fps), a visible snap on a beat of 0.4-0.5 s without turning the dance around.
struct TimingParams {
  double amount_seconds = 0.067;      // D: the largest advance (A) / delay (B), seconds
  double peak_fraction = 1.0 / 3.0;   // where in the segment D is reached: the "first part"
  double min_rate = 0.25;             // slowest playback allowed, input frames per output frame
  bool start_with_b = false;          // letters B, A, B, ... instead of A, B, A, ... (kSame: all B)
  TimingPattern pattern = TimingPattern::kAlternating;
};

// "ABAB...", "BABA...", "all A" or "all B": the pattern as messages print it (not translated: the
// letters are the paper's names).
const char* timing_pattern_name(const TimingParams& params);

// The filter of segment k.
Filter filter_for(std::size_t k, const TimingParams& params);

class TimeWarp {
 public:
  struct Piece {
    Segment segment;
    Filter filter = Filter::kA;
    double amount = 0;       // D after clamping, input frames (>= 0)
    double peak = 0;         // t_p, output frame (fractional)
    double start_slope = 0;  // d'(first): w'(first) = 1 + start_slope
    double end_slope = 0;    // d'(last)
  };

  // `segments` must cover 0..frames-1 as find_segments returns them; fps > 0.
  TimeWarp(std::span<const Segment> segments, double fps, const TimingParams& params, double strength = 1.0);
  // Each segment its own strength (--strength auto: one per segment, from the song's energy);
  // a missing entry counts as the last one given (none: 1).
  TimeWarp(std::span<const Segment> segments, double fps, const TimingParams& params,
           std::span<const double> segment_strength);

  // Input time (fractional frame) of output time t; outside the segments, t itself.
  double operator()(double t) const;
  // dw/dt at t.
  double slope(double t) const;
  // One input time per output frame 0..frames-1.
  std::vector<double> input_times() const;
  const std::vector<Piece>& pieces() const { return pieces_; }

 private:
  void build(std::span<const Segment> segments, double fps, const TimingParams& params,
             std::span<const double> segment_strength);
  const Piece* piece_at(double t) const;
  std::vector<Piece> pieces_;
  int frames_ = 0;
  bool identity_ = true;
};

// TimeWarp(segments, fps, params, strength).input_times().
std::vector<double> timing_warp(std::span<const Segment> segments, double fps, const TimingParams& params,
                                double strength = 1.0);

// The motion played at `input_time` (one per output frame): rotations slerped and translations
// lerped between the neighbouring input frames floor(t) and floor(t) + 1; an integer time copies
// its frame exactly. Times are clamped to [0, frames - 1]. The output has input_time.size() frames
// (normally the input's count) at the input's fps; rotations stay sign-continuous.
retarget::Motion apply_time_warp(const retarget::Motion& motion, std::span<const double> input_time);

}  // namespace odoru::expressive
