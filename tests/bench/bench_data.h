// The real files the benchmarks read: ../shared/data, or $ODORU_DATA.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

namespace odoru::bench {

inline std::filesystem::path data_dir() {
  const char* env = std::getenv("ODORU_DATA");
  return env ? std::filesystem::path(env) : std::filesystem::path(ODORU_SHARED_DATA);
}

inline std::vector<std::uint8_t> slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace odoru::bench
