// Issue 15's acceptance measured the way a user meets it: the preset `odoru learn` makes from the
// Bandai Namco walk pair (bn1_walk_normal_001.bvh -> bn1_walk_happy_001.bvh), given to
// `odoru convert --style`, and the VMD it writes played by odoru's MMD runtime (VmdPlayer +
// MmdEvaluator, IK on, as MikuMikuDance plays it) on the default skeleton and on a PMX 2.0 model.
// Against the plain conversion of the normal take and the plain conversion of the happy take,
// measured on the played model (not on the canonical motion learn worked on), by the features of
// learn_walk.h: knee angle at the bends, up-down range, arm extension, spine lean, and the timing
// of the steps (the knee bends' frames). tests/integration/learn_three_test.cc measures the same
// on the VMDs as three.js plays them.
// The learned preset's timing for this pair is A on every segment (learn's step 5b, chosen by a
// whole-body slope-limited DTW; learn_data_test measures it by DTWs of its own): the test asserts
// every posture feature and the step timing of the played VMD closer to happy.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "expressive/learn.h"  // style_to_json
#include "expressive/style.h"
#include "learn_walk.h"

namespace {

namespace fs = std::filesystem;
namespace ex = odoru::expressive;
namespace lw = odoru::test::learn_walk;
using odoru::test::u8;

TEST(LearnVmd, WalkPresetBringsThePlayedNormalTowardsHappy) {
  ODORU_REAL_FILE(normal, lw::kNormal);
  ODORU_REAL_FILE(happy, lw::kHappy);
  const fs::path dir = lw::work_dir("learn-vmd");
  const fs::path preset = dir / "walk_happy.json";
  const odoru::test::ProcessResult l = lw::learn(normal, happy, preset);
  ASSERT_EQ(l.exit_code, 0) << l.output;
  for (const std::string& model : {std::string(), std::string(lw::kMiku)}) {
    if (!model.empty()) {
      ODORU_REAL_FILE(pmx, "mmd/" + model);
    }
    std::vector<std::string> target;
    if (!model.empty()) target = {"--model", u8(odoru::test::shared_data() / "mmd" / model)};
    auto with = [&](std::vector<std::string> a) {
      a.insert(a.end(), target.begin(), target.end());
      return a;
    };
    const odoru::retarget::MmdSkeleton sk = lw::load_model(model);
    const lw::Positions plain = lw::play_in_odoru(lw::convert(with({u8(normal)}), dir / "plain.vmd"), sk);
    const lw::Positions styled =
        lw::play_in_odoru(lw::convert(with({u8(normal), "--style", u8(preset)}), dir / "styled.vmd"), sk);
    const lw::Positions target_take = lw::play_in_odoru(lw::convert(with({u8(happy)}), dir / "happy.vmd"), sk);
    ASSERT_EQ(plain.size(), styled.size());
    std::printf("  on %s (%zu / %zu frames played):\n", model.empty() ? "the default skeleton" : model.c_str(),
                plain.size(), target_take.size());
    lw::expect_closer("odoru", lw::features(plain, sk), lw::features(styled, sk), lw::features(target_take, sk));
    const lw::EventTiming tp = lw::timing_against(plain, target_take, sk);
    const lw::EventTiming ts = lw::timing_against(styled, target_take, sk);
    std::printf("    %-34s plain %8.3f  learned %8.3f frames RMS (%zu / %zu knee bends paired with happy's)\n",
                "timing of the knee bends", tp.residual_frames, ts.residual_frames, tp.pairs, ts.pairs);
    EXPECT_GE(tp.pairs, 10u) << model;
    EXPECT_GE(ts.pairs, 10u) << model;
    EXPECT_LT(ts.residual_frames, tp.residual_frames) << model;
    if (model.empty()) {
      // The measure sees a timing filter: the same preset with a 2-frame A/B warp (B first, the
      // walk's majority letter) moves the bends' timing residual by more than a tenth of a frame.
      const std::vector<std::uint8_t> bytes = odoru::test::slurp(preset);
      auto learned = ex::parse_style(std::string(bytes.begin(), bytes.end()));
      ASSERT_TRUE(learned.ok());
      ex::StylePreset warped = learned.value();
      warped.timing.pattern = ex::TimingPattern::kAlternating;
      warped.timing.start_with_b = true;
      warped.timing.amount_seconds = 2.0 / 30;
      const fs::path warped_path = dir / "walk_warped.json";
      std::ofstream(warped_path, std::ios::binary) << ex::style_to_json(warped);
      const lw::Positions w =
          lw::play_in_odoru(lw::convert(with({u8(normal), "--style", u8(warped_path)}), dir / "warped.vmd"), sk);
      const lw::EventTiming tw = lw::timing_against(w, target_take, sk);
      std::printf("    %-34s with a 2-frame A/B warp added: %.3f frames RMS (%zu bends paired)\n", "",
                  tw.residual_frames, tw.pairs);
      EXPECT_GT(std::abs(tw.residual_frames - tp.residual_frames), 0.1);
    }
  }
  fs::remove_all(dir);
}

}  // namespace
