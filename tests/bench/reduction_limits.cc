// What key reduction can reach on a dance, as figures (a measurement, not a test): the figures
// behind the key-reduction issue's note.
//
//   odoru_reduction_limits [BVH [PMX]]   (default: ../shared/data's perfume_A_test.bvh onto
//                                          sample_model.pmx; PMX "-" = the default skeleton)
//
// The dance is converted as `odoru convert` does (30 fps, the tempo estimated from the motion,
// or 120 BPM from frame 0 for a file of samples/, their known tempo), then:
//  1. Tolerance sweep: reduce_keys at each tolerance; keys, ratio, max, p99, share on 1/4 beats.
//  2. The no-accumulation bound: each keyed bone reduced alone, every other bone keyed on every
//     frame (exact), at the tolerance; the sum over bones of those key counts. A reduction of
//     all bones at once can only beat it where one bone's error cancels another's at the same
//     shell point: the errors of a bone's own shell points and of the bones between it and the
//     next keyed bone cannot be cancelled by its descendants. Printed with and without the grid.
//  3. For each bone alone at the tolerance: its keys and how many are off the 1/4-beat grid.
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "expressive/tempo.h"
#include "formats/bvh.h"
#include "formats/pmx.h"
#include "retarget/bone_map.h"
#include "retarget/bvh_source.h"
#include "retarget/key_reduction.h"
#include "retarget/retarget.h"

#include "tests/bench/bench_data.h"

namespace {

namespace f = odoru::formats;
namespace rt = odoru::retarget;
namespace fs = std::filesystem;

std::size_t off_grid(const f::VmdMotion& m, const rt::BeatGrid& g, const std::string& bone) {
  std::size_t n = 0;
  for (const f::BoneKey& k : m.bones) {
    const std::string name(reinterpret_cast<const char*>(k.name.data()),
                           strnlen(reinterpret_cast<const char*>(k.name.data()), k.name.size()));
    if (!bone.empty() && name != bone) continue;
    const int l = rt::grid_level(g, k.frame);
    if (l < 0 || l > 2) ++n;
  }
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path bvh_path =
      argc > 1 ? fs::path(argv[1]) : odoru::bench::data_dir() / "bvh/perfume_A_test.bvh";
  const std::string pmx_arg =
      argc > 2 ? argv[2]
               : (odoru::bench::data_dir() / "mmd/miu200521358__mlib_go__sample_model.pmx").string();
  f::Warnings w;
  const auto bvh_bytes = odoru::bench::slurp(bvh_path);
  auto bvh = f::read_bvh(bvh_bytes, w);
  if (!bvh.ok()) {
    std::fprintf(stderr, "cannot read %s (../shared/data absent? set ODORU_DATA)\n",
                 bvh_path.string().c_str());
    return 1;
  }
  rt::MmdSkeleton model = rt::default_skeleton();
  if (pmx_arg != "-") {
    const auto pmx_bytes = odoru::bench::slurp(pmx_arg);
    auto pmx = f::read_pmx(pmx_bytes, w);
    if (!pmx.ok()) {
      std::fprintf(stderr, "cannot read %s\n", pmx_arg.c_str());
      return 1;
    }
    model = rt::skeleton_from_pmx(pmx.value());
  }
  rt::BvhSource src = rt::bvh_to_canonical(bvh.value());
  rt::assign_roles(src.skeleton);
  const rt::Motion at30 = rt::resample(src.skeleton, src.motion, 30.0);
  const rt::RetargetResult dense = rt::retarget(src.skeleton, at30, model);
  rt::BeatGrid grid{120, 0};  // samples/: their known tempo
  const bool sample = bvh_path.parent_path().filename() == "samples";
  if (!sample) {
    const auto tempo = odoru::expressive::estimate_tempo(src.skeleton, at30);
    grid = {tempo.bpm, tempo.beat_offset};
  }
  std::printf("%s onto %s: %zu frames, grid %.2f BPM from frame %.2f (%s)\n\n",
              bvh_path.filename().string().c_str(),
              pmx_arg == "-" ? "the default skeleton" : fs::path(pmx_arg).filename().string().c_str(),
              dense.track.frames, grid.bpm, grid.offset, sample ? "known" : "estimated");

  std::printf("1. tolerance sweep\n%9s %7s %7s %8s %8s %8s\n", "tolerance", "keys", "1/ratio",
              "max", "p99", "on 1/4");
  for (double tol : {0.03, 0.035, 0.04, 0.05, 0.07, 0.1, 0.15, 0.2}) {
    rt::ReductionOptions o;
    o.grid = grid;
    o.tolerance = tol;
    rt::ReductionReport r;
    rt::reduce_keys(dense, model, o, r);
    std::printf("%9.3f %7zu %7.2f %8.4f %8.4f %7.1f%%\n", tol, r.keys_after,
                static_cast<double>(r.keys_before) / static_cast<double>(r.keys_after), r.max_error,
                r.p99_error, 100 * r.on_quarter_beat);
  }

  std::vector<int> keyed;
  for (std::size_t b = 0; b < dense.track.keyed.size() && b < model.bones.size(); ++b)
    if (dense.track.keyed[b]) keyed.push_back(static_cast<int>(b));
  const std::size_t dense_keys = keyed.size() * dense.track.frames;
  std::printf("\n2. no-accumulation bound (each bone alone, the others exact)\n");
  for (double tol : {0.035, 0.05, 0.1}) {
    for (bool with_grid : {true, false}) {
      std::size_t sum = 0, off = 0;
      for (int b : keyed) {
        rt::ReductionOptions o;
        if (with_grid) o.grid = grid;
        o.tolerance = tol;
        for (int other : keyed)
          if (other != b) o.dense_bones.push_back(other);
        rt::ReductionReport r;
        const f::VmdMotion m = rt::reduce_keys(dense, model, o, r);
        const std::size_t own = r.keys_after - (keyed.size() - 1) * dense.track.frames;
        sum += own;
        if (with_grid) off += off_grid(m, grid, model.bones[b].name_cp932);
      }
      std::printf("  tolerance %.3f %-9s: %zu keys (1/%.2f of %zu)", tol,
                  with_grid ? "on grid" : "no grid", sum,
                  static_cast<double>(dense_keys) / static_cast<double>(sum), dense_keys);
      if (with_grid)
        std::printf(", %zu off the 1/4-beat grid (%.1f%% on)", off,
                    100.0 * (1.0 - static_cast<double>(off) / static_cast<double>(sum)));
      std::printf("\n");
    }
  }

  std::printf("\n3. each bone alone at tolerance 0.035 on the grid: keys, off the 1/4-beat grid\n");
  for (int b : keyed) {
    rt::ReductionOptions o;
    o.grid = grid;
    o.tolerance = 0.035;
    for (int other : keyed)
      if (other != b) o.dense_bones.push_back(other);
    rt::ReductionReport r;
    const f::VmdMotion m = rt::reduce_keys(dense, model, o, r);
    std::printf("  %-14s %5zu %5zu\n", model.bones[b].name.c_str(),
                r.keys_after - (keyed.size() - 1) * dense.track.frames,
                off_grid(m, grid, model.bones[b].name_cp932));
  }
  return 0;
}
