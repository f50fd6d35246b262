// The VMD odoru writes, played by an independent MMD runtime: three.js r171's MMDLoader +
// MMDAnimationHelper (tests/integration/three/play.mjs, in node), against odoru's own evaluator.
// Skips with a message when node or the npm packages are absent (`npm ci` in
// tests/integration/three), fails with it under CI=true; .ci/deps and .ci/test install them.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "formats/bvh.h"
#include "formats/pmx.h"
#include "formats/vmd.h"
#include "retarget/bone_map.h"
#include "retarget/bvh_source.h"
#include "retarget/key_reduction.h"
#include "retarget/mmd_eval.h"
#include "retarget/retarget.h"
#include "retarget/shell_error.h"
#include "test_data.h"
#include "three_play.h"

namespace odoru::retarget {
namespace {

namespace f = odoru::formats;
namespace fs = std::filesystem;
namespace three = odoru::test::three;
using three::run;

// Bones whose pose the leg IK decides: IK links and targets, what hangs from them, and what
// inherits from them (足D ...).
std::set<int> ik_driven(const MmdSkeleton& s) {
  std::set<int> driven;
  for (const MmdBone& b : s.bones) {
    if (!b.ik) continue;
    driven.insert(b.ik->target);
    for (const IkLink& l : b.ik->links) driven.insert(l.bone);
  }
  for (bool grew = true; grew;) {
    grew = false;
    for (std::size_t i = 0; i < s.bones.size(); ++i) {
      const MmdBone& b = s.bones[i];
      const bool from = (b.parent >= 0 && driven.count(b.parent)) ||
                        (b.inherit_parent >= 0 && driven.count(b.inherit_parent));
      if (from && driven.insert(static_cast<int>(i)).second) grew = true;
    }
  }
  return driven;
}

double p99(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(0.99 * static_cast<double>(v.size() - 1))];
}

// The skips both comparisons share: node, three.js and the real files (failures under CI=true).
#define ODORU_NEED_THREE_AND_FILES()                                           \
  ODORU_NEED_THREE();                                                          \
  [[maybe_unused]] const fs::path three_dir = three::dir();                    \
  ODORU_REAL_FILE(bvh_path, "bvh/perfume_A_test.bvh");                         \
  ODORU_REAL_FILE(model_path, "mmd/miu200521358__mlib_go__sample_model.pmx")

// A capture onto the sample model as the CLI converts it (dense keys).
struct PerfumeOnSample {
  MmdSkeleton model;
  RetargetResult result;
};
PerfumeOnSample convert_perfume(const fs::path& bvh_path, const fs::path& model_path) {
  PerfumeOnSample c;
  f::Warnings w;
  auto bvh = f::read_bvh(odoru::test::slurp(bvh_path), w);
  EXPECT_TRUE(bvh.ok());
  BvhSource src = bvh_to_canonical(bvh.value());
  assign_roles(src.skeleton);
  const Motion at30 = resample(src.skeleton, src.motion, 30.0);
  auto pmx = f::read_pmx(odoru::test::slurp(model_path), w);
  EXPECT_TRUE(pmx.ok());
  c.model = skeleton_from_pmx(pmx.value());
  c.result = retarget(src.skeleton, at30, c.model);
  return c;
}

// Perfume A, and the Bandai Namco walk (bones along local X: aligned on a frame of its motion,
// issue 11), played by three.js against odoru's evaluator.
class ThreeJsPlays : public ::testing::TestWithParam<const char*> {};

TEST_P(ThreeJsPlays, OdorusVmdLikeOdorusEvaluator) {
  ODORU_NEED_THREE_AND_FILES();
  ODORU_REAL_FILE(capture, std::string("bvh/") + GetParam());

  // Convert as the CLI does and write the VMD where node can read it.
  const auto [model, result] = convert_perfume(capture, model_path);
  const std::vector<std::uint8_t> file = f::write_vmd(to_vmd(result, model));
  const fs::path vmd_path = fs::temp_directory_path() / ("odoru-three-" + std::to_string(getpid()) + ".vmd");
  {
    std::ofstream out(vmd_path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(file.data()), static_cast<std::streamsize>(file.size()));
  }

  // Every 5th frame; three's CCD converged with 2000 iterations (its default loop count leaves
  // 0.01-0.1 unit residuals), times rounded to float32 as three stores its key times (keys one
  // frame apart otherwise read the previous key).
  std::string frames;
  std::vector<std::size_t> frame_list;
  for (std::size_t fr = 0; fr < result.track.frames; fr += 5) {
    if (!frames.empty()) frames += ',';
    frames += std::to_string(fr);
    frame_list.push_back(fr);
  }
  const std::string cmd = "node '" + (three_dir / "play.mjs").string() + "' '" + model_path.string() + "' '" +
                          vmd_path.string() + "' --frames " + frames +
                          " --ik-iterations 2000 --float32-time 2>/dev/null";
  int status = 0;
  const std::string out = run(cmd, status);
  fs::remove(vmd_path);
  ASSERT_EQ(status, 0) << "play.mjs failed";
  const nlohmann::json played = nlohmann::json::parse(out);
  const auto& indices = played["indices"];
  const auto& positions = played["positions"];
  ASSERT_EQ(positions.size(), frame_list.size());

  f::Warnings w;
  auto vmd = f::read_vmd(file, w);
  ASSERT_TRUE(vmd.ok());
  const VmdPlayer player(vmd.value(), model);
  const MmdEvaluator eval(model);
  EvalOptions converged;
  converged.ik_loop_scale = 50;  // 40 loops x 50 = three's 2000
  const std::set<int> driven = ik_driven(model);
  std::vector<double> free_err, leg_err;
  std::vector<BonePose> local;
  std::vector<std::uint8_t> ik;
  WorldPose pose;
  for (std::size_t k = 0; k < frame_list.size(); ++k) {
    player.sample(static_cast<double>(frame_list[k]), local, ik);
    eval.evaluate(local, ik, pose, converged);
    for (std::size_t i = 0; i < indices.size(); ++i) {
      const int b = indices[i].get<int>();
      const auto& p = positions[k][i];
      const Vec3 theirs(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
      const double d = (theirs - pose.position[b]).norm();
      (driven.count(b) ? leg_err : free_err).push_back(d);
    }
  }
  const double free_p99 = p99(free_err), leg_p99 = p99(leg_err);
  std::printf("  %zu frames x %zu bones: bones not driven by IK p99 %.3e units (max %.3e), "
              "IK-driven p99 %.3e units (max %.3e)\n",
              frame_list.size(), indices.size(), free_p99,
              *std::max_element(free_err.begin(), free_err.end()), leg_p99,
              *std::max_element(leg_err.begin(), leg_err.end()));
  // 2x what is measured: not IK-driven p99 2.03e-5 max 4.07e-4, IK-driven p99 8.9e-6 max 1.07e-4.
  EXPECT_LE(free_p99, 4e-5);
  EXPECT_LE(*std::max_element(free_err.begin(), free_err.end()), 8e-4);
  // The Bandai walk (39 frames): IK-driven p99 2.77e-5 units (2.2 micrometres), max 3.13e-5;
  // bound 2x as for Perfume.
  const bool bandai = std::string(GetParam()).find("bn1_") != std::string::npos;
  EXPECT_LE(leg_p99, bandai ? 5.6e-5 : 2e-5);
  EXPECT_LE(*std::max_element(leg_err.begin(), leg_err.end()), 2.2e-4);
}

INSTANTIATE_TEST_SUITE_P(RealFiles, ThreeJsPlays, ::testing::Values("perfume_A_test.bvh", "bn1_walk_normal_001.bvh"),
                         [](const auto& p) {
                           return std::string(p.param).find("perfume") != std::string::npos ? std::string("perfume_A")
                                                                                             : std::string("bandai_walk");
                         });

using three::TempVmd;

// The reduced VMD (beat-grid keys with fitted curves, the default tolerance), played by three,
// against the dense VMD played by three: the shell error of shell_error.h (six points at
// +-shell_distance along each bone's axes) on every bone at every frame, key times as float32.
// IK runs with the model's own loop counts, as MMD (and odoru's measure) plays it: a converged
// CCD (--ik-iterations 2000) starts both motions' legs from their keyed link rotations and ends
// them on different swivels (0.25 units apart at the knee on this capture), which is not how
// the file plays in MMD. This measures with another runtime's Bézier solver, IK and grants.
TEST(ThreeJs, PlaysTheReducedVmdLikeTheDenseWithinTheTolerance) {
  ODORU_NEED_THREE_AND_FILES();

  const auto [model, result] = convert_perfume(bvh_path, model_path);
  // The grid: 128 BPM from frame 0 (as key_reduction_accept assumes; the grid only moves keys).
  ReductionOptions options;
  options.grid = BeatGrid{128, 0};
  ReductionReport report;
  const f::VmdMotion reduced = reduce_keys(result, model, options, report);
  const std::size_t frames = result.track.frames;
  ASSERT_GT(frames, 0u);

  const TempVmd dense_file(to_vmd(result, model), "dense");
  const TempVmd reduced_file(reduced, "reduced");
  three::Play dense, keys;
  ASSERT_TRUE(three::play(model_path, dense_file.path, frames, dense)) << "play.mjs failed";
  ASSERT_TRUE(three::play(model_path, reduced_file.path, frames, keys)) << "play.mjs failed";
  ASSERT_EQ(dense.indices, keys.indices);

  const std::set<int> driven = ik_driven(model);
  std::vector<double> free_err, leg_err, all;
  double worst = 0;
  std::size_t worst_frame = 0;
  int worst_bone = -1;
  for (std::size_t fr = 0; fr < frames; ++fr) {
    for (std::size_t i = 0; i < keys.indices.size(); ++i) {
      const int b = keys.indices[i];
      const double d = shell_distance(model, b);
      const Vec3 dp = dense.position[fr][i] - keys.position[fr][i];
      double e = 0;
      for (int k = 0; k < 3; ++k) {
        const Vec3 c = d * (axis_column(dense.rotation[fr][i].normalized(), k) -
                            axis_column(keys.rotation[fr][i].normalized(), k));
        e = std::max({e, (dp + c).norm(), (dp - c).norm()});
      }
      (driven.count(b) ? leg_err : free_err).push_back(e);
      all.push_back(e);
      if (e > worst) {
        worst = e;
        worst_frame = fr;
        worst_bone = b;
      }
    }
  }
  ASSERT_GE(worst_bone, 0);
  std::printf("  odoru's report: keys %zu -> %zu, max %.4f units (%s, frame %u), p99 %.4f "
              "(tolerance %.3f)\n",
              report.keys_before, report.keys_after, report.max_error, report.worst_bone.c_str(),
              report.worst_frame, report.p99_error, options.tolerance);
  std::printf("  three.js, reduced vs dense, %zu frames x %zu bones: max %.5f units (%s, frame "
              "%zu), p99 %.5f; bones not driven by IK max %.4f p99 %.4f, IK-driven max %.4f "
              "p99 %.4f\n",
              frames, keys.indices.size(), worst, model.bones[worst_bone].name.c_str(),
              worst_frame, p99(all), *std::max_element(free_err.begin(), free_err.end()),
              p99(free_err), *std::max_element(leg_err.begin(), leg_err.end()), p99(leg_err));
  // Measured: three's max 0.03503 (右中指先, frame 851) against odoru's 0.03500, p99 0.02870
  // against 0.0287. The tolerance is the product's promise, which odoru's own report keeps
  // (key_reduction_accept); three plays with its own Bézier solver (it stops about 0.1 % of a
  // step early) and float32 times, so its max may pass the tolerance by that much: 3 % allowed,
  // as in key_reduction_accept (kThreeMaxMargin, from 0.03549 measured there). Three's p99 within
  // 1e-4 of the report's (about 3x the largest difference seen on the five reductions three
  // re-measures), its max within 1e-3 (2x the largest, 5e-4 on Perfume at its estimated tempo).
  EXPECT_LE(worst, options.tolerance * 1.03);
  EXPECT_NEAR(p99(all), report.p99_error, 1e-4);
  EXPECT_NEAR(worst, report.max_error, 1e-3);
}

}  // namespace
}  // namespace odoru::retarget
