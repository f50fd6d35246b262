#include "expressive/learn.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

#include "expressive/dtw.h"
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
  if (natural.frames != styled.frames)
    return learn_error(fmt::format("the takes must be the same choreography and length: {} has {} frames, {} has {}",
                                   o.natural_label, natural.frames, o.styled_label, styled.frames));
  if (natural.frames < 2) return learn_error(fmt::format("{} has {} frames; learn needs 2 or more", o.natural_label, natural.frames));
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

  // ---- 1. segments from the Natural's Weight Effort ----
  const std::vector<double> gamma = paper_weights(natural_skel);
  rep.weight_effort = weight_effort_euler(natural_skel, natural, gamma, o.euler_orders);
  rep.segments = find_segments(rep.weight_effort, fps, o.segments);

  // ---- 2-4. per segment: DTW on the right knee, stall rule, warp ----
  // The knee angles of both takes, and the Natural's extrema (step 6 and the ratio profile).
  std::array<std::vector<double>, 2> nat_angle, sty_angle;
  std::array<KneeExtrema, 2> nat_ext;
  for (int side = 0; side < 2; ++side) {
    const Side sd = side == 0 ? Side::kLeft : Side::kRight;
    nat_angle[uz(side)] = knee_angle(natural_skel, natural, sd);
    sty_angle[uz(side)] = knee_angle(styled_skel, styled, sd);
    nat_ext[uz(side)] = find_extrema(nat_angle[uz(side)], o.hysteresis_deg);
  }
  const std::vector<double>& nat_knee = nat_angle[1];

  // Aligns every segment on `sty_knee` (the Styled right knee, possibly with the ratio undone):
  // fills rep.per_segment and rep.warp. Returns the used segments' amounts and peaks.
  std::vector<double> amounts, peaks;
  auto align = [&](const std::vector<double>& sty_knee) {
    rep.per_segment.clear();
    rep.stalls = 0;
    amounts.clear();
    peaks.clear();
    rep.warp.resize(frames);
    for (std::size_t f = 0; f < frames; ++f) rep.warp[f] = dbl(f);
    for (const Segment& seg : rep.segments) {
      LearnSegment ls;
      ls.segment = seg;
      const int len = seg.length();
      double range_n = 0, range_s = 0;
      const Eigen::MatrixXd n_norm = normalised_slice(nat_knee, seg, &range_n);
      const Eigen::MatrixXd s_norm = normalised_slice(sty_knee, seg, &range_s);
      if (len < 4 || range_n < o.min_range_deg || range_s < o.min_range_deg) {
        ls.used = false;
        rep.per_segment.push_back(ls);
        continue;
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
      amounts.push_back(best);
      peaks.push_back(ls.peak_fraction);
      rep.per_segment.push_back(ls);
    }
  };

  // ---- 6 (used in the iterations too). The knee ratio at the Natural's bends ----
  // Styled time whose warp value is `t` (the warp is non-decreasing), linear between frames.
  auto styled_time_of = [&](double t) {
    const auto it = std::lower_bound(rep.warp.begin(), rep.warp.end(), t);
    if (it == rep.warp.begin()) return 0.0;
    if (it == rep.warp.end()) return dbl(frames - 1);
    const std::size_t f = static_cast<std::size_t>(it - rep.warp.begin());
    const double w1 = rep.warp[f], w0 = rep.warp[f - 1];
    return w1 > w0 ? dbl(f - 1) + (t - w0) / (w1 - w0) : dbl(f);
  };
  auto measure_bends = [&] {
    rep.bends.clear();
    for (int side = 0; side < 2; ++side) {
      const std::vector<double>& na = nat_angle[uz(side)];
      const std::vector<double>& sa = sty_angle[uz(side)];
      for (std::size_t mn : nat_ext[uz(side)].minima) {
        if (na[mn] > o.bend_max_deg || na[mn] <= 0) continue;
        LearnBend bend;
        bend.side = side;
        bend.frame = mn;
        bend.natural_deg = na[mn];
        bend.styled_time = styled_time_of(dbl(mn));
        const std::size_t f0 = std::min(frames - 1, static_cast<std::size_t>(std::floor(bend.styled_time)));
        const std::size_t f1 = std::min(frames - 1, f0 + 1);
        const double u = bend.styled_time - dbl(f0);
        bend.styled_deg = sa[f0] + (f1 > f0 ? u * (sa[f1] - sa[f0]) : 0.0);
        bend.ratio = bend.styled_deg / bend.natural_deg;
        rep.bends.push_back(bend);
      }
    }
  };
  // The Styled right knee with the measured ratio undone: styled(t) / r(w(t)), r the ratio
  // profile on Natural time (each bend's own ratio at its minimum, 1 at the maxima and at
  // minima that are not bends, linear in frame count between, held beyond the first and last).
  auto unscaled_right_knee = [&] {
    std::vector<std::pair<double, double>> keys;  // (natural frame, ratio)
    for (const LearnBend& b : rep.bends)
      if (b.side == 1) keys.push_back({dbl(b.frame), b.ratio});
    for (std::size_t mx : nat_ext[1].maxima) keys.push_back({dbl(mx), 1.0});
    for (std::size_t mn : nat_ext[1].minima)
      if (nat_knee[mn] > o.bend_max_deg) keys.push_back({dbl(mn), 1.0});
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
    std::vector<double> out = sty_angle[1];
    for (std::size_t f = 0; f < frames; ++f) out[f] /= std::max(0.05, ratio_at(rep.warp[f]));
    return out;
  };

  align(sty_angle[1]);
  if (amounts.empty())
    return learn_error(fmt::format("no segment of {} could be aligned: the right knee moves less than {:g} degrees "
                                   "in each of its {} segments",
                                   o.natural_label, o.min_range_deg, rep.segments.size()));
  measure_bends();
  if (rep.bends.empty())
    return learn_error(fmt::format("{} has no knee bend (a minimum of the knee angle at or below {:g} degrees) to "
                                   "measure the knee ratio at",
                                   o.natural_label, o.bend_max_deg));
  for (int it = 0; it < o.undo_ratio_iterations; ++it) {
    align(unscaled_right_knee());
    measure_bends();
  }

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
  rep.amount_frames = quantile(amounts, 0.5);  // the median
  rep.peak_fraction = std::clamp(quantile(peaks, 0.5), 0.05, 0.95);
  rep.start_with_b = start_b;
  timing.amount_seconds = std::clamp(rep.amount_frames / fps, 0.0, 1.0);
  timing.peak_fraction = rep.peak_fraction;

  double sum = 0;
  for (const LearnBend& b : rep.bends) sum += b.ratio;
  rep.knee_ratio = std::clamp(sum / dbl(rep.bends.size()), 0.5, 1.5);

  StylePreset p;
  p.name = o.name;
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
  return p;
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
  j["knee"] = {{"ratio", p.knee_ratio}};
  j["feet"] = {{"fix", p.fix_feet}};
  return j.dump(2) + "\n";
}

}  // namespace odoru::expressive
