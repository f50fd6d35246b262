// libFuzzer harness for the pmx reader: any bytes must give a result or an error, never a crash,
// a hang or a huge allocation (run with -rss_limit_mb and -timeout to catch the last two).
#include <cstddef>
#include <cstdint>

#include "formats/pmx.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  odoru::formats::Warnings warnings;
  auto result = odoru::formats::read_pmx(odoru::formats::Bytes(data, size), warnings);
  (void)result.ok();
  return 0;
}
