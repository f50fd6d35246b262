// Access to ../shared/data, the real files nobody here wrote. Tests that need a file skip with a
// message naming it when the folder is absent (a checkout without shared/); with the environment
// variable CI set to "true" (CI, .ci/run) the same message is a failure, not a skip.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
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

// CI=true: every prerequisite of every test must be there.
inline bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && std::strcmp(ci, "true") == 0;
}

}  // namespace odoru::test

// Skips the test with `message` (a stream chain: "a " << b), saying why; under CI=true fails it
// with the same message instead. A statement that returns, as GTEST_SKIP() is (no if/else inside,
// so `if (missing) ODORU_SKIP_OR_FAIL(...);` is unambiguous).
#define ODORU_SKIP_OR_FAIL(message)                                                         \
  return ::testing::internal::AssertHelper(::odoru::test::in_ci()                           \
                                               ? ::testing::TestPartResult::kFatalFailure   \
                                               : ::testing::TestPartResult::kSkip,          \
                                           __FILE__, __LINE__, "") =                        \
             ::testing::Message() << message                                                \
                                  << (::odoru::test::in_ci()                                \
                                          ? " (CI=true: a missing prerequisite is a failure)" \
                                          : " (skipped; under CI=true this fails)")

// Skips the test, naming the file, when a real data file is missing (fails under CI=true).
#define ODORU_REAL_FILE(var, relative)                                                   \
  const std::filesystem::path var = ::odoru::test::shared_data() / (relative);           \
  if (!std::filesystem::exists(var))                                                     \
  ODORU_SKIP_OR_FAIL("real data file " << var.string()                                   \
                     << " is absent (../shared/data not beside the checkout)")
