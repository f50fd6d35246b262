// Issue 15's acceptance measured the way a user meets it: the preset `odoru learn` makes from the
// Bandai Namco walk pair (bn1_walk_normal_001.bvh -> bn1_walk_happy_001.bvh), given to
// `odoru convert --style`, and the VMD it writes played by odoru's MMD runtime (VmdPlayer +
// MmdEvaluator, IK on, as MikuMikuDance plays it) on the default skeleton and on a PMX 2.0 model.
// Against the plain conversion of the normal take and the plain conversion of the happy take,
// measured on the played model (not on the canonical motion learn worked on):
//  * knee angle at the bends (interior angle 足-ひざ-足首 at its minima <= 175 deg, both legs);
//  * up-down range (RMS of 下半身's height about its centred 1 s moving mean, cm);
//  * arm extension (interior angle 腕-ひじ-手首 at its minima <= 175 deg, both arms);
//  * spine lean (tilt of 上半身 -> 首 from vertical, mean, degrees);
//  * timing of the steps: the frames of the knee bends (both legs), each paired with the happy
//    take's nearest once the overall speed ratio is taken out, the least-squares line through
//    the pairs removed (the overall speed and start, which a style never changes), RMS in frames.
//    Not a DTW of the played poses: a walk repeats every step, and DTW on the played bones
//    slipped by a step or half of one depending on its band (residuals of 0.6 to 8 frames for
//    bands of 12 to 30 frames, plain and learned alike), which measures the band, not the style.
// The learned preset has no timing for this pair (learn_data_test shows why: the happy walk's
// timing inside a step is the normal's, and the knee's measured warp takes the whole body further
// from happy): the test asserts the learned VMD keeps the plain conversion's step timing within a
// tenth of a frame, and every posture feature closer to happy.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "child_process.h"
#include "odoru_bin.h"
#include "expressive/knee_filter.h"
#include "expressive/learn.h"  // style_to_json
#include "expressive/style.h"
#include "formats/pmd.h"
#include "formats/pmx.h"
#include "formats/vmd.h"
#include "retarget/mmd_eval.h"
#include "retarget/mmd_skeleton.h"
#include "test_data.h"

namespace {

namespace fs = std::filesystem;
namespace f = odoru::formats;
namespace rt = odoru::retarget;
namespace ex = odoru::expressive;
using odoru::test::u8;

constexpr double kCmPerUnit = 8.0;  // MMD: 1 unit = 8 cm
constexpr double kDeg = 180.0 / 3.14159265358979323846;

using odoru::test::odoru_bin;

rt::MmdSkeleton load(const std::string& file) {
  if (file.empty()) return rt::default_skeleton();
  const auto bytes = odoru::test::slurp(odoru::test::shared_data() / "mmd" / file);
  f::Warnings w;
  if (f::looks_like_pmd(bytes)) return rt::skeleton_from_pmd(f::read_pmd(bytes, w).value());
  return rt::skeleton_from_pmx(f::read_pmx(bytes, w).value());
}

// A VMD played frame by frame: world positions and effective local rotations per bone.
struct Played {
  std::vector<rt::WorldPose> world;
  std::vector<std::vector<rt::Quat>> local;
};
Played play(const f::VmdMotion& vmd, const rt::MmdSkeleton& model) {
  const rt::VmdPlayer player(vmd, model);
  const rt::MmdEvaluator eval(model);
  Played out;
  std::vector<rt::BonePose> local;
  std::vector<std::uint8_t> ik;
  for (std::uint32_t fr = 0; fr <= player.last_frame(); ++fr) {
    player.sample(fr, local, ik);
    rt::WorldPose w;
    eval.evaluate(local, ik, w);
    out.world.push_back(w);
    out.local.push_back(eval.last_local_rotations());
  }
  return out;
}

double interior_deg(const rt::Vec3& a, const rt::Vec3& joint, const rt::Vec3& b) {
  const rt::Vec3 u = a - joint, v = b - joint;
  return std::atan2(u.cross(v).norm(), u.dot(v)) * kDeg;
}

double mean_at_bends(const std::vector<double>& angle) {
  double sum = 0;
  int n = 0;
  for (std::size_t fr : ex::find_extrema(angle, 5.0).minima)
    if (angle[fr] <= 175) sum += angle[fr], ++n;
  return n ? sum / n : 180;
}

struct Features {
  double knee_deg = 0, up_down_cm = 0, elbow_deg = 0, lean_deg = 0;
};

Features features(const Played& p, const rt::MmdSkeleton& m) {
  Features out;
  auto chain_mean = [&](const char* a, const char* b, const char* c) {
    double sum = 0;
    for (const char* lr : {"左", "右"}) {
      const int ia = m.find(std::string(lr) + a), ib = m.find(std::string(lr) + b), ic = m.find(std::string(lr) + c);
      EXPECT_TRUE(ia >= 0 && ib >= 0 && ic >= 0) << lr << b;
      if (ia < 0 || ib < 0 || ic < 0) return 0.0;
      std::vector<double> angle;
      for (const rt::WorldPose& w : p.world) angle.push_back(interior_deg(w.position[ia], w.position[ib], w.position[ic]));
      sum += mean_at_bends(angle) / 2;
    }
    return sum;
  };
  out.knee_deg = chain_mean("足", "ひざ", "足首");
  out.elbow_deg = chain_mean("腕", "ひじ", "手首");
  const int hips = m.find("下半身"), upper = m.find("上半身"), neck = m.find("首");
  EXPECT_TRUE(hips >= 0 && upper >= 0 && neck >= 0);
  if (hips < 0 || upper < 0 || neck < 0) return out;
  const int n = static_cast<int>(p.world.size());
  double sq = 0;
  for (int fr = 0; fr < n; ++fr) {
    double mean = 0;
    int c = 0;
    for (int k = std::max(0, fr - 15); k <= std::min(n - 1, fr + 15); ++k, ++c) mean += p.world[k].position[hips].y();
    sq += std::pow(p.world[fr].position[hips].y() - mean / c, 2);
  }
  out.up_down_cm = std::sqrt(sq / n) * kCmPerUnit;
  for (const rt::WorldPose& w : p.world) {
    const rt::Vec3 d = w.position[neck] - w.position[upper];
    out.lean_deg += std::atan2(std::hypot(d.x(), d.z()), d.y()) * kDeg / n;
  }
  return out;
}

// Timing as the steps' events: the frames of every knee bend (minimum of the interior angle
// 足-ひざ-足首 at or below 175 deg, refined by a parabola through its neighbours), both legs.
// Against the happy take: each event paired with happy's nearest after the overall speed ratio
// (the takes' durations) is taken out, the least-squares line through the pairs removed (what is
// left of the overall speed and the start), RMS in frames. A style's timing filter moves these
// events inside their segments; the overall tempo it keeps.
std::vector<double> bend_times(const Played& p, const rt::MmdSkeleton& m, const char* lr) {
  const int ia = m.find(std::string(lr) + "足"), ib = m.find(std::string(lr) + "ひざ"),
            ic = m.find(std::string(lr) + "足首");
  std::vector<double> angle, out;
  if (ia < 0 || ib < 0 || ic < 0) return out;
  for (const rt::WorldPose& w : p.world) angle.push_back(interior_deg(w.position[ia], w.position[ib], w.position[ic]));
  for (std::size_t fr : ex::find_extrema(angle, 5.0).minima) {
    if (angle[fr] > 175 || fr == 0 || fr + 1 == angle.size()) continue;  // the take's ends are no bends
    double t = static_cast<double>(fr);
    if (fr > 0 && fr + 1 < angle.size()) {
      const double den = angle[fr - 1] - 2 * angle[fr] + angle[fr + 1];
      if (den > 0) t += std::clamp(0.5 * (angle[fr - 1] - angle[fr + 1]) / den, -0.5, 0.5);
    }
    out.push_back(t);
  }
  return out;
}

struct EventTiming {
  double residual_frames = 0;
  std::size_t pairs = 0;
};
EventTiming timing_against(const Played& a, const Played& b, const rt::MmdSkeleton& m) {
  const double ratio = static_cast<double>(b.world.size() - 1) / static_cast<double>(a.world.size() - 1);
  std::vector<std::pair<double, double>> pairs;
  for (const char* lr : {"左", "右"}) {
    const std::vector<double> ta = bend_times(a, m, lr), tb = bend_times(b, m, lr);
    for (double t : ta) {
      double best = 1e300, at = 0;
      for (double u : tb)
        if (std::abs(u - t * ratio) < best) best = std::abs(u - t * ratio), at = u;
      if (best < 5) pairs.push_back({t, at});  // within a third of a step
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

fs::path work_dir() {
  const fs::path dir = fs::temp_directory_path() / ("odoru-learn-vmd-" + std::to_string(odoru::test::process_id()));
  fs::create_directories(dir);
  return dir;
}

f::VmdMotion run_convert(const std::vector<std::string>& args, const fs::path& out) {
  std::vector<std::string> a = {"convert"};
  a.insert(a.end(), args.begin(), args.end());
  a.insert(a.end(), {"-o", u8(out), "--force"});
  const odoru::test::ProcessResult r = odoru::test::run_program(odoru_bin(), a, {{"LC_ALL", "C.UTF-8"}});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  f::Warnings w;
  auto m = f::read_vmd(odoru::test::slurp(out), w);
  EXPECT_TRUE(m.ok()) << u8(out);
  return m.ok() ? m.value() : f::VmdMotion{};
}

TEST(LearnVmd, WalkPresetBringsThePlayedNormalTowardsHappy) {
  ODORU_REAL_FILE(normal, "bvh/bn1_walk_normal_001.bvh");
  ODORU_REAL_FILE(happy, "bvh/bn1_walk_happy_001.bvh");
  const fs::path dir = work_dir();
  const fs::path preset = dir / "walk_happy.json";
  const odoru::test::ProcessResult l = odoru::test::run_program(
      odoru_bin(), {"learn", u8(normal), u8(happy), "-o", u8(preset), "--force"}, {{"LC_ALL", "C.UTF-8"}});
  ASSERT_EQ(l.exit_code, 0) << l.output;
  for (const std::string& model : {std::string(), std::string("MMD-Blender__blender_mmd_tools__hatsune_miku.pmx")}) {
    if (!model.empty()) {
      ODORU_REAL_FILE(pmx, "mmd/" + model);
    }
    std::vector<std::string> target;
    if (!model.empty()) target = {"--model", u8(odoru::test::shared_data() / "mmd" / model)};
    auto with = [&](std::vector<std::string> a) {
      a.insert(a.end(), target.begin(), target.end());
      return a;
    };
    const rt::MmdSkeleton sk = load(model);
    const Played plain = play(run_convert(with({u8(normal)}), dir / "plain.vmd"), sk);
    const Played styled = play(run_convert(with({u8(normal), "--style", u8(preset)}), dir / "styled.vmd"), sk);
    const Played target_take = play(run_convert(with({u8(happy)}), dir / "happy.vmd"), sk);
    ASSERT_EQ(plain.world.size(), styled.world.size());
    const Features fp = features(plain, sk), fs_ = features(styled, sk), fh = features(target_take, sk);
    std::printf("  on %s (%zu / %zu frames played):\n", model.empty() ? "the default skeleton" : model.c_str(),
                plain.world.size(), target_take.world.size());
    struct Row {
      const char* name;
      double Features::*field;
    };
    for (const Row& row : {Row{"knee angle at bends (deg)", &Features::knee_deg},
                           Row{"up-down RMS (cm)", &Features::up_down_cm},
                           Row{"elbow angle at bends (deg)", &Features::elbow_deg},
                           Row{"spine lean (deg)", &Features::lean_deg}}) {
      const double before = std::abs(fp.*(row.field) - fh.*(row.field));
      const double after = std::abs(fs_.*(row.field) - fh.*(row.field));
      std::printf("    %-28s plain %8.3f  learned %8.3f  happy %8.3f   |gap| %.3f -> %.3f\n", row.name, fp.*(row.field),
                  fs_.*(row.field), fh.*(row.field), before, after);
      EXPECT_LT(after, before) << row.name << " on " << model;
    }
    const EventTiming tp = timing_against(plain, target_take, sk), ts = timing_against(styled, target_take, sk);
    std::printf("    %-28s plain %8.3f  learned %8.3f frames RMS (%zu / %zu knee bends paired with happy's; the "
                "preset has no timing)\n",
                "timing of the knee bends", tp.residual_frames, ts.residual_frames, tp.pairs, ts.pairs);
    EXPECT_GE(tp.pairs, 10u) << model;
    EXPECT_EQ(ts.pairs, tp.pairs) << model;
    EXPECT_NEAR(ts.residual_frames, tp.residual_frames, 0.1) << model;
    if (model.empty()) {
      // The measure sees a timing filter: the same preset with a 2-frame A/B warp (B first, the
      // walk's majority letter) moves the bends' timing residual by more than a tenth of a frame.
      const std::vector<std::uint8_t> bytes = odoru::test::slurp(preset);
      auto learned = ex::parse_style(std::string(bytes.begin(), bytes.end()));
      ASSERT_TRUE(learned.ok());
      ex::StylePreset warped = learned.value();
      warped.timing.amount_seconds = 2.0 / 30;
      const fs::path warped_path = dir / "walk_warped.json";
      std::ofstream(warped_path, std::ios::binary) << ex::style_to_json(warped);
      const Played w = play(run_convert(with({u8(normal), "--style", u8(warped_path)}), dir / "warped.vmd"), sk);
      const EventTiming tw = timing_against(w, target_take, sk);
      std::printf("    %-28s with a 2-frame A/B warp added: %.3f frames RMS (%zu bends paired)\n", "", tw.residual_frames,
                  tw.pairs);
      EXPECT_GT(std::abs(tw.residual_frames - tp.residual_frames), 0.1);
    }
  }
  fs::remove_all(dir);
}

}  // namespace
