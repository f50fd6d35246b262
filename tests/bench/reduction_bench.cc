// Key reduction cost: perfume_A_test.bvh (975 frames at 30 fps after resampling) converted onto
// sample_model.pmx once, outside the timing, with its tempo estimated as `odoru convert` does
// (114.85 BPM, first beat at frame 3.48); then reduce_keys on the dense result at the default
// tolerance on that grid.
// The figure includes the measurements reduce_keys runs (the dense and the reduced motion
// played with IK on the model).
#include <benchmark/benchmark.h>

#include <optional>

#include "expressive/tempo.h"
#include "retarget/key_reduction.h"
#include "retarget/retarget.h"

#include "tests/bench/bench_data.h"
#include "tests/bench/bench_takes.h"

namespace {

using odoru::bench::data_dir;

namespace rt = odoru::retarget;

struct Perfume {
  rt::MmdSkeleton model;
  rt::RetargetResult dense;
  rt::BeatGrid grid;
};

// The conversion, once.
const std::optional<Perfume>& perfume() {
  static const std::optional<Perfume> p = []() -> std::optional<Perfume> {
    const auto take = odoru::bench::read_take_at_30fps(data_dir() / "bvh/perfume_A_test.bvh");
    auto model = odoru::bench::read_pmx_model(data_dir() / "mmd/miu200521358__mlib_go__sample_model.pmx");
    if (!take || !model) return std::nullopt;
    Perfume out;
    out.model = std::move(*model);
    out.dense = rt::retarget(take->source.skeleton, take->at30, out.model);
    const auto tempo = odoru::expressive::estimate_tempo(take->source.skeleton, take->at30);
    out.grid = rt::BeatGrid{tempo.bpm, tempo.beat_offset};
    return out;
  }();
  return p;
}

void BM_ReducePerfumeOnSampleModel(benchmark::State& state) {
  const auto& p = perfume();
  if (!p) {
    state.SkipWithError("real files absent (set ODORU_DATA)");
    return;
  }
  rt::ReductionOptions o;
  o.grid = p->grid;
  rt::ReductionReport report;
  for (auto _ : state) benchmark::DoNotOptimize(rt::reduce_keys(p->dense, p->model, o, report));
  state.counters["keys_before"] = static_cast<double>(report.keys_before);
  state.counters["keys_after"] = static_cast<double>(report.keys_after);
  state.counters["max_units"] = report.max_error;
  state.counters["p99_units"] = report.p99_error;
  state.counters["passes"] = report.passes;
  state.counters["bpm"] = p->grid.bpm;
}
BENCHMARK(BM_ReducePerfumeOnSampleModel)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
