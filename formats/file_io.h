// Whole-file reads and writes that never lose the user's data.
//
// Writes go to a temporary file in the destination's folder, are flushed and checked, then
// renamed over the destination: a failure leaves no partial file and the old file intact.
// Paths are std::filesystem::path, so Japanese names work (on Windows the wide API is used).
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "formats/diagnostics.h"

namespace odoru::formats {

// Largest input odoru reads (1 GiB): bigger than any real motion or model, small enough that a
// mistaken path (a disk image) is refused instead of exhausting memory.
inline constexpr std::uintmax_t kMaxInputBytes = std::uintmax_t{1} << 30;

Result<std::vector<std::uint8_t>> read_file(const std::filesystem::path& path);

enum class Overwrite { kRefuse, kAllow };

// Refuses to overwrite an existing file unless `overwrite` is kAllow.
Result<Done> write_file_atomic(const std::filesystem::path& path,
                               std::span<const std::uint8_t> bytes,
                               Overwrite overwrite = Overwrite::kRefuse);

// UTF-8 text of a path, for messages and JSON.
std::string path_utf8(const std::filesystem::path& path);

}  // namespace odoru::formats
