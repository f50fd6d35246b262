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

#include "formats/byte_io.h"
#include "formats/diagnostics.h"

namespace odoru::formats {

// Largest input odoru reads (1 GiB): bigger than any real motion or model, small enough that a
// mistaken path (a disk image) is refused instead of exhausting memory.
inline constexpr std::uintmax_t kMaxInputBytes = std::uintmax_t{1} << 30;

Result<std::vector<std::uint8_t>> read_file(const std::filesystem::path& path);

// A whole file in memory, never zeroed first. On Linux a regular file of 1 MiB or more is mapped
// read-only with all its pages present (no copy, no page fault per 4 KiB); elsewhere, and for
// smaller files, it is read in one go into memory committed in one call. What the main inputs
// are read with; move-only. Should another program cut a mapped file short while odoru reads
// it, odoru says so and exits with status 1 (SIGBUS handler) rather than read past its end.
class FileBytes {
 public:
  FileBytes() = default;
  FileBytes(FileBytes&& other) noexcept;
  FileBytes& operator=(FileBytes&& other) noexcept;
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;
  ~FileBytes() { release(); }

  Bytes bytes() const { return {data_, size_}; }
  operator Bytes() const { return bytes(); }
  const std::uint8_t* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  friend Result<FileBytes> load_file(const std::filesystem::path& path);
  void release();

  std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t capacity_ = 0;  // what was allocated (the file may have shrunk while read)
  bool pages_ = false;        // allocated as pages of its own (else new[])
};

// The same errors as read_file.
Result<FileBytes> load_file(const std::filesystem::path& path);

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
