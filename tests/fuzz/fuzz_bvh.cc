// libFuzzer harness for the bvh reader: any bytes must give a result or an error, never a crash,
// a hang or a huge allocation (run with -rss_limit_mb and -timeout to catch the last two).
#include <cstddef>
#include <cstdint>

#include "formats/bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  odoru::formats::Warnings warnings;
  auto result = odoru::formats::read_bvh(odoru::formats::Bytes(data, size), warnings);
  // inspect's pass checks every value without storing it: the same verdict, the same counts.
  odoru::formats::Warnings skip_warnings;
  auto skipped = odoru::formats::read_bvh(odoru::formats::Bytes(data, size), skip_warnings,
                                          odoru::formats::BvhValues::kSkip);
  if (skipped.ok() != result.ok() || skip_warnings.size() != warnings.size()) __builtin_trap();
  if (result.ok() && (skipped.value().frame_count != result.value().frame_count || !skipped.value().values.empty()))
    __builtin_trap();
  return 0;
}
