#include "cli/common.h"

#include <fmt/format.h>

#include "cli/console.h"
#include "cli/messages.h"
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

std::string error_line(const std::filesystem::path& file, const f::Diagnostic& d) {
  return tr(msg::kError, describe(d, file));
}

std::string warning_lines(const std::filesystem::path& file, const f::Warnings& warnings) {
  std::string out;
  for (const f::Diagnostic& w : warnings) out += tr(msg::kWarning, describe(w, file));
  return out;
}

int fail(const std::filesystem::path& file, const f::Diagnostic& d) {
  write_text(Stream::kErr, error_line(file, d));
  return 1;
}

void warn_all(const std::filesystem::path& file, const f::Warnings& warnings) {
  if (!warnings.empty()) write_text(Stream::kErr, warning_lines(file, warnings));
}

f::Result<rt::MmdSkeleton> load_model(const std::filesystem::path& path) {
  f::Warnings w;
  auto m = load_model(path, w);
  warn_all(path, w);
  return m;
}

f::Result<rt::MmdSkeleton> load_model(const std::filesystem::path& path, f::Warnings& w) {
  auto bytes = f::load_file(path);
  if (!bytes.ok()) return bytes.error();
  f::Result<rt::MmdSkeleton> out = f::Diagnostic{tr(msg::kModelKind), "signature", 0, 0, f::Problem::kNotThisFormat};
  if (f::looks_like_pmx(bytes.value())) {
    auto m = f::read_pmx(bytes.value(), w);
    if (!m.ok()) return m.error();
    out = rt::skeleton_from_pmx(m.value());
  } else if (f::looks_like_pmd(bytes.value())) {
    auto m = f::read_pmd(bytes.value(), w);
    if (!m.ok()) return m.error();
    out = rt::skeleton_from_pmd(m.value());
  }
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
  auto bytes = f::load_file(in);
  if (!bytes.ok()) return bytes.error();
  f::Warnings warnings;
  Take t;
  if (f::looks_like_bvh(bytes.value())) {
    auto bvh = f::read_bvh(bytes.value(), warnings);
    if (!bvh.ok()) return bvh.error();
    rt::BvhSource source = rt::bvh_to_canonical(bvh.value());
    rt::assign_roles(source.skeleton);
    rt::stand_upright(source);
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
