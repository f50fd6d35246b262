#include "cli/learn.h"

#include <fmt/format.h>

#include <cstdint>
#include <span>
#include <string>
#include <utility>

#include "cli/common.h"
#include "expressive/learn.h"
#include "expressive/weight_effort.h"
#include "formats/bvh.h"
#include "formats/file_io.h"
#include "formats/vmd.h"
#include "retarget/bone_map.h"
#include "retarget/bvh_source.h"
#include "retarget/mmd_skeleton.h"
#include "retarget/mmd_source.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace rt = odoru::retarget;
namespace ex = odoru::expressive;
namespace fs = std::filesystem;


int learn_files(const fs::path& natural, const fs::path& styled, const fs::path& out, const LearnCliOptions& o) {
  std::error_code ec;
  for (const fs::path* in : {&natural, &styled})
    if (fs::exists(out, ec) && fs::equivalent(*in, out, ec))
      return fail(out, {"the output is an input; odoru never overwrites an input", "write", 0, 0});
  if (!o.force && fs::exists(out, ec))
    return fail(out, {"the output exists; pass --force to overwrite it", "write", 0, 0});

  auto nat = load_take(natural, rt::default_skeleton(), "learn");
  if (!nat.ok()) return fail(natural, nat.error());
  auto sty = load_take(styled, rt::default_skeleton(), "learn");
  if (!sty.ok()) return fail(styled, sty.error());

  ex::LearnOptions lo;
  lo.name = o.name.empty() ? f::path_utf8(out.stem()) : o.name;
  lo.natural_label = f::path_utf8(natural.filename());
  lo.styled_label = f::path_utf8(styled.filename());
  lo.euler_orders = nat.value().orders;
  ex::LearnReport rep;
  auto preset = ex::learn_style(nat.value().skeleton, nat.value().motion, sty.value().skeleton, sty.value().motion,
                                lo, &rep);
  if (!preset.ok()) return fail(natural, preset.error());

  const std::string json = ex::style_to_json(preset.value());
  auto done = f::write_file_atomic(out, std::span(reinterpret_cast<const std::uint8_t*>(json.data()), json.size()),
                                   o.force ? f::Overwrite::kAllow : f::Overwrite::kRefuse);
  if (!done.ok()) return fail(out, done.error());
  if (!o.quiet) {
    const ex::StylePreset& p = preset.value();
    fmt::print("{}: learned \"{}\" from {} segments ({}): timing amount {:.3f} s ({:.2f} frames at 30 fps), "
               "peak at {:.2f} of the segment, start with {}; knee ratio {:.3f} ({} bends)\n",
               f::path_utf8(out), p.name, rep.segments.size(), rep.letters, p.timing.amount_seconds,
               rep.amount_frames, p.timing.peak_fraction, p.timing.start_with_b ? 'B' : 'A', p.knee_ratio,
               rep.bends.size());
  }
  return 0;
}

}  // namespace odoru::cli
