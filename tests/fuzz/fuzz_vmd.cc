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
  return 0;
}
