// The stages of `odoru convert perfume_A_test.bvh --model hatsune_miku.pmx --style happy` (beat
// keys), each timed alone on the inputs the stage before made (computed once, outside the
// timing), the way cli/convert.cc chains them (issue 14):
//   read      the file loaded and parsed (BVH), canonical skeleton, roles, the calibration T-pose
//             held, resampled 40 -> 30 fps
//   tempo     the motion's tempo checked (whole and halves: the style's beat, the keys' grid)
//   style     the Happy filter (expressive::apply_style)
//   retarget  onto the model (retarget::retarget) and the dense VMD (to_vmd)
//   reduce    key reduction with its shell measurements (the filter's segment boundaries forced)
//   write     the reduced VMD's bytes (formats::write_vmd)
// Retarget and reduce run at 1 and 2 threads (the argument), their outputs the same.
// Perfume x1: 1,300 frames at 40 fps, 975 at 30. Figures in ms; without ../shared/data (or
// $ODORU_DATA) every benchmark reports an error and runs nothing.
#include <benchmark/benchmark.h>

#include <optional>
#include <vector>

#include "expressive/style.h"
#include "expressive/tempo.h"
#include "formats/file_io.h"
#include "formats/vmd.h"
#include "retarget/canonical.h"
#include "retarget/key_reduction.h"
#include "retarget/retarget.h"

#include "tests/bench/bench_data.h"
#include "tests/bench/bench_takes.h"

namespace {

namespace ex = odoru::expressive;
namespace f = odoru::formats;
namespace rt = odoru::retarget;
using odoru::bench::data_dir;

std::filesystem::path bvh_path() { return data_dir() / "bvh/perfume_A_test.bvh"; }

// The read stage as convert runs it. Empty when the file is absent or does not read.
std::optional<odoru::bench::Take30> read_take() {
  auto bytes = f::load_file(bvh_path());
  if (!bytes.ok()) return std::nullopt;
  f::Warnings w;
  auto bvh = f::read_bvh(bytes.value(), w);
  if (!bvh.ok()) return std::nullopt;
  odoru::bench::Take30 t{std::move(bvh.value()), {}, {}};
  t.source = rt::bvh_to_canonical(t.bvh);
  rt::assign_roles(t.source.skeleton);
  const rt::CalibrationFrames cal = rt::find_calibration_frames(t.source.skeleton, t.source.motion);
  if (cal.count > 0) rt::hold_first_dance_frame(t.source.motion, cal.count);
  t.at30 = rt::resample(t.source.skeleton, t.source.motion, 30.0);
  return t;
}

// Every stage's output, once.
struct Pipeline {
  odoru::bench::Take30 take;
  rt::MmdSkeleton model;
  ex::StylePreset happy;
  ex::TempoTrust tempo;
  ex::StyleOptions style_options;
  ex::StyleReport style_report;
  rt::Motion styled;
  rt::RetargetResult dense;
  f::VmdMotion dense_vmd;
  rt::ReductionOptions reduction;
  f::VmdMotion reduced;
};

const std::optional<Pipeline>& pipeline() {
  static const std::optional<Pipeline> p = []() -> std::optional<Pipeline> {
    auto take = read_take();
    auto model = odoru::bench::read_pmx_model(data_dir() / "mmd/MMD-Blender__blender_mmd_tools__hatsune_miku.pmx");
    auto happy = ex::builtin_style("happy");
    if (!take || !model || !happy) return std::nullopt;
    Pipeline out{};
    out.take = std::move(*take);
    out.model = std::move(*model);
    out.happy = *happy;
    // As cli/beats.cc: a grid only from a trusted tempo (this take's is not: "tempo unclear",
    // keys placed freely), the estimate still sets the style's beat.
    out.tempo = ex::check_tempo(out.take.source.skeleton, out.take.at30);
    std::optional<rt::BeatGrid> grid;
    if (out.tempo.trusted) grid = ex::motion_grid(out.tempo.whole, out.take.at30.fps);
    out.style_options.estimated_bpm = out.tempo.whole.bpm;
    out.style_options.grid = grid;
    out.style_options.euler_orders = ex::bvh_euler_orders(out.take.bvh);
    out.styled = ex::apply_style(out.take.source.skeleton, out.take.at30, out.happy, out.style_options, &out.style_report);
    out.dense = rt::retarget(out.take.source.skeleton, out.styled, out.model);
    out.dense_vmd = rt::to_vmd(out.dense, out.model);
    // As convert places keys: the filter's segment boundaries are keys.
    out.reduction.grid = grid;
    for (std::size_t i = 1; i < out.style_report.segments.size(); ++i)
      out.reduction.forced_frames.push_back(static_cast<std::uint32_t>(out.style_report.segments[i].first));
    rt::ReductionReport report;
    out.reduced = rt::reduce_keys(out.dense, out.model, out.reduction, report, out.dense_vmd);
    return out;
  }();
  return p;
}

#define ODORU_NEED_PIPELINE(p)                                                       \
  const auto& p = pipeline();                                                        \
  if (!p) {                                                                          \
    state.SkipWithError("real files absent (../shared/data, or set ODORU_DATA)");    \
    return;                                                                          \
  }

void BM_StageRead(benchmark::State& state) {
  ODORU_NEED_PIPELINE(p);
  for (auto _ : state) {
    auto take = read_take();
    benchmark::DoNotOptimize(take->at30.rotations.data());
  }
  state.counters["frames_30fps"] = static_cast<double>(p->take.at30.frames);
}
BENCHMARK(BM_StageRead)->Unit(benchmark::kMillisecond);

void BM_StageTempo(benchmark::State& state) {
  ODORU_NEED_PIPELINE(p);
  for (auto _ : state) benchmark::DoNotOptimize(ex::check_tempo(p->take.source.skeleton, p->take.at30));
  state.counters["bpm"] = p->tempo.whole.bpm;
}
BENCHMARK(BM_StageTempo)->Unit(benchmark::kMillisecond);

void BM_StageStyle(benchmark::State& state) {
  ODORU_NEED_PIPELINE(p);
  ex::StyleReport report;
  for (auto _ : state) {
    rt::Motion m = ex::apply_style(p->take.source.skeleton, p->take.at30, p->happy, p->style_options, &report);
    benchmark::DoNotOptimize(m.rotations.data());
  }
  state.counters["segments"] = static_cast<double>(report.segments.size());
}
BENCHMARK(BM_StageStyle)->Unit(benchmark::kMillisecond);

void BM_StageRetarget(benchmark::State& state) {
  ODORU_NEED_PIPELINE(p);
  rt::RetargetOptions o;
  o.threads = static_cast<std::size_t>(state.range(0));
  for (auto _ : state) {
    const rt::RetargetResult r = rt::retarget(p->take.source.skeleton, p->styled, p->model, o);
    benchmark::DoNotOptimize(rt::to_vmd(r, p->model).bones.data());
  }
  state.counters["dense_keys"] = static_cast<double>(p->dense_vmd.bones.size());
}
BENCHMARK(BM_StageRetarget)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_StageReduce(benchmark::State& state) {
  ODORU_NEED_PIPELINE(p);
  rt::ReductionOptions o = p->reduction;
  o.threads = static_cast<std::size_t>(state.range(0));
  rt::ReductionReport report;
  for (auto _ : state) benchmark::DoNotOptimize(rt::reduce_keys(p->dense, p->model, o, report, p->dense_vmd));
  state.counters["keys_after"] = static_cast<double>(report.keys_after);
  state.counters["max_units"] = report.max_error;
  state.counters["passes"] = report.passes;
}
BENCHMARK(BM_StageReduce)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_StageWrite(benchmark::State& state) {
  ODORU_NEED_PIPELINE(p);
  for (auto _ : state) benchmark::DoNotOptimize(f::write_vmd(p->reduced).data());
  state.counters["bone_keys"] = static_cast<double>(p->reduced.bones.size());
}
BENCHMARK(BM_StageWrite)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
