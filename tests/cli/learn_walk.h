// Issue 15's acceptance measured the way a user meets it, shared by the test that plays the
// written VMDs in odoru's MMD runtime (tests/cli/learn_vmd_accept_test.cc) and the one that plays
// them in three.js's (tests/integration/learn_three_test.cc):
//  * the CLI steps: `odoru learn` on the Bandai Namco walk pair (bn1_walk_normal_001.bvh ->
//    bn1_walk_happy_001.bvh) and `odoru convert` of a take, with or without `--style`;
//  * the features of a played dance, from its bones' world positions per frame whichever runtime
//    computed them:
//    - knee angle at the bends: interior angle 足-ひざ-足首 at its minima <= 175 deg, both legs;
//    - up-down range: RMS of 下半身's height about its centred 1 s moving mean, cm;
//    - arm extension: interior angle 腕-ひじ-手首 at its minima <= 175 deg, both arms;
//    - spine lean: tilt of 上半身 -> 首 from vertical, mean, degrees;
//    - timing of the steps: the frames of the knee bends (both legs) against the other take's
//      (tests/step_events.h), RMS in frames. Not a DTW of the played poses: a walk repeats every
//      step, and DTW on the played bones slipped by a step or half of one depending on its band
//      (residuals of 0.6 to 8 frames for bands of 12 to 30 frames, plain and learned alike),
//      which measures the band, not the style.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "child_process.h"
#include "expressive/knee_filter.h"  // find_extrema
#include "formats/pmd.h"
#include "formats/pmx.h"
#include "formats/vmd.h"
#include "odoru_bin.h"
#include "retarget/mmd_eval.h"
#include "retarget/mmd_skeleton.h"
#include "step_events.h"
#include "test_data.h"

namespace odoru::test::learn_walk {

namespace fs = std::filesystem;

inline constexpr const char* kNormal = "bvh/bn1_walk_normal_001.bvh";
inline constexpr const char* kHappy = "bvh/bn1_walk_happy_001.bvh";
inline constexpr const char* kMiku = "MMD-Blender__blender_mmd_tools__hatsune_miku.pmx";  // PMX 2.0
inline constexpr double kCmPerUnit = 8.0;                                                 // MMD: 1 unit = 8 cm
inline constexpr double kDeg = 180.0 / 3.14159265358979323846;

// Bone world positions of a played VMD: [frame][model bone], MMD units.
using Positions = std::vector<std::vector<retarget::Vec3>>;

// The model a file of ../shared/data/mmd names; "" is odoru's built-in default skeleton.
inline retarget::MmdSkeleton load_model(const std::string& file) {
  if (file.empty()) return retarget::default_skeleton();
  const auto bytes = slurp(shared_data() / "mmd" / file);
  formats::Warnings w;
  if (formats::looks_like_pmd(bytes)) return retarget::skeleton_from_pmd(formats::read_pmd(bytes, w).value());
  return retarget::skeleton_from_pmx(formats::read_pmx(bytes, w).value());
}

// A folder of this process's own in the temp folder.
inline fs::path work_dir(const std::string& tag) {
  const fs::path dir = fs::temp_directory_path() / ("odoru-" + tag + "-" + std::to_string(process_id()));
  fs::create_directories(dir);
  return dir;
}

// `odoru learn normal happy -o preset`; the process's result (exit code and output).
inline ProcessResult learn(const fs::path& normal, const fs::path& happy, const fs::path& preset) {
  return run_program(odoru_bin(), {"learn", u8(normal), u8(happy), "-o", u8(preset), "--force"},
                     {{"LC_ALL", "C.UTF-8"}});
}

// `odoru convert args... -o out`, the VMD it wrote read back (empty on failure, which it flags).
inline formats::VmdMotion convert(const std::vector<std::string>& args, const fs::path& out) {
  std::vector<std::string> a = {"convert"};
  a.insert(a.end(), args.begin(), args.end());
  a.insert(a.end(), {"-o", u8(out), "--force"});
  const ProcessResult r = run_program(odoru_bin(), a, {{"LC_ALL", "C.UTF-8"}});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  formats::Warnings w;
  auto m = formats::read_vmd(slurp(out), w);
  EXPECT_TRUE(m.ok()) << u8(out);
  return m.ok() ? m.value() : formats::VmdMotion{};
}

// The VMD played by odoru's MMD runtime (VmdPlayer + MmdEvaluator, IK on), frames 0..last key.
inline Positions play_in_odoru(const formats::VmdMotion& vmd, const retarget::MmdSkeleton& model) {
  const retarget::VmdPlayer player(vmd, model);
  const retarget::MmdEvaluator eval(model);
  Positions out;
  std::vector<retarget::BonePose> local;
  std::vector<std::uint8_t> ik;
  for (std::uint32_t fr = 0; fr <= player.last_frame(); ++fr) {
    player.sample(fr, local, ik);
    retarget::WorldPose w;
    eval.evaluate(local, ik, w);
    out.push_back(w.position);
  }
  return out;
}

inline double interior_deg(const retarget::Vec3& a, const retarget::Vec3& joint, const retarget::Vec3& b) {
  const retarget::Vec3 u = a - joint, v = b - joint;
  return std::atan2(u.cross(v).norm(), u.dot(v)) * kDeg;
}

// The interior angle a-b-c per frame, for the side `lr` ("左" / "右"); empty when a bone is missing.
inline std::vector<double> chain_angle(const Positions& p, const retarget::MmdSkeleton& m, const std::string& lr,
                                       const char* a, const char* b, const char* c) {
  const int ia = m.find(lr + a), ib = m.find(lr + b), ic = m.find(lr + c);
  std::vector<double> angle;
  if (ia < 0 || ib < 0 || ic < 0) return angle;
  for (const auto& w : p) angle.push_back(interior_deg(w[ia], w[ib], w[ic]));
  return angle;
}

inline double mean_at_bends(const std::vector<double>& angle) {
  double sum = 0;
  int n = 0;
  for (std::size_t fr : expressive::find_extrema(angle, 5.0).minima)
    if (angle[fr] <= 175) sum += angle[fr], ++n;
  return n ? sum / n : 180;
}

struct Features {
  double knee_deg = 0, up_down_cm = 0, elbow_deg = 0, lean_deg = 0;
};

inline Features features(const Positions& p, const retarget::MmdSkeleton& m) {
  Features out;
  auto both_sides = [&](const char* a, const char* b, const char* c) {
    double sum = 0;
    for (const char* lr : {"左", "右"}) {
      const std::vector<double> angle = chain_angle(p, m, lr, a, b, c);
      EXPECT_FALSE(angle.empty()) << lr << b;
      sum += mean_at_bends(angle) / 2;
    }
    return sum;
  };
  out.knee_deg = both_sides("足", "ひざ", "足首");
  out.elbow_deg = both_sides("腕", "ひじ", "手首");
  const int hips = m.find("下半身"), upper = m.find("上半身"), neck = m.find("首");
  EXPECT_TRUE(hips >= 0 && upper >= 0 && neck >= 0);
  if (hips < 0 || upper < 0 || neck < 0) return out;
  const int n = static_cast<int>(p.size());
  double sq = 0;
  for (int fr = 0; fr < n; ++fr) {
    double mean = 0;
    int c = 0;
    for (int k = std::max(0, fr - 15); k <= std::min(n - 1, fr + 15); ++k, ++c) mean += p[k][hips].y();
    sq += std::pow(p[fr][hips].y() - mean / c, 2);
  }
  out.up_down_cm = std::sqrt(sq / n) * kCmPerUnit;
  for (const auto& w : p) {
    const retarget::Vec3 d = w[neck] - w[upper];
    out.lean_deg += std::atan2(std::hypot(d.x(), d.z()), d.y()) * kDeg / n;
  }
  return out;
}

// The posture features, for printing and comparing row by row.
struct FeatureRow {
  const char* name;
  double Features::*field;
};
inline constexpr FeatureRow kFeatureRows[] = {{"knee angle at bends (deg)", &Features::knee_deg},
                                              {"up-down RMS (cm)", &Features::up_down_cm},
                                              {"elbow angle at bends (deg)", &Features::elbow_deg},
                                              {"spine lean (deg)", &Features::lean_deg}};

// Prints each posture feature of the plain conversion, the learned one and the happy take's, as
// `runtime` played them, and expects every gap to happy to shrink.
inline void expect_closer(const char* runtime, const Features& plain, const Features& learned, const Features& happy) {
  for (const FeatureRow& row : kFeatureRows) {
    const double before = std::abs(plain.*(row.field) - happy.*(row.field));
    const double after = std::abs(learned.*(row.field) - happy.*(row.field));
    std::printf("    %-6s %-27s plain %8.3f  learned %8.3f  happy %8.3f   |gap| %.3f -> %.3f\n", runtime, row.name,
                plain.*(row.field), learned.*(row.field), happy.*(row.field), before, after);
    EXPECT_LT(after, before) << row.name << " played by " << runtime;
  }
}

using step_events::EventTiming;

// The step timing of `a` against `b` (step_events.h) from the played knees 足-ひざ-足首.
inline EventTiming timing_against(const Positions& a, const Positions& b, const retarget::MmdSkeleton& m) {
  auto knees = [&](const Positions& p) {
    return std::array<std::vector<double>, 2>{chain_angle(p, m, "左", "足", "ひざ", "足首"),
                                              chain_angle(p, m, "右", "足", "ひざ", "足首")};
  };
  return step_events::timing_against(knees(a), knees(b));
}

}  // namespace odoru::test::learn_walk
