// End-to-end conversion cost: perfume_A_test.bvh (1300 frames at 40 fps) onto
// sample_model.pmx, from the files' bytes in memory to the VMD's bytes; and the MMD evaluator's
// per-frame cost (FK + inherit + IK) on the result. Files are read into memory once.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "formats/bvh.h"
#include "formats/pmx.h"
#include "formats/vmd.h"
#include "retarget/bone_map.h"
#include "retarget/bvh_source.h"
#include "retarget/mmd_eval.h"
#include "retarget/retarget.h"

#include "tests/bench/bench_data.h"

namespace {

using odoru::bench::data_dir;
using odoru::bench::slurp;

namespace f = odoru::formats;
namespace rt = odoru::retarget;
namespace fs = std::filesystem;



const std::vector<std::uint8_t>& bvh_bytes() {
  static const auto b = slurp(data_dir() / "bvh/perfume_A_test.bvh");
  return b;
}
const std::vector<std::uint8_t>& pmx_bytes() {
  static const auto b = slurp(data_dir() / "mmd/miu200521358__mlib_go__sample_model.pmx");
  return b;
}

std::vector<std::uint8_t> convert() {
  f::Warnings w;
  auto bvh = f::read_bvh(bvh_bytes(), w);
  auto pmx = f::read_pmx(pmx_bytes(), w);
  if (!bvh.ok() || !pmx.ok()) return {};
  const rt::MmdSkeleton model = rt::skeleton_from_pmx(pmx.value());
  rt::BvhSource src = rt::bvh_to_canonical(bvh.value());
  rt::assign_roles(src.skeleton);
  const rt::Motion at30 = rt::resample(src.skeleton, src.motion, 30.0);
  return f::write_vmd(rt::to_vmd(rt::retarget(src.skeleton, at30, model), model));
}

void BM_ConvertPerfumeOntoSampleModel(benchmark::State& state) {
  if (bvh_bytes().empty() || pmx_bytes().empty()) {
    state.SkipWithError("real files absent (set ODORU_DATA)");
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(convert());
}
BENCHMARK(BM_ConvertPerfumeOntoSampleModel)->Unit(benchmark::kMillisecond);

// One frame of FK + inherit + CCD IK (IK on, the model's own loop counts) on the converted
// motion, averaged over all 975 frames.
void BM_EvaluateFrameWithIk(benchmark::State& state) {
  const std::vector<std::uint8_t> vmd_bytes = convert();
  f::Warnings w;
  auto vmd = f::read_vmd(vmd_bytes, w);
  auto pmx = f::read_pmx(pmx_bytes(), w);
  if (!vmd.ok() || !pmx.ok()) {
    state.SkipWithError("conversion failed");
    return;
  }
  const rt::MmdSkeleton model = rt::skeleton_from_pmx(pmx.value());
  const rt::VmdPlayer player(vmd.value(), model);
  const rt::MmdEvaluator eval(model);
  const std::uint32_t frames = player.last_frame() + 1;
  std::vector<rt::BonePose> local;
  std::vector<std::uint8_t> ik;
  rt::WorldPose pose;
  std::uint32_t frame = 0;
  for (auto _ : state) {
    player.sample(frame, local, ik);
    eval.evaluate(local, ik, pose);
    benchmark::DoNotOptimize(pose.position.data());
    frame = (frame + 1) % frames;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EvaluateFrameWithIk)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
