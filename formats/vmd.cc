#include "formats/vmd.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string_view>
#include <thread>
#include <vector>

#include "formats/text.h"

namespace odoru::formats {
namespace {

constexpr std::string_view kSignatureV2 = "Vocaloid Motion Data 0002";
constexpr std::string_view kSignatureOld = "Vocaloid Motion Data file";
constexpr std::size_t kSignatureCompare = 25;  // bytes after these 25 are NUL and junk

// A name field's bytes up to its NUL, zero-padded: equal keys are equal names.
using NameKey = std::array<std::uint64_t, 3>;  // room for the 20-byte IK names

// The same for a 15-byte name whose record holds at least 16 bytes from it (bone and morph
// records: 111 and 23 bytes), without a branch per byte: two 64-bit words (little-endian, as
// every platform odoru builds for), the first zero byte found by the word trick (the lowest
// byte flagged by (w - 0x01..) & ~w & 0x80.. is always a true zero), the bytes from it cleared.
// inspect of the 45 MB VMD spent most of its time in the byte loop's mispredicted branches.
NameKey name_key15(const std::uint8_t* field) {
  static_assert(std::endian::native == std::endian::little, "name_key15 reads little-endian words");
  std::uint64_t w[2];
  std::memcpy(w, field, sizeof w);
  w[1] &= 0x00FFFFFFFFFFFFFFull;  // byte 15 is the frame's, not the name's
  NameKey key{0, 0, 0};
  for (int i = 0; i < 2; ++i) {
    const std::uint64_t zero = (w[i] - 0x0101010101010101ull) & ~w[i] & 0x8080808080808080ull;
    if (zero != 0) {
      const int bytes = std::countr_zero(zero) / 8;
      key[i] = bytes == 0 ? 0 : w[i] & (~0ull >> (64 - 8 * bytes));
      return key;
    }
    key[i] = w[i];
  }
  return key;
}

NameKey name_key(const std::uint8_t* field, std::size_t size) {
  std::array<std::uint8_t, sizeof(NameKey)> b{};
  // A plain loop: for 15 or 20 bytes it beats a library memchr call (measured: 40 % of inspect).
  for (std::size_t i = 0; i < size && field[i] != 0; ++i) b[i] = field[i];
  NameKey key;
  std::memcpy(key.data(), b.data(), sizeof key);
  return key;
}

// The distinct names seen, in an open-addressing table (power-of-two size, at most half full).
class NameSet {
 public:
  // True when `key` was not in the set before.
  bool insert(const NameKey& key) {
    if (2 * (count_ + 1) > slots_.size()) grow();
    std::size_t i = hash(key) & (slots_.size() - 1);
    while (used_[i]) {
      if (slots_[i] == key) return false;
      i = (i + 1) & (slots_.size() - 1);
    }
    used_[i] = 1;
    slots_[i] = key;
    ++count_;
    return true;
  }
  std::size_t size() const { return count_; }

 private:
  static std::size_t hash(const NameKey& k) {
    std::uint64_t h = (k[0] ^ (k[1] * 0x9E3779B97F4A7C15ull) ^ (k[2] * 0xC2B2AE3D27D4EB4Full)) * 0xFF51AFD7ED558CCDull;
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
  void grow() {
    std::vector<NameKey> old_slots = std::move(slots_);
    std::vector<std::uint8_t> old_used = std::move(used_);
    slots_.assign(old_slots.empty() ? 64 : 2 * old_slots.size(), NameKey{});
    used_.assign(slots_.size(), 0);
    count_ = 0;
    for (std::size_t i = 0; i < old_slots.size(); ++i)
      if (old_used[i]) insert(old_slots[i]);
  }
  std::vector<NameKey> slots_;
  std::vector<std::uint8_t> used_;
  std::size_t count_ = 0;
};

// The name check is the first touch of each record: asking for the records this far ahead hides
// part of the memory's latency (inspect of the 45 MB VMD: 44 -> 38 ms of CPU with name_key15).
constexpr std::size_t kPrefetchAhead = 32;  // records (3.5 KB of bone keys)
inline void prefetch(const std::uint8_t* p) {
#if defined(__GNUC__) || defined(__clang__)
  __builtin_prefetch(p);
#else
  (void)p;
#endif
}

enum class NameKind { kBone, kMorph, kIk };

// Counts the distinct names of each kind, comparing raw bytes (no string per key), and checks
// each distinct name's CP932 once; warns once per file for names that are not valid CP932.
class NameChecker {
 public:
  explicit NameChecker(Warnings& warnings) : warnings_(warnings) {}

  void check(const std::uint8_t* field, std::size_t size, std::size_t offset, NameKind kind) {
    const NameKey key = size == 15 ? name_key15(field) : name_key(field, size);
    Last& last = last_[static_cast<int>(kind)];
    if (last.valid && key == last.key) return;  // keys of one bone usually come together
    last = {key, true};
    if (!sets_[static_cast<int>(kind)].insert(key) || warned_) return;
    validate(field, size, offset, kind);
  }

  // check() for each of `count` records of `size` bytes from `records` (offset `at` in the file),
  // the name being the first 15 bytes of each. A long run (a 45 MB dance's 400,000 bone keys) is
  // split in two: a second thread collects the distinct names of the second half, in file order,
  // which are then checked after the first half's, so the counts and the warning (the first bad
  // name of the file) are those of one pass.
  void check_run(const std::uint8_t* records, std::size_t count, std::size_t size, std::size_t at, NameKind kind) {
    if (count < kSplitNames || std::thread::hardware_concurrency() < 2) {
      for (std::size_t i = 0; i < count; ++i) {
        if (i + kPrefetchAhead < count) prefetch(records + (i + kPrefetchAhead) * size);
        check(records + i * size, 15, at + i * size, kind);
      }
      return;
    }
    const std::size_t half = count / 2;
    std::vector<std::size_t> firsts;  // record indices of the second half's first occurrences
    std::thread second([&] {
      NameSet seen;
      Last last;
      for (std::size_t i = half; i < count; ++i) {
        if (i + kPrefetchAhead < count) prefetch(records + (i + kPrefetchAhead) * size);
        const NameKey key = name_key15(records + i * size);
        if (last.valid && key == last.key) continue;
        last = {key, true};
        if (seen.insert(key)) firsts.push_back(i);
      }
    });
    for (std::size_t i = 0; i < half; ++i) {
      if (i + kPrefetchAhead < half) prefetch(records + (i + kPrefetchAhead) * size);
      check(records + i * size, 15, at + i * size, kind);
    }
    second.join();
    for (std::size_t i : firsts) {
      if (sets_[static_cast<int>(kind)].insert(name_key15(records + i * size)) && !warned_)
        validate(records + i * size, 15, at + i * size, kind);
    }
    last_[static_cast<int>(kind)] = {name_key15(records + (count - 1) * size), true};
  }

 private:
  // Warns (once per file) when the name is not valid CP932.
  void validate(const std::uint8_t* field, std::size_t size, std::size_t offset, NameKind kind) {
    bool invalid = false;
    const std::string decoded = text::cp932_to_utf8(text::until_nul(Bytes(field, size)), &invalid);
    if (invalid) {
      static constexpr const char* kWhat[] = {"bone", "morph", "IK bone"};
      warnings_.push_back({fmt::format("{} name \"{}\" is not valid CP932 (shown with U+FFFD; its "
                                       "bytes are kept); later bad names are not reported",
                                       kWhat[static_cast<int>(kind)], decoded),
                           "names", offset, 0});
      warned_ = true;
    }
  }

 public:
  std::size_t distinct(NameKind kind) const { return sets_[static_cast<int>(kind)].size(); }

 private:
  // Runs of at least this many records are checked on two threads.
  static constexpr std::size_t kSplitNames = 65536;
  struct Last {
    NameKey key{};
    bool valid = false;
  };
  Warnings& warnings_;
  Last last_[3];
  NameSet sets_[3];
  bool warned_ = false;
};

struct SectionInfo {
  const char* name;
  std::size_t record_size;  // 0 for the variable-size show/IK records
};
constexpr SectionInfo kSections[6] = {
    {"bone keys", kVmdBoneKeySize},         {"morph keys", kVmdMorphKeySize},
    {"camera keys", kVmdCameraKeySize},     {"light keys", kVmdLightKeySize},
    {"self-shadow keys", kVmdSelfShadowKeySize}, {"show/IK keys", 0},
};

// Record decoders: `p` points at a whole record (the walker has checked that it fits).
template <class T>
const std::uint8_t* take(const std::uint8_t* p, T& out) {
  std::memcpy(&out, p, sizeof(T));
  return p + sizeof(T);
}
void decode(const std::uint8_t* p, BoneKey& k) {
  p = take(take(take(take(p, k.name), k.frame), k.position), k.rotation);
  take(p, k.interpolation.bytes);
}
void decode(const std::uint8_t* p, MorphKey& k) { take(take(take(p, k.name), k.frame), k.weight); }
void decode(const std::uint8_t* p, CameraKey& k) {
  p = take(take(take(take(p, k.frame), k.distance), k.target), k.rotation);
  take(take(take(p, k.interpolation), k.view_angle), k.perspective);
}
void decode(const std::uint8_t* p, LightKey& k) { take(take(take(p, k.frame), k.color), k.direction); }
void decode(const std::uint8_t* p, SelfShadowKey& k) { take(take(take(p, k.frame), k.mode), k.distance); }

// Byte offsets inside a bone record: frame after the 15-byte name, the interpolation block last.
constexpr std::size_t kBoneFrameAt = 15;
constexpr std::size_t kBoneInterpolationAt = 15 + 4 + 12 + 16;

// The file's structure, shared by read_vmd and census_vmd: the header, the six sections with
// their counts checked against the bytes left, the variable show/IK records, the names checked.
// Each section's records go to the sink as one run of bytes; what the sink makes of them is the
// only difference between reading a motion and counting one.
template <class Sink>
std::optional<Diagnostic> walk_vmd(Bytes data, Warnings& warnings, NameChecker& names, Sink& sink) {
  ByteReader r(data);
  if (!looks_like_vmd(data)) {
    return Diagnostic{"not a VMD file: expected \"Vocaloid Motion Data 0002\" or \"Vocaloid "
                      "Motion Data file\" at the start",
                      "signature", 0, 0, Problem::kNotThisFormat};
  }
  const std::string_view head(reinterpret_cast<const char*>(data.data()), kSignatureCompare);
  const VmdVersion version = head == kSignatureV2 ? VmdVersion::kV2 : VmdVersion::kOld;
  const std::size_t name_size = version == VmdVersion::kV2 ? 20 : 10;
  Bytes signature, model_name;
  if (!r.view(30, signature) || !r.view(name_size, model_name)) {
    return Diagnostic{fmt::format("file ends inside the {}-byte header", 30 + name_size), "header", r.offset(), 0,
                      Problem::kCut};
  }
  sink.header(version, signature, model_name);
  for (int s = 0; s < 6; ++s) {
    if (r.at_end()) return std::nullopt;  // a file may end at any section boundary
    const std::size_t count_at = r.offset();
    std::uint32_t count = 0;
    if (!r.read(count)) {
      warnings.push_back({fmt::format("{} trailing bytes where the {} count would be; dropped", r.remaining(),
                                      kSections[s].name),
                          kSections[s].name, count_at, 0});
      return std::nullopt;
    }
    const std::size_t size = kSections[s].record_size;
    if (size != 0 && !r.fits(count, size)) {
      warnings.push_back({fmt::format("count {} needs {} bytes but {} are left: the count is damaged; this "
                                      "section and everything after it were dropped",
                                      count, std::uint64_t{count} * size, r.remaining()),
                          kSections[s].name, count_at, 0, Problem::kCut});
      return std::nullopt;
    }
    const std::size_t records_at = r.offset();
    Bytes records;
    if (size != 0) r.view(std::size_t{count} * size, records);
    switch (s) {
      case 0:
        names.check_run(records.data(), count, size, records_at, NameKind::kBone);
        sink.bones(records, count);
        break;
      case 1:
        names.check_run(records.data(), count, size, records_at, NameKind::kMorph);
        sink.morphs(records, count);
        break;
      case 2: sink.cameras(records, count); break;
      case 3: sink.lights(records, count); break;
      case 4: sink.shadows(records, count); break;
      case 5: {
        // Variable records: frame u32, show u8, n u32, n x (name 20, enabled u8). A record is
        // at least 9 bytes, which bounds the count before anything is allocated.
        if (!r.fits(count, 9)) {
          warnings.push_back({fmt::format("count {} cannot fit in the {} bytes left; this section was dropped", count,
                                          r.remaining()),
                              kSections[s].name, count_at, 0, Problem::kCut});
          return std::nullopt;
        }
        sink.begin_show_ik(count);
        for (std::uint32_t i = 0; i < count; ++i) {
          const std::size_t at = r.offset();
          std::uint32_t frame = 0, n = 0;
          std::uint8_t show = 0;
          Bytes states;
          if (!r.read(frame) || !r.read(show) || !r.read(n) || !r.fits(n, kVmdIkStateSize)) {
            warnings.push_back({fmt::format("key {} of {} is cut or its IK count {} does not fit "
                                            "in the {} bytes left; this section was dropped",
                                            i, count, n, r.remaining()),
                                kSections[s].name, at, 0, Problem::kCut});
            sink.drop_show_ik();
            return std::nullopt;
          }
          r.view(std::size_t{n} * kVmdIkStateSize, states);
          for (std::uint32_t j = 0; j < n; ++j) names.check(states.data() + j * kVmdIkStateSize, 20, at, NameKind::kIk);
          sink.show_ik(frame, show, states, n);
        }
        break;
      }
    }
    sink.section_done(s + 1);
  }
  if (!r.at_end()) {
    warnings.push_back(
        {fmt::format("{} bytes after the last section were ignored", r.remaining()), "end", r.offset(), 0});
  }
  return std::nullopt;
}

// read_vmd's sink: every record decoded into the motion's arrays, each allocated once.
struct MotionSink {
  VmdMotion& m;

  template <class Key>
  static void decode_all(Bytes records, std::uint32_t count, std::size_t size, std::vector<Key>& out) {
    out.resize(count);
    for (std::uint32_t i = 0; i < count; ++i) decode(records.data() + std::size_t{i} * size, out[i]);
  }
  void header(VmdVersion v, Bytes signature, Bytes model_name) {
    m.version = v;
    std::memcpy(m.signature.data(), signature.data(), signature.size());
    std::memcpy(m.model_name.data(), model_name.data(), model_name.size());
    m.sections = 0;
  }
  void bones(Bytes r, std::uint32_t n) { decode_all(r, n, kVmdBoneKeySize, m.bones); }
  void morphs(Bytes r, std::uint32_t n) { decode_all(r, n, kVmdMorphKeySize, m.morphs); }
  void cameras(Bytes r, std::uint32_t n) { decode_all(r, n, kVmdCameraKeySize, m.cameras); }
  void lights(Bytes r, std::uint32_t n) { decode_all(r, n, kVmdLightKeySize, m.lights); }
  void shadows(Bytes r, std::uint32_t n) { decode_all(r, n, kVmdSelfShadowKeySize, m.shadows); }
  void begin_show_ik(std::uint32_t n) { m.show_ik.reserve(n); }
  void show_ik(std::uint32_t frame, std::uint8_t show, Bytes states, std::uint32_t n) {
    ShowIkKey& k = m.show_ik.emplace_back();
    k.frame = frame;
    k.show = show;
    k.ik.resize(n);
    for (std::uint32_t j = 0; j < n; ++j) {
      const std::uint8_t* p = states.data() + std::size_t{j} * kVmdIkStateSize;
      take(take(p, k.ik[j].name), k.ik[j].enabled);
    }
  }
  void drop_show_ik() { m.show_ik.clear(); }  // a cut show/IK section is dropped whole
  void section_done(int sections) { m.sections = sections; }
};

// census_vmd's sink: counts, the last frame and the physics switches, read in place.
struct CensusSink {
  VmdCensus& c;

  static std::uint32_t frame_at(const std::uint8_t* p) {
    std::uint32_t f;
    std::memcpy(&f, p, 4);
    return f;
  }
  void last_of(Bytes r, std::uint32_t n, std::size_t size, std::size_t frame_at_offset) {
    for (std::uint32_t i = 0; i < n; ++i)
      c.last_frame = std::max(c.last_frame, frame_at(r.data() + std::size_t{i} * size + frame_at_offset));
  }
  void header(VmdVersion v, Bytes, Bytes model_name) {
    c.version = v;
    std::memcpy(c.model_name.data(), model_name.data(), model_name.size());
    c.sections = 0;
  }
  void bones(Bytes r, std::uint32_t n) {
    c.bone_keys = n;
    for (std::uint32_t i = 0; i < n; ++i) {
      const std::uint8_t* k = r.data() + std::size_t{i} * kVmdBoneKeySize;
      c.last_frame = std::max(c.last_frame, frame_at(k + kBoneFrameAt));
      c.physics_off_keys += k[kBoneInterpolationAt + 2] == 0x63 && k[kBoneInterpolationAt + 3] == 0x0F;
    }
  }
  void morphs(Bytes r, std::uint32_t n) {
    c.morph_keys = n;
    last_of(r, n, kVmdMorphKeySize, 15);
  }
  void cameras(Bytes r, std::uint32_t n) {
    c.camera_keys = n;
    last_of(r, n, kVmdCameraKeySize, 0);
  }
  void lights(Bytes r, std::uint32_t n) {
    c.light_keys = n;
    last_of(r, n, kVmdLightKeySize, 0);
  }
  void shadows(Bytes r, std::uint32_t n) {
    c.shadow_keys = n;
    last_of(r, n, kVmdSelfShadowKeySize, 0);
  }
  void begin_show_ik(std::uint32_t) {}
  void show_ik(std::uint32_t frame, std::uint8_t, Bytes, std::uint32_t) {
    ++c.ik_keys;
    last_frame_ik = std::max(last_frame_ik, frame);
  }
  void drop_show_ik() {
    c.ik_keys = 0;
    last_frame_ik = 0;
  }
  void section_done(int sections) {
    c.sections = sections;
    if (sections == 6) c.last_frame = std::max(c.last_frame, last_frame_ik);
  }
  std::uint32_t last_frame_ik = 0;
};

}  // namespace

std::array<std::uint8_t, 30> VmdMotion::default_signature() {
  std::array<std::uint8_t, 30> s{};
  std::memcpy(s.data(), kSignatureV2.data(), kSignatureV2.size());
  return s;
}

Bezier BoneInterpolation::curve(BoneChannel c) const {
  const std::size_t row = 16 * static_cast<std::size_t>(c);
  return {bytes[row + 0], bytes[row + 4], bytes[row + 8], bytes[row + 12]};
}

BoneInterpolation BoneInterpolation::make(const std::array<Bezier, 4>& curves, bool physics_off) {
  std::array<std::uint8_t, 16> c{};
  for (int ch = 0; ch < 4; ++ch) {
    c[ch + 0] = curves[ch].x1;
    c[ch + 4] = curves[ch].y1;
    c[ch + 8] = curves[ch].x2;
    c[ch + 12] = curves[ch].y2;
  }
  BoneInterpolation out;
  for (std::size_t row = 0; row < 4; ++row) {
    for (std::size_t j = 0; j < 16; ++j) {
      // Row `row` is c shifted left by `row`; old MMD fills the freed tail with 01 00 00.
      const std::size_t src = j + row;
      out.bytes[16 * row + j] = src < 16 ? c[src] : (src == 16 ? 1 : 0);
    }
  }
  if (physics_off) {
    out.bytes[2] = 0x63;
    out.bytes[3] = 0x0F;
  }
  return out;
}

bool looks_like_vmd(Bytes data) {
  if (data.size() < kSignatureCompare) return false;
  const std::string_view head(reinterpret_cast<const char*>(data.data()), kSignatureCompare);
  return head == kSignatureV2 || head == kSignatureOld;
}

Result<VmdMotion> read_vmd(Bytes data, Warnings& warnings) {
  VmdMotion m;
  NameChecker names(warnings);
  MotionSink sink{m};
  if (auto error = walk_vmd(data, warnings, names, sink)) return *error;
  return m;
}

Result<VmdCensus> census_vmd(Bytes data, Warnings& warnings) {
  VmdCensus c;
  NameChecker names(warnings);
  CensusSink sink{c};
  if (auto error = walk_vmd(data, warnings, names, sink)) return *error;
  c.bones = names.distinct(NameKind::kBone);
  c.morphs = names.distinct(NameKind::kMorph);
  c.ik_states = c.sections == 6 ? names.distinct(NameKind::kIk) : 0;
  return c;
}

std::vector<std::uint8_t> write_vmd(const VmdMotion& m) {
  std::size_t ik_bytes = 0;
  for (const ShowIkKey& k : m.show_ik) ik_bytes += 9 + k.ik.size() * kVmdIkStateSize;
  std::vector<std::uint8_t> out;
  out.reserve(30 + 20 + 6 * 4 + m.bones.size() * kVmdBoneKeySize +
              m.morphs.size() * kVmdMorphKeySize + m.cameras.size() * kVmdCameraKeySize +
              m.lights.size() * kVmdLightKeySize + m.shadows.size() * kVmdSelfShadowKeySize +
              ik_bytes);
  ByteWriter w(out);
  w.write(m.signature);
  w.write_bytes(m.model_name.data(), m.model_name_size());

  const bool nonempty[6] = {!m.bones.empty(),  !m.morphs.empty(),  !m.cameras.empty(),
                            !m.lights.empty(), !m.shadows.empty(), !m.show_ik.empty()};
  int sections = std::clamp(m.sections, 0, 6);
  for (int s = 0; s < 6; ++s)
    if (nonempty[s]) sections = std::max(sections, s + 1);

  auto count = [&](std::size_t n) { w.write(static_cast<std::uint32_t>(n)); };
  if (sections > 0) {
    count(m.bones.size());
    for (const BoneKey& k : m.bones) {
      w.write(k.name);
      w.write(k.frame);
      w.write(k.position);
      w.write(k.rotation);
      w.write(k.interpolation.bytes);
    }
  }
  if (sections > 1) {
    count(m.morphs.size());
    for (const MorphKey& k : m.morphs) {
      w.write(k.name);
      w.write(k.frame);
      w.write(k.weight);
    }
  }
  if (sections > 2) {
    count(m.cameras.size());
    for (const CameraKey& k : m.cameras) {
      w.write(k.frame);
      w.write(k.distance);
      w.write(k.target);
      w.write(k.rotation);
      w.write(k.interpolation);
      w.write(k.view_angle);
      w.write(k.perspective);
    }
  }
  if (sections > 3) {
    count(m.lights.size());
    for (const LightKey& k : m.lights) {
      w.write(k.frame);
      w.write(k.color);
      w.write(k.direction);
    }
  }
  if (sections > 4) {
    count(m.shadows.size());
    for (const SelfShadowKey& k : m.shadows) {
      w.write(k.frame);
      w.write(k.mode);
      w.write(k.distance);
    }
  }
  if (sections > 5) {
    count(m.show_ik.size());
    for (const ShowIkKey& k : m.show_ik) {
      w.write(k.frame);
      w.write(k.show);
      count(k.ik.size());
      for (const IkState& st : k.ik) {
        w.write(st.name);
        w.write(st.enabled);
      }
    }
  }
  return out;
}

std::uint32_t last_frame(const VmdMotion& m) {
  std::uint32_t last = 0;
  auto scan = [&](const auto& keys) {
    for (const auto& k : keys) last = std::max(last, k.frame);
  };
  scan(m.bones);
  scan(m.morphs);
  scan(m.cameras);
  scan(m.lights);
  scan(m.shadows);
  scan(m.show_ik);
  return last;
}

}  // namespace odoru::formats
