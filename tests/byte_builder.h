// Hand-made test files: appends values little-endian (the byte order of every MMD format and of
// the machines odoru runs on). Format tests derive from it to add their texts, names and indices.
#pragma once

#include <cstdint>
#include <cstring>
#include <string_view>
#include <vector>

namespace odoru::test {

struct ByteBuilder {
  std::vector<std::uint8_t> b;

  template <class T>
  void put(T v) {
    std::uint8_t raw[sizeof(T)];
    std::memcpy(raw, &v, sizeof(T));
    b.insert(b.end(), raw, raw + sizeof(T));
  }
  void u8(std::uint8_t v) { put(v); }
  void u16(std::uint16_t v) { put(v); }
  void u32(std::uint32_t v) { put(v); }
  void i32(std::int32_t v) { put(v); }
  void f32(float v) { put(v); }
  void v2(float x, float y) { f32(x), f32(y); }
  void v3(float x, float y, float z) { f32(x), f32(y), f32(z); }
  void v4(float x, float y, float z, float w) { v3(x, y, z), f32(w); }
  void raw(std::string_view s) { b.insert(b.end(), s.begin(), s.end()); }
};

}  // namespace odoru::test
