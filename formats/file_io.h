// Whole-file reads and writes that never lose the user's data.
//
// A write goes to a temporary file in the destination's folder, is flushed to the disk, and only
// then takes the destination's name, so a failure or a kill at any moment leaves the old file
// intact. The temporary file cannot outlive the process either: on Linux it has no name until
// it is complete (O_TMPFILE, then linkat; a named ".NAME.XXXXXXXX.tmp" where the filesystem lacks
// O_TMPFILE, removed on SIGINT/SIGTERM/SIGHUP), on Windows it is delete-pending while written
// (FileDispositionInfo), so Windows removes it if the process dies. The rename itself is one
// system call: rename/linkat on Linux, MoveFileExW on Windows. Without kAllow an existing
// destination is never replaced, not even one created between the check and the rename
// (linkat and MoveFileExW without MOVEFILE_REPLACE_EXISTING fail on an existing name).
//
// Paths are std::filesystem::path, so Japanese names work: the wide API on Windows (CreateFileW,
// MoveFileExW), bytes on Linux. Errors carry a Problem, so callers can say them in the user's
// language: a file another program holds open (a Windows sharing violation) is kLocked.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "formats/diagnostics.h"

namespace odoru::formats {

// Largest input odoru reads (1 GiB): bigger than any real motion or model, small enough that a
// mistaken path (a disk image) is refused instead of exhausting memory.
inline constexpr std::uintmax_t kMaxInputBytes = std::uintmax_t{1} << 30;

Result<std::vector<std::uint8_t>> read_file(const std::filesystem::path& path);

enum class Overwrite { kRefuse, kAllow };

// Refuses to replace an existing file unless `overwrite` is kAllow.
Result<Done> write_file_atomic(const std::filesystem::path& path, std::span<const std::uint8_t> bytes,
                               Overwrite overwrite = Overwrite::kRefuse);

// UTF-8 text of a path, for messages and JSON.
std::string path_utf8(const std::filesystem::path& path);
// A path from UTF-8 text (a command line, a setting, JSON).
std::filesystem::path path_from_utf8(std::string_view utf8);

// Test hook, for the tests that kill a conversion in the middle of a write: when the environment
// variable ODORU_TEST_STALL_WRITE names a file, write_file_atomic writes half of its bytes, creates
// that file and waits (60 s) before going on. Nothing else reads it.
inline constexpr const char* kStallWriteVariable = "ODORU_TEST_STALL_WRITE";

}  // namespace odoru::formats
