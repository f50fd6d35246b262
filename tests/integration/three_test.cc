// The VMD odoru writes, played by an independent MMD runtime: three.js r171's MMDLoader +
// MMDAnimationHelper (tests/integration/three/play.mjs, in node), against odoru's own evaluator.
// Skips with a message when node or the npm packages are absent (`npm ci` in
// tests/integration/three); .ci/test installs them.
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
#include "retarget/mmd_eval.h"
#include "retarget/retarget.h"
#include "test_data.h"

namespace odoru::retarget {
namespace {

namespace f = odoru::formats;
namespace fs = std::filesystem;

std::string run(const std::string& cmd, int& status) {
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[65536];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int s = pclose(p);
  status = WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  return out;
}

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

TEST(ThreeJs, PlaysOdorusVmdLikeOdorusEvaluator) {
  const fs::path three = fs::path(ODORU_SOURCE_DIR) / "tests/integration/three";
  int status = 0;
  run("node --version > /dev/null 2>&1", status);
  if (status != 0) GTEST_SKIP() << "node is not installed; the three.js comparison is skipped";
  if (!fs::exists(three / "node_modules/three/package.json"))
    GTEST_SKIP() << "three.js is not installed: run `npm ci` in " << three.string();
  ODORU_REAL_FILE(bvh_path, "bvh/perfume_A_test.bvh");
  ODORU_REAL_FILE(model_path, "mmd/miu200521358__mlib_go__sample_model.pmx");

  // Convert as the CLI does and write the VMD where node can read it.
  f::Warnings w;
  auto bvh = f::read_bvh(odoru::test::slurp(bvh_path), w);
  ASSERT_TRUE(bvh.ok());
  BvhSource src = bvh_to_canonical(bvh.value());
  assign_roles(src.skeleton);
  const Motion at30 = resample(src.skeleton, src.motion, 30.0);
  auto pmx = f::read_pmx(odoru::test::slurp(model_path), w);
  ASSERT_TRUE(pmx.ok());
  const MmdSkeleton model = skeleton_from_pmx(pmx.value());
  const RetargetResult result = retarget(src.skeleton, at30, model);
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
    frames += (frames.empty() ? "" : ",") + std::to_string(fr);
    frame_list.push_back(fr);
  }
  const std::string cmd = "node '" + (three / "play.mjs").string() + "' '" + model_path.string() + "' '" +
                          vmd_path.string() + "' --frames " + frames +
                          " --ik-iterations 2000 --float32-time 2>/dev/null";
  const std::string out = run(cmd, status);
  fs::remove(vmd_path);
  ASSERT_EQ(status, 0) << "play.mjs failed";
  const nlohmann::json played = nlohmann::json::parse(out);
  const auto& indices = played["indices"];
  const auto& positions = played["positions"];
  ASSERT_EQ(positions.size(), frame_list.size());

  auto vmd = f::read_vmd(file, w);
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
  std::printf("  %zu frames x %zu bones: bones not driven by IK p99 %.5f units (max %.5f), "
              "IK-driven p99 %.5f units (max %.5f)\n",
              frame_list.size(), indices.size(), free_p99,
              *std::max_element(free_err.begin(), free_err.end()), leg_p99,
              *std::max_element(leg_err.begin(), leg_err.end()));
  EXPECT_LE(free_p99, 0.01);
  EXPECT_LE(leg_p99, 0.05);
}

}  // namespace
}  // namespace odoru::retarget
