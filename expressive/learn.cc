#include "expressive/learn.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include "expressive/dtw.h"
#include "expressive/ground.h"
#include "expressive/posture.h"
#include "expressive/knee_filter.h"
#include "expressive/time_warp.h"

namespace odoru::expressive {
namespace {

namespace r = odoru::retarget;

formats::Diagnostic learn_error(std::string what) { return {std::move(what), "learn", 0, 0}; }

std::size_t uz(int i) { return static_cast<std::size_t>(i); }
double dbl(std::size_t i) { return static_cast<double>(i); }


// The leg roles a take lacks, as "left upperLeg, right foot"; empty when all are there.
std::string missing_leg_roles(const r::Skeleton& s) {
  const std::pair<r::Role, const char*> roles[] = {
      {r::Role::kLeftUpperLeg, "leftUpperLeg"},   {r::Role::kLeftLowerLeg, "leftLowerLeg"},
      {r::Role::kLeftFoot, "leftFoot"},           {r::Role::kRightUpperLeg, "rightUpperLeg"},
      {r::Role::kRightLowerLeg, "rightLowerLeg"}, {r::Role::kRightFoot, "rightFoot"}};
  std::string out;
  for (const auto& [role, name] : roles)
    if (s.find(role) < 0) out += fmt::format("{}{}", out.empty() ? "" : ", ", name);
  return out;
}

// The segment's slice of `angle`, min-max normalised to 0..1 (a flat slice gives zeros), as a
// one-column matrix.
Eigen::MatrixXd normalised_slice(const std::vector<double>& angle, const Segment& s, double* range) {
  const auto first = angle.begin() + s.first, last = angle.begin() + s.last + 1;
  const auto [lo, hi] = std::minmax_element(first, last);
  const double lo_v = *lo, span = *hi - *lo;
  *range = span;
  Eigen::MatrixXd m(s.length() + 1, 1);
  for (int i = 0; i <= s.length(); ++i) m(i, 0) = span > 0 ? (angle[uz(s.first + i)] - lo_v) / span : 0.0;
  return m;
}

Eigen::MatrixXd raw_slice(const std::vector<double>& angle, const Segment& s) {
  Eigen::MatrixXd m(s.length() + 1, 1);
  for (int i = 0; i <= s.length(); ++i) m(i, 0) = angle[uz(s.first + i)];
  return m;
}

std::vector<double> column(const Eigen::MatrixXd& m) {
  std::vector<double> v(static_cast<std::size_t>(m.rows()));
  for (Eigen::Index i = 0; i < m.rows(); ++i) v[static_cast<std::size_t>(i)] = m(i, 0);
  return v;
}

// One pass of the stall rule over runs that keep coordinate `axis` (0: a, 1: b) fixed.
std::size_t stall_pass(std::vector<std::pair<int, int>>& path, int axis, const std::vector<double>& a_angle,
                       const std::vector<double>& b_angle, double samples_per_second, const LearnOptions& o) {
  auto fixed = [axis](const std::pair<int, int>& c) { return axis == 0 ? c.first : c.second; };
  auto moving = [axis](const std::pair<int, int>& c) { return axis == 0 ? c.second : c.first; };
  const std::vector<double>& mover = axis == 0 ? b_angle : a_angle;
  const int fixed_last = axis == 0 ? static_cast<int>(a_angle.size()) - 1 : static_cast<int>(b_angle.size()) - 1;
  const double lo = o.stall_min_deg_per_frame * o.paper_fps, hi = o.stall_max_deg_per_frame * o.paper_fps;
  const std::size_t steps = uz(std::max(2, o.stall_steps)), half = uz(std::clamp(o.stall_half, 1, o.stall_steps));
  std::size_t cuts = 0;
  std::size_t k = 0;
  while (k < path.size()) {
    std::size_t end = k;
    while (end + 1 < path.size() && fixed(path[end + 1]) == fixed(path[k])) ++end;
    const std::size_t count = end - k + 1;
    const int f0 = fixed(path[k]);
    if (count < steps || f0 >= fixed_last) {
      k = end + 1;
      continue;
    }
    // Velocity of the advancing take between the sample before the run and the run's
    // `steps`-th sample.
    const int before = std::max(0, moving(path[k]) - 1);
    const int at = moving(path[k + steps - 1]);
    const double samples = std::max(1, at - before);
    const double velocity = std::abs(mover[uz(at)] - mover[uz(before)]) / samples * samples_per_second;
    const std::size_t cut = velocity >= lo && velocity <= hi ? steps : half;
    if (count <= cut) {
      k = end + 1;
      continue;
    }
    for (std::size_t c = k + cut; c <= end; ++c) (axis == 0 ? path[c].first : path[c].second) = f0 + 1;
    // The run's last cell may now equal the next one (the DTW stepped the fixed take there).
    if (end + 1 < path.size() && path[end] == path[end + 1]) path.erase(path.begin() + static_cast<std::ptrdiff_t>(end));
    ++cuts;
    k += cut;  // the rest of the run, now on the next sample, is checked again
  }
  return cuts;
}

}  // namespace

std::size_t apply_stall_rule(std::vector<std::pair<int, int>>& path, const std::vector<double>& a_angle,
                             const std::vector<double>& b_angle, double samples_per_second,
                             const LearnOptions& options) {
  std::size_t total = 0;
  for (int round = 0; round < 8; ++round) {
    const std::size_t cuts = stall_pass(path, 0, a_angle, b_angle, samples_per_second, options) +
                             stall_pass(path, 1, a_angle, b_angle, samples_per_second, options);
    total += cuts;
    if (cuts == 0) break;
  }
  return total;
}

namespace {

// Step 0's pose feature: per frame, the 9 entries of the local rotation matrix of every joint
// both skeletons have a role for, but the hips (their heading is where the dancer faces, which
// differs between takes). Columns in Role order, so two skeletons with different joint orders
// line up.
Eigen::MatrixXd role_pose_features(const r::Skeleton& s, const r::Motion& m, const std::vector<r::Role>& roles) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(m.frames), static_cast<Eigen::Index>(9 * roles.size()));
  for (std::size_t f = 0; f < m.frames; ++f)
    for (std::size_t k = 0; k < roles.size(); ++k) {
      const Eigen::Matrix3d rot = m.rotation(f, uz(s.find(roles[k]))).toRotationMatrix();
      for (int e = 0; e < 9; ++e)
        out(static_cast<Eigen::Index>(f), static_cast<Eigen::Index>(9 * k + uz(e))) = rot(e / 3, e % 3);
    }
  return out;
}

double mean_of(const std::vector<double>& v) {
  double sum = 0;
  for (double x : v) sum += x;
  return v.empty() ? 0 : sum / dbl(v.size());
}

double sd_of(const std::vector<double>& v) {
  if (v.size() < 2) return 0;
  const double m = mean_of(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / dbl(v.size() - 1));
}

// Triangular smoothing of v[first..last] with half-width h frames, shrunk symmetrically at the
// ends (a straight map stays straight); outside [first, last] v is continued with the slope of
// the overlap's ends (held as the nearest value's slope 1 / speed), then made non-decreasing.
std::vector<double> smooth_time_map(const std::vector<double>& v, std::size_t first, std::size_t last, int h,
                                    double slope) {
  std::vector<double> out = v;
  for (std::size_t i = first; i <= last; ++i) {
    const int reach = std::min({h, static_cast<int>(i - first), static_cast<int>(last - i)});
    double sum = 0, weight = 0;
    for (int k = -reach; k <= reach; ++k) {
      const double w = reach + 1 - std::abs(k);
      sum += w * v[uz(static_cast<int>(i) + k)];
      weight += w;
    }
    out[i] = sum / weight;
  }
  for (std::size_t i = 0; i < first; ++i) out[i] = out[first] - slope * dbl(first - i);
  for (std::size_t i = last + 1; i < out.size(); ++i) out[i] = out[last] + slope * dbl(i - last);
  for (std::size_t i = 1; i < out.size(); ++i) out[i] = std::max(out[i], out[i - 1]);
  return out;
}

// The roles both skeletons have a joint for, but the hips (whose heading is the walking
// direction, which differs between takes), in Role order.
std::vector<r::Role> common_roles(const r::Skeleton& a, const r::Skeleton& b) {
  std::vector<r::Role> roles;
  for (std::size_t k = 0; k < r::kRoleCount; ++k) {
    const auto role = static_cast<r::Role>(k);
    if (role == r::Role::kNone || role == r::Role::kHips) continue;
    if (a.find(role) >= 0 && b.find(role) >= 0) roles.push_back(role);
  }
  return roles;
}

}  // namespace

formats::Result<GlobalAlignment> align_takes(const r::Skeleton& natural_skel, const r::Motion& natural,
                                             const r::Skeleton& styled_skel, const r::Motion& styled,
                                             const LearnOptions& o) {
  GlobalAlignment g;
  g.done = true;
  const std::vector<r::Role> roles = common_roles(natural_skel, styled_skel);
  const int n = static_cast<int>(natural.frames), m = static_cast<int>(styled.frames);
  // DTW keeps the cells of its band (step 5b's slope-limited DTW 17 bytes each): the factor drops
  // until they are at most 9 million (153 MB); without a band, every pair of frames. A 5-minute
  // pair (9000 frames at 30 fps) keeps x4 with a 1 s band (36,000 rows of 242 cells).
  auto cells = [&](int f) {
    const double rows = dbl(uz(n - 1) * uz(f) + 1), cols = dbl(uz(m - 1) * uz(f) + 1);
    if (o.global_band_seconds <= 0) return rows * cols;
    const double slope = rows > 1 ? (cols - 1) / (rows - 1) : 0.0;
    const double band = std::max(o.global_band_seconds * natural.fps * f, 1.0 + std::max(0.0, slope - 1.0));
    return rows * std::min(cols, 2 * band + 2);
  };
  int factor = std::max(1, o.global_upsample);
  while (factor > 1 && cells(factor) > 9e6) --factor;
  g.factor = factor;
  if (cells(1) > 9e6)
    return learn_error(fmt::format("the takes are too long to align ({} x {} frames at 30 fps; the alignment keeps "
                                   "one number per pair of frames{}, at most 9 million): cut them to the same passage",
                                   n, m,
                                   o.global_band_seconds > 0
                                       ? fmt::format(" within {} s of each other", o.global_band_seconds)
                                       : std::string()));
  const Eigen::MatrixXd a = upsample_cubic(role_pose_features(natural_skel, natural, roles), factor);
  const Eigen::MatrixXd b = upsample_cubic(role_pose_features(styled_skel, styled, roles), factor);
  DtwOptions dopt;
  dopt.band = o.global_band_seconds > 0 ? o.global_band_seconds * natural.fps * factor : -1;
  DtwResult d = dtw(a, b, dopt);
  if (d.path.empty()) return learn_error("the takes have no joints in common to align them on");
  g.cost = d.cost;
  auto knee = [&](const r::Skeleton& s, const r::Motion& mo) {
    return column(upsample_cubic(raw_slice(knee_angle(s, mo, Side::kRight), Segment{0, static_cast<int>(mo.frames) - 1}), factor));
  };
  g.stalls = apply_stall_rule(d.path, knee(natural_skel, natural), knee(styled_skel, styled), natural.fps * factor, o);
  // The overlap: Natural samples paired with the styled take's first (last) sample lie before
  // (after) it.
  const int a_last = static_cast<int>(a.rows()) - 1, b_last = static_cast<int>(b.rows()) - 1;
  int lo = 0, hi = a_last;
  for (const auto& [i, j] : d.path) {
    if (j == 0) lo = std::max(lo, i);
    if (j == b_last) hi = std::min(hi, i);
  }
  g.first = uz((lo + factor - 1) / factor);
  g.last = uz(hi / factor);
  if (g.last <= g.first || dbl(g.last - g.first) / natural.fps < o.min_overlap_seconds)
    return learn_error(fmt::format("the takes share only {:.2f} s of movement after alignment; learn needs {:g} s "
                                   "or more of the same content",
                                   g.last > g.first ? dbl(g.last - g.first) / natural.fps : 0.0, o.min_overlap_seconds));
  const std::vector<double> mw = measured_warp(d.path, a_last + 1);
  g.raw_time.resize(natural.frames);
  for (std::size_t f = 0; f < natural.frames; ++f) g.raw_time[f] = mw[f * uz(factor)] / factor;
  g.speed_ratio = (g.raw_time[g.last] - g.raw_time[g.first]) / dbl(g.last - g.first);
  const int h = std::max(0, static_cast<int>(std::lround(o.global_smooth_seconds * natural.fps)));
  g.styled_time = smooth_time_map(g.raw_time, g.first, g.last, h, g.speed_ratio);
  g.speed_ratio = (g.styled_time[g.last] - g.styled_time[g.first]) / dbl(g.last - g.first);
  if (g.speed_ratio < 1 / o.max_speed_ratio || g.speed_ratio > o.max_speed_ratio)
    return learn_error(fmt::format("after alignment the styled take plays {:.2f} times as long as the Natural; more "
                                   "than {:g}x either way is not the same content danced in another style",
                                   g.speed_ratio, o.max_speed_ratio));
  return g;
}

namespace {

struct TimingFit {
  double amount_frames = 0, peak_fraction = 1.0 / 3, rms_identity = 0, rms_fit = 0;
  bool start_with_b = false;
};

// Step 5's least-squares fit (see the top of learn.h): the preset's own warp (timing_warp) with
// D = 1 frame gives the unit displacement u(t) for a peak and a first letter; below the
// per-segment clamp the displacement is D u(t), so the best D for them is <d, u> / <u, u> (>= 0)
// over the used segments' frames, d(t) = measured warp - t. Peaks 0.05..0.95 in steps of 0.01,
// both first letters; the best peak is refined by a parabola through its neighbours' residuals.
TimingFit fit_timing(const LearnReport& rep, double fps, double min_rate) {
  std::vector<std::size_t> frames;
  for (const LearnSegment& ls : rep.per_segment)
    if (ls.used)
      for (int f = ls.segment.first; f <= ls.segment.last; ++f) frames.push_back(uz(f));
  TimingFit best;
  if (frames.empty()) return best;
  double dd = 0;
  for (std::size_t f : frames) dd += std::pow(rep.warp[f] - dbl(f), 2);
  best.rms_identity = std::sqrt(dd / dbl(frames.size()));
  best.rms_fit = best.rms_identity;
  auto residual = [&](double peak, bool start_b, double* amount) {
    TimingParams unit;
    unit.amount_seconds = 1 / fps;
    unit.peak_fraction = peak;
    unit.min_rate = min_rate;
    unit.start_with_b = start_b;
    const std::vector<double> w = timing_warp(rep.segments, fps, unit);
    double du = 0, uu = 0;
    for (std::size_t f : frames) {
      const double u = w[f] - dbl(f), d = rep.warp[f] - dbl(f);
      du += d * u;
      uu += u * u;
    }
    *amount = uu > 0 ? std::max(0.0, du / uu) : 0.0;
    return std::max(0.0, dd - 2 * *amount * du + *amount * *amount * uu);  // |d - a u|^2
  };
  double best_sq = dd;
  for (bool start_b : {false, true}) {
    std::vector<double> sq;
    for (int k = 5; k <= 95; ++k) {
      double amount = 0;
      sq.push_back(residual(k / 100.0, start_b, &amount));
    }
    const std::size_t i = uz(static_cast<int>(std::min_element(sq.begin(), sq.end()) - sq.begin()));
    double peak = (dbl(i) + 5) / 100;
    if (i > 0 && i + 1 < sq.size()) {
      const double den = sq[i - 1] - 2 * sq[i] + sq[i + 1];
      if (den > 0) peak += 0.01 * std::clamp(0.5 * (sq[i - 1] - sq[i + 1]) / den, -0.5, 0.5);
    }
    double amount = 0;
    const double at = residual(peak, start_b, &amount);
    if (at < best_sq) {
      best_sq = at;
      best.amount_frames = amount;
      best.peak_fraction = peak;
      best.start_with_b = start_b;
    }
  }
  best.rms_fit = std::sqrt(best_sq / dbl(frames.size()));
  return best;
}

// Step 7 (see the top of learn.h): the posture ratios of the aligned styled take (`styled`, the
// Natural's frame count) to the Natural over the overlap, with their spreads over segments.
// `styled_time_of(t)`: the styled frame the per-segment warp aligns to Natural frame t.
template <typename StyledTimeOf>
void learn_posture(const r::Skeleton& natural_skel, const r::Motion& natural, const r::Skeleton& styled_skel,
                   const r::Motion& styled, LearnReport& rep, const LearnOptions& o, const StyledTimeOf& styled_time_of) {
  const std::size_t first = rep.global.first, last = rep.global.last;
  // The Natural with the learned knee ratio and the feet (what apply_style's knee and feet steps
  // do): the up-down term is what they leave.
  r::Motion kneed = natural;
  apply_knee_filter(natural_skel, kneed, rep.knee_ratio, 1.0, nullptr);
  fix_feet(natural_skel, natural, kneed, FeetOptions{}, nullptr);
  const PostureCurves nat = posture_curves(natural_skel, kneed);
  const PostureCurves nat_plain = posture_curves(natural_skel, natural);
  const PostureCurves sty = posture_curves(styled_skel, styled);

  // A ratio over [first, last] and its spread over the segments inside: `measure` reduces a
  // curve's frames [a, b] to one number (a deviation or a mean).
  auto ratio_and_spread = [&](const std::vector<double>& num, const std::vector<double>& den, auto measure,
                              double* spread) {
    *spread = 0;
    if (num.empty() || den.empty()) return 1.0;
    const double d = measure(den, first, last);
    if (!(std::abs(d) > 1e-9)) return 1.0;
    std::vector<double> per;
    for (const Segment& seg : rep.segments) {
      if (uz(seg.first) < first || uz(seg.last) > last || seg.length() < 4) continue;
      const double ds = measure(den, uz(seg.first), uz(seg.last));
      if (std::abs(ds) > 1e-9) per.push_back(measure(num, uz(seg.first), uz(seg.last)) / ds);
    }
    *spread = sd_of(per);
    return measure(num, first, last) / d;
  };
  auto deviation_sd = [](const std::vector<double>& dev, std::size_t a, std::size_t b) {
    double s = 0;
    for (std::size_t f = a; f <= b; ++f) s += dev[f] * dev[f];
    return std::sqrt(s / dbl(b - a + 1));
  };
  auto mean_over = [](const std::vector<double>& v, std::size_t a, std::size_t b) {
    double s = 0;
    for (std::size_t f = a; f <= b; ++f) s += v[f];
    return s / dbl(b - a + 1);
  };
  auto deviation = [](const PostureCurves& c) {
    std::vector<double> d(c.hips_height.size());
    for (std::size_t f = 0; f < d.size(); ++f) d[f] = c.hips_height[f] - c.hips_baseline[f];
    return d;
  };
  double sp_updown = 0, sp_lean = 0, sp_head = 0;
  rep.posture.up_down = std::clamp(ratio_and_spread(deviation(sty), deviation(nat), deviation_sd, &sp_updown), 0.25, 4.0);
  rep.posture.lean = std::clamp(ratio_and_spread(sty.lean_deg, nat_plain.lean_deg, mean_over, &sp_lean), 0.25, 4.0);
  rep.posture.head = std::clamp(ratio_and_spread(sty.head_height, nat_plain.head_height, mean_over, &sp_head), 0.5, 1.5);

  // Arm: styled / Natural elbow angle at the Natural's elbow bends, as the knee ratio.
  std::vector<double> arm_ratios;
  for (int side = 0; side < 2; ++side) {
    const std::vector<double>& na = nat_plain.elbow_deg[uz(side)];
    const std::vector<double>& sa = sty.elbow_deg[uz(side)];
    if (na.empty() || sa.empty()) continue;
    for (std::size_t mn : find_extrema(na, o.hysteresis_deg).minima) {
      if (na[mn] > 180 - o.hysteresis_deg || mn < first || mn > last || na[mn] <= 0) continue;
      const double t = styled_time_of(dbl(mn));
      const std::size_t f0 = std::min(sa.size() - 1, static_cast<std::size_t>(std::floor(t)));
      const std::size_t f1 = std::min(sa.size() - 1, f0 + 1);
      const double u = t - dbl(f0);
      arm_ratios.push_back((sa[f0] + (f1 > f0 ? u * (sa[f1] - sa[f0]) : 0.0)) / na[mn]);
    }
  }
  rep.arm_bends = arm_ratios.size();
  rep.posture.arm = arm_ratios.empty() ? 1.0 : std::clamp(mean_of(arm_ratios), 0.5, 1.5);
  rep.spread.push_back({"arm", sd_of(arm_ratios)});
  rep.spread.push_back({"up_down", sp_updown});
  rep.spread.push_back({"lean", sp_lean});
  rep.spread.push_back({"head", sp_head});
}

}  // namespace
namespace {

// Steps 2-4 and 6's inputs: both knees' interior angles of both takes on the Natural's frames
// (the styled take after step 0), and the Natural's extrema.
struct KneeCurves {
  std::array<std::vector<double>, 2> natural, styled;  // [0] left, [1] right, degrees
  std::array<KneeExtrema, 2> natural_extrema;
};

// What steps 2-4 leave for step 5: the used segments' amounts (frames) and peaks (fractions), and
// the mean displacement profile's sum (x = 0..1 in 1 % steps, frames, each segment's signed by
// its own letter).
struct SegmentTimings {
  std::vector<double> amounts, peaks;
  std::vector<double> profile = std::vector<double>(101, 0.0);
  std::size_t profile_count = 0;
};

// The Natural frames inside step 0's overlap.
struct Overlap {
  std::size_t first = 0, last = 0;
  bool inside(const Segment& seg) const { return uz(seg.first) >= first && uz(seg.last) <= last; }
};

// Steps 2-4 on one segment: DTW of the styled right knee `sty_knee` against the Natural's
// `nat_knee` (each min-max normalised over the segment, upsampled), the stall rule, the warp.
// Fills `ls` and rep.warp over the segment; returns the upsampled warp m (styled sample -> Natural
// sample, ends exact) and its factor, or an empty warp when the segment cannot be aligned.
std::vector<double> align_one_segment(const std::vector<double>& nat_knee, const std::vector<double>& sty_knee,
                                      const Overlap& overlap, double fps, const LearnOptions& o, LearnSegment& ls,
                                      LearnReport& rep, int* factor_out) {
  const Segment& seg = ls.segment;
  const int len = seg.length();
  double range_n = 0, range_s = 0;
  const Eigen::MatrixXd n_norm = normalised_slice(nat_knee, seg, &range_n);
  const Eigen::MatrixXd s_norm = normalised_slice(sty_knee, seg, &range_s);
  if (len < 4 || range_n < o.min_range_deg || range_s < o.min_range_deg || !overlap.inside(seg)) {
    ls.used = false;
    return {};
  }
  int factor = std::max(1, o.upsample);
  while (factor > 1 && len * factor + 1 > o.max_upsampled) --factor;
  const Eigen::MatrixXd a = upsample_cubic(s_norm, factor);  // a: styled (output)
  const Eigen::MatrixXd b = upsample_cubic(n_norm, factor);  // b: natural (input)
  DtwOptions dopt;
  dopt.band = o.band_seconds > 0 ? o.band_seconds * fps * factor : -1;
  DtwResult d = dtw(a, b, dopt);
  ls.dtw_cost = d.cost;
  const std::vector<double> a_raw = column(upsample_cubic(raw_slice(sty_knee, seg), factor));
  const std::vector<double> b_raw = column(upsample_cubic(raw_slice(nat_knee, seg), factor));
  ls.stalls = apply_stall_rule(d.path, a_raw, b_raw, fps * factor, o);
  rep.stalls += ls.stalls;
  const int samples = len * factor + 1;
  std::vector<double> m = measured_warp(d.path, samples);
  m.front() = 0;  // non-decreasing already, and never past samples - 1 (the same length)
  m.back() = samples - 1;
  // d(t) in frames, its largest size and where it is.
  double best = 0, best_signed = 0;
  int best_at = 0;
  for (int i = 0; i < samples; ++i) {
    const double disp = (m[uz(i)] - i) / factor;
    if (std::abs(disp) > best) {
      best = std::abs(disp);
      best_signed = disp;
      best_at = i;
    }
  }
  ls.amount_frames = best;
  ls.signed_amount = best_signed;
  ls.peak_fraction = static_cast<double>(best_at) / (samples - 1);
  const int quarter = std::max(1, (samples - 1) / 4);
  ls.start_slope = m[uz(quarter)] / quarter;
  ls.letter = ls.start_slope > 1 ? 'A' : 'B';
  for (int f = seg.first; f <= seg.last; ++f)
    rep.warp[uz(f)] = seg.first + m[uz((f - seg.first) * factor)] / factor;  // ends exact
  *factor_out = factor;
  return m;
}

// Steps 2-4 over every segment on `sty_knee` (the styled right knee, possibly with the ratio
// undone): fills rep.per_segment, rep.warp and rep.stalls afresh.
SegmentTimings align_segments(const std::vector<double>& nat_knee, const std::vector<double>& sty_knee,
                              const Overlap& overlap, double fps, const LearnOptions& o, LearnReport& rep) {
  SegmentTimings st;
  rep.per_segment.clear();
  rep.stalls = 0;
  rep.warp.resize(rep.frames);
  for (std::size_t f = 0; f < rep.frames; ++f) rep.warp[f] = dbl(f);
  for (const Segment& seg : rep.segments) {
    LearnSegment ls;
    ls.segment = seg;
    int factor = 1;
    const std::vector<double> m = align_one_segment(nat_knee, sty_knee, overlap, fps, o, ls, rep, &factor);
    if (!m.empty()) {
      const int samples = static_cast<int>(m.size());
      st.amounts.push_back(ls.amount_frames);
      st.peaks.push_back(ls.peak_fraction);
      // The displacement as a profile over the segment (x = 0..1 in 1 % steps), signed so that
      // the segment's own letter counts positive (A ahead, B behind), for the mean profile.
      const double sign = ls.letter == 'A' ? 1.0 : -1.0;
      for (std::size_t j = 0; j < st.profile.size(); ++j) {
        const double at = dbl(j) / dbl(st.profile.size() - 1) * (samples - 1);
        const int i0 = std::min(samples - 2, static_cast<int>(at));
        const double u = at - i0;
        const double d0 = m[uz(i0)] - i0, d1 = m[uz(i0 + 1)] - (i0 + 1);
        st.profile[j] += sign * (d0 + u * (d1 - d0)) / factor;
      }
      ++st.profile_count;
    }
    rep.per_segment.push_back(ls);
  }
  return st;
}

// Styled time whose warp value is `t` (the warp is non-decreasing), linear between frames.
double styled_time_of(const std::vector<double>& warp, double t) {
  const auto it = std::lower_bound(warp.begin(), warp.end(), t);
  if (it == warp.begin()) return 0.0;
  if (it == warp.end()) return dbl(warp.size() - 1);
  const std::size_t f = static_cast<std::size_t>(it - warp.begin());
  const double w1 = warp[f], w0 = warp[f - 1];
  return w1 > w0 ? dbl(f - 1) + (t - w0) / (w1 - w0) : dbl(f);
}

// Step 6: the knee ratio at each of the Natural's bends inside the overlap (rep.bends afresh).
void measure_bends(const KneeCurves& k, const Overlap& overlap, const LearnOptions& o, LearnReport& rep) {
  const std::size_t frames = rep.frames;
  rep.bends.clear();
  for (int side = 0; side < 2; ++side) {
    const std::vector<double>& na = k.natural[uz(side)];
    const std::vector<double>& sa = k.styled[uz(side)];
    for (std::size_t mn : k.natural_extrema[uz(side)].minima) {
      if (na[mn] > o.bend_max_deg || na[mn] <= 0 || mn < overlap.first || mn > overlap.last) continue;
      LearnBend bend;
      bend.side = side;
      bend.frame = mn;
      bend.natural_deg = na[mn];
      bend.styled_time = styled_time_of(rep.warp, dbl(mn));
      const std::size_t f0 = std::min(frames - 1, static_cast<std::size_t>(std::floor(bend.styled_time)));
      const std::size_t f1 = std::min(frames - 1, f0 + 1);
      const double u = bend.styled_time - dbl(f0);
      bend.styled_deg = sa[f0] + (f1 > f0 ? u * (sa[f1] - sa[f0]) : 0.0);
      bend.ratio = bend.styled_deg / bend.natural_deg;
      rep.bends.push_back(bend);
    }
  }
}

// Step 2b: the styled right knee with the measured ratio undone: styled(t) / r(w(t)), r the ratio
// profile on Natural time (each bend's own ratio at its minimum, 1 at the maxima and at minima
// that are not bends, linear in frame count between, held beyond the first and last).
std::vector<double> unscaled_right_knee(const KneeCurves& k, const LearnOptions& o, const LearnReport& rep) {
  std::vector<std::pair<double, double>> keys;  // (natural frame, ratio)
  for (const LearnBend& b : rep.bends)
    if (b.side == 1) keys.push_back({dbl(b.frame), b.ratio});
  for (std::size_t mx : k.natural_extrema[1].maxima) keys.push_back({dbl(mx), 1.0});
  for (std::size_t mn : k.natural_extrema[1].minima)
    if (k.natural[1][mn] > o.bend_max_deg) keys.push_back({dbl(mn), 1.0});
  std::sort(keys.begin(), keys.end());
  auto ratio_at = [&](double t) {
    if (keys.empty()) return 1.0;
    if (t <= keys.front().first) return keys.front().second;
    if (t >= keys.back().first) return keys.back().second;
    const auto it = std::upper_bound(keys.begin(), keys.end(), std::pair<double, double>(t, 1e300));
    const auto& [t1, r1] = *it;
    const auto& [t0, r0] = *(it - 1);
    return t1 > t0 ? r0 + (t - t0) / (t1 - t0) * (r1 - r0) : r1;
  };
  std::vector<double> out = k.styled[1];
  for (std::size_t f = 0; f < rep.frames; ++f) out[f] /= std::max(0.05, ratio_at(rep.warp[f]));
  return out;
}

// Step 5 (see the top of learn.h): the preset's timing from the per-segment results.
TimingParams choose_timing(const SegmentTimings& st, double fps, const LearnOptions& o, LearnReport& rep) {
  // ---- 5. the timing parameters ----
  std::size_t agree_a = 0, agree_b = 0;
  for (std::size_t k = 0; k < rep.per_segment.size(); ++k) {
    const LearnSegment& ls = rep.per_segment[k];
    if (!ls.used) continue;
    const char a_first = k % 2 == 0 ? 'A' : 'B';
    (ls.letter == a_first ? agree_a : agree_b) += 1;
  }
  bool start_b = agree_b > agree_a;
  if (agree_a == agree_b) {
    for (std::size_t k = 0; k < rep.per_segment.size(); ++k)
      if (rep.per_segment[k].used) {
        const bool letter_b = rep.per_segment[k].letter == 'B';
        start_b = (k % 2 == 0) == letter_b;
        break;
      }
  }
  TimingParams timing;
  timing.start_with_b = start_b;
  for (std::size_t k = 0; k < rep.per_segment.size(); ++k) {
    LearnSegment& ls = rep.per_segment[k];
    if (!ls.used) ls.letter = filter_letter(filter_for(k, timing));
    rep.letters += ls.letter;
  }
  rep.median_amount_frames = quantile(st.amounts, 0.5);
  rep.median_peak_fraction = std::clamp(quantile(st.peaks, 0.5), 0.05, 0.95);
  {
    // The mean profile's peak, refined by a parabola through its neighbours.
    std::size_t j = 5;
    for (std::size_t k = 5; k <= 95; ++k)
      if (st.profile[k] > st.profile[j]) j = k;
    double peak = dbl(j) / 100;
    const double den = st.profile[j - 1] - 2 * st.profile[j] + st.profile[j + 1];
    if (den < 0) peak += 0.01 * std::clamp(0.5 * (st.profile[j - 1] - st.profile[j + 1]) / den, -0.5, 0.5);
    rep.profile_peak_fraction = peak;
  }
  rep.amount_frames = rep.median_amount_frames;
  rep.peak_fraction = rep.median_peak_fraction;
  if (o.timing_fit == LearnOptions::TimingFit::kProfile) {
    rep.peak_fraction = std::clamp(rep.profile_peak_fraction, 0.05, 0.95);
    // Checked against the measured warp: when the alternation does not explain it better than
    // no warp at all, the least-squares fit takes over.
    TimingParams t;
    t.amount_seconds = rep.amount_frames / fps;
    t.peak_fraction = rep.peak_fraction;
    t.min_rate = timing.min_rate;
    t.start_with_b = start_b;
    const std::vector<double> w = timing_warp(rep.segments, fps, t);
    double sq = 0, id = 0;
    std::size_t n = 0;
    for (const LearnSegment& ls : rep.per_segment)
      if (ls.used)
        for (int f = ls.segment.first; f <= ls.segment.last; ++f, ++n) {
          sq += std::pow(rep.warp[uz(f)] - w[uz(f)], 2);
          id += std::pow(rep.warp[uz(f)] - f, 2);
        }
    rep.timing_rms_fit = n ? std::sqrt(sq / dbl(n)) : 0;
    rep.timing_rms_identity = n ? std::sqrt(id / dbl(n)) : 0;
    rep.timing_fallback = rep.timing_rms_fit >= rep.timing_rms_identity;
  }
  if (o.timing_fit == LearnOptions::TimingFit::kLeastSquares || rep.timing_fallback) {
    const TimingFit fit = fit_timing(rep, fps, timing.min_rate);
    rep.amount_frames = fit.amount_frames;
    rep.peak_fraction = fit.peak_fraction;
    start_b = fit.start_with_b;
    rep.timing_rms_identity = fit.rms_identity;
    rep.timing_rms_fit = fit.rms_fit;
  }
  // A warp that explains less than `min_timing_explained` of the measured displacement's variance
  // is not the style's timing (a walk's per-segment wobble): measured and reported, not applied.
  rep.timing_explained = rep.timing_rms_identity > 0
                             ? 1 - std::pow(rep.timing_rms_fit / rep.timing_rms_identity, 2) : 0.0;
  rep.knee_amount_frames = rep.amount_frames;
  if (o.timing_fit != LearnOptions::TimingFit::kMedians && rep.timing_explained < o.min_timing_explained)
    rep.amount_frames = 0;
  rep.start_with_b = start_b;
  timing.start_with_b = start_b;
  timing.amount_seconds = std::clamp(rep.amount_frames / fps, 0.0, 1.0);
  timing.peak_fraction = rep.peak_fraction;
  return timing;
}

// Step 5b's measure (see the top of learn.h): the time map from the Natural played by `m` onto
// the styled take as recorded (whole-body DTW as in step 0, but slope-limited and not smoothed),
// and its RMS distance from its least-squares line over the middle 80 % of the overlap, in
// frames: what is left of the timing once the overall speed and start are taken out.
// `styled_up`: the styled take's features upsampled by `factor`.
double timing_residual(const Eigen::MatrixXd& styled_up, int factor, const r::Skeleton& natural_skel,
                       const r::Motion& m, const std::vector<r::Role>& roles, const GlobalAlignment& g,
                       const LearnOptions& o) {
  const Eigen::MatrixXd a = upsample_cubic(role_pose_features(natural_skel, m, roles), factor);
  DtwOptions dopt;
  dopt.band = o.global_band_seconds > 0 ? o.global_band_seconds * m.fps * factor : -1;
  dopt.slope_limited = true;
  const DtwResult d = dtw(a, styled_up, dopt);
  if (d.path.empty()) return std::numeric_limits<double>::infinity();
  const std::vector<double> map = measured_warp(d.path, static_cast<int>(a.rows()));
  const std::size_t trim = (g.last - g.first) / 10, first = g.first + trim, last = g.last - trim;
  double sx = 0, sy = 0, sxx = 0, sxy = 0, k = 0;
  for (std::size_t f = first; f <= last; ++f) {
    const double x = dbl(f), y = map[f * uz(factor)] / factor;
    sx += x, sy += y, sxx += x * x, sxy += x * y, k += 1;
  }
  const double slope = (k * sxy - sx * sy) / (k * sxx - sx * sx), start = (sy - slope * sx) / k;
  double sq = 0;
  for (std::size_t f = first; f <= last; ++f) sq += std::pow(map[f * uz(factor)] / factor - (start + slope * dbl(f)), 2);
  return std::sqrt(sq / k);
}

// Step 5b (see the top of learn.h): each candidate timing played on the Natural, measured by
// timing_residual against the styled take. When the least residual is below the Natural's own
// by kResidualGain: the knee's reading (the first candidate) stands if it is within kKneeTie of
// the least, else the smallest amount among those within kResidualTie of it wins. Otherwise the
// amount is 0.
void choose_timing_by_dtw(const r::Skeleton& natural_skel, const r::Motion& natural, const r::Skeleton& styled_skel,
                          const r::Motion& styled, double fps, const LearnOptions& o, TimingParams& timing,
                          LearnReport& rep) {
  // Relative. The whole body's residual tells the pattern (which letters) apart by 20-100 % on
  // the pairs measured, but the amount only coarsely: neighbouring amounts differ by 0.3-4 %
  // and the least sits half a frame above the generator's 2 frames on the synthetic pair
  // (2.5: 0.956 against 2.0: 0.993 on its 10 %-stretched copy), where the knee's per-segment
  // reading (x10 upsampled, the paper's) gets 2.00-2.05. So the knee's amount stands within 5 %
  // of the least; else the smallest amount within 1 % of it. The walk pair's best is 8 % below
  // the Natural's, the synthetic pair's 36 %.
  constexpr double kResidualTie = 0.01, kKneeTie = 0.05, kResidualGain = 0.02;
  const std::vector<r::Role> roles = common_roles(natural_skel, styled_skel);
  const int factor = rep.global.done ? rep.global.factor : std::max(1, o.global_upsample);
  const Eigen::MatrixXd styled_up = upsample_cubic(role_pose_features(styled_skel, styled, roles), factor);
  auto residual = [&](const r::Motion& m) {
    return timing_residual(styled_up, factor, natural_skel, m, roles, rep.global, o);
  };
  rep.timing_residual_plain = residual(natural);
  rep.timing_residual_measured = residual(apply_time_warp(natural, rep.warp));
  std::vector<double> amounts;  // frames
  if (rep.knee_amount_frames > 0) amounts.push_back(rep.knee_amount_frames);
  for (int half = 1; half <= 6; ++half) amounts.push_back(0.5 * half);
  const std::pair<TimingPattern, bool> patterns[] = {{timing.pattern, timing.start_with_b},
                                                     {TimingPattern::kAlternating, !timing.start_with_b},
                                                     {TimingPattern::kSame, false},
                                                     {TimingPattern::kSame, true}};
  // The peak: step 5's where its warp explains the measured one (the variance gate passed);
  // else the paper's third of the segment, since a fit explaining a few per cent has no peak
  // to speak of (the walk pair's 0.18 from 7 %).
  const double peak = rep.timing_explained >= o.min_timing_explained ? timing.peak_fraction : TimingParams{}.peak_fraction;
  rep.timing_candidates.clear();
  double least = std::numeric_limits<double>::infinity();
  for (const auto& [pattern, start_b] : patterns)
    for (double amount : amounts) {
      TimingParams t = timing;
      t.pattern = pattern;
      t.start_with_b = start_b;
      t.peak_fraction = peak;
      t.amount_seconds = std::clamp(amount / fps, 0.0, 1.0);
      const double res = residual(apply_time_warp(natural, timing_warp(rep.segments, fps, t)));
      rep.timing_candidates.push_back({t, res});
      least = std::min(least, res);
    }
  TimingParams best = timing;
  best.amount_seconds = 0;
  rep.timing_residual_chosen = rep.timing_residual_plain;
  if (least < (1 - kResidualGain) * rep.timing_residual_plain) {
    const LearnReport::TimingCandidate* pick = nullptr;
    const LearnReport::TimingCandidate& knee = rep.timing_candidates.front();
    if (rep.knee_amount_frames > 0 && knee.residual <= (1 + kKneeTie) * least) {
      pick = &knee;
    } else {
      for (const LearnReport::TimingCandidate& c : rep.timing_candidates)
        if (c.residual <= (1 + kResidualTie) * least && (!pick || c.timing.amount_seconds < pick->timing.amount_seconds))
          pick = &c;
    }
    best = pick->timing;
    rep.timing_residual_chosen = pick->residual;
  }
  rep.timing_confirmed = best.amount_seconds > 0;
  timing = best;
  rep.amount_frames = best.amount_seconds * fps;
  rep.start_with_b = best.start_with_b;
}

// The preset learn_style returns: the learned terms, the Natural's segmentation options, and an
// "about" naming the takes and the figures.
StylePreset preset_from(const LearnReport& rep, const TimingParams& timing, const LearnOptions& o) {
  const bool start_b = timing.start_with_b;
  StylePreset p;
  p.name = o.name;
  p.posture = rep.posture;
  p.provenance.spread = rep.spread;
  p.from_paper = false;
  p.weight_effort = WeightEffortKind::kEuler;
  p.part = PartChoice::kPaper;
  p.segments = o.segments;
  p.timing = timing;
  p.knee_ratio = rep.knee_ratio;
  p.fix_feet = true;
  p.about = fmt::format(
      "Learned by odoru learn from {} (Natural) and {} (styled): {} segments ({}), timing amount {:.4f} s "
      "({:.2f} frames at 30 fps) peaking at {:.3f} of the segment, starting with {}; knee ratio {:.4f} "
      "(mean over {} bends).",
      o.natural_label, o.styled_label, rep.segments.size(), rep.letters, timing.amount_seconds, rep.amount_frames,
      timing.peak_fraction, start_b ? 'B' : 'A', rep.knee_ratio, rep.bends.size());
  if (rep.global.done)
    p.about += fmt::format(" The takes were aligned first (styled / Natural duration {:.4f}, not applied).",
                           rep.global.speed_ratio);
  if (!p.posture.identity())
    p.about += fmt::format(" Posture ratios: up-down {:.4f}, arm {:.4f} ({} elbow bends), lean {:.4f}, head {:.4f}.",
                           p.posture.up_down, p.posture.arm, rep.arm_bends, p.posture.lean, p.posture.head);
  return p;
}

}  // namespace

formats::Result<StylePreset> learn_style(const r::Skeleton& natural_skel, const r::Motion& natural,
                                         const r::Skeleton& styled_skel, const r::Motion& styled,
                                         const LearnOptions& o, LearnReport* report) {
  LearnReport local;
  LearnReport& rep = report ? *report : local;
  rep = LearnReport{};

  // ---- checks ----
  for (const auto& [m, label] : {std::pair<const r::Motion*, const std::string*>{&natural, &o.natural_label},
                                 std::pair<const r::Motion*, const std::string*>{&styled, &o.styled_label}})
    if (std::abs(m->fps - 30.0) > o.fps_tolerance)
      return learn_error(fmt::format("{} is at {:g} fps; learn needs both takes at 30 fps", *label, m->fps));
  for (const auto& [m, label] : {std::pair<const r::Motion*, const std::string*>{&natural, &o.natural_label},
                                 std::pair<const r::Motion*, const std::string*>{&styled, &o.styled_label}})
    if (m->frames < 2) return learn_error(fmt::format("{} has {} frames; learn needs 2 or more", *label, m->frames));
  for (const auto& [s, label] : {std::pair<const r::Skeleton*, const std::string*>{&natural_skel, &o.natural_label},
                                 std::pair<const r::Skeleton*, const std::string*>{&styled_skel, &o.styled_label}}) {
    const std::string missing = missing_leg_roles(*s);
    if (!missing.empty())
      return learn_error(fmt::format("{}: no joint found for the leg roles {} (learn needs both legs' hip, knee "
                                     "and ankle; give a bone map)", *label, missing));
  }
  const double fps = natural.fps;
  const std::size_t frames = natural.frames;
  rep.fps = fps;
  rep.frames = frames;

  // ---- 0. the global alignment: the styled take on the Natural's frames ----
  const bool align_globally = o.align == LearnOptions::Align::kAlways ||
                              (o.align == LearnOptions::Align::kWhenLengthsDiffer && natural.frames != styled.frames);
  r::Motion aligned_storage;
  if (align_globally) {
    auto g = align_takes(natural_skel, natural, styled_skel, styled, o);
    if (!g.ok()) return g.error();
    rep.global = std::move(g.value());
    aligned_storage = apply_time_warp(styled, rep.global.styled_time);
  } else if (natural.frames != styled.frames) {
    return learn_error(fmt::format("the takes differ in length ({} has {} frames, {} has {}) and alignment is off",
                                   o.natural_label, natural.frames, o.styled_label, styled.frames));
  } else {
    rep.global.first = 0;
    rep.global.last = frames - 1;
  }
  const r::Motion& sty_motion = align_globally ? aligned_storage : styled;
  const Overlap overlap{rep.global.first, rep.global.last};

  // ---- 1. segments from the Natural's Weight Effort ----
  const std::vector<double> gamma = paper_weights(natural_skel);
  rep.weight_effort = weight_effort_euler(natural_skel, natural, gamma, o.euler_orders);
  rep.segments = find_segments(rep.weight_effort, fps, o.segments);

  // ---- 2-4 and 6. per segment: DTW on the right knee, stall rule, warp; the knee ratio ----
  KneeCurves knees;
  for (int side = 0; side < 2; ++side) {
    const Side sd = side == 0 ? Side::kLeft : Side::kRight;
    knees.natural[uz(side)] = knee_angle(natural_skel, natural, sd);
    knees.styled[uz(side)] = knee_angle(styled_skel, sty_motion, sd);
    knees.natural_extrema[uz(side)] = find_extrema(knees.natural[uz(side)], o.hysteresis_deg);
  }
  const std::vector<double>& nat_knee = knees.natural[1];
  SegmentTimings st = align_segments(nat_knee, knees.styled[1], overlap, fps, o, rep);
  if (st.amounts.empty())
    return learn_error(fmt::format("no segment of {} could be aligned: the right knee moves less than {:g} degrees "
                                   "in each of its {} segments",
                                   o.natural_label, o.min_range_deg, rep.segments.size()));
  measure_bends(knees, overlap, o, rep);
  if (rep.bends.empty())
    return learn_error(fmt::format("{} has no knee bend (a minimum of the knee angle at or below {:g} degrees) to "
                                   "measure the knee ratio at",
                                   o.natural_label, o.bend_max_deg));
  for (int it = 0; it < o.undo_ratio_iterations; ++it) {
    st = align_segments(nat_knee, unscaled_right_knee(knees, o, rep), overlap, fps, o, rep);
    measure_bends(knees, overlap, o, rep);
  }

  // ---- 5. the timing parameters ----
  TimingParams timing = choose_timing(st, fps, o, rep);
  rep.knee_timing = timing;
  if (o.confirm_timing_by_dtw) choose_timing_by_dtw(natural_skel, natural, styled_skel, styled, fps, o, timing, rep);

  double sum = 0;
  for (const LearnBend& b : rep.bends) sum += b.ratio;
  rep.knee_ratio = std::clamp(sum / dbl(rep.bends.size()), 0.5, 1.5);

  // ---- spreads of the paper's terms ----
  std::vector<double> bend_ratios, amount_seconds;
  for (const LearnBend& b : rep.bends) bend_ratios.push_back(b.ratio);
  for (double a : st.amounts) amount_seconds.push_back(a / fps);
  rep.spread = {{"knee", sd_of(bend_ratios)}, {"amount_seconds", sd_of(amount_seconds)}};

  // ---- 7. the posture terms ----
  if (o.learn_posture) learn_posture(natural_skel, natural, styled_skel, sty_motion, rep, o,
                  [&](double t) { return styled_time_of(rep.warp, t); });

  return preset_from(rep, timing, o);
}

std::string style_to_json(const StylePreset& p) {
  nlohmann::ordered_json j;
  j["name"] = p.name;
  j["from_paper"] = p.from_paper;
  j["about"] = p.about;
  j["weight_effort"] = p.weight_effort == WeightEffortKind::kEuler ? "euler" : "speed";
  j["part"] = std::string(part_choice_name(p.part));
  j["segments"] = {{"low_quantile", p.segments.low_quantile},
                   {"window_seconds", p.segments.window_seconds},
                   {"min_rise", p.segments.min_rise},
                   {"min_seconds", p.segments.min_seconds}};
  j["timing"] = {{"amount_seconds", p.timing.amount_seconds},
                 {"peak_fraction", p.timing.peak_fraction},
                 {"min_rate", p.timing.min_rate},
                 {"start_with", p.timing.start_with_b ? "B" : "A"}};
  // The alternation is the default: written only when the letters are all the same.
  if (p.timing.pattern == TimingPattern::kSame) j["timing"]["pattern"] = "same";
  j["knee"] = {{"ratio", p.knee_ratio}};
  j["feet"] = {{"fix", p.fix_feet}};
  // Issue 15's members only when they say something, so a preset without them writes as before.
  if (!p.posture.identity())
    j["posture"] = {{"up_down", p.posture.up_down}, {"arm", p.posture.arm}, {"lean", p.posture.lean},
                    {"head", p.posture.head}};
  if (!p.provenance.empty()) {
    nlohmann::ordered_json v;
    v["date"] = p.provenance.date;
    v["tool"] = p.provenance.tool;
    v["pairs"] = nlohmann::ordered_json::array();
    for (const StyleProvenance::Pair& pair : p.provenance.pairs)
      v["pairs"].push_back({{"natural", {{"file", pair.natural.file}, {"sha256", pair.natural.sha256}}},
                            {"styled", {{"file", pair.styled.file}, {"sha256", pair.styled.sha256}}},
                            {"speed_ratio", pair.speed_ratio}});
    v["spread"] = nlohmann::ordered_json::object();
    for (const auto& [key, value] : p.provenance.spread) v["spread"][key] = value;
    j["provenance"] = v;
  }
  return j.dump(2) + "\n";
}

StylePreset average_presets(std::span<const StylePreset> presets, const std::string& name,
                            std::vector<std::pair<std::string, double>>* consistency) {
  if (presets.empty()) return StylePreset{};
  StylePreset out = presets.front();
  out.name = name;
  if (presets.size() == 1) return out;
  struct Term {
    const char* key;
    double identity;
    double StylePreset::*plain = nullptr;
    double PostureRatios::*posture = nullptr;
    double TimingParams::*timing = nullptr;
  };
  const Term terms[] = {{"knee", 1, &StylePreset::knee_ratio},
                        {"amount_seconds", 0, nullptr, nullptr, &TimingParams::amount_seconds},
                        {"peak_fraction", -1, nullptr, nullptr, &TimingParams::peak_fraction},
                        {"arm", 1, nullptr, &PostureRatios::arm},
                        {"up_down", 1, nullptr, &PostureRatios::up_down},
                        {"lean", 1, nullptr, &PostureRatios::lean},
                        {"head", 1, nullptr, &PostureRatios::head}};
  auto field = [](StylePreset& p, const Term& t) -> double& {
    if (t.plain) return p.*(t.plain);
    if (t.posture) return p.posture.*(t.posture);
    return p.timing.*(t.timing);
  };
  out.provenance.spread.clear();
  out.provenance.pairs.clear();
  if (consistency) consistency->clear();
  for (const Term& t : terms) {
    std::vector<double> values;
    for (const StylePreset& p : presets) values.push_back(field(const_cast<StylePreset&>(p), t));
    const double mean = mean_of(values), sd = sd_of(values);
    field(out, t) = mean;
    out.provenance.spread.emplace_back(t.key, sd);
    if (consistency && t.identity >= 0) {
      // A change smaller than the floor counts as the floor's size: pairs that agree on "no
      // change" (a ratio of 1.00 +- 0.01) are consistent, not infinitely inconsistent.
      const double floor = t.timing ? 0.5 / 30 : 0.05;  // half a frame at 30 fps; 5 %
      consistency->emplace_back(t.key, sd / std::max(std::abs(mean - t.identity), floor));
    }
  }
  std::size_t b = 0, same = 0;
  for (const StylePreset& p : presets) {
    b += p.timing.start_with_b ? 1 : 0;
    same += p.timing.pattern == TimingPattern::kSame ? 1 : 0;
    for (const auto& pair : p.provenance.pairs) out.provenance.pairs.push_back(pair);
  }
  out.timing.start_with_b = 2 * b == presets.size() ? presets.front().timing.start_with_b : 2 * b > presets.size();
  out.timing.pattern = 2 * same == presets.size() ? presets.front().timing.pattern
                       : 2 * same > presets.size() ? TimingPattern::kSame
                                                   : TimingPattern::kAlternating;
  out.about = fmt::format(
      "Learned by odoru learn as the mean over {} pairs: timing amount {:.4f} s peaking at {:.3f}, starting with {}; "
      "knee ratio {:.4f}; posture ratios up-down {:.4f}, arm {:.4f}, lean {:.4f}, head {:.4f}.",
      presets.size(), out.timing.amount_seconds, out.timing.peak_fraction, out.timing.start_with_b ? 'B' : 'A',
      out.knee_ratio, out.posture.up_down, out.posture.arm, out.posture.lean, out.posture.head);
  return out;
}

}  // namespace odoru::expressive
