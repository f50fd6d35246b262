// CP932 through ICU's "windows-31j" converter (Linux build).
#include "formats/cp932.h"

#include <unicode/ucnv.h>

#include <memory>

namespace odoru::formats::text::cp932 {
namespace {

struct ConverterCloser {
  void operator()(UConverter* c) const { ucnv_close(c); }
};

// One converter per thread: ICU converters carry state and are not thread-safe. The callbacks
// stop at any bad sequence so that formats/text, not ICU's substitution character, decides what
// a person sees.
UConverter* converter() {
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

}  // namespace

Decoded decode_one(const char* p, const char* end) {
  UConverter* conv = converter();
  if (conv == nullptr) return {};
  UErrorCode status = U_ZERO_ERROR;
  const char* q = p;
  const UChar32 c = ucnv_getNextUChar(conv, &q, end, &status);
  if (U_FAILURE(status)) {
    ucnv_reset(conv);
    // ICU has stepped over the bad sequence; make sure we always move on.
    return {0, q > p ? static_cast<std::size_t>(q - p) : 1, false};
  }
  return {static_cast<char32_t>(c), static_cast<std::size_t>(q - p), true};
}

std::size_t encode_one(char32_t cp, char out[2]) {
  UConverter* conv = converter();
  if (conv == nullptr) return 0;
  UChar units[2];
  const int32_t n = utf16_units(cp, units);
  char buf[8];
  UErrorCode status = U_ZERO_ERROR;
  ucnv_resetFromUnicode(conv);
  const int32_t len = ucnv_fromUChars(conv, buf, sizeof buf, units, n, &status);
  if (U_FAILURE(status) || len <= 0 || len > 2) return 0;
  out[0] = buf[0];
  if (len == 2) out[1] = buf[1];
  return static_cast<std::size_t>(len);
}

}  // namespace odoru::formats::text::cp932
