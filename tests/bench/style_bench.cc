// The whole expressive filter (expressive/style.h, issue 4): apply_style with the built-in "happy"
// preset on perfume_A_test.bvh resampled to 30 fps (975 frames), as the product runs it. Loading,
// unit detection, role assignment and resampling happen once, outside the timing; the figure is
// Weight Effort, segments, the timing warp, the knee filter and the feet, with the report filled.
// Target (issue 4): < 50 ms on the project's 2-core machine. The stages alone are timed too, so a
// regression can be placed: timing only (knee ratio 1, no feet) and knees + feet without timing.
#include <benchmark/benchmark.h>

#include <optional>
#include <vector>

#include "expressive/style.h"

#include "tests/bench/bench_data.h"
#include "tests/bench/bench_takes.h"

namespace {

using odoru::bench::data_dir;

namespace ex = odoru::expressive;
namespace rt = odoru::retarget;

struct Take {
  rt::Skeleton skeleton;
  rt::Motion motion;  // 30 fps
  std::vector<ex::EulerOrder> orders;
};

const std::optional<Take>& perfume() {
  static const std::optional<Take> t = []() -> std::optional<Take> {
    auto take = odoru::bench::read_take_at_30fps(data_dir() / "bvh/perfume_A_test.bvh");
    if (!take) return std::nullopt;
    Take out;
    out.motion = std::move(take->at30);
    out.skeleton = std::move(take->source.skeleton);
    out.orders = ex::bvh_euler_orders(take->bvh);
    return out;
  }();
  return t;
}

void run(benchmark::State& state, const ex::StylePreset& preset) {
  const auto& p = perfume();
  if (!p) {
    state.SkipWithError("perfume_A_test.bvh absent (set ODORU_DATA)");
    return;
  }
  ex::StyleOptions o;
  o.euler_orders = p->orders;
  ex::StyleReport report;
  for (auto _ : state) {
    rt::Motion out = ex::apply_style(p->skeleton, p->motion, preset, o, &report);
    benchmark::DoNotOptimize(out.rotations.data());
    benchmark::ClobberMemory();
  }
  state.counters["frames"] = static_cast<double>(p->motion.frames);
  state.counters["segments"] = static_cast<double>(report.segments.size());
}

ex::StylePreset happy() { return ex::builtin_style("happy").value_or(ex::StylePreset{}); }

void BM_ApplyStyleHappyPerfume30fps(benchmark::State& state) { run(state, happy()); }
BENCHMARK(BM_ApplyStyleHappyPerfume30fps)->Unit(benchmark::kMillisecond);

void BM_ApplyStyleTimingOnlyPerfume30fps(benchmark::State& state) {
  ex::StylePreset p = happy();
  p.knee_ratio = 1.0;
  p.fix_feet = false;
  run(state, p);
}
BENCHMARK(BM_ApplyStyleTimingOnlyPerfume30fps)->Unit(benchmark::kMillisecond);

void BM_ApplyStyleKneesAndFeetPerfume30fps(benchmark::State& state) {
  ex::StylePreset p = happy();
  p.timing.amount_seconds = 0;
  run(state, p);
}
BENCHMARK(BM_ApplyStyleKneesAndFeetPerfume30fps)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
