// libFuzzer harness for the vmd reader: any bytes must give a result or an error, never a crash,
// a hang or a huge allocation (run with -rss_limit_mb and -timeout to catch the last two).
#include <cstddef>
#include <cstdint>

#include "formats/vmd.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  odoru::formats::Warnings warnings;
  auto result = odoru::formats::read_vmd(odoru::formats::Bytes(data, size), warnings);
  if (result.ok()) {
    // Whatever was kept must write and read back to the same bytes.
    const auto bytes = odoru::formats::write_vmd(result.value());
    odoru::formats::Warnings again;
    auto reread = odoru::formats::read_vmd(bytes, again);
    if (!reread.ok() || odoru::formats::write_vmd(reread.value()) != bytes) __builtin_trap();
  }
  // inspect's census walks the same bytes without decoding: it must agree on what was kept.
  odoru::formats::Warnings census_warnings;
  auto census = odoru::formats::census_vmd(odoru::formats::Bytes(data, size), census_warnings);
  if (census.ok() != result.ok() || census_warnings.size() != warnings.size()) __builtin_trap();
  if (census.ok()) {
    const auto& m = result.value();
    const auto& c = census.value();
    if (c.bone_keys != m.bones.size() || c.morph_keys != m.morphs.size() || c.ik_keys != m.show_ik.size() ||
        c.sections != m.sections || c.last_frame != odoru::formats::last_frame(m))
      __builtin_trap();
  }
  return 0;
}
