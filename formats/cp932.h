// The one platform-specific piece of formats/text: one CP932 character at a time, through ICU
// ("windows-31j", formats/cp932_icu.cc) on Linux and through the Win32 API (code page 932,
// formats/cp932_win32.cc) on Windows, where Debian has no ICU for MinGW. Both backends give the
// same bytes: tests/formats/text_test.cc runs unchanged on both builds.
#pragma once

#include <cstddef>

namespace odoru::formats::text::cp932 {

struct Decoded {
  char32_t code_point = 0;  // meaningful only when ok
  std::size_t size = 1;     // bytes consumed, >= 1 even when not ok
  bool ok = false;
};

// Decodes the character starting at p (p < end, *p >= 0x80). A byte sequence that is not CP932
// is not ok; `size` then says how much of it to step over: both bytes of a well-formed but
// unassigned pair, only the lead byte when the next byte cannot be a trail byte (so the next
// character, often ASCII, is not swallowed).
Decoded decode_one(const char* p, const char* end);

// The UTF-16 code units of a code point (both backends speak UTF-16): 1 or 2 written to out.
template <class Unit>
int utf16_units(char32_t cp, Unit out[2]) {
  if (cp < 0x10000) {
    out[0] = static_cast<Unit>(cp);
    return 1;
  }
  out[0] = static_cast<Unit>(0xD7C0 + (cp >> 10));
  out[1] = static_cast<Unit>(0xDC00 | (cp & 0x3FF));
  return 2;
}

// Writes the CP932 bytes of `code_point` (not ASCII) to out; returns 1 or 2, or 0 when CP932
// has no round-trip code for it (no best-fit substitutes: a name must come back as it was).
std::size_t encode_one(char32_t code_point, char out[2]);

}  // namespace odoru::formats::text::cp932
