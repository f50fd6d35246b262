#include "cli/common.h"

#include <fmt/format.h>

#include "formats/bvh.h"
#include "formats/file_io.h"
#include "formats/pmd.h"
#include "formats/pmx.h"
#include "formats/vmd.h"
#include "retarget/bone_map.h"
#include "retarget/bvh_source.h"
#include "retarget/mmd_source.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace rt = odoru::retarget;

int fail(const std::filesystem::path& file, const f::Diagnostic& d) {
  fmt::print(stderr, "error: {}\n", f::describe(d, f::path_utf8(file)));
  return 1;
}

void warn_all(const std::filesystem::path& file, const f::Warnings& warnings) {
  for (const f::Diagnostic& w : warnings) fmt::print(stderr, "warning: {}\n", f::describe(w, f::path_utf8(file)));
}

f::Result<rt::MmdSkeleton> load_model(const std::filesystem::path& path) {
  auto bytes = f::read_file(path);
  if (!bytes.ok()) return bytes.error();
  f::Warnings w;
  f::Result<rt::MmdSkeleton> out = f::Diagnostic{"--model takes a PMX or PMD file", "signature", 0, 0};
  if (f::looks_like_pmx(bytes.value())) {
    auto m = f::read_pmx(bytes.value(), w);
    if (!m.ok()) return m.error();
    out = rt::skeleton_from_pmx(m.value());
  } else if (f::looks_like_pmd(bytes.value())) {
    auto m = f::read_pmd(bytes.value(), w);
    if (!m.ok()) return m.error();
    out = rt::skeleton_from_pmd(m.value());
  }
  warn_all(path, w);
  return out;
}

f::Result<rt::MmdSkeleton> load_model_or_default(const std::filesystem::path& path) {
  if (path.empty()) return rt::default_skeleton();
  return load_model(path);
}

expressive::StyleOptions style_options(double strength, const std::string& part, std::optional<double> bpm,
                                       std::optional<double> beat_offset) {
  expressive::StyleOptions so;
  so.strength = strength;
  if (!part.empty()) so.part = expressive::part_choice_from_name(part);
  if (bpm) {
    so.bpm = bpm;
    so.beat_offset = beat_offset.value_or(0.0);
  }
  return so;
}

f::Result<Take> load_take(const std::filesystem::path& in, const rt::MmdSkeleton& model, std::string_view command) {
  auto bytes = f::read_file(in);
  if (!bytes.ok()) return bytes.error();
  f::Warnings warnings;
  Take t;
  if (f::looks_like_bvh(bytes.value())) {
    auto bvh = f::read_bvh(bytes.value(), warnings);
    if (!bvh.ok()) return bvh.error();
    rt::BvhSource source = rt::bvh_to_canonical(bvh.value());
    rt::assign_roles(source.skeleton);
    t.motion = rt::resample(source.skeleton, source.motion, 30.0);
    t.skeleton = std::move(source.skeleton);
    t.orders = expressive::bvh_euler_orders(bvh.value());
  } else if (f::looks_like_vmd(bytes.value())) {
    auto vmd = f::read_vmd(bytes.value(), warnings);
    if (!vmd.ok()) return vmd.error();
    rt::MmdSource source = rt::mmd_to_canonical(vmd.value(), model);
    t.skeleton = std::move(source.skeleton);
    rt::assign_roles(t.skeleton);
    t.motion = std::move(source.motion);
  } else {
    return f::Diagnostic{fmt::format("{} reads BVH and VMD files; this is neither", command), "signature", 0, 0};
  }
  warn_all(in, warnings);
  return t;
}

}  // namespace odoru::cli
