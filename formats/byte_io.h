// Bounded little-endian cursor over a byte buffer, and its writing twin.
//
// Every read checks the bytes left first and consumes nothing on failure, so a reader can report
// the exact offset of the first record that does not fit. Counts are checked with
// fits(count, record_size), written so that count * record_size cannot overflow.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>
#include <type_traits>
#include <vector>

namespace odoru::formats {

static_assert(std::endian::native == std::endian::little,
              "the readers copy little-endian file data directly into host values");

using Bytes = std::span<const std::uint8_t>;

class ByteReader {
 public:
  explicit ByteReader(Bytes data) : data_(data) {}

  std::size_t offset() const { return pos_; }
  std::size_t remaining() const { return data_.size() - pos_; }
  bool at_end() const { return pos_ == data_.size(); }
  Bytes rest() const { return data_.subspan(pos_); }

  // True when `count` records of `record_size` bytes fit in what is left.
  bool fits(std::uint64_t count, std::uint64_t record_size) const {
    return record_size == 0 || count <= remaining() / record_size;
  }

  bool read_bytes(void* out, std::size_t n) {
    if (n > remaining()) return false;
    if (n != 0) std::memcpy(out, data_.data() + pos_, n);
    pos_ += n;
    return true;
  }

  // Arithmetic values and arrays of them (std::array<float, 3>, std::array<uint8_t, 15>, ...).
  template <class T>
  bool read(T& out) {
    static_assert(std::is_trivially_copyable_v<T>);
    return read_bytes(&out, sizeof(T));
  }

  bool view(std::size_t n, Bytes& out) {
    if (n > remaining()) return false;
    out = data_.subspan(pos_, n);
    pos_ += n;
    return true;
  }

  bool skip(std::size_t n) {
    if (n > remaining()) return false;
    pos_ += n;
    return true;
  }

  void seek(std::size_t pos) { pos_ = pos <= data_.size() ? pos : data_.size(); }

 private:
  Bytes data_;
  std::size_t pos_ = 0;
};

class ByteWriter {
 public:
  explicit ByteWriter(std::vector<std::uint8_t>& out) : out_(out) {}

  void write_bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    out_.insert(out_.end(), b, b + n);
  }
  template <class T>
  void write(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    write_bytes(&v, sizeof(T));
  }
  void write(Bytes b) { write_bytes(b.data(), b.size()); }
  std::size_t size() const { return out_.size(); }

 private:
  std::vector<std::uint8_t>& out_;
};

}  // namespace odoru::formats
