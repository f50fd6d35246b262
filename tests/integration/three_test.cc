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
#include "retarget/key_reduction.h"
#include "retarget/mmd_eval.h"
#include "retarget/retarget.h"
#include "retarget/shell_error.h"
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

// The skips both comparisons share: node, three.js and the real files.
#define ODORU_NEED_THREE_AND_FILES()                                                              \
  const fs::path three = fs::path(ODORU_SOURCE_DIR) / "tests/integration/three";                 \
  {                                                                                              \
    int node_status = 0;                                                                         \
    run("node --version > /dev/null 2>&1", node_status);                                         \
    if (node_status != 0) GTEST_SKIP() << "node is not installed; the three.js comparison is skipped"; \
  }                                                                                              \
  if (!fs::exists(three / "node_modules/three/package.json"))                                    \
    GTEST_SKIP() << "three.js is not installed: run `npm ci` in " << three.string();             \
  ODORU_REAL_FILE(bvh_path, "bvh/perfume_A_test.bvh");                                           \
  ODORU_REAL_FILE(model_path, "mmd/miu200521358__mlib_go__sample_model.pmx")

// Perfume onto the sample model as the CLI converts it (dense keys).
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

TEST(ThreeJs, PlaysOdorusVmdLikeOdorusEvaluator) {
  ODORU_NEED_THREE_AND_FILES();

  // Convert as the CLI does and write the VMD where node can read it.
  const auto [model, result] = convert_perfume(bvh_path, model_path);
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
  const std::string cmd = "node '" + (three / "play.mjs").string() + "' '" + model_path.string() + "' '" +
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

namespace odoru::retarget {
namespace {

// Writes a VMD where node can read it; removed when the holder goes.
struct TempVmd {
  explicit TempVmd(const formats::VmdMotion& m, const std::string& tag)
      : path(std::filesystem::temp_directory_path() /
             ("odoru-three-" + tag + "-" + std::to_string(getpid()) + ".vmd")) {
    const std::vector<std::uint8_t> file = formats::write_vmd(m);
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(file.data()), static_cast<std::streamsize>(file.size()));
  }
  ~TempVmd() { std::filesystem::remove(path); }
  TempVmd(const TempVmd&) = delete;
  TempVmd& operator=(const TempVmd&) = delete;
  std::filesystem::path path;
};

// Every bone's world position and rotation at every frame, as three plays the file.
struct ThreePlay {
  std::vector<int> indices;                // model bone of each column
  std::vector<std::vector<Vec3>> position;  // [frame][column]
  std::vector<std::vector<Quat>> rotation;
};

bool play_in_three(const std::filesystem::path& model, const std::filesystem::path& vmd,
                   std::size_t frames, ThreePlay& out) {
  const std::filesystem::path three =
      std::filesystem::path(ODORU_SOURCE_DIR) / "tests/integration/three";
  std::string cmd = "node '";
  cmd += (three / "play.mjs").string();
  cmd += "' '" + model.string() + "' '" + vmd.string() + "' --frames 0..";
  cmd += std::to_string(frames - 1) + " --float32-time --rotations 2>/dev/null";
  int status = 0;
  const std::string text = run(cmd, status);
  if (status != 0) return false;
  const nlohmann::json played = nlohmann::json::parse(text);
  out.indices = played["indices"].get<std::vector<int>>();
  for (const auto& row : played["positions"]) {
    std::vector<Vec3>& r = out.position.emplace_back();
    for (const auto& p : row) r.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  }
  for (const auto& row : played["rotations"]) {
    std::vector<Quat>& r = out.rotation.emplace_back();
    for (const auto& q : row)
      r.emplace_back(q[3].get<double>(), q[0].get<double>(), q[1].get<double>(), q[2].get<double>());
  }
  return out.position.size() == frames && out.rotation.size() == frames;
}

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
  ThreePlay dense, keys;
  ASSERT_TRUE(play_in_three(model_path, dense_file.path, frames, dense)) << "play.mjs failed";
  ASSERT_TRUE(play_in_three(model_path, reduced_file.path, frames, keys)) << "play.mjs failed";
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
  std::printf("  three.js, reduced vs dense, %zu frames x %zu bones: max %.4f units (%s, frame "
              "%zu), p99 %.4f; bones not driven by IK max %.4f p99 %.4f, IK-driven max %.4f "
              "p99 %.4f\n",
              frames, keys.indices.size(), worst, model.bones[worst_bone].name.c_str(),
              worst_frame, p99(all), *std::max_element(free_err.begin(), free_err.end()),
              p99(free_err), *std::max_element(leg_err.begin(), leg_err.end()), p99(leg_err));
  EXPECT_LE(worst, options.tolerance);
  EXPECT_LE(p99(all), report.p99_error * 1.1);
}

}  // namespace
}  // namespace odoru::retarget
