// The odoru executable a CLI test runs: $ODORU_BIN when set (to test another build's), else the
// one its test target was built with (the ODORU_BIN compile definition, tests/cli/CMakeLists.txt).
#pragma once

#include <cstdlib>
#include <filesystem>

#include "child_process.h"

namespace odoru::test {

inline std::filesystem::path odoru_bin() {
  const char* env = std::getenv("ODORU_BIN");
  return u8path(env ? env : ODORU_BIN);
}

}  // namespace odoru::test
