// Text as MMD files store it: CP932 (Microsoft's Shift_JIS, ICU "windows-31j") in VMD, PMD and
// VPD; UTF-16LE or UTF-8 in PMX. The rest of odoru speaks UTF-8.
//
// Names read from files stay raw bytes in the format structs (so a rewrite is byte-identical);
// these functions decode them for people and encode people's names for matching.
// Never the process's locale: CP932 is always CP932, whatever the machine's code page.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace odoru::formats::text {

using Bytes = std::span<const std::uint8_t>;

// The bytes of a fixed-size name field up to (not including) the first NUL; the whole field when
// it has none. Padding after the NUL (0x00 from new MMD, 0xFD from old MMD and PMD) is dropped.
Bytes until_nul(Bytes field);

// CP932 bytes to UTF-8. A byte sequence that is not CP932 (a lone lead byte where MMD cut a name
// mid-character, an unassigned code) becomes U+FFFD and sets *invalid. Stops at nothing: pass
// until_nul(field) for a name.
std::string cp932_to_utf8(Bytes cp932, bool* invalid = nullptr);

struct Encoded {
  std::string bytes;      // CP932
  bool lossless = true;   // false when a character has no CP932 code ('?' stands for it)
};
// UTF-8 to CP932. Invalid UTF-8 and characters CP932 lacks become '?'.
Encoded utf8_to_cp932(std::string_view utf8);

// UTF-16LE (PMX) to UTF-8. Unpaired surrogates and an odd trailing byte become U+FFFD.
std::string utf16le_to_utf8(Bytes utf16le, bool* invalid = nullptr);
// UTF-8 to UTF-16LE bytes (for building PMX files in tests and tools).
std::string utf8_to_utf16le(std::string_view utf8);

// True when the bytes are well-formed UTF-8 (PMX with encoding flag 1).
bool is_valid_utf8(std::string_view bytes);
// The bytes with every byte that does not start a well-formed UTF-8 sequence replaced by U+FFFD
// (one U+FFFD per bad byte, then decoding resumes at the next byte); sets *invalid when any was
// replaced. Well-formed UTF-8 comes back unchanged.
std::string repair_utf8(std::string_view bytes, bool* invalid = nullptr);

// MMD cuts names by raw bytes, even inside a double-byte character: keep that exact behaviour.
inline std::string_view truncate_raw(std::string_view cp932, std::size_t max_bytes) {
  return cp932.substr(0, max_bytes < cp932.size() ? max_bytes : cp932.size());
}

// A fixed-size name field as MMD writes it: the bytes cut to N, then NUL, then `pad` bytes.
template <std::size_t N>
std::array<std::uint8_t, N> to_field(std::string_view cp932, std::uint8_t pad = 0) {
  std::array<std::uint8_t, N> field;
  field.fill(pad);
  const std::string_view cut = truncate_raw(cp932, N);
  for (std::size_t i = 0; i < cut.size(); ++i) field[i] = static_cast<std::uint8_t>(cut[i]);
  if (cut.size() < N) field[cut.size()] = 0;
  return field;
}

// Does a VMD key's raw name field refer to the model bone called `name_utf8`? Compared the way
// MMD does: encode the bone name to CP932, cut it to the field's size, compare the bytes up to
// the field's first NUL.
bool name_matches(Bytes key_field, std::string_view name_utf8);

}  // namespace odoru::formats::text
