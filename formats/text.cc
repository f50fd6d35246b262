#include "formats/text.h"

#include <cstring>

#include "formats/cp932.h"

namespace odoru::formats::text {
namespace {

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

// Next code point of UTF-8 text, or kReplacement for a bad sequence. A bad sequence is
// stepped over by its maximal well-formed prefix (at least one byte), the Unicode standard's
// recommended practice (chapter 3, "U+FFFD substitution of maximal subparts"), so one '?' or
// U+FFFD stands for each broken piece. Overlong forms, surrogates and code points past U+10FFFF
// are not well-formed (Table 3-7).
char32_t next_utf8(std::string_view s, std::size_t& i, bool& bad) {
  const auto byte = [&](std::size_t k) { return static_cast<std::uint8_t>(s[k]); };
  const std::uint8_t b0 = byte(i);
  if (b0 < 0x80) {
    ++i;
    return b0;
  }
  std::size_t need = 0;
  std::uint8_t lo = 0x80, hi = 0xBF;  // the range of the second byte; later ones are 80..BF
  char32_t cp = 0;
  if (b0 >= 0xC2 && b0 <= 0xDF) {
    need = 1, cp = b0 & 0x1F;
  } else if (b0 >= 0xE0 && b0 <= 0xEF) {
    need = 2, cp = b0 & 0x0F;
    if (b0 == 0xE0) lo = 0xA0;
    if (b0 == 0xED) hi = 0x9F;
  } else if (b0 >= 0xF0 && b0 <= 0xF4) {
    need = 3, cp = b0 & 0x07;
    if (b0 == 0xF0) lo = 0x90;
    if (b0 == 0xF4) hi = 0x8F;
  } else {
    ++i;
    bad = true;
    return kReplacement;
  }
  std::size_t k = i + 1;
  for (std::size_t n = 0; n < need; ++n, ++k) {
    const bool in_range = k < s.size() && byte(k) >= (n == 0 ? lo : 0x80) && byte(k) <= (n == 0 ? hi : 0xBF);
    if (!in_range) {
      i = k;  // the lead byte and the trail bytes that were right
      bad = true;
      return kReplacement;
    }
    cp = (cp << 6) | (byte(k) & 0x3F);
  }
  i = k;
  return cp;
}

// Single bytes that windows-31j leaves unassigned (ICU rejects them; Windows' code page 932
// maps them to U+0080 and the private-use U+F8F0..U+F8F3). MMD never writes them: they are
// damage, and both backends say so.
bool unassigned_single(std::uint8_t b) { return b == 0x80 || b == 0xA0 || b >= 0xFD; }

// The CP932 bytes of `cp` only when they decode back to `cp`: no one-way (best-fit) mappings,
// which differ between ICU and Windows (ICU sends private-use U+F86F to 0x8782, which reads
// back as U+2116), and a name written must read back as it was.
std::size_t encode_round_trip(char32_t cp, char out[2]) {
  const std::size_t len = cp932::encode_one(cp, out);
  if (len == 0 || unassigned_single(static_cast<std::uint8_t>(out[0]))) return 0;
  const cp932::Decoded back = cp932::decode_one(out, out + len);
  return back.ok && back.size == len && back.code_point == cp ? len : 0;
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
  const char* p = reinterpret_cast<const char*>(in.data());
  const char* const end = p + in.size();
  while (p < end) {
    if (static_cast<std::uint8_t>(*p) < 0x80) {  // CP932 below 0x80 is ASCII (0x5C '\', 0x7E '~')
      out += *p++;
      continue;
    }
    const cp932::Decoded d = unassigned_single(static_cast<std::uint8_t>(*p)) ? cp932::Decoded{} : cp932::decode_one(p, end);
    p += d.size;
    if (!d.ok && invalid) *invalid = true;
    append_utf8(out, d.ok ? d.code_point : kReplacement);
  }
  return out;
}

Encoded utf8_to_cp932(std::string_view utf8) {
  Encoded result;
  std::size_t i = 0;
  while (i < utf8.size()) {
    if (static_cast<std::uint8_t>(utf8[i]) < 0x80) {
      result.bytes += utf8[i++];
      continue;
    }
    bool bad = false;
    const char32_t cp = next_utf8(utf8, i, bad);
    char buf[2];
    const std::size_t len = bad ? 0 : encode_round_trip(cp, buf);
    if (len == 0) {
      result.bytes += '?';
      result.lossless = false;
    } else {
      result.bytes.append(buf, len);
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
