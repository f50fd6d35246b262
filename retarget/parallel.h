// Threads for the work that splits (issue 14): frames of the retarget and of the shell
// measurements, bones of the key reduction. Each index writes only its own results, so the
// output is the same, bit for bit, whatever the number of threads.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

namespace odoru::retarget::detail {

// Runs fn(i, worker) for i in [0, count) on up to `workers` threads (worker = 0 .. workers - 1),
// handing out indices one at a time.
template <class Fn>
void parallel_for(std::size_t count, std::size_t workers, Fn&& fn) {
  workers = std::max<std::size_t>(1, std::min(workers, count));
  if (workers == 1) {
    for (std::size_t i = 0; i < count; ++i) fn(i, std::size_t{0});
    return;
  }
  std::atomic<std::size_t> next{0};
  auto run = [&](std::size_t worker) {
    for (std::size_t i; (i = next.fetch_add(1)) < count;) fn(i, worker);
  };
  std::vector<std::thread> threads;
  for (std::size_t w = 1; w < workers; ++w) threads.emplace_back(run, w);
  run(0);
  for (std::thread& t : threads) t.join();
}

// fn(first, last, worker) over [0, count) cut into contiguous blocks of at least `min_block`
// indices, about `workers` of them (one call per block: per-worker scratch set up once).
template <class Fn>
void parallel_blocks(std::size_t count, std::size_t workers, std::size_t min_block, Fn&& fn) {
  workers = std::max<std::size_t>(1, workers);
  const std::size_t block = std::max<std::size_t>({1, min_block, (count + workers - 1) / workers});
  parallel_for((count + block - 1) / block, workers, [&](std::size_t i, std::size_t w) {
    fn(i * block, std::min(count, (i + 1) * block), w);
  });
}

// Threads to use: `requested`, or with 0 the machine's (at most 8: beyond that the work's
// blocks get too small to pay for a thread).
inline std::size_t worker_count(std::size_t requested = 0) {
  if (requested > 0) return requested;
  const unsigned n = std::thread::hardware_concurrency();
  return std::clamp<std::size_t>(n == 0 ? 1 : n, 1, 8);
}

}  // namespace odoru::retarget::detail
