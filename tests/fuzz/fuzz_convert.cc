// libFuzzer harness for the whole conversion (issue 11): BVH bytes through `odoru convert` onto
// the default skeleton, with style none and happy and keys on a 120 BPM beat grid (style none
// with --feet follow, happy with the default plant, so both leg modes are fuzzed). Any bytes
// must give a written VMD or an error, never a crash or a hang; a VMD that is written must read
// back, with every key's position and rotation finite (a finding aborts).
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "cli/convert.h"
#include "formats/vmd.h"

namespace {

namespace fs = std::filesystem;

const fs::path& work_dir();

void remove_work_dir() {
  std::error_code ec;
  fs::remove_all(work_dir(), ec);
}

// A folder of this process's own, removed at exit (registered once the path exists, so the
// removal runs before the path is destroyed).
const fs::path& work_dir() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("odoru-fuzz-convert-" + std::to_string(getpid()));
    fs::create_directories(d);
    return d;
  }();
  static const bool cleanup = (std::atexit(remove_work_dir), true);
  (void)cleanup;
  return dir;
}

void check_written(const fs::path& out) {
  std::ifstream in(out, std::ios::binary);
  const std::vector<std::uint8_t> bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  odoru::formats::Warnings w;
  auto vmd = odoru::formats::read_vmd(bytes, w);
  if (!vmd.ok()) std::abort();  // odoru wrote a VMD it cannot read back
  for (const auto& k : vmd.value().bones) {
    for (float v : k.position)
      if (!std::isfinite(v)) std::abort();
    for (float v : k.rotation)
      if (!std::isfinite(v)) std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fs::path in = work_dir() / "in.bvh", out = work_dir() / "out.vmd";
  {
    std::ofstream f(in, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  for (const char* style : {"none", "happy"}) {
    odoru::cli::ConvertOptions o;
    o.style = style;
    o.feet_follow = std::string(style) == "none";
    o.bpm = 120;
    o.force = true;
    o.quiet = true;
    std::error_code ec;
    fs::remove(out, ec);
    const odoru::cli::ConvertOutcome r = odoru::cli::convert_one(in, out, o);
    if (r.status == 0) check_written(out);
  }
  return 0;
}
