// The loading steps the retarget and expressive benchmarks share, done as `odoru convert` does
// them, outside any timing: a BVH as the canonical motion at 30 fps, a PMX as the MMD skeleton.
#pragma once

#include <filesystem>
#include <optional>

#include "formats/bvh.h"
#include "formats/pmx.h"
#include "retarget/bone_map.h"
#include "retarget/bvh_source.h"
#include "retarget/mmd_skeleton.h"
#include "retarget/retarget.h"

#include "tests/bench/bench_data.h"

namespace odoru::bench {

struct Take30 {
  formats::BvhMotion bvh;     // as read (the expressive filter wants its Euler orders)
  retarget::BvhSource source;  // roles assigned
  retarget::Motion at30;       // source.motion resampled to 30 fps
};

// Empty when the file is absent or does not read.
inline std::optional<Take30> read_take_at_30fps(const std::filesystem::path& bvh_path) {
  const auto bytes = slurp(bvh_path);
  if (bytes.empty()) return std::nullopt;
  formats::Warnings w;
  auto bvh = formats::read_bvh(bytes, w);
  if (!bvh.ok()) return std::nullopt;
  Take30 t{std::move(bvh.value()), {}, {}};
  t.source = retarget::bvh_to_canonical(t.bvh);
  retarget::assign_roles(t.source.skeleton);
  t.at30 = retarget::resample(t.source.skeleton, t.source.motion, 30.0);
  return t;
}

inline std::optional<retarget::MmdSkeleton> read_pmx_model(const std::filesystem::path& pmx_path) {
  const auto bytes = slurp(pmx_path);
  if (bytes.empty()) return std::nullopt;
  formats::Warnings w;
  auto pmx = formats::read_pmx(bytes, w);
  if (!pmx.ok()) return std::nullopt;
  return retarget::skeleton_from_pmx(pmx.value());
}

}  // namespace odoru::bench
