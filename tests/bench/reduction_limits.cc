// What key reduction can reach on a dance, as figures (a measurement, not a test): the figures
// behind the key-reduction issue's note.
//
//   odoru_reduction_limits [BVH [PMX [BPM]]]   (default: ../shared/data's perfume_A_test.bvh
//                                                onto sample_model.pmx; PMX "-" = the default
//                                                skeleton; samples/ dances: BPM 120)
//
// The dance is converted as `odoru convert` does (30 fps; the grid at BPM from frame 0, or the
// tempo estimated from the motion), then:
//  1. Tolerance sweep: reduce_keys at each tolerance; keys, ratio, max, p99, share on 1/4 beats.
//  2. The no-accumulation bound: each keyed bone reduced alone, every other bone keyed on every
//     frame (exact), at the tolerance; the sum over bones of those key counts. A reduction of
//     all bones at once can only beat it where one bone's error cancels another's at the same
//     shell point: the errors of a bone's own shell points and of the bones between it and the
//     next keyed bone cannot be cancelled by its descendants. Printed with and without the grid.
//  3. For each bone alone at the tolerance: its keys and how many are off the 1/4-beat grid.
#include <array>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "expressive/tempo.h"
#include "formats/text.h"
#include "retarget/key_reduction.h"
#include "retarget/retarget.h"

#include "tests/bench/bench_data.h"
#include "tests/bench/bench_takes.h"

namespace {

namespace f = odoru::formats;
namespace rt = odoru::retarget;
namespace fs = std::filesystem;

// Keys of `bone` (all bones when < 0) off the 1/4-beat grid.
std::size_t off_grid(const f::VmdMotion& m, const rt::BeatGrid& g, const rt::MmdSkeleton& model,
                     int bone) {
  const auto name = bone >= 0 ? f::text::to_field<15>(model.bones[bone].name_cp932)
                              : std::array<std::uint8_t, 15>{};
  std::size_t n = 0;
  for (const f::BoneKey& k : m.bones) {
    if (bone >= 0 && k.name != name) continue;
    const int l = rt::grid_level(g, k.frame);
    if (l < 0 || l > 2) ++n;
  }
  return n;
}

// One keyed bone reduced alone: every other keyed bone keeps all its frames.
struct Alone {
  std::size_t keys = 0, off_grid = 0;
};
Alone reduce_alone(const rt::RetargetResult& dense, const rt::MmdSkeleton& model,
                   const std::vector<int>& keyed, int bone, double tolerance,
                   const std::optional<rt::BeatGrid>& grid) {
  rt::ReductionOptions o;
  o.grid = grid;
  o.tolerance = tolerance;
  for (int other : keyed)
    if (other != bone) o.dense_bones.push_back(other);
  rt::ReductionReport r;
  const f::VmdMotion m = rt::reduce_keys(dense, model, o, r);
  return {r.keys_after - (keyed.size() - 1) * dense.track.frames,
          grid ? off_grid(m, *grid, model, bone) : 0};
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path bvh_path =
      argc > 1 ? fs::path(argv[1]) : odoru::bench::data_dir() / "bvh/perfume_A_test.bvh";
  const std::string pmx_arg =
      argc > 2 ? argv[2]
               : (odoru::bench::data_dir() / "mmd/miu200521358__mlib_go__sample_model.pmx").string();
  const auto take = odoru::bench::read_take_at_30fps(bvh_path);
  if (!take) {
    std::fprintf(stderr, "cannot read %s (../shared/data absent? set ODORU_DATA)\n",
                 bvh_path.string().c_str());
    return 1;
  }
  rt::MmdSkeleton model = rt::default_skeleton();
  if (pmx_arg != "-") {
    auto pmx = odoru::bench::read_pmx_model(pmx_arg);
    if (!pmx) {
      std::fprintf(stderr, "cannot read %s\n", pmx_arg.c_str());
      return 1;
    }
    model = std::move(*pmx);
  }
  const rt::Skeleton& src = take->source.skeleton;
  const rt::Motion& at30 = take->at30;
  const rt::RetargetResult dense = rt::retarget(src, at30, model);
  const bool known = argc > 3;
  rt::BeatGrid grid{known ? std::atof(argv[3]) : 0.0, 0};
  if (!known) {
    const auto tempo = odoru::expressive::estimate_tempo(src, at30);
    grid = {tempo.bpm, tempo.beat_offset};
  }
  std::printf("%s onto %s: %zu frames, grid %.2f BPM from frame %.2f (%s)\n\n",
              bvh_path.filename().string().c_str(),
              pmx_arg == "-" ? "the default skeleton" : fs::path(pmx_arg).filename().string().c_str(),
              dense.track.frames, grid.bpm, grid.offset, known ? "given" : "estimated");

  std::printf("1. tolerance sweep\n%9s %7s %7s %8s %8s %8s\n", "tolerance", "keys", "1/ratio",
              "max", "p99", "on 1/4");
  f::VmdMotion joint;  // the reduction of all bones at once at part 3's tolerance
  for (double tol : {0.03, 0.035, 0.04, 0.05, 0.07, 0.1, 0.15, 0.2}) {
    rt::ReductionOptions o;
    o.grid = grid;
    o.tolerance = tol;
    rt::ReductionReport r;
    f::VmdMotion m = rt::reduce_keys(dense, model, o, r);
    if (tol == 0.035) joint = std::move(m);
    std::printf("%9.3f %7zu %7.2f %8.4f %8.4f %7.1f%%\n", tol, r.keys_after,
                static_cast<double>(r.keys_before) / static_cast<double>(r.keys_after), r.max_error,
                r.p99_error, 100 * r.on_quarter_beat);
  }

  std::vector<int> keyed;
  for (std::size_t b = 0; b < dense.track.keyed.size() && b < model.bones.size(); ++b)
    if (dense.track.keyed[b]) keyed.push_back(static_cast<int>(b));
  const std::size_t dense_keys = keyed.size() * dense.track.frames;
  std::printf("\n2. no-accumulation bound (each bone alone, the others exact)\n");
  constexpr double kShown = 0.035;  // the tolerance whose per-bone figures part 3 lists
  std::vector<Alone> shown;
  for (double tol : {kShown, 0.05, 0.1}) {
    for (bool with_grid : {true, false}) {
      std::size_t sum = 0, off = 0;
      for (int b : keyed) {
        const Alone a = reduce_alone(dense, model, keyed, b, tol,
                                     with_grid ? std::optional(grid) : std::nullopt);
        sum += a.keys;
        off += a.off_grid;
        if (tol == kShown && with_grid) shown.push_back(a);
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

  std::printf("\n3. each bone alone at tolerance %.3f on the grid: keys, off the 1/4-beat grid; "
              "then its keys in the reduction of all bones at once (part 1), and their ratio\n",
              kShown);
  for (std::size_t i = 0; i < keyed.size(); ++i) {
    const auto name = f::text::to_field<15>(model.bones[keyed[i]].name_cp932);
    std::size_t together = 0;
    for (const f::BoneKey& k : joint.bones) together += k.name == name ? 1 : 0;
    std::printf("  %-14s %5zu %5zu %6zu %5.2f\n", model.bones[keyed[i]].name.c_str(), shown[i].keys,
                shown[i].off_grid, together,
                static_cast<double>(together) / static_cast<double>(std::max<std::size_t>(shown[i].keys, 1)));
  }

  // 4. How far the 1/4-beat grid alone can carry the dance: every bone keyed on every 1/4 beat
  // (forced), the reduction adding keys only where a span between two grid keys still errs past
  // the tolerance. Those added keys are off the grid in any reduction that keeps the grid's keys,
  // and fewer grid keys leave longer spans, which need more: so the share printed is about the
  // most any reduction at this tolerance can have on 1/4 beats.
  std::printf("\n4. every bone keyed on every 1/4 beat, keys added only where the tolerance needs them\n");
  for (double tol : {kShown, 0.05}) {
    rt::ReductionOptions o;
    o.grid = grid;
    o.tolerance = tol;
    for (std::size_t fr = 0; fr < dense.track.frames; ++fr) {
      const int level = rt::grid_level(grid, static_cast<std::uint32_t>(fr));
      if (level >= 0 && level <= 2) o.forced_frames.push_back(static_cast<std::uint32_t>(fr));
    }
    rt::ReductionReport r;
    const f::VmdMotion m = rt::reduce_keys(dense, model, o, r);
    const std::size_t off = off_grid(m, grid, model, -1);
    std::printf("  tolerance %.3f: %zu keys, %zu off the 1/4-beat grid (%.1f%% on), max %.4f\n", tol, r.keys_after, off,
                100.0 * (1.0 - static_cast<double>(off) / static_cast<double>(r.keys_after)), r.max_error);
    std::map<std::string, std::size_t> by_bone;
    for (const f::BoneKey& k : m.bones) {
      const int l = rt::grid_level(grid, k.frame);
      if (l < 0 || l > 2) ++by_bone[f::text::cp932_to_utf8(f::text::until_nul(k.name))];
    }
    for (const auto& [name, n] : by_bone) std::printf("    %s %zu", name.c_str(), n);
    if (!by_bone.empty()) std::printf("\n");
  }
  return 0;
}
