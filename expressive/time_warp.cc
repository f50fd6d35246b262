#include "expressive/time_warp.h"

#include <algorithm>
#include <cmath>

namespace odoru::expressive {
namespace {

// Bound on |d'| / secant for a cubic Hermite piece with one end slope in [0, secant] and the
// other 0 (see the header): the derivative is a quadratic of mean 1 (in secants) whose largest
// value is 1.5, reached with both end slopes 0.
constexpr double kSlopeBound = 1.5;

}  // namespace

Filter filter_for(std::size_t k, const TimingParams& params) {
  const bool even = params.pattern == TimingPattern::kSame || k % 2 == 0;
  const bool a = even != params.start_with_b;
  return a ? Filter::kA : Filter::kB;
}

const char* timing_pattern_name(const TimingParams& params) {
  if (params.pattern == TimingPattern::kSame) return params.start_with_b ? "all B" : "all A";
  return params.start_with_b ? "BABA..." : "ABAB...";
}

TimeWarp::TimeWarp(std::span<const Segment> segments, double fps, const TimingParams& params, double strength) {
  const double s = std::max(0.0, strength);
  build(segments, fps, params, std::span<const double>(&s, 1));
}

TimeWarp::TimeWarp(std::span<const Segment> segments, double fps, const TimingParams& params,
                   std::span<const double> segment_strength) {
  build(segments, fps, params, segment_strength);
}

void TimeWarp::build(std::span<const Segment> segments, double fps, const TimingParams& params,
                     std::span<const double> segment_strength) {
  frames_ = segments.empty() ? 0 : segments.back().last + 1;
  // D before clamping of segment k, input frames.
  auto wanted_at = [&](std::size_t k) {
    const double s = segment_strength.empty() ? 1.0 : segment_strength[std::min(k, segment_strength.size() - 1)];
    return std::max(0.0, s) * params.amount_seconds * fps;
  };
  identity_ = true;
  for (std::size_t k = 0; k < segments.size(); ++k) identity_ = identity_ && !(wanted_at(k) > 0);
  const double fraction = std::clamp(params.peak_fraction, 0.05, 0.95);
  const double min_rate = std::clamp(params.min_rate, 0.0, 0.99);
  if (identity_) return;

  std::vector<double> rise_secant(segments.size()), fall_secant(segments.size());
  for (std::size_t k = 0; k < segments.size(); ++k) {
    Piece p;
    p.segment = segments[k];
    p.filter = filter_for(k, params);
    const double length = static_cast<double>(segments[k].length());
    const double rise = fraction * length;      // frames from the start to the peak
    const double fall = length - rise;          // frames from the peak to the end
    const double slow = p.filter == Filter::kA ? fall : rise;  // the piece where w' < 1
    p.amount = length > 0 ? std::min(wanted_at(k), (1.0 - min_rate) * slow / kSlopeBound) : 0.0;
    p.peak = segments[k].first + rise;
    rise_secant[k] = rise > 0 ? p.amount / rise : 0.0;
    fall_secant[k] = fall > 0 ? p.amount / fall : 0.0;
    pieces_.push_back(p);
  }
  for (std::size_t k = 0; k < pieces_.size(); ++k) {
    const double sign = pieces_[k].filter == Filter::kA ? 1.0 : -1.0;  // of the attack
    // Between two segments with the same letter the pieces' slopes have opposite signs: 0 there.
    const bool same_before = k > 0 && pieces_[k - 1].filter == pieces_[k].filter;
    const bool same_after = k + 1 < pieces_.size() && pieces_[k + 1].filter == pieces_[k].filter;
    const double start = k == 0 ? rise_secant[k] : same_before ? 0.0 : std::min(rise_secant[k], fall_secant[k - 1]);
    const double end = k + 1 == pieces_.size() ? fall_secant[k]
                       : same_after            ? 0.0
                                               : std::min(fall_secant[k], rise_secant[k + 1]);
    pieces_[k].start_slope = sign * start;
    pieces_[k].end_slope = -sign * end;
  }
}

const TimeWarp::Piece* TimeWarp::piece_at(double t) const {
  if (pieces_.empty() || t < pieces_.front().segment.first || t > pieces_.back().segment.last) return nullptr;
  // The first segment whose last frame is at or after t.
  auto it = std::lower_bound(pieces_.begin(), pieces_.end(), t,
                             [](const Piece& p, double v) { return p.segment.last < v; });
  return it == pieces_.end() ? nullptr : &*it;
}

double TimeWarp::operator()(double t) const {
  if (identity_) return t;
  const Piece* p = piece_at(t);
  if (!p || t <= p->segment.first || t >= p->segment.last || p->amount == 0.0) return t;
  const double peak = (p->filter == Filter::kA ? 1.0 : -1.0) * p->amount;  // d(t_p)
  double d;
  if (t <= p->peak) {
    const double h = p->peak - p->segment.first;
    const double x = (t - p->segment.first) / h;
    const double h10 = x * (1 - x) * (1 - x);   // x^3 - 2x^2 + x
    const double h01 = x * x * (3 - 2 * x);     // -2x^3 + 3x^2
    d = h10 * h * p->start_slope + h01 * peak;
  } else {
    const double h = p->segment.last - p->peak;
    const double x = (t - p->peak) / h;
    const double h00 = (1 - x) * (1 - x) * (1 + 2 * x);  // 2x^3 - 3x^2 + 1
    const double h11 = x * x * (x - 1);                   // x^3 - x^2
    d = h00 * peak + h11 * h * p->end_slope;
  }
  return t + d;
}

double TimeWarp::slope(double t) const {
  if (identity_) return 1.0;
  const Piece* p = piece_at(t);
  if (!p || p->amount == 0.0) return 1.0;
  if (t <= p->segment.first) return 1.0 + p->start_slope;
  if (t >= p->segment.last) return 1.0 + p->end_slope;
  const double peak = (p->filter == Filter::kA ? 1.0 : -1.0) * p->amount;
  double dd;
  if (t <= p->peak) {
    const double h = p->peak - p->segment.first;
    const double x = (t - p->segment.first) / h;
    // d/dx of h10 = 3x^2 - 4x + 1, of h01 = 6x - 6x^2.
    dd = (3 * x * x - 4 * x + 1) * p->start_slope + (6 * x - 6 * x * x) * peak / h;
  } else {
    const double h = p->segment.last - p->peak;
    const double x = (t - p->peak) / h;
    // d/dx of h00 = 6x^2 - 6x, of h11 = 3x^2 - 2x.
    dd = (6 * x * x - 6 * x) * peak / h + (3 * x * x - 2 * x) * p->end_slope;
  }
  return 1.0 + dd;
}

std::vector<double> TimeWarp::input_times() const {
  std::vector<double> out(static_cast<std::size_t>(std::max(frames_, 0)));
  for (std::size_t f = 0; f < out.size(); ++f) out[f] = (*this)(static_cast<double>(f));
  return out;
}

std::vector<double> timing_warp(std::span<const Segment> segments, double fps, const TimingParams& params,
                                double strength) {
  return TimeWarp(segments, fps, params, strength).input_times();
}

retarget::Motion apply_time_warp(const retarget::Motion& motion, std::span<const double> input_time) {
  retarget::Motion out;
  out.fps = motion.fps;
  out.resize(input_time.size(), motion.joints);
  if (motion.frames == 0) return out;
  const double last = static_cast<double>(motion.frames - 1);
  for (std::size_t f = 0; f < input_time.size(); ++f) {
    const double t = std::clamp(input_time[f], 0.0, last);
    const double floor_t = std::floor(t);
    const auto i0 = static_cast<std::size_t>(floor_t);
    const double u = t - floor_t;  // 0 <= u < 1
    for (std::size_t j = 0; j < motion.joints; ++j) {
      if (u == 0.0) {
        out.rotation(f, j) = motion.rotation(i0, j);
        out.root_position(f, j) = motion.root_position(i0, j);
      } else {
        // Eigen's slerp takes the short way and keeps the sign of the first rotation, so the
        // output follows the input's sign-continuous track.
        out.rotation(f, j) = motion.rotation(i0, j).slerp(u, motion.rotation(i0 + 1, j));
        out.root_position(f, j) =
            (1.0 - u) * motion.root_position(i0, j) + u * motion.root_position(i0 + 1, j);
      }
    }
  }
  return out;
}

}  // namespace odoru::expressive
