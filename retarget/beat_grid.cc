#include "retarget/beat_grid.h"

#include <algorithm>
#include <cmath>

namespace odoru::retarget {

std::string_view beat_source_name(BeatSource s) {
  switch (s) {
    case BeatSource::kGiven: return "given";
    case BeatSource::kMotion: return "motion";
    case BeatSource::kSong: return "song";
  }
  return "given";
}

bool BeatGrid::valid() const {
  if (!(std::isfinite(bpm) && std::isfinite(offset) && bpm > 0)) return false;
  for (std::size_t i = 1; i < beats.size(); ++i)
    if (!(beats[i] > beats[i - 1]) || !std::isfinite(beats[i])) return false;
  return beats.size() != 1;
}

double BeatGrid::position(double frame) const {
  if (!measured()) return (frame - offset) * bpm / 1800.0;
  const std::size_t n = beats.size();
  if (frame <= beats[0]) return (frame - beats[0]) / (beats[1] - beats[0]);
  if (frame >= beats[n - 1]) return static_cast<double>(n - 1) + (frame - beats[n - 1]) / (beats[n - 1] - beats[n - 2]);
  const auto it = std::upper_bound(beats.begin(), beats.end(), frame);  // first beat after frame
  const auto k = static_cast<std::size_t>(it - beats.begin()) - 1;
  return static_cast<double>(k) + (frame - beats[k]) / (beats[k + 1] - beats[k]);
}

double BeatGrid::frame_at(double p) const {
  if (!measured()) return offset + p * 1800.0 / bpm;
  const std::size_t n = beats.size();
  if (p <= 0) return beats[0] + p * (beats[1] - beats[0]);
  if (p >= static_cast<double>(n - 1))
    return beats[n - 1] + (p - static_cast<double>(n - 1)) * (beats[n - 1] - beats[n - 2]);
  const auto k = static_cast<std::size_t>(std::floor(p));
  return beats[k] + (p - static_cast<double>(k)) * (beats[k + 1] - beats[k]);
}

double BeatGrid::beat_frames(double frame) const {
  if (!measured()) return 1800.0 / bpm;
  const double p = std::floor(position(frame));
  return frame_at(p + 1) - frame_at(p);
}

BeatGrid grid_from_beat_times(const std::vector<double>& seconds, double confidence, BeatSource source) {
  BeatGrid g;
  g.source = source;
  g.confidence = confidence;
  for (double s : seconds) g.beats.push_back(30.0 * s);
  if (g.beats.size() < 2) {
    g.bpm = 0;  // not a grid
    g.beats.clear();
    return g;
  }
  std::vector<double> tempo;
  for (std::size_t i = 1; i < g.beats.size(); ++i) tempo.push_back(1800.0 / (g.beats[i] - g.beats[i - 1]));
  std::nth_element(tempo.begin(), tempo.begin() + static_cast<long>(tempo.size() / 2), tempo.end());
  g.bpm = tempo[tempo.size() / 2];
  g.offset = g.beats[0];
  return g;
}

}  // namespace odoru::retarget
