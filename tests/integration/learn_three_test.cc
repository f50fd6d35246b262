// Issue 15's acceptance on a second MMD runtime: the preset `odoru learn` makes from the Bandai
// Namco walk pair, given to `odoru convert --style` onto MMD-Blender's hatsune_miku.pmx (PMX 2.0),
// and the VMD it writes played by three.js r171 (MMDLoader + MMDAnimationHelper with CCDIKSolver
// and GrantSolver, tests/integration/three/play.mjs, in node). Against the plain conversion of
// the normal take and the plain conversion of the happy take, the posture features of
// tests/cli/learn_walk.h (knee angle at the bends, up-down range, elbow angle at the bends, spine
// lean) are taken from three's bone world positions, printed beside the same features of the
// same files played by odoru's runtime, and every gap to happy must shrink in three as well.
// The step timing (knee bends' frames) is printed for both runtimes; the preset's timing for this
// pair (A on every segment, tests/expressive/learn_data_test.cc) must bring the steps closer to
// happy's in three too.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "learn_walk.h"
#include "three_play.h"

namespace {

namespace fs = std::filesystem;
namespace lw = odoru::test::learn_walk;
namespace three = odoru::test::three;
using odoru::test::u8;

// three's play of `vmd` on `model`, frames 0..frames-1, as positions per model bone: the bones the
// features read (the others stay at the origin; fewer bones, less JSON for node to write).
lw::Positions play_in_three(const fs::path& model_path, const odoru::retarget::MmdSkeleton& model, const fs::path& vmd,
                            std::size_t frames) {
  std::string bones = "下半身,上半身,首";
  for (const char* lr : {"左", "右"})
    for (const char* b : {"足", "ひざ", "足首", "腕", "ひじ", "手首"}) bones += std::string(",") + lr + b;
  three::Play p;
  EXPECT_TRUE(three::play(model_path, vmd, frames, p, "--bones " + bones)) << "node play.mjs on " << u8(vmd);
  lw::Positions out(p.position.size(),
                    std::vector<odoru::retarget::Vec3>(model.bones.size(), odoru::retarget::Vec3::Zero()));
  for (std::size_t fr = 0; fr < p.position.size(); ++fr)
    for (std::size_t c = 0; c < p.indices.size(); ++c)
      out[fr][static_cast<std::size_t>(p.indices[c])] = p.position[fr][c];
  return out;
}

TEST(LearnThree, WalkPresetBringsTheNormalTowardsHappyAsThreePlaysIt) {
  ODORU_NEED_THREE();
  ODORU_REAL_FILE(normal, lw::kNormal);
  ODORU_REAL_FILE(happy, lw::kHappy);
  ODORU_REAL_FILE(model_path, std::string("mmd/") + lw::kMiku);
  const fs::path dir = lw::work_dir("learn-three");
  const fs::path preset = dir / "walk_happy.json";
  const odoru::test::ProcessResult l = lw::learn(normal, happy, preset);
  ASSERT_EQ(l.exit_code, 0) << l.output;
  const odoru::retarget::MmdSkeleton sk = lw::load_model(lw::kMiku);
  struct Take {
    const char* name;
    std::vector<std::string> args;
    lw::Positions odoru, three;
  };
  Take takes[] = {{"plain", {u8(normal)}, {}, {}},
                  {"learned", {u8(normal), "--style", u8(preset)}, {}, {}},
                  {"happy", {u8(happy)}, {}, {}}};
  for (Take& t : takes) {
    t.args.insert(t.args.end(), {"--model", u8(model_path)});
    const fs::path vmd = dir / (std::string(t.name) + ".vmd");
    t.odoru = lw::play_in_odoru(lw::convert(t.args, vmd), sk);
    ASSERT_GT(t.odoru.size(), 100u) << t.name;
    t.three = play_in_three(model_path, sk, vmd, t.odoru.size());
    ASSERT_EQ(t.three.size(), t.odoru.size()) << t.name;
  }
  const Take &plain = takes[0], &learned = takes[1], &target = takes[2];
  std::printf("  on %s (%zu / %zu frames played), each feature as odoru's runtime and three.js play the files:\n",
              lw::kMiku, plain.odoru.size(), target.odoru.size());
  const lw::Features po = lw::features(plain.odoru, sk), lo = lw::features(learned.odoru, sk),
                     ho = lw::features(target.odoru, sk);
  const lw::Features pt = lw::features(plain.three, sk), lt = lw::features(learned.three, sk),
                     ht = lw::features(target.three, sk);
  lw::expect_closer("odoru", po, lo, ho);
  lw::expect_closer("three", pt, lt, ht);
  // And the two runtimes play the same files alike: every feature within 0.05 (deg or cm; three
  // keeps key values in float32 and solves IK with its own CCD).
  for (const lw::FeatureRow& row : lw::kFeatureRows)
    for (const auto& [o, t] : {std::pair{po, pt}, std::pair{lo, lt}, std::pair{ho, ht}})
      EXPECT_NEAR(t.*(row.field), o.*(row.field), 0.05) << row.name;
  const lw::EventTiming tpo = lw::timing_against(plain.odoru, target.odoru, sk),
                        tlo = lw::timing_against(learned.odoru, target.odoru, sk);
  const lw::EventTiming tpt = lw::timing_against(plain.three, target.three, sk),
                        tlt = lw::timing_against(learned.three, target.three, sk);
  std::printf(
      "    timing of the knee bends (frames RMS against happy's): odoru plain %.3f learned %.3f (%zu / %zu "
      "paired); three plain %.3f learned %.3f (%zu / %zu)\n",
      tpo.residual_frames, tlo.residual_frames, tpo.pairs, tlo.pairs, tpt.residual_frames, tlt.residual_frames,
      tpt.pairs, tlt.pairs);
  EXPECT_GE(tpt.pairs, 10u);
  EXPECT_GE(tlt.pairs, 10u);
  EXPECT_LT(tlt.residual_frames, tpt.residual_frames);
  fs::remove_all(dir);
}

}  // namespace
