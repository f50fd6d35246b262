// Cutting a take into segments at the minima of its Weight Effort, where the dancer "takes the
// beat" (METHOD.md section 1), and optionally snapping the cuts to the song's beat grid.
//
// A minimum of W counts when (all thresholds relative to the take's own W, so they carry across
// dances, joints weights and the two W variants):
//  1. it is a local minimum (a flat bottom counts once, at its middle frame);
//  2. it is low for its passage: W(min) <= the `low_quantile` quantile of W over the frames within
//     `window_seconds` of it (a take with long still passages has a low median over all, yet its
//     vigorous passages have their beats too);
//  3. it is a real dip: between two kept minima, W rises above the higher of the two by at least
//     `min_rise` x the take's W range, the range being quantile 0.95 - quantile 0.05 (robust:
//     a calibration jump at frame 0 or a glitch does not stretch it);
//  4. segments last at least `min_seconds` (in seconds, so the rule is the same at 30 and 120 fps),
//     the first (from frame 0) and the last (to the end) included.
// Where rules 3 or 4 fail for a pair, the higher of the two minima goes (for the first and last
// segments, the minimum itself), the highest such minimum first, until every pair passes.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include "retarget/beat_grid.h"

namespace odoru::expressive {

// Frames first..last inclusive. Consecutive segments share their boundary frame:
// seg[k].last == seg[k + 1].first; the first starts at 0, the last ends at frames - 1.
struct Segment {
  int first = 0;
  int last = 0;
  int length() const { return last - first; }  // frames between the boundaries
  friend bool operator==(const Segment&, const Segment&) = default;
};

struct SegmentOptions {
  // Rule 2. The median of the passage: a beat is where the movement is slower than usual there.
  double low_quantile = 0.5;
  // Rule 2's window, seconds each side: 1 s holds two beats even at 60 BPM. <= 0: the whole take.
  double window_seconds = 1.0;
  // Rule 3. A tenth of the range: knee bounces and steps dip by most of it, capture jitter by a
  // few per cent.
  double min_rise = 0.1;
  // Rule 4. 0.2 s: a half beat at 150 BPM, so half-beat accents survive at ordinary tempos and a
  // segment is long enough (6 frames at 30 fps) to carry a timing warp.
  double min_seconds = 0.2;
};

// Segments of a take whose Weight Effort is `w` (one value per frame, any unit; W(0) is taken
// as it is: the boundary frame 0 is fixed anyway) at `fps` frames per second. No frames: none;
// one frame: {0, 0}; otherwise one segment {0, frames - 1} when no minimum passes.
std::vector<Segment> find_segments(std::span<const double> w, double fps, const SegmentOptions& options = {});

// The interior boundary frames of `segments` (each seg[k].last but the last).
std::vector<int> boundaries(std::span<const Segment> segments);
// Segments from interior boundaries (strictly increasing, inside (0, frames - 1)).
std::vector<Segment> segments_from_boundaries(std::span<const int> interior, int frames);

// How boundaries snap to a beat grid (retarget/beat_grid.h: the song's beats, --bpm, or the
// motion's own tempo) for a motion at `fps`.
struct SnapOptions {
  double fps = 30;
  // How far (seconds) a boundary may move to a beat: 0.1 s, 3 frames at 30 fps, a fifth of a
  // beat at 120 BPM: a W minimum a little off the beat is the dancer's timing, further off it is
  // not a beat.
  double tolerance_seconds = 0.1;
  bool half_beats = true;  // also snap to half beats (the "and" between beats)
};

// Moves each interior boundary to the nearest integer frame within one frame of a beat (or half
// beat) time, i.e. floor(t) or ceil(t) of the grid time t nearest the boundary, whichever is
// closer to it, when that is within the tolerance; others stay. Boundaries that land on the same
// frame, on frame 0 or on the last frame merge; the rest keep their order. An invalid grid or
// fps <= 0 leaves the segments as they are. Tempo changes of a measured grid are followed.
std::vector<Segment> snap_to_beats(std::span<const Segment> segments, const retarget::BeatGrid& grid,
                                   const SnapOptions& options = {});

// Issue 12, item 4: no segment spans more than one bar of the grid (grid.beats_per_bar beats,
// measured where the segment is, so a tempo change is followed). A longer one is cut at the beat
// nearest its middle (its frame rounded), and the halves again until every segment fits; a beat
// on the segment's own ends (or within a frame of them) is not used. Without a valid grid the
// segments stay as they are (nothing says how long a bar is). Every part of the body is then
// back in sync with the input at least once a bar.
std::vector<Segment> cut_at_bars(std::span<const Segment> segments, const retarget::BeatGrid& grid, double fps);

// Quantile q (0..1) of the values, linear between order statistics. 0 for no values.
double quantile(std::span<const double> values, double q);

}  // namespace odoru::expressive
