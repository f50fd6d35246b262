// The timing half of the expressive filter: Weight Effort (eq. (1) and the robust variant),
// segmentation at its minima, beat snapping, the timing filters A and B, applying a warp, and
// DTW. Expected values are worked out by hand (in the comments) or by a second method (the BVH
// file's own channel values; finite differences; DTW measuring what the warp did).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "expressive/dtw.h"
#include "expressive/learn.h"
#include "expressive/segments.h"
#include "expressive/style.h"
#include "expressive/time_warp.h"
#include "expressive/weight_effort.h"
#include "formats/bvh.h"
#include "retarget/bone_map.h"
#include "retarget/bvh_source.h"
#include "takes.h"
#include "test_data.h"

namespace odoru::expressive {
namespace {

namespace r = odoru::retarget;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

r::Quat axis_deg(Axis a, double degrees) {
  return r::Quat(Eigen::AngleAxisd(degrees * kDeg, r::Vec3::Unit(static_cast<int>(a))));
}

// R = R(o[0], e[0]) R(o[1], e[1]) R(o[2], e[2]), the BVH convention.
r::Quat from_euler(EulerOrder o, double e0, double e1, double e2) {
  return axis_deg(o[0], e0) * axis_deg(o[1], e1) * axis_deg(o[2], e2);
}

double angle_between(const r::Quat& a, const r::Quat& b) {
  return 2 * std::atan2((a.conjugate() * b).vec().norm(), std::abs((a.conjugate() * b).w()));
}

r::Skeleton chain(std::size_t joints) {
  r::Skeleton s;
  for (std::size_t j = 0; j < joints; ++j) {
    r::Joint joint;
    joint.name = "j";
    joint.name += std::to_string(j);
    joint.parent = static_cast<int>(j) - 1;
    joint.offset = r::Vec3(0, 0.1, 0);
    s.joints.push_back(joint);
  }
  return s;
}

constexpr EulerOrder kYXZ = {Axis::kY, Axis::kX, Axis::kZ};  // Perfume's order

// ---- Weight Effort ---------------------------------------------------------------------------

TEST(timing_test, eq1_on_hand_made_euler_angles_with_a_wrap) {
  // Joint 0 in Perfume's order YXZ; its Y angle crosses +-180: 170, 178, -174 (= 186), -170
  // (= 190). Joint 1 in ZXY (the default) with its middle angle passing 90: 80, 88, 96, 100
  // (a decomposition gives 84 and 80 for the last two, with the other two angles turned by 180).
  const r::Skeleton s = chain(2);
  r::Motion m;
  m.fps = 30;
  m.resize(4, 2);
  const double y0[4] = {170, 178, -174, -170}, x0[4] = {10, 12, 15, 15}, z0[4] = {5, 5, 3, 3};
  const double z1[4] = {20, 22, 22, 25}, x1[4] = {80, 88, 96, 100}, y1[4] = {-30, -30, -31, -31};
  for (std::size_t f = 0; f < 4; ++f) {
    m.rotation(f, 0) = from_euler(kYXZ, y0[f], x0[f], z0[f]);
    m.rotation(f, 1) = from_euler(kDefaultEulerOrder, z1[f], x1[f], y1[f]);
  }
  r::make_sign_continuous(m);
  const std::vector<EulerOrder> orders = {kYXZ, kDefaultEulerOrder};
  // By hand, joint 0: |8|+|2|+|0| = 10, |8|+|3|+|2| = 13, |4|+0+0 = 4 (unwrapped Y steps are 8, 8,
  // 4 degrees, not 352). Joint 1: 2+8+0 = 10, 0+8+1 = 9, 3+4+0 = 7.
  const double gamma_only0[2] = {1, 0};
  const std::vector<double> w0 = weight_effort_euler(s, m, gamma_only0, orders);
  const double expect0[4] = {0, 10, 13, 4};
  const double gamma_only1[2] = {0, 1};
  const std::vector<double> w1 = weight_effort_euler(s, m, gamma_only1, orders);
  const double expect1[4] = {0, 10, 9, 7};
  // Weighted sum: 2 x joint 0 + 0.5 x joint 1.
  const double gamma_both[2] = {2, 0.5};
  const std::vector<double> wb = weight_effort_euler(s, m, gamma_both, orders);
  // Without orders every joint is read in ZXY: joint 1 is unchanged.
  const std::vector<double> w1_default = weight_effort_euler(s, m, gamma_only1);
  ASSERT_EQ(w0.size(), 4u);
  for (std::size_t f = 0; f < 4; ++f) {
    std::printf("  frame %zu: W joint0 %.9f (hand %.0f), joint1 %.9f (hand %.0f), 2*j0+0.5*j1 %.9f\n", f, w0[f],
                expect0[f], w1[f], expect1[f], wb[f]);
    EXPECT_NEAR(w0[f], expect0[f], 1e-9);
    EXPECT_NEAR(w1[f], expect1[f], 1e-9);
    EXPECT_NEAR(wb[f], 2 * expect0[f] + 0.5 * expect1[f], 1e-9);
    EXPECT_NEAR(w1_default[f], expect1[f], 1e-9);
  }
  EXPECT_EQ(w0[0], 0.0);  // W(0) = 0 by definition
  // The continuous track itself: Y of joint 0 reads 170, 178, 186, 190.
  const std::vector<double> track = euler_track(m, 0, kYXZ);
  EXPECT_NEAR(track[3 * 3 + 0] - track[0], 20.0, 1e-9);
  // And the decomposition of a single rotation.
  const auto e = euler_degrees(from_euler(kYXZ, -120, 35, 60), kYXZ);
  EXPECT_NEAR(e[0], -120, 1e-9);
  EXPECT_NEAR(e[1], 35, 1e-9);
  EXPECT_NEAR(e[2], 60, 1e-9);
  // All six orders round-trip (odd and even permutations use different signs).
  const EulerOrder all[6] = {{Axis::kX, Axis::kY, Axis::kZ}, {Axis::kX, Axis::kZ, Axis::kY},
                             {Axis::kY, Axis::kX, Axis::kZ}, {Axis::kY, Axis::kZ, Axis::kX},
                             {Axis::kZ, Axis::kX, Axis::kY}, {Axis::kZ, Axis::kY, Axis::kX}};
  for (const EulerOrder& o : all) {
    const auto g = euler_degrees(from_euler(o, 25, -40, 130), o);
    EXPECT_NEAR(g[0], 25, 1e-9);
    EXPECT_NEAR(g[1], -40, 1e-9);
    EXPECT_NEAR(g[2], 130, 1e-9);
  }
}

TEST(timing_test, robust_variant_on_hand_computed_angles) {
  const r::Skeleton s = chain(2);
  r::Motion m;
  m.fps = 30;
  m.resize(4, 2);
  // Joint 0: Rx(10) -> Rx(90): 80 degrees; Rx(90) -> Ry(90): Rx(-90) Ry(90) has the quaternion
  // (cos 45, -sin 45, 0, 0)(cos 45, 0, sin 45, 0) = (0.5, -0.5, 0.5, -0.5) (w, x, y, z), so
  // 2 acos(0.5) = 120 degrees; Ry(90) -> Ry(90): 0.
  m.rotation(0, 0) = axis_deg(Axis::kX, 10);
  m.rotation(1, 0) = axis_deg(Axis::kX, 90);
  m.rotation(2, 0) = axis_deg(Axis::kY, 90);
  m.rotation(3, 0) = axis_deg(Axis::kY, 90);
  // Joint 1 about Z: -170 -> 170 is 20 degrees the short way (not 340); 170 -> 175: 5; 175 -> -175: 10.
  m.rotation(0, 1) = axis_deg(Axis::kZ, -170);
  m.rotation(1, 1) = axis_deg(Axis::kZ, 170);
  m.rotation(2, 1) = axis_deg(Axis::kZ, 175);
  m.rotation(3, 1) = axis_deg(Axis::kZ, -175);
  const double gamma[2] = {1, 2};
  const std::vector<double> w = weight_effort_speed(s, m, gamma);
  const double expect[4] = {0, 80 + 2 * 20, 120 + 2 * 5, 0 + 2 * 10};
  for (std::size_t f = 0; f < 4; ++f) {
    std::printf("  frame %zu: W speed %.9f deg/frame (hand %.0f)\n", f, w[f], expect[f]);
    EXPECT_NEAR(w[f], expect[f], 1e-9);
  }
}

// ---- real files ------------------------------------------------------------------------------

using Loaded = odoru::test::LoadedTake;

bool load_bvh(const std::filesystem::path& p, Loaded& out) {
  out = odoru::test::load_bvh_take(p);
  return out.ok;
}

TEST(timing_test, eq1_matches_the_bvh_files_own_channels) {
  // Second method: eq. (1) straight from the file's channel values (each channel unwrapped as a
  // scalar), against weight_effort_euler on the rotations rebuilt from them.
  ODORU_REAL_FILE(path, "bvh/perfume_A_test.bvh");
  Loaded l;
  ASSERT_TRUE(load_bvh(path, l));
  const std::vector<double> gamma = paper_weights(l.skeleton);
  std::string leg;
  for (std::size_t j = 0; j < gamma.size(); ++j)
    if (gamma[j] > 0) {
      leg += l.skeleton.joints[j].name;
      leg += ' ';
    }
  std::printf("  right leg (gamma = 1): %s\n", leg.c_str());
  EXPECT_EQ(std::count(gamma.begin(), gamma.end(), 1.0), 3);
  const std::vector<EulerOrder> orders = bvh_euler_orders(l.bvh);
  const std::vector<double> w = weight_effort_euler(l.skeleton, l.raw, gamma, orders);
  const std::size_t width = l.bvh.channel_count();
  std::vector<double> ref(l.bvh.frame_count, 0.0);
  for (std::size_t j = 0; j < l.bvh.joints.size(); ++j) {
    if (gamma[j] == 0) continue;
    const formats::BvhJoint& bj = l.bvh.joints[j];
    for (std::size_t c = 0; c < bj.channels.size(); ++c) {
      if (bj.channels[c] < formats::BvhChannel::kXrotation) continue;
      const std::size_t col = bj.first_channel + c;
      for (std::size_t f = 1; f < l.bvh.frame_count; ++f) {
        double d = l.bvh.values[f * width + col] - l.bvh.values[(f - 1) * width + col];
        d -= 360.0 * std::round(d / 360.0);
        ref[f] += std::abs(d);
      }
    }
  }
  double worst = 0, mean = 0;
  std::size_t worst_frame = 0;
  for (std::size_t f = 0; f < w.size(); ++f) {
    mean += w[f] / static_cast<double>(w.size());
    if (std::abs(w[f] - ref[f]) > worst) {
      worst = std::abs(w[f] - ref[f]);
      worst_frame = f;
    }
  }
  // Triangle inequality: the frame-to-frame rotation's angle is at most the sum of its Euler
  // steps, so the robust W never exceeds eq. (1).
  const std::vector<double> ws = weight_effort_speed(l.skeleton, l.raw, gamma);
  double worst_excess = -1e300, mean_s = 0;
  for (std::size_t f = 0; f < w.size(); ++f) {
    worst_excess = std::max(worst_excess, ws[f] - w[f]);
    mean_s += ws[f] / static_cast<double>(w.size());
  }
  std::printf("  perfume_A_test.bvh %zu frames at %.0f fps: mean W eq.(1) %.3f deg/frame, worst |W - W_channels| "
              "%.2e at frame %zu; robust W mean %.3f, max (W_speed - W_euler) %.2e\n",
              w.size(), l.raw.fps, mean, worst, worst_frame, mean_s, worst_excess);
  EXPECT_EQ(w.size(), 1300u);
  EXPECT_LT(worst, 1e-6);
  EXPECT_LE(worst_excess, 1e-9);
}

// ---- a synthetic humanoid stepping on the beat ------------------------------------------------

using odoru::test::Body;
using odoru::test::make_body;

struct Stepping {
  double bpm = 128;
  double fps = 30;
  double seconds = 12;
  double first_beat = 3.7;  // frame (fractional) of beat 0
  bool legs = true;         // the right leg steps on every beat
  bool arms = false;        // the arms punch on every beat (legs still) instead
  double noise = 0.1;       // degrees per angle per frame
};

// The right leg moves between two poses, arriving on each beat: down (thigh X -5, Z -10, knee
// 10, ankle -5 degrees) on even beats, lifted across (thigh X -40, Z +10, knee 70, ankle -30) on
// odd ones; within a beat (phase p = 0..1) every angle follows the smoothstep 3p^2 - 2p^3, whose
// speed 6p(1 - p) is zero only at p = 0 and 1. So the leg is still only on the beat: one W minimum
// per beat, at the beat. The arms variant does the same with the arms (legs still).
r::Motion make_stepping(const Body& b, const Stepping& d, unsigned seed = 7) {
  r::Motion m;
  m.fps = d.fps;
  const auto frames = static_cast<std::size_t>(d.seconds * d.fps);
  m.resize(frames, b.skeleton.joints.size());
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, d.noise);
  const double beat = 60 * d.fps / d.bpm;
  for (std::size_t f = 0; f < frames; ++f) {
    const double u = (static_cast<double>(f) - d.first_beat) / beat;  // beats since beat 0
    const double k = std::floor(u), p = u - k;
    const double s3 = 3 * p * p - 2 * p * p * p;
    // 0 on even beats, 1 on odd ones, smoothstep in between.
    const bool even = std::fmod(std::abs(k), 2.0) == 0;
    const double up = even ? s3 : 1 - s3;
    auto set = [&](int j, double x, double y, double z) {
      // One draw per statement: the order of a call's arguments is unspecified (gcc and clang
      // differ), and the take must be the same on every compiler. This order is gcc's.
      const double ny = noise(rng), nx = noise(rng), nz = noise(rng);
      m.rotation(f, static_cast<std::size_t>(j)) = from_euler(kDefaultEulerOrder, z + nz, x + nx, y + ny);
    };
    m.root_position(f, static_cast<std::size_t>(b.hips)) = r::Vec3(0, 0.95, 0);
    set(b.hips, 0, 0, 0);
    set(b.spine, 0, 0, 0);
    set(b.chest, 0, 0, 0);
    set(b.neck, 0, 0, 0);
    set(b.head, 0, 0, 0);
    for (int s = 0; s < 2; ++s) {
      const double lift = d.legs && s == 1 ? up : 0;
      set(b.upper_leg[s], -5 - 35 * lift, 0, -10 + 20 * lift);
      set(b.lower_leg[s], 10 + 60 * lift, 0, 0);
      set(b.foot[s], -5 - 25 * lift, 0, 0);
      const double side = s == 0 ? 1.0 : -1.0;
      const double punch = d.arms ? up : 0;  // arms: forward and bent on odd beats
      set(b.upper_arm[s], -60 * punch, side * 20 * punch, -side * 65);
      set(b.lower_arm[s], 0, side * (20 + 50 * punch), 0);
      set(b.hand[s], 0, 0, 0);
    }
  }
  r::make_sign_continuous(m);
  return m;
}

std::vector<double> beat_frames(const Stepping& d, std::size_t frames) {
  std::vector<double> out;
  const double beat = 60 * d.fps / d.bpm;
  for (double t = d.first_beat; t <= static_cast<double>(frames - 1); t += beat) out.push_back(t);
  return out;
}

double nearest(const std::vector<double>& grid, double v) {
  double best = 1e300;
  for (double g : grid) best = std::min(best, std::abs(g - v));
  return best;
}

TEST(timing_test, choose_part_finds_the_part_on_the_beat) {
  const Body b = make_body();
  std::array<double, 3> st{};
  const r::Motion legs = make_stepping(b, {.legs = true, .arms = false});
  const BodyPart p1 = choose_part(b.skeleton, legs, 128, &st);
  std::printf("  stepping legs: chose %s; strengths legs %.3f arms %.3f trunk %.3f\n", body_part_name(p1), st[0],
              st[1], st[2]);
  EXPECT_EQ(p1, BodyPart::kLegs);
  const r::Motion arms = make_stepping(b, {.legs = false, .arms = true});
  const BodyPart p2 = choose_part(b.skeleton, arms, 128, &st);
  std::printf("  punching arms: chose %s; strengths legs %.3f arms %.3f trunk %.3f\n", body_part_name(p2), st[0],
              st[1], st[2]);
  EXPECT_EQ(p2, BodyPart::kArms);
  // Tempo not given: estimated.
  const BodyPart p3 = choose_part(b.skeleton, arms, 0, &st);
  std::printf("  punching arms, tempo estimated: chose %s; strengths legs %.3f arms %.3f trunk %.3f\n",
              body_part_name(p3), st[0], st[1], st[2]);
  EXPECT_EQ(p3, BodyPart::kArms);
}

// ---- segmentation ----------------------------------------------------------------------------

TEST(timing_test, segments_at_known_minima_of_a_synthetic_w) {
  // W(f) = 1 - cos(2 pi (f - 3) / 20) over 100 frames: minima (0) at 3, 23, 43, 63, 83; range
  // (q95 - q05) about 2, median about 1. Frame 3 is within 0.2 s (6 frames) of the start: dropped.
  std::vector<double> w(100);
  for (std::size_t f = 0; f < w.size(); ++f) w[f] = 1 - std::cos(2 * kPi * (static_cast<double>(f) - 3) / 20);
  // Noise minima: a dip at a peak (frame 33, W about 2 > median: rule 2) and a shallow dip 4
  // frames after 63 (W 0.40 between 0.41 and 0.95: rises 0.01 < 0.1 x range: rules 3 and 4).
  w[33] -= 0.1;
  w[67] = w[66] - 0.01;
  const std::vector<Segment> seg = find_segments(w, 30.0);
  const std::vector<int> got = boundaries(seg);
  std::printf("  boundaries:");
  for (int v : got) std::printf(" %d", v);
  std::printf(" (expected 23 43 63 83)\n");
  EXPECT_EQ(got, (std::vector<int>{23, 43, 63, 83}));
  ASSERT_FALSE(seg.empty());
  EXPECT_EQ(seg.front().first, 0);
  EXPECT_EQ(seg.back().last, 99);
  for (std::size_t k = 0; k + 1 < seg.size(); ++k) EXPECT_EQ(seg[k].last, seg[k + 1].first);
  // Rule 3 alone rejects frame 67 (segments may be as short as 1 frame) ...
  const std::vector<int> rule3 = boundaries(find_segments(w, 30.0, {.min_seconds = 0.01}));
  EXPECT_EQ(rule3, (std::vector<int>{3, 23, 43, 63, 83}));
  // ... and without rules 3 and 4 it is kept; rule 2 still rejects 33.
  const std::vector<int> loose = boundaries(find_segments(w, 30.0, {.min_rise = 0, .min_seconds = 0.01}));
  EXPECT_EQ(loose, (std::vector<int>{3, 23, 43, 63, 67, 83}));
  // The same W at 120 fps (4x the frames): the minimum length in seconds carries over.
  std::vector<double> w4(400);
  for (std::size_t f = 0; f < w4.size(); ++f) w4[f] = 1 - std::cos(2 * kPi * (static_cast<double>(f) - 12) / 80);
  EXPECT_EQ(boundaries(find_segments(w4, 120.0)), (std::vector<int>{92, 172, 252, 332}));
  // Edge cases.
  EXPECT_TRUE(find_segments(std::vector<double>{}, 30).empty());
  EXPECT_EQ(find_segments(std::vector<double>{1.0}, 30), (std::vector<Segment>{{0, 0}}));
  EXPECT_EQ(find_segments(std::vector<double>(50, 1.0), 30), (std::vector<Segment>{{0, 49}}));
}

TEST(timing_test, segments_of_a_stepping_dance_sit_on_its_beats) {
  const Body b = make_body();
  for (double fps : {30.0, 40.0}) {
    for (double bpm : {100.0, 128.0, 150.0}) {
      const Stepping d{.bpm = bpm, .fps = fps, .first_beat = 3.7 * fps / 30};
      const r::Motion m = make_stepping(b, d);
      const std::vector<double> beats = beat_frames(d, m.frames);
      for (int variant = 0; variant < 2; ++variant) {
        const std::vector<double> gamma = paper_weights(b.skeleton);
        const std::vector<double> w = variant == 0 ? weight_effort_euler(b.skeleton, m, gamma)
                                                   : weight_effort_speed(b.skeleton, m, gamma);
        const std::vector<Segment> seg = find_segments(w, fps);
        const std::vector<int> bounds = boundaries(seg);
        // Against the beat's nearest frame (the "beat frame"): W is a backward difference, so a
        // minimum of speed at beat time t shows at round(t + 1/2), and capture noise moves it by
        // a frame at most.
        double worst = 0;
        for (int v : bounds) {
          double off = 1e300;
          for (double t : beats) off = std::min(off, std::abs(std::round(t) - v));
          worst = std::max(worst, off);
        }
        // Every beat at least min_seconds (0.2 s) from both ends has its boundary.
        std::size_t expected = 0;
        for (double t : beats)
          if (t >= 0.2 * fps - 0.5 && t <= static_cast<double>(m.frames - 1) - 0.2 * fps + 0.5) ++expected;
        std::printf("  %3.0f BPM at %2.0f fps, W %s: %zu segments, %zu boundaries (beats inside: %zu), worst "
                    "|boundary - beat frame| %.0f frames\n",
                    bpm, fps, variant == 0 ? "eq.(1)" : "speed ", seg.size(), bounds.size(), expected, worst);
        EXPECT_LE(worst, 1.0) << bpm << " BPM at " << fps;
        EXPECT_EQ(bounds.size(), expected) << bpm << " BPM at " << fps;
        // Snapped to the true grid: every boundary within one frame of its beat.
        const std::vector<Segment> snapped =
            snap_to_beats(seg, retarget::BeatGrid{bpm, d.first_beat * 30 / fps}, {.fps = fps, .half_beats = false});
        double worst_snapped = 0;
        for (int v : boundaries(snapped)) worst_snapped = std::max(worst_snapped, nearest(beats, v));
        EXPECT_LT(worst_snapped, 1.0);
        EXPECT_EQ(snapped.size(), seg.size());
      }
    }
  }
}

TEST(timing_test, beat_snapping_by_hand) {
  // 120 BPM at 30 fps: a beat is 15 frames, a half beat 7.5; offset 2.3: grid times 2.3, 9.8,
  // 17.3, 24.8, 32.3, 39.8, 47.3, 54.8, 62.3. Tolerance 0.05 s = 1.5 frames.
  //   20 -> nearest grid 17.3 -> candidates 17, 18 -> 18 is 2 frames away: stays 20;
  //   31 -> 32.3 -> 32 (1 frame): moves;
  //   47 -> 47.3 -> 47 is itself within 1 frame of the half beat: stays;
  //   58 -> 54.8 (3.2) or 62.3 (4.3): 54.8 -> 55, 3 frames: stays;
  //   61 -> 62.3 -> 62 (1 frame): moves.
  const std::vector<Segment> seg = segments_from_boundaries(std::vector<int>{20, 31, 47, 58, 61}, 70);
  const retarget::BeatGrid grid{120, 2.3};
  const SnapOptions snap{.fps = 30, .tolerance_seconds = 0.05};
  EXPECT_EQ(boundaries(snap_to_beats(seg, grid, snap)), (std::vector<int>{20, 32, 47, 58, 62}));
  // Whole beats only: 47 -> 47.3 still; 31 -> 32.3 -> 32; 61 -> 62.3 -> 62; 20 -> 17.3 -> 18
  // (2 > 1.5): stays; 58 -> 62.3 -> 62 is 4 away: stays.
  SnapOptions whole = snap;
  whole.half_beats = false;
  EXPECT_EQ(boundaries(snap_to_beats(seg, grid, whole)), (std::vector<int>{20, 32, 47, 58, 62}));
  // Tolerance 0.1 s = 3 frames: 20 -> 18, 58 -> 55 too.
  SnapOptions wide = snap;
  wide.tolerance_seconds = 0.1;
  EXPECT_EQ(boundaries(snap_to_beats(seg, grid, wide)), (std::vector<int>{18, 32, 47, 55, 62}));
  // Two boundaries that land on the same frame merge: 31 -> 32 and 32 stays 32.
  const std::vector<Segment> close = segments_from_boundaries(std::vector<int>{31, 32, 47}, 70);
  EXPECT_EQ(boundaries(snap_to_beats(close, grid, snap)), (std::vector<int>{32, 47}));
  // Fractional beats: 128 BPM at 30 fps is 14.0625 frames; offset 0: beat 3 at 42.1875 ->
  // 42 or 43; from 44 (tolerance 1.5) it goes to 43.
  const std::vector<Segment> frac = segments_from_boundaries(std::vector<int>{44}, 70);
  EXPECT_EQ(boundaries(snap_to_beats(frac, retarget::BeatGrid{128, 0},
                                     {.fps = 30, .tolerance_seconds = 0.05, .half_beats = false})),
            (std::vector<int>{43}));
  // No grid: unchanged.
  EXPECT_EQ(snap_to_beats(seg, retarget::BeatGrid{0, 0}), seg);
}

// ---- the timing filters ----------------------------------------------------------------------

// Finite-difference slope of the warp on each side of t (h = 1e-6 output frames).
double left_slope(const TimeWarp& w, double t) { return (w(t) - w(t - 1e-6)) / 1e-6; }
double right_slope(const TimeWarp& w, double t) { return (w(t + 1e-6) - w(t)) / 1e-6; }

TEST(timing_test, warps_have_fixed_ends_are_monotone_smooth_and_of_the_right_letter) {
  // Lengths 14 (a beat at 128 BPM), 14, 32, 6, 4, 30 frames at 30 fps; letters A B A B A B.
  const std::vector<Segment> seg = segments_from_boundaries(std::vector<int>{14, 28, 60, 66, 70}, 101);
  const TimingParams params;  // 0.067 s = 2.01 frames
  const TimeWarp warp(seg, 30.0, params);
  const std::vector<double> in = warp.input_times();
  ASSERT_EQ(in.size(), 101u);
  // Amounts by hand: D = min(2.01, 0.75 x (slow piece) / 1.5); slow piece = 2L/3 for A, L/3 for B.
  //   A 14: min(2.01, 4.667) = 2.01; B 14: min(2.01, 2.333) = 2.01; A 32: 2.01; B 6: 1.0;
  //   A 4: 1.333; B 30: 2.01 (fixed, not proportional to the length).
  const double expect_amount[6] = {2.01, 2.01, 2.01, 1.0, 4.0 / 3.0, 2.01};
  double worst_jump = 0, min_slope = 1e300, max_slope = 0;
  for (std::size_t k = 0; k < seg.size(); ++k) {
    const Segment& s = seg[k];
    const TimeWarp::Piece& p = warp.pieces()[k];
    const char letter = filter_letter(p.filter);
    EXPECT_EQ(letter, k % 2 == 0 ? 'A' : 'B');
    EXPECT_NEAR(p.amount, expect_amount[k], 1e-12) << k;
    // Ends exact.
    EXPECT_EQ(in[static_cast<std::size_t>(s.first)], static_cast<double>(s.first));
    EXPECT_EQ(in[static_cast<std::size_t>(s.last)], static_cast<double>(s.last));
    // Displacement at the peak (t_p = first + L/3) is +-D: the fixed amount.
    const double tp = s.first + s.length() / 3.0;
    EXPECT_NEAR(warp(tp) - tp, (letter == 'A' ? 1 : -1) * expect_amount[k], 1e-9) << k;
    // Start slope by finite differences: A > 1, B < 1; the first frame after the start is
    // ahead (A) or behind (B).
    const double start = right_slope(warp, s.first);
    EXPECT_TRUE(letter == 'A' ? start > 1 : start < 1) << k << " " << start;
    const double one = in[static_cast<std::size_t>(s.first + 1)] - (s.first + 1);
    EXPECT_TRUE(letter == 'A' ? one > 0 : one < 0) << k;
    std::printf("  segment %zu [%3d,%3d] %c: D %.3f frames, start slope %.3f, end slope %.3f, d(first+1) %+.3f\n",
                k, s.first, s.last, letter, p.amount, start, left_slope(warp, s.last), one);
    // C1 at the boundary and at the peak: finite-difference slopes agree on both sides.
    worst_jump = std::max(worst_jump, std::abs(left_slope(warp, tp) - right_slope(warp, tp)));
    if (k > 0) worst_jump = std::max(worst_jump, std::abs(left_slope(warp, s.first) - right_slope(warp, s.first)));
  }
  // Monotone and C1 everywhere: dense sampling, successive slope estimates close.
  double prev_slope = right_slope(warp, 0);
  double worst_step = 0;
  for (double t = 0.001; t < 100; t += 0.001) {
    const double sl = (warp(t + 0.0005) - warp(t - 0.0005)) / 0.001;
    min_slope = std::min(min_slope, sl);
    max_slope = std::max(max_slope, sl);
    worst_step = std::max(worst_step, std::abs(sl - prev_slope));
    prev_slope = sl;
    EXPECT_GT(warp(t), warp(t - 0.001));
  }
  std::printf("  slopes over the take: %.3f .. %.3f (min_rate %.2f); worst slope jump at boundaries/peaks %.2e, "
              "between samples 1 ms apart %.2e\n",
              min_slope, max_slope, params.min_rate, worst_jump, worst_step);
  EXPECT_GE(min_slope, params.min_rate - 1e-6);
  EXPECT_LT(worst_jump, 1e-4);
  EXPECT_LT(worst_step, 1e-2);
  // The analytic slope agrees with the finite differences.
  for (double t = 0.25; t < 100; t += 0.5)
    EXPECT_NEAR(warp.slope(t), (warp(t + 1e-6) - warp(t - 1e-6)) / 2e-6, 1e-5) << t;

  // Strength: 0 is the identity bit for bit, 2 doubles the amount (where the clamp allows).
  const std::vector<double> zero = timing_warp(seg, 30.0, params, 0.0);
  for (std::size_t f = 0; f < zero.size(); ++f) EXPECT_EQ(zero[f], static_cast<double>(f));
  const TimeWarp twice(seg, 30.0, params, 2.0);
  EXPECT_NEAR(twice.pieces()[2].amount, 4.02, 1e-12);  // A 32: clamp 0.75 x 21.33 / 1.5 = 10.7
  EXPECT_NEAR(twice.pieces()[1].amount, 14.0 / 6.0, 1e-12);  // B 14: clamp L / 6 = 2.333
  // Starting with B.
  TimingParams b_first = params;
  b_first.start_with_b = true;
  const TimeWarp bw(seg, 30.0, b_first);
  EXPECT_EQ(bw.pieces()[0].filter, Filter::kB);
  EXPECT_EQ(bw.pieces()[1].filter, Filter::kA);
  EXPECT_LT(right_slope(bw, 0), 1.0);
}

TEST(timing_test, apply_time_warp_by_hand) {
  r::Motion m;
  m.fps = 30;
  m.resize(3, 1);
  m.rotation(0, 0) = axis_deg(Axis::kX, 0);
  m.rotation(1, 0) = axis_deg(Axis::kX, 30);
  m.rotation(2, 0) = axis_deg(Axis::kX, 90);
  m.root_position(0, 0) = r::Vec3(0, 1, 0);
  m.root_position(1, 0) = r::Vec3(1, 1, 0);
  m.root_position(2, 0) = r::Vec3(3, 1, 2);
  // t = 0.5: halfway from 0 to 30 degrees = 15; t = 1.25: a quarter from 30 to 90 = 45;
  // positions (0.5, 1, 0) and (1.5, 1, 0.5); t = 2 copies frame 2; beyond the end clamps.
  const std::vector<double> times = {0.5, 1.25, 2.0, 5.0};
  const r::Motion out = apply_time_warp(m, times);
  ASSERT_EQ(out.frames, 4u);
  EXPECT_NEAR(angle_between(out.rotation(0, 0), axis_deg(Axis::kX, 15)), 0, 1e-12);
  EXPECT_NEAR(angle_between(out.rotation(1, 0), axis_deg(Axis::kX, 45)), 0, 1e-12);
  EXPECT_NEAR((out.root_position(0, 0) - r::Vec3(0.5, 1, 0)).norm(), 0, 1e-15);
  EXPECT_NEAR((out.root_position(1, 0) - r::Vec3(1.5, 1, 0.5)).norm(), 0, 1e-15);
  EXPECT_EQ(out.rotation(2, 0).coeffs(), m.rotation(2, 0).coeffs());
  EXPECT_EQ(out.rotation(3, 0).coeffs(), m.rotation(2, 0).coeffs());
  EXPECT_EQ(out.fps, 30.0);
}

TEST(timing_test, warped_stepping_dance_keeps_its_boundary_poses) {
  const Body b = make_body();
  const r::Motion m = make_stepping(b, {});
  const std::vector<Segment> seg = find_segments(weight_effort_euler(b.skeleton, m, paper_weights(b.skeleton)), 30);
  const std::vector<double> in = timing_warp(seg, 30.0, TimingParams{});
  const r::Motion out = apply_time_warp(m, in);
  ASSERT_EQ(out.frames, m.frames);
  double worst = 0;
  for (const Segment& s : seg)
    for (std::size_t j = 0; j < m.joints; ++j)
      worst = std::max(worst, angle_between(out.rotation(static_cast<std::size_t>(s.first), j),
                                            m.rotation(static_cast<std::size_t>(s.first), j)));
  std::printf("  %zu segments; worst boundary pose difference %.2e rad\n", seg.size(), worst);
  EXPECT_LE(worst, 1e-9);
  // Strength 0: the motion comes back bit for bit.
  const r::Motion same = apply_time_warp(m, timing_warp(seg, 30.0, TimingParams{}, 0.0));
  EXPECT_EQ(same.rotations.size(), m.rotations.size());
  bool identical = true;
  for (std::size_t i = 0; i < m.rotations.size(); ++i)
    identical = identical && same.rotations[i].coeffs() == m.rotations[i].coeffs() &&
                same.root_positions[i] == m.root_positions[i];
  EXPECT_TRUE(identical);
}

// Issue 16: a held span (an MMD dance's physics-off passage) leaves the segments it overlaps
// unwarped, frame for frame, and the segments away from it warped as without it.
TEST(timing_test, held_timing_leaves_its_segments_unwarped) {
  const Body b = make_body();
  const r::Motion m = make_stepping(b, {});
  const StylePreset happy = *builtin_style("happy");
  StyleReport free_rep;
  (void)apply_style(b.skeleton, m, happy, StyleOptions{}, &free_rep);
  ASSERT_GE(free_rep.segments.size(), 5u);
  const Segment held = free_rep.segments[2];
  StyleOptions o;
  o.held_timing = {{held.first + 1, held.first + 2}};  // inside segment 2 only
  StyleReport rep;
  (void)apply_style(b.skeleton, m, happy, o, &rep);
  ASSERT_EQ(rep.segments, free_rep.segments);
  EXPECT_EQ(rep.held_segments, 1u);
  ASSERT_EQ(rep.warp.size(), m.frames);
  double moved_before = 0, moved_after = 0;
  for (int f = held.first; f <= held.last; ++f) {
    moved_before = std::max(moved_before, std::abs(free_rep.warp[static_cast<std::size_t>(f)] - f));
    moved_after = std::max(moved_after, std::abs(rep.warp[static_cast<std::size_t>(f)] - f));
  }
  EXPECT_GT(moved_before, 0.1);   // without the hold, segment 2 is warped ...
  EXPECT_EQ(moved_after, 0.0);    // ... with it, each frame shows its own instant exactly
  // Two segments away (boundary slopes are shared only with neighbours): the same warp.
  const Segment far = free_rep.segments[4];
  for (int f = far.first; f <= far.last; ++f)
    EXPECT_EQ(rep.warp[static_cast<std::size_t>(f)], free_rep.warp[static_cast<std::size_t>(f)]) << f;
  std::printf("  segment 2 = frames %d-%d: warped by up to %.3f frames free, %.3f held\n", held.first, held.last,
              moved_before, moved_after);
}

// ---- DTW -------------------------------------------------------------------------------------

Eigen::MatrixXd column(std::initializer_list<double> v) {
  Eigen::MatrixXd m(static_cast<Eigen::Index>(v.size()), 1);
  Eigen::Index i = 0;
  for (double x : v) m(i++, 0) = x;
  return m;
}

// The unconstrained DTW by its textbook recursion over a full matrix (a second method): D(i, j) =
// |a_i - b_j| + min(D(i-1, j), D(i, j-1), D(i-1, j-1)), cells outside the band infinite. The band
// as dtw.h states it: |j - i (m-1)/(n-1)| <= band.
double full_matrix_dtw_cost(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double band) {
  const Eigen::Index n = a.rows(), m = b.rows();
  const double slope = static_cast<double>(m - 1) / static_cast<double>(n - 1);
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd d = Eigen::MatrixXd::Constant(n, m, inf);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < m; ++j) {
      if (band >= 0 && std::abs(static_cast<double>(j) - static_cast<double>(i) * slope) > band) continue;
      double best = i == 0 && j == 0 ? 0.0 : inf;
      if (i > 0) best = std::min(best, d(i - 1, j));
      if (j > 0) best = std::min(best, d(i, j - 1));
      if (i > 0 && j > 0) best = std::min(best, d(i - 1, j - 1));
      d(i, j) = best + (a.row(i) - b.row(j)).norm();
    }
  return d(n - 1, m - 1);
}

TEST(timing_test, banded_dtw_equals_the_full_matrix_recursion) {
  // Random 3-feature takes of unequal lengths; dtw stores only the band's cells, the reference
  // the whole matrix. Bands from the narrowest that connects the corners to none at all.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const auto& [n, m] : {std::pair{40, 40}, std::pair{37, 52}, std::pair{60, 31}}) {
    const Eigen::MatrixXd a = Eigen::MatrixXd::NullaryExpr(n, 3, [&] { return u(rng); });
    const Eigen::MatrixXd b = Eigen::MatrixXd::NullaryExpr(m, 3, [&] { return u(rng); });
    const double slope = static_cast<double>(m - 1) / (n - 1);
    for (double band : {-1.0, 2.0, 5.0, 12.5}) {
      const DtwResult r = dtw(a, b, {.band = band});
      // dtw widens a band too narrow to connect the corners (dtw.h); the reference gets the same.
      const double used = band < 0 ? band : std::max(band, 1.0 + std::max(0.0, slope - 1.0));
      EXPECT_NEAR(r.cost, full_matrix_dtw_cost(a, b, used), 1e-12) << n << "x" << m << " band " << band;
      // The path's own cost adds up to the reported one and stays in the band.
      double along = 0;
      for (const auto& [i, j] : r.path) {
        along += (a.row(i) - b.row(j)).norm();
        if (used >= 0) {
          EXPECT_LE(std::abs(j - i * slope), used + 1e-9);
        }
      }
      EXPECT_NEAR(along, r.cost, 1e-9);
    }
  }
}

TEST(timing_test, dtw_by_hand) {
  // b repeats a's first and third samples: the zero-cost path is forced.
  const DtwResult r1 = dtw(column({0, 1, 2, 3}), column({0, 0, 1, 2, 2, 3}));
  const std::vector<std::pair<int, int>> path = {{0, 0}, {0, 1}, {1, 2}, {2, 3}, {2, 4}, {3, 5}};
  EXPECT_EQ(r1.path, path);
  EXPECT_EQ(r1.cost, 0.0);
  EXPECT_EQ(measured_warp(r1.path, 4), (std::vector<double>{0.5, 2, 3.5, 5}));
  // a = 0 5 0, b = 0 0 5: costs by hand: path (0,0) (0,1) (1,2) (2,2): 0 + 0 + 0 + 5 = 5.
  const DtwResult r2 = dtw(column({0, 5, 0}), column({0, 0, 5}));
  EXPECT_EQ(r2.cost, 5.0);
  // With a band of 0 (widened to 1 frame) the same path is still allowed (|j - i| <= 1).
  EXPECT_EQ(dtw(column({0, 5, 0}), column({0, 0, 5}), {.band = 0}).cost, 5.0);
  // A shifted pulse outside the band cannot be matched: a's pulse at 1, b's at 8; band 2.
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(10, 1), b = Eigen::MatrixXd::Zero(10, 1);
  a(1, 0) = 1;
  b(8, 0) = 1;
  EXPECT_EQ(dtw(a, b).cost, 0.0);                // free: aligns the pulses
  EXPECT_EQ(dtw(a, b, {.band = 2}).cost, 2.0);   // banded: each pulse pays once
  // Natural cubic spline through (0, 1, 0): M1 = -3, value at 0.5 = 0.5 + 1.125 / 6 = 0.6875.
  const Eigen::MatrixXd up = upsample_cubic(column({0, 1, 0}), 10);
  ASSERT_EQ(up.rows(), 21);
  EXPECT_NEAR(up(5, 0), 0.6875, 1e-15);
  EXPECT_EQ(up(10, 0), 1.0);
  EXPECT_EQ(up(20, 0), 0.0);
  // A straight line stays straight.
  const Eigen::MatrixXd line = upsample_cubic(column({1, 3, 5, 7}), 4);
  for (Eigen::Index i = 0; i < line.rows(); ++i) EXPECT_NEAR(line(i, 0), 1 + 0.5 * static_cast<double>(i), 1e-12);
}

TEST(timing_test, slope_limited_dtw_by_hand) {
  // The same pair as dtw_by_hand, whose free path opens with a run on a's frame 0. With P = 1 a
  // path from (0, 0) to (3, 5) is one diagonal step (weight 2 on the cell reached) and two of
  // (1, 2) (weight 2 on the cell passed through, 1 on the cell reached), in some order. By hand:
  // H H D = 2 |1 - 0| + 0 + 0 + 0 + 0 = 2; H D H = 2 + 0 + 2 |3 - 2| + 0 = 4; D H H = 2 + 2 + 2 = 6.
  const DtwResult r = dtw(column({0, 1, 2, 3}), column({0, 0, 1, 2, 2, 3}), {.slope_limited = true});
  const std::vector<std::pair<int, int>> path = {{0, 0}, {1, 1}, {1, 2}, {2, 3}, {2, 4}, {3, 5}};
  EXPECT_EQ(r.path, path);
  EXPECT_EQ(r.cost, 2.0);
  // Equal lengths, equal samples: the diagonal, every cell weighted 2.
  const DtwResult same = dtw(column({0, 1, 4}), column({0, 1, 4}), {.slope_limited = true});
  EXPECT_EQ(same.path, (std::vector<std::pair<int, int>>{{0, 0}, {1, 1}, {2, 2}}));
  EXPECT_EQ(same.cost, 0.0);
  // Slopes beyond 2: 2 frames against 5 have no path (one step moves at most 2 frames of b).
  EXPECT_TRUE(dtw(column({0, 1}), column({0, 1, 2, 3, 4}), {.slope_limited = true}).path.empty());
  EXPECT_TRUE(dtw(column({0}), column({0, 1}), {.slope_limited = true}).path.empty());
}

// ---- the real capture ------------------------------------------------------------------------

TEST(timing_test, perfume_segments_warp_and_dtw) {
  ODORU_REAL_FILE(path, "bvh/perfume_A_test.bvh");
  Loaded l;
  ASSERT_TRUE(load_bvh(path, l));
  const r::Motion& m = l.motion;
  ASSERT_EQ(m.frames, 975u);
  const std::vector<EulerOrder> orders = bvh_euler_orders(l.bvh);
  const std::vector<double> w = weight_effort_euler(l.skeleton, m, paper_weights(l.skeleton), orders);
  const std::vector<Segment> seg = find_segments(w, m.fps);
  std::array<double, 3> st{};
  const BodyPart part = choose_part(l.skeleton, m, 0, &st);
  int shortest = 1 << 30, longest = 0;
  double mean_len = 0;
  for (const Segment& s : seg) {
    shortest = std::min(shortest, s.length());
    longest = std::max(longest, s.length());
    mean_len += s.length() / static_cast<double>(seg.size());
  }
  std::printf("  perfume_A_test.bvh at 30 fps, %zu frames: %zu segments, lengths %d..%d frames (mean %.1f); "
              "strongest beat: %s (legs %.3f arms %.3f trunk %.3f)\n",
              m.frames, seg.size(), shortest, longest, mean_len, body_part_name(part), st[0], st[1], st[2]);
  ASSERT_GE(seg.size(), 10u);
  EXPECT_GE(shortest, 6);  // 0.2 s

  const TimeWarp warp(seg, m.fps, TimingParams{});
  const std::vector<double> in = warp.input_times();
  const r::Motion out = apply_time_warp(m, in);
  ASSERT_EQ(out.frames, m.frames);
  double worst_pose = 0;
  for (const Segment& s : seg)
    for (int f : {s.first, s.last})
      for (std::size_t j = 0; j < m.joints; ++j)
        worst_pose = std::max(worst_pose, angle_between(out.rotation(static_cast<std::size_t>(f), j),
                                                        m.rotation(static_cast<std::size_t>(f), j)));

  // DTW of the output against the input on the whole pose (every joint weighs 1), band 0.5 s.
  const std::vector<double> all(m.joints, 1.0);
  const DtwResult align = dtw(pose_features(out, all), pose_features(m, all), {.band = 15});
  ASSERT_FALSE(align.path.empty());
  const std::vector<double> measured = measured_warp(align.path, static_cast<int>(out.frames));
  double worst_boundary = 0, worst_everywhere = 0;
  for (const Segment& s : seg)
    worst_boundary = std::max(worst_boundary, std::abs(measured[static_cast<std::size_t>(s.first)] - s.first));
  for (std::size_t f = 0; f < in.size(); ++f)
    worst_everywhere = std::max(worst_everywhere, std::abs(measured[f] - in[f]));
  // Per segment the measured start slope: the measured displacement over the first part (up to
  // the peak) against the segment's start, positive for A (ahead), negative for B (behind).
  int checked = 0, matched = 0, tiny = 0;
  for (std::size_t k = 0; k < seg.size(); ++k) {
    const TimeWarp::Piece& p = warp.pieces()[k];
    if (p.amount < 1.0) {  // less than a frame of warp: below what DTW on frames can see
      ++tiny;
      continue;
    }
    const int a = seg[k].first;
    const int tp = static_cast<int>(std::lround(p.peak));
    // Slope of the measured warp from the start to the peak: (m(tp) - m(a)) / (tp - a).
    const double slope = (measured[static_cast<std::size_t>(tp)] - measured[static_cast<std::size_t>(a)]) / (tp - a);
    ++checked;
    const bool ok = p.filter == Filter::kA ? slope > 1 : slope < 1;
    matched += ok ? 1 : 0;
    EXPECT_TRUE(ok) << "segment " << k << " [" << seg[k].first << "," << seg[k].last << "] "
                    << filter_letter(p.filter) << ": measured start slope " << slope;
  }
  std::printf("  warp: worst boundary pose change %.2e rad; DTW (band 15 frames): worst |measured - boundary| "
              "%.2f frames, worst |measured - designed| %.2f frames anywhere; start slope sign matches its "
              "letter in %d of %d segments (%d with D < 1 frame not checked)\n",
              worst_pose, worst_boundary, worst_everywhere, matched, checked, tiny);
  // Measured: boundary poses exact (0 rad), DTW 0.50 frames off at the boundaries and 0.59 anywhere
  // from the designed warp; bounds 2x those (float noise for the exact one).
  EXPECT_LE(worst_pose, 1e-9);
  EXPECT_LE(worst_boundary, 1.0);
  EXPECT_LE(worst_everywhere, 1.2);
  EXPECT_EQ(matched, checked);
  EXPECT_GT(checked, static_cast<int>(seg.size()) / 2);
}


// Issue 15: one letter on every segment (TimingPattern::kSame). The same segments as above; by
// hand: D = min(2.01, 0.75 x (slow piece) / 1.5), slow piece 2L/3 for A (clamp L/3), L/3 for B
// (clamp L/6). Where two segments of one letter meet the shared slope is 0 (w' = 1), so the warp
// stays C1 and monotone; boundaries exact. The preset's JSON says "pattern": "same".
TEST(timing_test, one_letter_on_every_segment_by_hand) {
  const std::vector<Segment> seg = segments_from_boundaries(std::vector<int>{14, 28, 60, 66, 70}, 101);
  const double lengths[6] = {14, 14, 32, 6, 4, 30};
  for (bool b : {false, true}) {
    TimingParams params;  // 2.01 frames, peak 1/3
    params.pattern = TimingPattern::kSame;
    params.start_with_b = b;
    EXPECT_STREQ(timing_pattern_name(params), b ? "all B" : "all A");
    const TimeWarp warp(seg, 30.0, params);
    const std::vector<double> in = warp.input_times();
    ASSERT_EQ(in.size(), 101u);
    double worst_jump = 0, min_slope = 1e300;
    for (std::size_t k = 0; k < seg.size(); ++k) {
      const Segment& s = seg[k];
      const TimeWarp::Piece& p = warp.pieces()[k];
      EXPECT_EQ(p.filter, b ? Filter::kB : Filter::kA) << k;
      EXPECT_NEAR(p.amount, std::min(2.01, lengths[k] / (b ? 6.0 : 3.0)), 1e-12) << k;
      EXPECT_EQ(in[static_cast<std::size_t>(s.first)], static_cast<double>(s.first));
      EXPECT_EQ(in[static_cast<std::size_t>(s.last)], static_cast<double>(s.last));
      const double tp = s.first + s.length() / 3.0;
      EXPECT_NEAR(warp(tp) - tp, (b ? -1 : 1) * p.amount, 1e-9) << k;
      // Inside the segment the input is ahead all the way (A) or behind (B).
      for (double t = s.first + 0.25; t < s.last; t += 0.25)
        EXPECT_TRUE(b ? warp(t) < t : warp(t) > t) << k << " " << t;
      if (k > 0) {
        EXPECT_NEAR(left_slope(warp, s.first), 1.0, 1e-3) << k;
        EXPECT_NEAR(right_slope(warp, s.first), 1.0, 1e-3) << k;
        worst_jump = std::max(worst_jump, std::abs(left_slope(warp, s.first) - right_slope(warp, s.first)));
      }
    }
    for (double t = 0.001; t < 100; t += 0.001)
      min_slope = std::min(min_slope, (warp(t + 0.0005) - warp(t - 0.0005)) / 0.001);
    std::printf("  all %c: amounts %.3f %.3f %.3f %.3f %.3f %.3f frames; slowest rate %.3f; worst boundary slope "
                "jump %.2e\n",
                b ? 'B' : 'A', warp.pieces()[0].amount, warp.pieces()[1].amount, warp.pieces()[2].amount,
                warp.pieces()[3].amount, warp.pieces()[4].amount, warp.pieces()[5].amount, min_slope, worst_jump);
    EXPECT_GE(min_slope, params.min_rate - 1e-6);
    EXPECT_LT(worst_jump, 1e-4);
    for (double t = 0.25; t < 100; t += 0.5)
      EXPECT_NEAR(warp.slope(t), (warp(t + 1e-6) - warp(t - 1e-6)) / 2e-6, 1e-5) << t;
  }
  // The preset's JSON: "pattern" read, written only when "same", a wrong value refused.
  const auto same = parse_style(R"({"name": "w", "timing": {"start_with": "B", "pattern": "same"}})");
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same.value().timing.pattern, TimingPattern::kSame);
  EXPECT_TRUE(same.value().timing.start_with_b);
  EXPECT_NE(style_to_json(same.value()).find(R"("pattern": "same")"), std::string::npos);
  const auto alt = parse_style(R"({"name": "w", "timing": {"pattern": "alternating"}})");
  ASSERT_TRUE(alt.ok());
  EXPECT_EQ(alt.value().timing.pattern, TimingPattern::kAlternating);
  EXPECT_EQ(style_to_json(alt.value()).find("pattern"), std::string::npos);
  const auto wrong = parse_style(R"({"name": "w", "timing": {"pattern": "ABBA"}})");
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.error().what.find("pattern"), std::string::npos);
}

}  // namespace
}  // namespace odoru::expressive
