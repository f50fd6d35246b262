// Access to ../shared/data, the real files nobody here wrote. Tests that need a file skip with a
// message naming it when the folder is absent (a checkout without shared/), and run in CI.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace odoru::test {

inline std::filesystem::path shared_data() { return std::filesystem::path(ODORU_SHARED_DATA); }
inline std::filesystem::path source_dir() { return std::filesystem::path(ODORU_SOURCE_DIR); }

inline std::vector<std::uint8_t> slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace odoru::test

// Skips the test, naming the file, when a real data file is missing.
#define ODORU_REAL_FILE(var, relative)                                                   \
  const std::filesystem::path var = ::odoru::test::shared_data() / (relative);           \
  if (!std::filesystem::exists(var))                                                     \
  GTEST_SKIP() << "real data file " << var.string()                                      \
               << " is absent (../shared/data not beside the checkout); skipping"
