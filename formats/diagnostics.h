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

struct Diagnostic {
  std::string what;          // e.g. "light key count 4294967271 needs 120259083588 bytes, 65 left"
  std::string section;       // e.g. "header", "bone keys", "HIERARCHY"
  std::uint64_t offset = 0;  // byte offset from the start of the file
  std::uint64_t line = 0;    // 1-based line for text formats; 0 for binary ones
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
