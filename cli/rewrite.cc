#include "cli/rewrite.h"

#include "cli/common.h"

#include <fmt/format.h>

#include <cstdio>
#include <system_error>

#include "formats/bvh.h"
#include "formats/file_io.h"
#include "formats/vmd.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace fs = std::filesystem;


int rewrite_file(const fs::path& in, const fs::path& out, const RewriteOptions& options) {
  std::error_code ec;
  if (fs::exists(out, ec) && fs::equivalent(in, out, ec)) {
    return fail(out, {"the output is the input; odoru never overwrites an input", "write", 0, 0});
  }
  auto bytes = f::read_file(in);
  if (!bytes.ok()) return fail(in, bytes.error());
  const f::Bytes data = bytes.value();

  f::Warnings warnings;
  std::vector<std::uint8_t> written;
  if (f::looks_like_vmd(data)) {
    auto motion = f::read_vmd(data, warnings);
    if (!motion.ok()) return fail(in, motion.error());
    written = f::write_vmd(motion.value());
  } else if (f::looks_like_bvh(data)) {
    auto motion = f::read_bvh(data, warnings);
    if (!motion.ok()) return fail(in, motion.error());
    const std::string text = f::write_bvh(motion.value());
    written.assign(text.begin(), text.end());
  } else {
    return fail(in, {"rewrite reads VMD and BVH files; this is neither", "signature", 0, 0});
  }
  warn_all(in, warnings);
  auto done = f::write_file_atomic(out, written,
                                   options.force ? f::Overwrite::kAllow : f::Overwrite::kRefuse);
  if (!done.ok()) return fail(out, done.error());
  const bool identical = written.size() == data.size() &&
                         std::equal(written.begin(), written.end(), data.begin());
  fmt::print("{} -> {}: {} bytes{}\n", f::path_utf8(in), f::path_utf8(out), written.size(),
             identical ? ", byte-identical"
                       : warnings.empty() ? "" : ", damaged parts dropped (see warnings)");
  return 0;
}

}  // namespace odoru::cli
