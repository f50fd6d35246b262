#include "formats/diagnostics.h"

#include <fmt/format.h>

namespace odoru::formats {

std::string describe(const Diagnostic& d, std::string_view file) {
  std::string out;
  if (!file.empty()) out = fmt::format("{}: ", file);
  if (!d.section.empty()) out += d.section;
  if (d.line != 0) {
    out += fmt::format(" at line {} (byte {})", d.line, d.offset);
  } else {
    out += fmt::format(" at byte {}", d.offset);
  }
  out += ": ";
  out += d.what;
  return out;
}

}  // namespace odoru::formats
