#include "expressive/segments.h"

#include <algorithm>
#include <cmath>

namespace odoru::expressive {

double quantile(std::span<const double> values, double q) {
  if (values.empty()) return 0.0;
  std::vector<double> v(values.begin(), values.end());
  std::sort(v.begin(), v.end());
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  const double u = pos - static_cast<double>(lo);
  return v[lo] + (v[hi] - v[lo]) * u;
}

std::vector<int> boundaries(std::span<const Segment> segments) {
  std::vector<int> out;
  for (std::size_t k = 0; k + 1 < segments.size(); ++k) out.push_back(segments[k].last);
  return out;
}

std::vector<Segment> segments_from_boundaries(std::span<const int> interior, int frames) {
  std::vector<Segment> out;
  if (frames <= 0) return out;
  int first = 0;
  for (int b : interior) {
    if (b <= first || b >= frames - 1) continue;  // out of order or at an end: not a boundary
    out.push_back({first, b});
    first = b;
  }
  out.push_back({first, frames - 1});
  return out;
}

std::vector<Segment> find_segments(std::span<const double> w, double fps, const SegmentOptions& options) {
  const int frames = static_cast<int>(w.size());
  if (frames == 0) return {};
  if (frames == 1) return {{0, 0}};

  // Rule 1: local minima strictly inside; a flat bottom counts once, at its middle.
  std::vector<int> minima;
  for (int f = 1; f < frames - 1;) {
    int end = f;  // the run of equal values f..end
    while (end + 1 < frames - 1 && w[static_cast<std::size_t>(end + 1)] == w[static_cast<std::size_t>(f)]) ++end;
    const double here = w[static_cast<std::size_t>(f)];
    if (w[static_cast<std::size_t>(f - 1)] > here && w[static_cast<std::size_t>(end + 1)] > here)
      minima.push_back((f + end) / 2);
    f = end + 1;
  }

  // Rule 2: low enough for its passage (or for the whole take without a window).
  const int half_window = options.window_seconds > 0
                              ? std::max(1, static_cast<int>(std::lround(options.window_seconds * fps)))
                              : frames;
  std::erase_if(minima, [&](int m) {
    const int a = std::max(0, m - half_window), b = std::min(frames - 1, m + half_window);
    const double low = quantile(w.subspan(static_cast<std::size_t>(a), static_cast<std::size_t>(b - a + 1)),
                                options.low_quantile);
    return w[static_cast<std::size_t>(m)] > low;
  });

  // Rules 3 and 4: drop the highest offending minimum until every pair passes.
  const double range = quantile(w, 0.95) - quantile(w, 0.05);
  const double rise = options.min_rise * range;
  const int min_frames = std::max(1, static_cast<int>(std::lround(options.min_seconds * fps)));
  auto value = [&](int f) { return w[static_cast<std::size_t>(f)]; };
  for (;;) {
    int worst = -1;  // index into minima of the one to drop
    auto consider = [&](std::size_t k) {
      if (worst < 0 || value(minima[k]) > value(minima[static_cast<std::size_t>(worst)])) worst = static_cast<int>(k);
    };
    for (std::size_t k = 0; k < minima.size(); ++k) {
      if (minima[k] < min_frames || frames - 1 - minima[k] < min_frames) consider(k);
      if (k + 1 < minima.size()) {
        const int a = minima[k], b = minima[k + 1];
        const double peak = *std::max_element(w.begin() + a, w.begin() + b + 1);
        const bool too_short = b - a < min_frames;
        const bool no_dip = peak - std::max(value(a), value(b)) < rise;
        if (too_short || no_dip) consider(value(a) >= value(b) ? k : k + 1);
      }
    }
    if (worst < 0) break;
    minima.erase(minima.begin() + worst);
  }
  return segments_from_boundaries(minima, frames);
}

std::vector<Segment> snap_to_beats(std::span<const Segment> segments, const retarget::BeatGrid& grid,
                                   const SnapOptions& options) {
  std::vector<Segment> in(segments.begin(), segments.end());
  if (in.empty() || !grid.valid() || !(options.fps > 0)) return in;
  const int frames = in.back().last + 1;
  const double to30 = 30.0 / options.fps;  // the grid counts 30 fps frames
  const double step = options.half_beats ? 0.5 : 1.0;  // in beats
  const double tolerance = options.tolerance_seconds * options.fps;  // frames
  std::vector<int> moved;
  for (int b : boundaries(in)) {
    const double p = std::round(grid.position(b * to30) / step) * step;  // nearest grid position
    const double t = grid.frame_at(p) / to30;                           // its time, motion frames
    const double lo = std::floor(t), hi = std::ceil(t);
    const double target = std::abs(lo - b) <= std::abs(hi - b) ? lo : hi;
    const int snapped = std::abs(target - b) <= tolerance ? static_cast<int>(target) : b;
    moved.push_back(snapped);
  }
  // Keep order; merge boundaries that collapsed (segments_from_boundaries skips the non-increasing
  // ones and those at the ends).
  std::sort(moved.begin(), moved.end());
  moved.erase(std::unique(moved.begin(), moved.end()), moved.end());
  return segments_from_boundaries(moved, frames);
}

namespace {

// The frame to cut [first, last] at, or -1 when none is usable: the beat nearest the middle.
int cut_frame(const Segment& s, const retarget::BeatGrid& grid, double fps, bool& needs) {
  const double to30 = 30.0 / fps;
  const double mid = 0.5 * (s.first + s.last);
  const double p0 = grid.position(s.first * to30), p1 = grid.position(s.last * to30);
  needs = p1 - p0 > grid.beats_per_bar + 1e-9;
  if (!needs) return -1;
  const double pm = grid.position(mid * to30);
  // Beats from the nearest to the middle outwards; the first strictly inside by more than a frame.
  for (int d = 0; d <= grid.beats_per_bar + 1; ++d)
    for (double k : {std::round(pm) - d, std::round(pm) + d}) {
      const int f = static_cast<int>(std::lround(grid.frame_at(k) / to30));
      if (f > s.first + 1 && f < s.last - 1) return f;
    }
  return static_cast<int>(std::lround(mid));
}

}  // namespace

std::vector<Segment> cut_at_bars(std::span<const Segment> segments, const retarget::BeatGrid& grid, double fps) {
  std::vector<Segment> todo(segments.rbegin(), segments.rend());  // a stack, first on top
  std::vector<Segment> out;
  if (!(fps > 0) || !grid.valid()) return {segments.begin(), segments.end()};
  while (!todo.empty()) {
    const Segment s = todo.back();
    todo.pop_back();
    bool needs = false;
    const int f = s.length() >= 4 ? cut_frame(s, grid, fps, needs) : -1;
    if (f < 0) {
      out.push_back(s);
      continue;
    }
    todo.push_back({f, s.last});
    todo.push_back({s.first, f});
  }
  return out;
}

}  // namespace odoru::expressive
