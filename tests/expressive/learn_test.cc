// learn_style (expressive/learn.h) on the project's ground truth: samples/natural.bvh and
// samples/happy.bvh, made by samples/make_samples.cc with known parameters (knee ratio 0.88 at
// each bend; timing A, B, A, ... of 2 frames peaking at a third of each 15-frame beat).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "expressive/knee_filter.h"
#include "expressive/learn.h"
#include "expressive/style.h"
#include "takes.h"

namespace odoru::expressive {
namespace {

namespace r = odoru::retarget;

struct Pair {
  test::LoadedTake natural, happy;
  std::vector<EulerOrder> orders;
};

const Pair& ground_truth() {
  static const Pair p = [] {
    Pair q;
    q.natural = test::load_bvh_take(test::source_dir() / "samples" / "natural.bvh");
    q.happy = test::load_bvh_take(test::source_dir() / "samples" / "happy.bvh");
    if (q.natural.ok) q.orders = bvh_euler_orders(q.natural.bvh);
    return q;
  }();
  return p;
}

LearnOptions options_for(const Pair& p) {
  LearnOptions o;
  o.name = "happy-learned";
  o.natural_label = "natural.bvh";
  o.styled_label = "happy.bvh";
  o.euler_orders = p.orders;
  return o;
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0 : std::sqrt(s / static_cast<double>(v.size()));
}

TEST(Learn, GroundTruthGivesTheGeneratorsParameters) {
  const Pair& p = ground_truth();
  ASSERT_TRUE(p.natural.ok && p.happy.ok);
  LearnReport rep;
  auto learned = learn_style(p.natural.skeleton, p.natural.motion, p.happy.skeleton, p.happy.motion, options_for(p), &rep);
  ASSERT_TRUE(learned.ok()) << learned.error().what;
  const StylePreset& s = learned.value();
  std::printf("  learned: %zu segments %s, amount %.4f s (%.3f frames), peak %.3f, start %c, knee %.4f "
              "(%zu bends), %zu stall cuts\n",
              rep.segments.size(), rep.letters.c_str(), s.timing.amount_seconds, rep.amount_frames,
              s.timing.peak_fraction, s.timing.start_with_b ? 'B' : 'A', s.knee_ratio, rep.bends.size(), rep.stalls);
  for (const LearnSegment& ls : rep.per_segment)
    std::printf("    [%3d, %3d] %c amount %+.3f frames at %.3f, start slope %.3f, stalls %zu%s\n", ls.segment.first,
                ls.segment.last, ls.letter, ls.signed_amount, ls.peak_fraction, ls.start_slope, ls.stalls,
                ls.used ? "" : " (not used)");
  double worst_bend = 0;
  for (const LearnBend& b : rep.bends) worst_bend = std::max(worst_bend, std::abs(b.ratio - 0.88));
  std::printf("  learn: |knee - 0.88| %.3e, worst bend |ratio - 0.88| %.3e, |amount - 2| %.3e frames, "
              "|peak - 1/3| %.3e\n",
              std::abs(s.knee_ratio - 0.88), worst_bend, std::abs(s.timing.amount_seconds * 30.0 - 2.0),
              std::abs(s.timing.peak_fraction - 1.0 / 3.0));
  EXPECT_EQ(s.name, "happy-learned");
  EXPECT_FALSE(s.from_paper);
  EXPECT_NE(s.about.find("natural.bvh"), std::string::npos) << s.about;
  EXPECT_NE(s.about.find("happy.bvh"), std::string::npos) << s.about;
  // Bounds from what is measured (2x, or float noise where it is exact): knee ratio and every bend
  // 0.88 within 3e-16; amount 2.05 frames (made with 2); peak 0.325 (made with 1/3; the mean
  // profile's peak, the median of the per-segment argmaxes gave 0.307).
  EXPECT_NEAR(s.knee_ratio, 0.88, 1e-9);
  for (const LearnBend& b : rep.bends) EXPECT_NEAR(b.ratio, 0.88, 1e-9) << "side " << b.side << " frame " << b.frame;
  EXPECT_FALSE(s.timing.start_with_b);
  EXPECT_NEAR(s.timing.amount_seconds * 30.0, 2.0, 0.1);
  ASSERT_EQ(rep.segments.size(), 16u);  // 16 beats of 15 frames
  ASSERT_EQ(rep.letters.size(), rep.segments.size());
  for (std::size_t k = 0; k < rep.letters.size(); ++k) EXPECT_EQ(rep.letters[k], k % 2 == 0 ? 'A' : 'B') << k;
  // The generator's bump peaks at x = 1/3.
  EXPECT_NEAR(s.timing.peak_fraction, 1.0 / 3.0, 0.054);
}

TEST(Learn, PresetRoundTripsThroughParseStyle) {
  const Pair& p = ground_truth();
  ASSERT_TRUE(p.natural.ok && p.happy.ok);
  auto learned = learn_style(p.natural.skeleton, p.natural.motion, p.happy.skeleton, p.happy.motion, options_for(p));
  ASSERT_TRUE(learned.ok()) << learned.error().what;
  const StylePreset& a = learned.value();
  const std::string text = style_to_json(a);
  auto parsed = parse_style(text);
  ASSERT_TRUE(parsed.ok()) << parsed.error().what << "\n" << text;
  const StylePreset& b = parsed.value();
  EXPECT_EQ(b.name, a.name);
  EXPECT_EQ(b.from_paper, a.from_paper);
  EXPECT_EQ(b.about, a.about);
  EXPECT_EQ(b.weight_effort, a.weight_effort);
  EXPECT_EQ(b.part, a.part);
  EXPECT_DOUBLE_EQ(b.segments.low_quantile, a.segments.low_quantile);
  EXPECT_DOUBLE_EQ(b.segments.window_seconds, a.segments.window_seconds);
  EXPECT_DOUBLE_EQ(b.segments.min_rise, a.segments.min_rise);
  EXPECT_DOUBLE_EQ(b.segments.min_seconds, a.segments.min_seconds);
  EXPECT_DOUBLE_EQ(b.timing.amount_seconds, a.timing.amount_seconds);
  EXPECT_DOUBLE_EQ(b.timing.peak_fraction, a.timing.peak_fraction);
  EXPECT_DOUBLE_EQ(b.timing.min_rate, a.timing.min_rate);
  EXPECT_EQ(b.timing.start_with_b, a.timing.start_with_b);
  EXPECT_DOUBLE_EQ(b.knee_ratio, a.knee_ratio);
  EXPECT_EQ(b.fix_feet, a.fix_feet);
  // And the built-in Happy preset survives the writer too.
  const auto happy = builtin_style("happy");
  ASSERT_TRUE(happy.has_value());
  auto again = parse_style(style_to_json(*happy));
  ASSERT_TRUE(again.ok());
  EXPECT_DOUBLE_EQ(again.value().timing.amount_seconds, happy->timing.amount_seconds);
  EXPECT_TRUE(again.value().from_paper);
}

// The learned preset applied to natural.bvh comes close to happy.bvh: the knee angle at the
// knees' extrema (where the timing warp keeps the frames: they are the beats) and, for
// information, frame for frame.
TEST(Learn, LearnedPresetBringsNaturalTowardsHappy) {
  const Pair& p = ground_truth();
  ASSERT_TRUE(p.natural.ok && p.happy.ok);
  auto learned = learn_style(p.natural.skeleton, p.natural.motion, p.happy.skeleton, p.happy.motion, options_for(p));
  ASSERT_TRUE(learned.ok()) << learned.error().what;
  StyleOptions so;
  so.euler_orders = p.orders;
  const r::Motion out = apply_style(p.natural.skeleton, p.natural.motion, learned.value(), so);
  ASSERT_EQ(out.frames, p.happy.motion.frames);
  std::vector<double> before_ext, after_ext, before_all, after_all;
  for (Side side : {Side::kLeft, Side::kRight}) {
    const auto n = knee_angle(p.natural.skeleton, p.natural.motion, side);
    const auto h = knee_angle(p.happy.skeleton, p.happy.motion, side);
    const auto o = knee_angle(p.natural.skeleton, out, side);
    ASSERT_EQ(n.size(), h.size());
    ASSERT_EQ(o.size(), h.size());
    const KneeExtrema ext = find_extrema(n, 5.0);
    std::vector<std::size_t> frames = ext.minima;
    frames.insert(frames.end(), ext.maxima.begin(), ext.maxima.end());
    for (std::size_t f : frames) {
      before_ext.push_back(n[f] - h[f]);
      after_ext.push_back(o[f] - h[f]);
    }
    for (std::size_t f = 0; f < n.size(); ++f) {
      before_all.push_back(n[f] - h[f]);
      after_all.push_back(o[f] - h[f]);
    }
  }
  const double be = rms(before_ext), ae = rms(after_ext), ba = rms(before_all), aa = rms(after_all);
  std::printf("  knee angle RMS vs happy.bvh: at the %zu extrema %.3f -> %.3f deg (%.1f %% less); every frame "
              "%.3f -> %.3f deg (%.1f %% less)\n",
              before_ext.size(), be, ae, 100 * (1 - ae / be), ba, aa, 100 * (1 - aa / ba));
  // Measured: 1.5e-14 deg at the extrema (the learned knee ratio is the generator's), 0.437 of the
  // RMS before on every frame (the timing is learned to 2.5 %, not exactly).
  EXPECT_LE(ae, 1e-9);
  EXPECT_LE(aa, 0.5 * ba);
}

TEST(Learn, ErrorsSayWhatIsWrong) {
  const Pair& p = ground_truth();
  ASSERT_TRUE(p.natural.ok && p.happy.ok);
  const LearnOptions o = options_for(p);
  // Frame counts, with the global alignment off (with it, learn_data_test covers other lengths).
  r::Motion shorter = p.happy.motion;
  shorter.resize(shorter.frames - 10, shorter.joints);
  LearnOptions never = o;
  never.align = LearnOptions::Align::kNever;
  auto e1 = learn_style(p.natural.skeleton, p.natural.motion, p.happy.skeleton, shorter, never);
  ASSERT_FALSE(e1.ok());
  EXPECT_NE(e1.error().what.find("241 frames"), std::string::npos) << e1.error().what;
  EXPECT_NE(e1.error().what.find("231"), std::string::npos) << e1.error().what;
  // Frame rate.
  r::Motion at60 = p.natural.motion;
  at60.fps = 60;
  auto e2 = learn_style(p.natural.skeleton, at60, p.happy.skeleton, p.happy.motion, o);
  ASSERT_FALSE(e2.ok());
  EXPECT_NE(e2.error().what.find("30 fps"), std::string::npos) << e2.error().what;
  // Missing roles.
  r::Skeleton no_knee = p.happy.skeleton;
  for (auto& j : no_knee.joints)
    if (j.role == r::Role::kRightLowerLeg) j.role = r::Role::kNone;
  auto e3 = learn_style(p.natural.skeleton, p.natural.motion, no_knee, p.happy.motion, o);
  ASSERT_FALSE(e3.ok());
  EXPECT_NE(e3.error().what.find("rightLowerLeg"), std::string::npos) << e3.error().what;
  EXPECT_NE(e3.error().what.find("happy.bvh"), std::string::npos) << e3.error().what;
}

// A take played over and over, to `frames` frames (the root keeps each copy's own positions).
r::Motion tiled(const r::Motion& m, std::size_t frames) {
  r::Motion out = m;
  out.resize(frames, m.joints);
  for (std::size_t f = 0; f < frames; ++f)
    for (std::size_t j = 0; j < m.joints; ++j) {
      out.rotation(f, j) = m.rotation(f % m.frames, j);
      out.root_position(f, j) = m.root_position(f % m.frames, j);
    }
  return out;
}

// Step 0 keeps only its band's cells: a pair of 2-minute takes (3600 frames, 13 million pairs of
// frames, which the full matrix refused past 9 million) aligns at the full x4 (14,397 rows of 242
// cells), and the same take against itself is aligned frame for frame.
TEST(Learn, LongTakesAlignWithinTheBand) {
  const Pair& p = ground_truth();
  ASSERT_TRUE(p.natural.ok);
  const r::Motion long_take = tiled(p.natural.motion, 3600);
  const auto g = align_takes(p.natural.skeleton, long_take, p.natural.skeleton, long_take, options_for(p));
  ASSERT_TRUE(g.ok()) << g.error().what;
  EXPECT_EQ(g.value().factor, 4);
  EXPECT_NEAR(g.value().speed_ratio, 1.0, 1e-9);
  EXPECT_NEAR(g.value().cost, 0.0, 1e-9);
}

// The stall rule on a hand-made path: a's sample 5 holds b for 40 steps.
TEST(Learn, StallRuleCutsLongRuns) {
  std::vector<std::pair<int, int>> path;
  for (int i = 0; i < 5; ++i) path.push_back({i, i});
  for (int j = 5; j < 45; ++j) path.push_back({5, j});
  for (int i = 6; i < 50; ++i) path.push_back({i, i + 39});
  std::vector<double> a(50, 0.0), b(89, 0.0);
  LearnOptions o;
  // b moves fast along the run (1 deg per sample at 300 samples/s: 300 deg/s, outside the
  // paper's 1.2-42 deg/s): cut at the 16th step.
  for (int j = 0; j < 89; ++j) b[static_cast<std::size_t>(j)] = j;
  auto fast = path;
  EXPECT_GE(apply_stall_rule(fast, a, b, 300, o), 1u);
  std::size_t run = 0;
  for (const auto& c : fast) run += c.first == 5;
  EXPECT_EQ(run, 16u);
  // Monotone and connected, same corners.
  EXPECT_EQ(fast.front(), path.front());
  EXPECT_EQ(fast.back(), path.back());
  for (std::size_t k = 1; k < fast.size(); ++k) {
    const int di = fast[k].first - fast[k - 1].first, dj = fast[k].second - fast[k - 1].second;
    EXPECT_TRUE(di >= 0 && dj >= 0 && di <= 1 && dj <= 1 && di + dj > 0) << k;
  }
  // b moves slowly (0.05 deg per sample at 300/s: 15 deg/s, inside): cut after the 30th.
  for (int j = 0; j < 89; ++j) b[static_cast<std::size_t>(j)] = 0.05 * j;
  auto slow = path;
  EXPECT_GE(apply_stall_rule(slow, a, b, 300, o), 1u);
  run = 0;
  for (const auto& c : slow) run += c.first == 5;
  EXPECT_EQ(run, 30u);
}

}  // namespace
}  // namespace odoru::expressive
