// Tempo estimation: synthetic dances made here at known tempos and first beats, and the project's
// own sample (samples/dance.bvh, 120 BPM). The Perfume capture is not here: its song's tempo is
// not stated with the data, and a check that the estimate is finite and in range held by
// construction (it passed at 114.85 BPM while other tests take Perfume as 128).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "expressive/tempo.h"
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

// ---- a small humanoid and the dances it does ----------------------------------------------

using odoru::test::Body;
using odoru::test::make_body;

enum class Style {
  kBounce,      // knees bend on every beat, arms swing and hips sway over two beats
  kPureBounce,  // knees only: the hardest case for the octave (the speed stops twice a beat)
  kStep,        // step-touch: the legs bend in turn, one a beat; arms swing over two beats
  kArms,        // upper body only: arms swing over two beats, the chest pulses on the beat
};

struct Dance {
  double bpm = 120;
  double fps = 30;
  double seconds = 25;
  double first_beat = 3.7;  // frame of the first beat (fractional)
  Style style = Style::kBounce;
  unsigned seed = 1;
  double wander = 0;  // beats: slow timing wander of the dancer against the metronome
  double still = 0;   // seconds standing still (after a T-pose frame 0) before the dance starts
};

r::Quat euler(double x_deg, double y_deg, double z_deg) {
  return r::Quat(Eigen::AngleAxisd(y_deg * kDeg, r::Vec3::UnitY()) *
                 Eigen::AngleAxisd(x_deg * kDeg, r::Vec3::UnitX()) *
                 Eigen::AngleAxisd(z_deg * kDeg, r::Vec3::UnitZ()));
}

r::Motion make_dance(const Body& b, const Dance& d) {
  r::Motion m;
  m.fps = d.fps;
  const auto frames = static_cast<std::size_t>(d.seconds * d.fps);
  m.resize(frames, b.skeleton.joints.size());
  std::mt19937 rng(d.seed);
  std::normal_distribution<double> noise(0.0, 0.6);  // degrees per angle per frame
  std::normal_distribution<double> jitter(0.0, 0.002);  // metres of hips position
  const double beat_frames = 60 * d.fps / d.bpm;  // 1800 / bpm at 30 fps: rarely whole
  std::uniform_real_distribution<double> phase(0, 2 * kPi);
  const double p1 = phase(rng), p2 = phase(rng), p3 = phase(rng);
  for (std::size_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f) / d.fps;  // seconds
    const double late = d.wander * (0.5 * std::sin(2 * kPi * t / 3.1 + p1) + 0.3 * std::sin(2 * kPi * t / 5.3 + p2) +
                                    0.2 * std::sin(2 * kPi * t / 8.9 + p3));
    const double u = (static_cast<double>(f) - d.first_beat) / beat_frames - late;  // beats
    // Slow variation of the movement's size (dancers are not metronomes): +-12 %.
    const double size = 1 + 0.12 * std::sin(2 * kPi * u / 7.3 + 0.4);
    // The dance fades in over half a second after `still` seconds of standing.
    const double env = d.still > 0 ? std::clamp((t - d.still) / 0.5, 0.0, 1.0) : 1.0;
    const double down = env * (0.5 + 0.5 * std::cos(2 * kPi * u));  // 1 on each beat: knees most bent
    const double swing = env * std::cos(kPi * u);                  // two-beat period, ends on beats
    auto n = [&] { return noise(rng); };
    auto set = [&](int j, double x, double y, double z) {
      const double nz = n(), ny = n(), nx = n();  // gcc's order (a call's argument order is unspecified)
      m.rotation(f, static_cast<std::size_t>(j)) = euler(x + nx, y + ny, z + nz);
    };
    const bool arms = d.style != Style::kPureBounce;
    double knee[2], drop;
    if (d.style == Style::kArms) {
      knee[0] = knee[1] = 10;
      drop = 0;
    } else if (d.style == Style::kStep) {
      // Left knee bends on even beats, right on odd ones: each leg repeats over two beats.
      const double left = 0.5 + 0.5 * std::cos(kPi * u);
      const double l = env * std::pow(left, 2), rr = env * std::pow(1 - left, 2);
      knee[0] = size * (8 + 40 * l);
      knee[1] = size * (8 + 40 * rr);
      drop = 0.05 * size * (l + rr);
    } else {
      knee[0] = knee[1] = size * (10 + 30 * down);
      drop = 0.06 * size * down;
    }
    // One draw per declarator (a call's argument order is unspecified; gcc's order, kept).
    const double jz = jitter(rng), jy = jitter(rng), jx = jitter(rng);
    m.root_position(f, static_cast<std::size_t>(b.hips)) =
        r::Vec3((arms ? 0.03 * swing * size : 0) + jx, 0.95 - drop + jy, jz);
    set(b.hips, 0, arms ? 10 * swing * size : 0, 0);
    set(b.spine, 5 * down * size, 0, arms ? -3 * swing : 0);
    set(b.chest, 3 * down, 0, 0);
    set(b.neck, -4 * down, 0, 0);
    set(b.head, 0, 0, 0);
    for (int s = 0; s < 2; ++s) {
      const double side = s == 0 ? 1.0 : -1.0;
      set(b.upper_leg[s], -knee[s] / 2, 0, 0);
      set(b.lower_leg[s], knee[s], 0, 0);
      set(b.foot[s], -knee[s] / 2, 0, 0);
      if (arms) {
        // Arms down from the T-pose, swinging forward and back in opposition.
        set(b.upper_arm[s], side * 30 * swing * size, 0, -side * 65);
        set(b.lower_arm[s], 0, side * (25 + 15 * down), 0);
        set(b.hand[s], 0, 0, -side * 8 * swing);
      } else {
        set(b.upper_arm[s], 0, 0, -side * 65);
        set(b.lower_arm[s], 0, side * 20, 0);
        set(b.hand[s], 0, 0, 0);
      }
    }
    if (d.still > 0 && f == 0) {
      // A calibration T-pose, as capture files often start with.
      for (std::size_t j = 0; j < m.joints; ++j) m.rotation(f, j) = r::Quat::Identity();
      m.root_position(f, static_cast<std::size_t>(b.hips)) = r::Vec3(0, 0.95, 0);
    }
  }
  r::make_sign_continuous(m);
  return m;
}

// Distance of two frames on a circle of `period` frames.
double phase_error(double a, double b, double period) {
  const double d = std::fmod(std::abs(a - b), period);
  return std::min(d, period - d);
}

struct Timed {
  TempoEstimate estimate;
  double milliseconds;
};

Timed run(const r::Skeleton& s, const r::Motion& m, double min_bpm = 60, double max_bpm = 200) {
  const auto t0 = std::chrono::steady_clock::now();
  Timed out{estimate_tempo(s, m, min_bpm, max_bpm), 0};
  out.milliseconds =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

// The acceptance: within +-1 BPM (so no octave error), the first beat within 2 frames.
void expect_dance(const Dance& d, const char* label, bool print = true) {
  const Body b = make_body();
  const r::Motion m = make_dance(b, d);
  const Timed got = run(b.skeleton, m);
  const TempoEstimate& e = got.estimate;
  const double period = 60 * d.fps / d.bpm;
  const double off = phase_error(e.beat_offset, d.first_beat, period);
  if (print)
    std::printf("  %-11s %5.1f BPM at %3.0f fps, %4zu frames: %8.3f BPM, confidence %.2f, first beat "
                "%6.2f (true %5.2f, off %.2f frames), %.1f ms\n",
                label, d.bpm, d.fps, m.frames, e.bpm, e.confidence, e.beat_offset, d.first_beat, off,
                got.milliseconds);
  EXPECT_NEAR(e.bpm, d.bpm, 1.0) << label << " at " << d.bpm << " BPM, seed " << d.seed;
  EXPECT_LE(off, 2.0) << label << " at " << d.bpm << " BPM, seed " << d.seed;
  EXPECT_GT(e.confidence, 0.0) << label << " at " << d.bpm << " BPM";
  EXPECT_LE(e.confidence, 1.0) << label << " at " << d.bpm << " BPM";
}

// The tempos; at 30 fps 128 and 175 BPM have fractional beats (14.0625 and 10.29 frames)
// and the first beat sits between frames (3.7) for all of them.
constexpr double kTempos[] = {90, 120, 128, 150, 175};

TEST(tempo_test, bounce_at_five_tempos) {
  for (double bpm : kTempos) expect_dance({.bpm = bpm, .seed = 11}, "bounce");
}

TEST(tempo_test, pure_bounce_at_five_tempos) {
  // Its speed stops twice a beat (bottom and top): the Weight Effort alone would say 2 x BPM.
  for (double bpm : kTempos)
    expect_dance({.bpm = bpm, .style = Style::kPureBounce, .seed = 12}, "pure bounce");
}

TEST(tempo_test, step_touch_at_five_tempos) {
  // Each leg repeats over two beats: a pose period alone would say BPM / 2.
  for (double bpm : kTempos) expect_dance({.bpm = bpm, .style = Style::kStep, .seed = 13}, "step-touch");
}

TEST(tempo_test, upper_body_at_five_tempos) {
  // No bounce: hips and hands sway over two beats, arms swing, the chest pulses on the beat.
  for (double bpm : kTempos) expect_dance({.bpm = bpm, .style = Style::kArms, .seed = 14}, "upper body");
}

TEST(tempo_test, still_start_t_pose_and_timing_wander) {
  // As captures are: a T-pose at frame 0, 3 s standing, then a dancer who drifts around the beat
  // by up to 0.03 beat.
  for (double bpm : kTempos) {
    expect_dance({.bpm = bpm, .style = Style::kBounce, .seed = 15, .wander = 0.03, .still = 3}, "bounce");
    expect_dance({.bpm = bpm, .style = Style::kStep, .seed = 16, .wander = 0.03, .still = 3}, "step-touch");
  }
}

TEST(tempo_test, at_forty_fps) {
  // Perfume's rate: 128 BPM is 18.75 frames a beat; 1300 frames is a Perfume-length take.
  expect_dance({.bpm = 128, .fps = 40, .seconds = 32.5, .first_beat = 11.2, .seed = 17}, "bounce");
  expect_dance({.bpm = 175, .fps = 40, .first_beat = 5.5, .style = Style::kStep, .seed = 18}, "step-touch");
}

TEST(tempo_test, at_120_fps) {
  // Averaged down to 60 fps inside; the offset comes back in the input's frames.
  expect_dance({.bpm = 128, .fps = 120, .seconds = 20, .first_beat = 31.4, .seed = 19}, "bounce");
  expect_dance({.bpm = 150, .fps = 120, .seconds = 20, .first_beat = 7.9, .style = Style::kArms, .seed = 20},
               "upper body");
}

TEST(tempo_test, sweep_over_the_whole_range) {
  // Every 5.3 BPM from 61 to 199, four styles, three seeds: no octave error anywhere.
  int runs = 0;
  for (Style style : {Style::kBounce, Style::kPureBounce, Style::kStep, Style::kArms})
    for (double bpm = 61; bpm <= 200; bpm += 5.3)
      for (unsigned seed = 1; seed <= 3; ++seed, ++runs)
        expect_dance({.bpm = bpm, .seconds = 20, .first_beat = 1.7 * seed, .style = style, .seed = 100 + seed},
                     "sweep", false);
  std::printf("  %d dances\n", runs);
}

TEST(tempo_test, skeleton_without_roles) {
  // Unmapped names: every joint weighs 1 and nothing is mirrored.
  Body b = make_body();
  const r::Motion m = make_dance(b, {.bpm = 128, .seed = 21});
  for (r::Joint& j : b.skeleton.joints) j.role = r::Role::kNone;
  const TempoEstimate e = estimate_tempo(b.skeleton, m);
  std::printf("  no roles, 128 BPM: %.3f BPM, confidence %.2f\n", e.bpm, e.confidence);
  EXPECT_NEAR(e.bpm, 128, 1.0);
}

TEST(tempo_test, respects_the_range) {
  const Body b = make_body();
  const r::Motion m = make_dance(b, {.bpm = 175, .seed = 22});
  // 175 is outside: the half (87.5) is the pulse left in range.
  const TempoEstimate e = estimate_tempo(b.skeleton, m, 60, 150);
  std::printf("  175 BPM dance, range 60-150: %.3f BPM, confidence %.2f\n", e.bpm, e.confidence);
  EXPECT_GE(e.bpm, 60);
  EXPECT_LE(e.bpm, 150);
  EXPECT_NEAR(e.bpm, 87.5, 1.0);
}

TEST(tempo_test, nothing_to_estimate) {
  const Body b = make_body();
  const r::Motion dance = make_dance(b, {.bpm = 120, .seconds = 10, .seed = 23});
  // Bad ranges.
  EXPECT_EQ(estimate_tempo(b.skeleton, dance, 0, 200).bpm, 0);
  EXPECT_EQ(estimate_tempo(b.skeleton, dance, 150, 150).bpm, 0);
  EXPECT_EQ(estimate_tempo(b.skeleton, dance, 200, 60).bpm, 0);
  // Shorter than two beats at 60 BPM (+ 1 frame): 60 frames at 30 fps.
  r::Motion short_take = dance;
  short_take.frames = 60;
  short_take.rotations.resize(60 * short_take.joints);
  short_take.root_positions.resize(60 * short_take.joints);
  EXPECT_EQ(estimate_tempo(b.skeleton, short_take).bpm, 0);
  short_take = dance;
  short_take.frames = 61;
  short_take.rotations.resize(61 * short_take.joints);
  short_take.root_positions.resize(61 * short_take.joints);
  EXPECT_GT(estimate_tempo(b.skeleton, short_take).bpm, 0);
  // A statue.
  r::Motion still;
  still.resize(300, b.skeleton.joints.size());
  const TempoEstimate e = estimate_tempo(b.skeleton, still);
  EXPECT_EQ(e.bpm, 0);
  EXPECT_EQ(e.confidence, 0);
  // No skeleton.
  EXPECT_EQ(estimate_tempo(r::Skeleton{}, dance).bpm, 0);
}

TEST(tempo_test, noise_has_low_confidence) {
  // Standing with capture jitter only: some number in range, but the confidence says so.
  const Body b = make_body();
  r::Motion m;
  m.fps = 30;
  m.resize(750, b.skeleton.joints.size());
  std::mt19937 rng(24);
  std::normal_distribution<double> deg(0.0, 1.0), metres(0.0, 0.003);
  for (std::size_t f = 0; f < m.frames; ++f) {
    // One draw per declarator (a call's argument order is unspecified; gcc's order, kept).
    for (std::size_t j = 0; j < m.joints; ++j) {
      const double c = deg(rng), b2 = deg(rng), a = deg(rng);
      m.rotation(f, j) = euler(a, b2, c);
    }
    const double mz = metres(rng), my = metres(rng), mx = metres(rng);
    m.root_position(f, 0) = r::Vec3(mx, 0.95 + my, mz);
  }
  r::make_sign_continuous(m);
  const TempoEstimate e = estimate_tempo(b.skeleton, m);
  std::printf("  noise: %.3f BPM, confidence %.3f\n", e.bpm, e.confidence);
  EXPECT_TRUE(e.bpm == 0 || (e.bpm >= 60 && e.bpm <= 200));
  EXPECT_LT(e.confidence, 0.1);
}

// ---- files, converted as a user's conversion does -------------------------------------------

using Loaded = odoru::test::Take30;  // 30 fps
Loaded load_bvh(const std::filesystem::path& p) { return odoru::test::load_take_30fps(p); }

TEST(tempo_test, own_sample_dance_at_120_bpm) {
  const auto path = odoru::test::source_dir() / "samples" / "dance.bvh";
  ASSERT_TRUE(std::filesystem::exists(path)) << path.string();
  const Loaded l = load_bvh(path);
  ASSERT_GT(l.motion.frames, 0u);
  const Timed got = run(l.skeleton, l.motion);
  const TempoEstimate& e = got.estimate;
  // make_samples.cc: 120 BPM, knees most bent on each beat from frame 0 (40 fps source, 8 beats;
  // 15 frames a beat at 30 fps).
  std::printf("  samples/dance.bvh (%zu frames at 30 fps): %.3f BPM, confidence %.2f, first beat "
              "%.2f (knees most bent at 0 mod 15), %.1f ms\n",
              l.motion.frames, e.bpm, e.confidence, e.beat_offset, got.milliseconds);
  // Only 8 beats long: the peak is broad, so +-2 BPM.
  EXPECT_NEAR(e.bpm, 120.0, 2.0);
  EXPECT_LE(phase_error(e.beat_offset, 0.0, 15.0), 2.0);
}

// The trust rule on a take made at one tempo but only 8 beats long: its first 2 s are too short
// for any estimate (nothing to contradict the whole), its second half confirms 120 BPM, so the
// grid is trusted and the keys go on it (README's first command converts this file).
TEST(tempo_test, short_take_trusted_when_no_half_contradicts_it) {
  const Loaded l = load_bvh(odoru::test::source_dir() / "samples" / "dance.bvh");
  ASSERT_GT(l.motion.frames, 0u);
  const TempoTrust t = check_tempo(l.skeleton, l.motion);
  std::printf("  samples/dance.bvh halves: %.2f and %.2f BPM, whole %.2f at confidence %.2f\n", t.first_half.bpm,
              t.second_half.bpm, t.whole.bpm, t.whole.confidence);
  EXPECT_NEAR(t.whole.bpm, 120.0, 2.0);
  EXPECT_NEAR(t.second_half.bpm, 120.0, 2.4);  // within the rule's 2 % of the whole
  EXPECT_TRUE(t.halves_agree);
  EXPECT_TRUE(t.trusted);
  // The same take with its second half replaced by the first played twice as fast would
  // contradict it; here it is enough that a motion whose halves both say nothing is not trusted.
  retarget::Motion still = l.motion;
  for (std::size_t f = 0; f < still.frames; ++f)
    for (std::size_t j = 0; j < still.joints; ++j) {
      still.rotation(f, j) = l.motion.rotation(0, j);
      still.root_position(f, j) = l.motion.root_position(0, j);
    }
  EXPECT_FALSE(check_tempo(l.skeleton, still).trusted);
}

}  // namespace
}  // namespace odoru::expressive
