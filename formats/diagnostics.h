// Diagnostics shared by every reader and writer: what went wrong, in which section, and where.
//
// Rules (the readers keep them):
//  - No exception crosses the library boundary: readers return Result<T>, writers Result<Done>.
//  - A Diagnostic always says what was expected or found, the section, and the byte offset from
//    the start of the file (text formats also give the 1-based line).
//  - Warnings are for data that was kept or repaired; errors are for input that cannot be read.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace odoru::formats {

// What kind of problem a diagnostic is, so that a program can say it in the user's language (the
// cli's message catalogue) and decide what to do (a locked file is worth a retry) without
// reading the English text. kOther: everything a reader finds inside a file.
enum class Problem : std::uint8_t {
  kOther,
  kNoSuchFile,     // open: the path names nothing
  kIsFolder,       // open: the path is a folder
  kCannotOpen,     // open: permission or another system error (what says which)
  kLocked,         // open/write: another program holds the file (a Windows sharing violation)
  kTooLarge,       // open: over kMaxInputBytes
  kReadFailed,     // open: the read itself failed
  kNotThisFormat,  // signature: not the kind of file the reader reads
  kCut,            // the file ends before the data it announces (a reader keeps what it could)
  kOutputExists,   // write: the output exists and may not be replaced
  kOutputIsInput,  // write: the output is one of the inputs
  kCannotCreate,   // write: no file can be made in the folder
  kWriteFailed,    // write: the bytes did not all reach the disk (full?)
  kCannotReplace,  // write: the finished file could not be moved into place
  kOption,         // a program's own error about its options; `what` is in the user's language
  kSettings,       // a settings file (odoru.toml); `line` says where
};

struct Diagnostic {
  std::string what;          // e.g. "light key count 4294967271 needs 120259083588 bytes, 65 left"
  std::string section;       // e.g. "header", "bone keys", "HIERARCHY"
  std::uint64_t offset = 0;  // byte offset from the start of the file
  std::uint64_t line = 0;    // 1-based line for text formats; 0 for binary ones
  Problem problem = Problem::kOther;
};

using Warnings = std::vector<Diagnostic>;

// One line for a person: "file: section at byte 1234 (line 7): what".
std::string describe(const Diagnostic& d, std::string_view file = {});

struct Done {};

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}
  Result(Diagnostic error) : v_(std::move(error)) {}

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  const Diagnostic& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Diagnostic> v_;
};

}  // namespace odoru::formats
