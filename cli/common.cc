#include "cli/common.h"

#include <fmt/format.h>

#include "formats/file_io.h"
#include "formats/pmd.h"
#include "formats/pmx.h"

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

}  // namespace odoru::cli
