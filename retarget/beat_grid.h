// The beat grid (issue 12): one type that every source of beats fills — the song's audio, a
// --bpm given by the user, the tempo estimated from the motion — and that every reader uses: the
// key reduction (keys on beats), the segment cutting of the timing filter (snapped to beats, cut
// at a bar), analyze's plot and the preview.
//
// Units: frames at 30 fps (the product's, and VMD's) counted from the motion's frame 0; may be
// fractional. Two forms:
//  - constant: beats is empty; beat k is at offset + k * 1800 / bpm, for every integer k;
//  - measured: beats holds the beat frames in increasing order (tempo changes followed); before
//    the first and after the last, the grid goes on with the first and last beat lengths.
// Beat positions: a frame's position is its fractional beat index (0 at beats[0], or at offset),
// linear between neighbouring beats; level s subdivisions are the positions k / 2^s.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

namespace odoru::retarget {

enum class BeatSource : std::uint8_t {
  kGiven,   // --bpm (and --offset): constant
  kMotion,  // estimated from the motion (expressive/tempo.h): constant
  kSong,    // the song's audio (expressive/song_beats.h): measured beats
};
std::string_view beat_source_name(BeatSource s);  // "given", "motion", "song"

struct BeatGrid {
  double bpm = 120;   // beats per minute; measured grids: the median of their beats' tempos
  double offset = 0;  // constant grids: the frame of beat 0; measured: beats[0]
  std::vector<double> beats = {};  // measured grids: beat frames, increasing (>= 2 of them)
  double confidence = 1;           // 0..1: how sure the source is (given: 1)
  BeatSource source = BeatSource::kGiven;
  int beats_per_bar = 4;

  // True when the grid can be used: bpm > 0 and finite, and a measured grid's beats increase.
  bool valid() const;
  bool measured() const { return beats.size() >= 2; }
  // Fractional beat index of a frame (30 fps), and its inverse.
  double position(double frame) const;
  double frame_at(double position) const;
  // Frames of one beat at `frame` (30 fps): 1800 / bpm for a constant grid.
  double beat_frames(double frame) const;
};

// A measured grid from beat times in seconds of the motion's clock (frame 0 = 0 s).
BeatGrid grid_from_beat_times(const std::vector<double>& seconds, double confidence, BeatSource source);

}  // namespace odoru::retarget
