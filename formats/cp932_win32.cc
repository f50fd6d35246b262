// CP932 through the Win32 API, code page 932 (Windows build: Debian has no ICU for MinGW).
#include "formats/cp932.h"

#include <windows.h>

namespace odoru::formats::text::cp932 {
namespace {

constexpr UINT kCp932 = 932;

// Shift_JIS lead bytes as code page 932 defines them (IsDBCSLeadByteEx agrees; spelled out so
// the rule is visible next to the trail-byte one).
bool is_lead(unsigned char b) { return (b >= 0x81 && b <= 0x9F) || (b >= 0xE0 && b <= 0xFC); }
bool is_trail(unsigned char b) { return (b >= 0x40 && b <= 0x7E) || (b >= 0x80 && b <= 0xFC); }

}  // namespace

Decoded decode_one(const char* p, const char* end) {
  const auto b = static_cast<unsigned char>(*p);
  int len = 1;
  if (is_lead(b)) {
    if (end - p < 2 || !is_trail(static_cast<unsigned char>(p[1]))) return {0, 1, false};
    len = 2;
  }
  wchar_t w[2];
  const int n = MultiByteToWideChar(kCp932, MB_ERR_INVALID_CHARS, p, len, w, 2);
  // Code page 932 maps every pair it lacks to U+30FB or U+FFFD without MB_ERR_INVALID_CHARS;
  // with it, such a pair fails, as ICU's does.
  if (n != 1) return {0, static_cast<std::size_t>(len), false};
  return {static_cast<char32_t>(w[0]), static_cast<std::size_t>(len), true};
}

std::size_t encode_one(char32_t cp, char out[2]) {
  wchar_t w[2];
  const int n = utf16_units(cp, w);
  char buf[8];
  BOOL used_default = FALSE;
  const int len = WideCharToMultiByte(kCp932, WC_NO_BEST_FIT_CHARS, w, n, buf, sizeof buf, nullptr, &used_default);
  if (len <= 0 || len > 2 || used_default) return 0;
  out[0] = buf[0];
  if (len == 2) out[1] = buf[1];
  return static_cast<std::size_t>(len);
}

}  // namespace odoru::formats::text::cp932
