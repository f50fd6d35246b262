// The song's beats, tempo and energy (issue 12), and the motion's alignment to them.
//
// Method (song_beats.cc has the details; odoru's own, no audio library beyond libsndfile's
// reading: aubio has no MinGW build in Debian and its waf build does not cross-compile, and the
// analysis below is ~300 lines that behave the same on Linux and Windows):
//  1. Onset strength, 200 Hz (5 ms hops): spectral flux of the log magnitude spectrum (Hann
//     window of ~23 ms, the song mixed down and brought to 16-24 kHz), half-wave rectified,
//     summed over bins, minus its running median over 0.5 s, divided by its standard deviation.
//  2. Local tempo, every second: the onset curve's autocorrelation over the 8 s around it, a comb
//     over 1..4 beats times a prior in log2(BPM) (a Gaussian of 1 octave about 120 BPM, the
//     usual dance-music pulse, which settles B against B/2 and 2B), best BPM in 60-200 on a
//     0.25 BPM grid; 1.5 B instead when its comb alone fits as well (a 2/3 reading: hats on the
//     eighths); each second folded onto the song's median octave (x2, x1/2), then
//     median-filtered over 5 s so a tempo change moves the period in a step.
//  3. Beats: dynamic programming (a beat is rewarded by its onset strength and charged by the
//     squared log ratio of its distance to the previous beat over the local period), traced back
//     from the best end; each beat then moved to the onset curve's peak within an eighth of a beat
//     (parabolic interpolation, sub-hop). A track with onsets as strong between its beats as on
//     them (confidence under 0.1: the prior halved a pulse over 170 BPM) is tracked again at twice
//     the tempo and the surer of the two kept.
//  4. Tempo sections: runs of beats whose tempo stays within 4 % of the run's median; each
//     section's BPM from a least-squares line through its beat times (beat index -> seconds).
//  5. Energy: RMS of 10 ms hops in dB full scale, and the waveform's peak per hop (for plots).
#pragma once

#include <span>
#include <vector>

#include "formats/song.h"
#include "retarget/beat_grid.h"

namespace odoru::expressive {

struct TempoSection {
  double start = 0, end = 0;  // seconds of the song (first and last beat of the section)
  double bpm = 0;
  std::size_t beats = 0;
};

struct SongAnalysis {
  double seconds = 0;
  std::vector<double> beats;  // seconds of the song
  double bpm = 0;             // median of the beats' tempos (0: no beat found)
  // 0..1: the onset strength on the beats against halfway between them, 1 - mid / on
  // (clamped): a click track about 1, a drum groove with off-beat hats ~0.5, noise about 0.
  double confidence = 0;
  std::vector<TempoSection> sections;  // tempo changes: more than one
  double onset_rate = 200;             // Hz of `onset`
  std::vector<double> onset;           // normalised onset strength (step 1)
  double envelope_rate = 100;          // Hz of `peak` and `energy_db`
  std::vector<float> peak;             // max |sample| per hop, 0..1
  std::vector<double> energy_db;       // RMS per hop, dB full scale (-120 for silence)
};

struct SongOptions {
  double min_bpm = 60, max_bpm = 200;
};

SongAnalysis analyze_song(const formats::Song& song, const SongOptions& options = {});

// Where the motion sits on the song: song time = motion time + offset (seconds). `weight_effort`
// is a backward difference per frame (weight_effort_speed: W(f) over frames f-1..f, so it is
// read at f - 1/2; W(0) = 0 is taken as W(1)). The motion's
// accents are its Weight Effort's minima: a(f) = (W's running mean over a beat) - W(f), made
// zero-mean; the score of an offset is the sum of a at the beats (Gaussian of 1 frame, read at
// fractional frames). The offset searched in +-max_shift seconds at 1 ms, the best refined by a
// parabola; between offsets scoring within 2 % of the best (a steady tempo repeats every beat)
// the smallest |offset| wins. score: the best's mean accent on a beat, in units of a's standard
// deviation (0 when nothing moves).
struct Alignment {
  double offset = 0;  // seconds
  double score = 0;
};
Alignment align_to_beats(std::span<const double> weight_effort, double fps, std::span<const double> beats,
                         double max_shift_seconds = 4.0);

// The song's beats on the motion's clock (frames at 30 fps): (t - offset) * 30.
retarget::BeatGrid song_grid(const SongAnalysis& song, double offset_seconds);

// --strength auto (issue 12, item 6): the strength per motion frame (at fps) from the song's
// loudness. Per bar of the grid, L = the mean energy (dB) over the bar; M = halfway between the
// bars' lower and upper quartile levels (the song's middle loudness, which a verse/chorus song
// of equal parts puts between the two, not on one's edge as its median would);
// s = base x (1 + 0.5 x clamp((L - M) / 6 dB, -1, 1)), so a bar 6 dB louder than M dances 1.5x,
// 6 dB quieter 0.5x, bounded to [0.5, 1.5] x base. Constant within a bar (it never jumps inside
// one); it changes only on bar lines.
std::vector<double> strength_from_energy(const SongAnalysis& song, const retarget::BeatGrid& grid,
                                         double offset_seconds, std::size_t frames, double fps, double base = 1.0);

}  // namespace odoru::expressive
