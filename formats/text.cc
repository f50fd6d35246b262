#include "formats/text.h"

#include <unicode/ucnv.h>
#include <unicode/utf8.h>

#include <cstring>
#include <memory>

namespace odoru::formats::text {
namespace {

struct ConverterCloser {
  void operator()(UConverter* c) const { ucnv_close(c); }
};

// One converter per thread: ICU converters carry state and are not thread-safe. The callbacks
// stop at any bad sequence so that this code, not ICU's substitution character, decides what
// a person sees.
UConverter* cp932() {
  thread_local std::unique_ptr<UConverter, ConverterCloser> conv = [] {
    UErrorCode status = U_ZERO_ERROR;
    UConverter* c = ucnv_open("windows-31j", &status);
    if (U_FAILURE(status)) return std::unique_ptr<UConverter, ConverterCloser>();
    ucnv_setToUCallBack(c, UCNV_TO_U_CALLBACK_STOP, nullptr, nullptr, nullptr, &status);
    ucnv_setFromUCallBack(c, UCNV_FROM_U_CALLBACK_STOP, nullptr, nullptr, nullptr, &status);
    return std::unique_ptr<UConverter, ConverterCloser>(c);
  }();
  return conv.get();
}

void append_utf8(std::string& out, char32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

constexpr char32_t kReplacement = 0xFFFD;

// Next code point of UTF-8 text, or kReplacement (advancing one byte) for a bad sequence.
char32_t next_utf8(std::string_view s, std::size_t& i, bool& bad) {
  UChar32 c;
  auto pos = static_cast<int32_t>(i);
  U8_NEXT(reinterpret_cast<const uint8_t*>(s.data()), pos, static_cast<int32_t>(s.size()), c);
  i = static_cast<std::size_t>(pos);
  if (c < 0) {
    bad = true;
    return kReplacement;
  }
  return static_cast<char32_t>(c);
}

}  // namespace

Bytes until_nul(Bytes field) {
  const void* nul = std::memchr(field.data(), 0, field.size());
  if (nul == nullptr) return field;
  return field.first(static_cast<const std::uint8_t*>(nul) - field.data());
}

std::string cp932_to_utf8(Bytes in, bool* invalid) {
  std::string out;
  out.reserve(in.size() * 3 / 2);
  UConverter* conv = cp932();
  const char* p = reinterpret_cast<const char*>(in.data());
  const char* const end = p + in.size();
  while (p < end) {
    const auto b = static_cast<std::uint8_t>(*p);
    if (b < 0x80) {  // CP932's single-byte range below 0x80 is ASCII (0x5C is '\', 0x7E '~')
      out += *p++;
      continue;
    }
    UErrorCode status = U_ZERO_ERROR;
    const char* before = p;
    UChar32 c = conv != nullptr ? ucnv_getNextUChar(conv, &p, end, &status) : 0xFFFD;
    if (conv == nullptr || U_FAILURE(status)) {
      ucnv_reset(conv);
      c = kReplacement;
      if (invalid) *invalid = true;
      // ICU has stepped over the bad sequence (an unassigned pair costs both bytes, a lead byte
      // followed by ASCII only the lead byte); make sure we always move on.
      if (p <= before) p = before + 1;
    }
    append_utf8(out, static_cast<char32_t>(c));
  }
  return out;
}

Encoded utf8_to_cp932(std::string_view utf8) {
  Encoded result;
  UConverter* conv = cp932();
  std::size_t i = 0;
  while (i < utf8.size()) {
    if (static_cast<std::uint8_t>(utf8[i]) < 0x80) {
      result.bytes += utf8[i++];
      continue;
    }
    bool bad = false;
    const char32_t cp = next_utf8(utf8, i, bad);
    UChar units[2];
    int32_t n = 0;
    if (cp < 0x10000) {
      units[n++] = static_cast<UChar>(cp);
    } else {
      units[n++] = static_cast<UChar>(0xD7C0 + (cp >> 10));
      units[n++] = static_cast<UChar>(0xDC00 | (cp & 0x3FF));
    }
    char buf[8];
    UErrorCode status = U_ZERO_ERROR;
    int32_t len = 0;
    if (!bad && conv != nullptr) {
      ucnv_resetFromUnicode(conv);
      len = ucnv_fromUChars(conv, buf, sizeof buf, units, n, &status);
    }
    if (bad || conv == nullptr || U_FAILURE(status) || len <= 0) {
      result.bytes += '?';
      result.lossless = false;
    } else {
      result.bytes.append(buf, static_cast<std::size_t>(len));
    }
  }
  return result;
}

std::string utf16le_to_utf8(Bytes in, bool* invalid) {
  std::string out;
  out.reserve(in.size() * 3 / 2);
  const std::size_t units = in.size() / 2;
  auto unit = [&](std::size_t k) -> char32_t { return in[2 * k] | (in[2 * k + 1] << 8); };
  for (std::size_t k = 0; k < units; ++k) {
    char32_t u = unit(k);
    if (u >= 0xD800 && u <= 0xDBFF && k + 1 < units && unit(k + 1) >= 0xDC00 &&
        unit(k + 1) <= 0xDFFF) {
      u = 0x10000 + ((u - 0xD800) << 10) + (unit(k + 1) - 0xDC00);
      ++k;
    } else if (u >= 0xD800 && u <= 0xDFFF) {
      u = kReplacement;
      if (invalid) *invalid = true;
    }
    append_utf8(out, u);
  }
  if (in.size() % 2 != 0) {
    append_utf8(out, kReplacement);
    if (invalid) *invalid = true;
  }
  return out;
}

std::string utf8_to_utf16le(std::string_view utf8) {
  std::string out;
  auto put = [&](char32_t u) {
    out += static_cast<char>(u & 0xFF);
    out += static_cast<char>(u >> 8);
  };
  std::size_t i = 0;
  while (i < utf8.size()) {
    bool bad = false;
    const char32_t cp = next_utf8(utf8, i, bad);
    if (cp >= 0x10000) {
      put(0xD7C0 + (cp >> 10));
      put(0xDC00 | (cp & 0x3FF));
    } else {
      put(cp);
    }
  }
  return out;
}

bool is_valid_utf8(std::string_view s) {
  std::size_t i = 0;
  bool bad = false;
  while (i < s.size() && !bad) next_utf8(s, i, bad);
  return !bad;
}

std::string repair_utf8(std::string_view s, bool* invalid) {
  std::string out;
  out.reserve(s.size() + 8);
  std::size_t i = 0;
  while (i < s.size()) {
    std::size_t next = i;
    bool bad = false;
    next_utf8(s, next, bad);
    if (bad) {
      append_utf8(out, kReplacement);  // for one bad byte, then resynchronise
      if (invalid) *invalid = true;
      ++i;
    } else {
      out.append(s.substr(i, next - i));
      i = next;
    }
  }
  return out;
}

bool name_matches(Bytes key_field, std::string_view name_utf8) {
  const Encoded enc = utf8_to_cp932(name_utf8);
  const std::string_view cut = truncate_raw(enc.bytes, key_field.size());
  const Bytes key = until_nul(key_field);
  return key.size() == cut.size() && std::memcmp(key.data(), cut.data(), cut.size()) == 0;
}

}  // namespace odoru::formats::text
