// Reader and writer throughput on the real files of ../shared/data (MB/s, 1 MB = 1e6 bytes, as
// Google Benchmark's bytes_per_second reports with --benchmark_counters_tabular).
// Run: build/tests/bench/odoru_bench   (or tests/bench/compare for the side-by-side with the
// JavaScript peers). Files are read into memory once; only the parse or the write is timed.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "formats/bvh.h"
#include "formats/pmx.h"
#include "formats/vmd.h"

#include "tests/bench/bench_data.h"

namespace {

using odoru::bench::data_dir;
using odoru::bench::slurp;

namespace f = odoru::formats;
namespace fs = std::filesystem;


template <class Read>
void bench_read(benchmark::State& state, const std::vector<std::uint8_t>& bytes, Read read) {
  for (auto _ : state) {
    f::Warnings warnings;
    auto result = read(f::Bytes(bytes), warnings);
    if (!result.ok()) {
      state.SkipWithError(f::describe(result.error()).c_str());
      return;
    }
    benchmark::DoNotOptimize(result);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes.size()));
}

void bench_vmd_write(benchmark::State& state, const std::vector<std::uint8_t>& bytes) {
  f::Warnings warnings;
  auto motion = f::read_vmd(bytes, warnings);
  if (!motion.ok()) {
    state.SkipWithError("unreadable");
    return;
  }
  std::size_t written = 0;
  for (auto _ : state) {
    auto out = f::write_vmd(motion.value());
    written = out.size();
    benchmark::DoNotOptimize(out);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * written));
}

void register_all(const fs::path& data) {
  // Kept alive for the whole run: the benchmarks refer to them.
  static std::vector<std::unique_ptr<std::vector<std::uint8_t>>> files;
  std::vector<fs::path> paths;
  for (const char* dir : {"mmd", "bvh"}) {
    if (!fs::exists(data / dir)) continue;
    for (const auto& e : fs::directory_iterator(data / dir)) paths.push_back(e.path());
  }
  std::sort(paths.begin(), paths.end());
  for (const fs::path& p : paths) {
    const std::string ext = p.extension().string();
    const std::string name = p.filename().string();
    if (ext != ".vmd" && ext != ".pmx" && ext != ".bvh") continue;
    files.push_back(std::make_unique<std::vector<std::uint8_t>>(slurp(p)));
    const std::vector<std::uint8_t>& bytes = *files.back();
    if (ext == ".vmd") {
      benchmark::RegisterBenchmark(("vmd_read/" + name).c_str(), [&bytes](benchmark::State& s) {
        bench_read(s, bytes, [](f::Bytes b, f::Warnings& w) { return f::read_vmd(b, w); });
      });
      benchmark::RegisterBenchmark(("vmd_write/" + name).c_str(),
                                   [&bytes](benchmark::State& s) { bench_vmd_write(s, bytes); });
    } else if (ext == ".pmx") {
      benchmark::RegisterBenchmark(("pmx_read/" + name).c_str(), [&bytes](benchmark::State& s) {
        bench_read(s, bytes, [](f::Bytes b, f::Warnings& w) { return f::read_pmx(b, w); });
      });
    } else {
      benchmark::RegisterBenchmark(("bvh_read/" + name).c_str(), [&bytes](benchmark::State& s) {
        bench_read(s, bytes, [](f::Bytes b, f::Warnings& w) { return f::read_bvh(b, w); });
      });
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path data = data_dir();
  if (!fs::exists(data)) {
    std::fprintf(stderr, "odoru_bench: no data folder at %s (set ODORU_DATA)\n",
                 data.string().c_str());
    return 1;
  }
  register_all(data);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
