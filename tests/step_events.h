// The timing of a walk's steps as events, for issue 15's acceptance tests (played VMDs in
// tests/cli/learn_walk.h, canonical takes in tests/expressive/learn_data_test.cc): the frames of
// the knee bends, each paired with the other take's nearest once the overall speed ratio is taken
// out, the least-squares line through the pairs removed (the overall speed and start, which a
// style never changes), RMS in frames. A style's timing filter moves these events inside their
// segments; the overall tempo it keeps.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "expressive/knee_filter.h"  // find_extrema

namespace odoru::test::step_events {

// The frames of a knee's bends: minima of its interior angle (degrees) at or below 175, refined by
// a parabola through the neighbours; the take's first and last frames are no bends.
inline std::vector<double> bend_times(const std::vector<double>& angle) {
  std::vector<double> out;
  for (std::size_t fr : expressive::find_extrema(angle, 5.0).minima) {
    if (angle[fr] > 175 || fr == 0 || fr + 1 == angle.size()) continue;
    double t = static_cast<double>(fr);
    const double den = angle[fr - 1] - 2 * angle[fr] + angle[fr + 1];
    if (den > 0) t += std::clamp(0.5 * (angle[fr - 1] - angle[fr + 1]) / den, -0.5, 0.5);
    out.push_back(t);
  }
  return out;
}

struct EventTiming {
  double residual_frames = 0;
  std::size_t pairs = 0;
};

// Both knees' angle curves of take a against take b's: pairs within 5 frames (a third of a step)
// of each other once the durations' ratio is taken out.
inline EventTiming timing_against(const std::array<std::vector<double>, 2>& a,
                                  const std::array<std::vector<double>, 2>& b) {
  const double ratio = static_cast<double>(b[0].size() - 1) / static_cast<double>(a[0].size() - 1);
  std::vector<std::pair<double, double>> pairs;
  for (std::size_t side = 0; side < 2; ++side) {
    const std::vector<double> ta = bend_times(a[side]), tb = bend_times(b[side]);
    for (double t : ta) {
      double best = 1e300, at = 0;
      for (double u : tb)
        if (std::abs(u - t * ratio) < best) best = std::abs(u - t * ratio), at = u;
      if (best < 5) pairs.push_back({t, at});
    }
  }
  EventTiming out;
  out.pairs = pairs.size();
  if (pairs.size() < 3) return out;
  double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0;
  for (const auto& [x, y] : pairs) sx += x, sy += y, sxx += x * x, sxy += x * y, n += 1;
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx), icpt = (sy - slope * sx) / n;
  double sq = 0;
  for (const auto& [x, y] : pairs) sq += std::pow(y - (icpt + slope * x), 2);
  out.residual_frames = std::sqrt(sq / n);
  return out;
}

}  // namespace odoru::test::step_events
