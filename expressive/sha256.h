// SHA-256 (FIPS 180-4) of a byte string: the provenance of a learned style preset names the
// files it was learned from by their digest, so a preset can be checked against the takes it
// claims (DESIGN.md "learn"). Small and self-contained: no dependency beyond the standard library.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace odoru::expressive {

// Incremental: update() any number of times, then digest() once.
class Sha256 {
 public:
  Sha256();
  void update(std::span<const std::uint8_t> bytes);
  void update(std::string_view text);
  std::array<std::uint8_t, 32> digest();  // finishes; the object must not be updated after

 private:
  void block(const std::uint8_t* p);  // one 64-byte block
  std::array<std::uint32_t, 8> h_;
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t buffered_ = 0;
  std::uint64_t length_ = 0;  // bytes hashed so far
};

// Lower-case hexadecimal, 64 characters (as sha256sum prints it).
std::string sha256_hex(std::span<const std::uint8_t> bytes);
std::string sha256_hex(std::string_view text);

}  // namespace odoru::expressive
