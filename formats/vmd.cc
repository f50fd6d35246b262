#include "formats/vmd.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <string_view>
#include <unordered_set>

#include "formats/text.h"

namespace odoru::formats {
namespace {

constexpr std::string_view kSignatureV2 = "Vocaloid Motion Data 0002";
constexpr std::string_view kSignatureOld = "Vocaloid Motion Data file";
constexpr std::size_t kSignatureCompare = 25;  // bytes after these 25 are NUL and junk

// Checks each distinct name once; warns once per file for names that are not valid CP932.
class NameChecker {
 public:
  explicit NameChecker(Warnings& warnings) : warnings_(warnings) {}

  template <std::size_t N>
  void check(const std::array<std::uint8_t, N>& field, std::size_t offset, const char* what) {
    const Bytes name = text::until_nul(field);
    const std::string_view key(reinterpret_cast<const char*>(name.data()), name.size());
    if (key == previous_) return;  // keys of one bone usually come together
    previous_.assign(key);
    if (warned_ || !seen_.insert(previous_).second) return;
    bool invalid = false;
    const std::string decoded = text::cp932_to_utf8(name, &invalid);
    if (invalid) {
      warnings_.push_back({fmt::format("{} name \"{}\" is not valid CP932 (shown with U+FFFD; its "
                                       "bytes are kept); later bad names are not reported",
                                       what, decoded),
                           "names", offset, 0});
      warned_ = true;
    }
  }

 private:
  Warnings& warnings_;
  std::string previous_;
  std::unordered_set<std::string> seen_;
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

void read_bone(ByteReader& r, BoneKey& k) {
  r.read(k.name);
  r.read(k.frame);
  r.read(k.position);
  r.read(k.rotation);
  r.read(k.interpolation.bytes);
}
void read_morph(ByteReader& r, MorphKey& k) {
  r.read(k.name);
  r.read(k.frame);
  r.read(k.weight);
}
void read_camera(ByteReader& r, CameraKey& k) {
  r.read(k.frame);
  r.read(k.distance);
  r.read(k.target);
  r.read(k.rotation);
  r.read(k.interpolation);
  r.read(k.view_angle);
  r.read(k.perspective);
}
void read_light(ByteReader& r, LightKey& k) {
  r.read(k.frame);
  r.read(k.color);
  r.read(k.direction);
}
void read_shadow(ByteReader& r, SelfShadowKey& k) {
  r.read(k.frame);
  r.read(k.mode);
  r.read(k.distance);
}

template <class Key, class ReadOne>
void read_fixed(ByteReader& r, std::uint32_t count, std::vector<Key>& out, ReadOne read_one) {
  out.resize(count);  // the caller has checked that count records fit
  for (Key& k : out) read_one(r, k);
}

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
  ByteReader r(data);
  VmdMotion m;
  if (!looks_like_vmd(data)) {
    return Diagnostic{"not a VMD file: expected \"Vocaloid Motion Data 0002\" or \"Vocaloid "
                      "Motion Data file\" at the start",
                      "signature", 0, 0, Problem::kNotThisFormat};
  }
  const std::string_view head(reinterpret_cast<const char*>(data.data()), kSignatureCompare);
  m.version = head == kSignatureV2 ? VmdVersion::kV2 : VmdVersion::kOld;
  if (!r.read(m.signature) || !r.read_bytes(m.model_name.data(), m.model_name_size())) {
    return Diagnostic{fmt::format("file ends inside the {}-byte header",
                                  30 + m.model_name_size()),
                      "header", r.offset(), 0, Problem::kCut};
  }

  NameChecker names(warnings);
  m.sections = 0;
  for (int s = 0; s < 6; ++s) {
    if (r.at_end()) return m;  // a file may end at any section boundary
    const std::size_t count_at = r.offset();
    std::uint32_t count = 0;
    if (!r.read(count)) {
      warnings.push_back({fmt::format("{} trailing bytes where the {} count would be; dropped",
                                      r.remaining(), kSections[s].name),
                          kSections[s].name, count_at, 0});
      return m;
    }
    const std::size_t size = kSections[s].record_size;
    if (size != 0 && !r.fits(count, size)) {
      warnings.push_back(
          {fmt::format("count {} needs {} bytes but {} are left: the count is damaged; this "
                       "section and everything after it were dropped",
                       count, std::uint64_t{count} * size, r.remaining()),
           kSections[s].name, count_at, 0, Problem::kCut});
      return m;
    }
    const std::size_t records_at = r.offset();
    switch (s) {
      case 0:
        read_fixed(r, count, m.bones, read_bone);
        for (std::size_t i = 0; i < m.bones.size(); ++i)
          names.check(m.bones[i].name, records_at + i * size, "bone");
        break;
      case 1:
        read_fixed(r, count, m.morphs, read_morph);
        for (std::size_t i = 0; i < m.morphs.size(); ++i)
          names.check(m.morphs[i].name, records_at + i * size, "morph");
        break;
      case 2: read_fixed(r, count, m.cameras, read_camera); break;
      case 3: read_fixed(r, count, m.lights, read_light); break;
      case 4: read_fixed(r, count, m.shadows, read_shadow); break;
      case 5: {
        // Variable records: frame u32, show u8, n u32, n x (name 20, enabled u8). A record is
        // at least 9 bytes, which bounds the count before anything is allocated.
        if (!r.fits(count, 9)) {
          warnings.push_back({fmt::format("count {} cannot fit in the {} bytes left; this "
                                          "section was dropped",
                                          count, r.remaining()),
                              kSections[s].name, count_at, 0, Problem::kCut});
          return m;
        }
        std::vector<ShowIkKey> keys(count);
        for (std::uint32_t i = 0; i < count; ++i) {
          const std::size_t at = r.offset();
          ShowIkKey& k = keys[i];
          std::uint32_t n = 0;
          if (!r.read(k.frame) || !r.read(k.show) || !r.read(n) || !r.fits(n, kVmdIkStateSize)) {
            warnings.push_back({fmt::format("key {} of {} is cut or its IK count {} does not fit "
                                            "in the {} bytes left; this section was dropped",
                                            i, count, n, r.remaining()),
                                kSections[s].name, at, 0, Problem::kCut});
            return m;
          }
          k.ik.resize(n);
          for (IkState& st : k.ik) {
            r.read(st.name);
            r.read(st.enabled);
            names.check(st.name, at, "IK bone");
          }
        }
        m.show_ik = std::move(keys);
        break;
      }
    }
    m.sections = s + 1;
  }
  if (!r.at_end()) {
    warnings.push_back({fmt::format("{} bytes after the last section were ignored", r.remaining()),
                        "end", r.offset(), 0});
  }
  return m;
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
