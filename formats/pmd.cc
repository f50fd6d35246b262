#include "formats/pmd.h"

#include <fmt/format.h>

#include <cstring>
#include <string_view>
#include <utility>

#include "formats/index_audit.h"
#include "formats/text.h"

namespace odoru::formats {
namespace {

constexpr std::string_view kSignature = "Pmd";

// Decodes fixed CP932 fields; warns once per file about names that are not valid CP932.
class NameDecoder {
 public:
  explicit NameDecoder(Warnings& warnings) : warnings_(warnings) {}

  template <std::size_t N>
  std::string operator()(const std::array<std::uint8_t, N>& field, const char* section,
                         std::size_t offset, const char* what) {
    const Bytes bytes = text::until_nul(field);
    if (bytes.empty()) return {};
    bool invalid = false;
    std::string out = text::cp932_to_utf8(bytes, &invalid);
    if (invalid && !warned_) {
      warned_ = true;
      warnings_.push_back({fmt::format("{} \"{}\" is not valid CP932 (shown with U+FFFD; its "
                                       "bytes are kept); later bad names are not reported",
                                       what, out),
                           section, offset, 0});
    }
    return out;
  }

 private:
  Warnings& warnings_;
  bool warned_ = false;
};

using detail::IndexAudit;

// 0xFFFF means "none" for bone indices.
void check_bone(IndexAudit& audit, std::uint16_t value, std::size_t limit,
                std::size_t owner_index) {
  if (value != kPmdNoBone) audit.check(value, limit, owner_index);
}

class PmdParser {
 public:
  PmdParser(Bytes data, Warnings& warnings)
      : r_(data), warnings_(warnings), decode_(warnings) {}

  Result<PmdModel> run() {
    if (!header() || !vertices() || !faces() || !materials() || !bones() || !iks() ||
        !morphs() || !morph_display() || !frame_names() || !bone_display() || !optional()) {
      return std::move(error_);
    }
    audit();
    if (!r_.at_end()) {
      warnings_.push_back({fmt::format("{} bytes after the last section were ignored",
                                       r_.remaining()),
                           "end", r_.offset(), 0});
    }
    return std::move(m_);
  }

 private:
  enum Section { kVertices, kFaces, kMaterials, kBones, kIks, kMorphs, kMorphDisplay,
                 kFrameNames, kBoneDisplay, kEnglish, kToons, kRigid, kJoints, kSectionCount };
  static constexpr const char* kSectionNames[kSectionCount] = {
      "vertices",         "faces",       "materials",          "bones",
      "IK chains",        "morphs",      "morph display list", "display frame names",
      "bone display list", "English names", "toon textures",   "rigid bodies",
      "joints"};

  ByteReader r_;
  Warnings& warnings_;
  NameDecoder decode_;
  PmdModel m_;
  Diagnostic error_;
  const char* section_ = "header";
  std::size_t section_at_[kSectionCount] = {};

  bool fail(std::string what, std::size_t offset) {
    // The messages that say the file ends early are the ones a cut file gives (kCut).
    const bool cut = what.find("the file ends") != std::string::npos;
    error_ = Diagnostic{std::move(what), section_, offset, 0, cut ? Problem::kCut : Problem::kOther};
    return false;
  }
  void begin(Section s) {
    section_ = kSectionNames[s];
    section_at_[s] = r_.offset();
  }
  template <std::size_t N>
  std::string name(const std::array<std::uint8_t, N>& field, std::size_t at, const char* what) {
    return decode_(field, section_, at, what);
  }

  // A count of type T; fails unless `count` records of at least `min_size` bytes fit.
  template <class T>
  bool count(std::size_t& out, std::uint64_t min_size, const char* what) {
    const std::size_t at = r_.offset();
    T n = 0;
    if (!r_.read(n)) {
      return fail(fmt::format("the file ends where the {} count should be", what), at);
    }
    if (!r_.fits(n, min_size)) {
      return fail(fmt::format("{} count {} needs at least {} bytes but {} are left", what, n,
                              std::uint64_t{n} * min_size, r_.remaining()),
                  at);
    }
    out = n;
    return true;
  }
  bool cut(const char* what, std::size_t i, std::size_t n, std::size_t at) {
    return fail(fmt::format("{} {} of {} starting here is cut: the file ends at byte {}", what, i,
                            n, r_.offset() + r_.remaining()),
                at);
  }

  bool header() {
    if (!looks_like_pmd(r_.rest())) {
      fail("not a PMD file: expected \"Pmd\" at the start", 0);
      error_.problem = Problem::kNotThisFormat;
      return false;
    }
    if (r_.remaining() < kPmdHeaderSize) {
      return fail(fmt::format("the file ends inside the {}-byte header", kPmdHeaderSize),
                  r_.remaining());
    }
    r_.skip(kSignature.size());
    r_.read(m_.version);
    if (m_.version != 1.0f) {
      return fail(fmt::format("version {} is not 1.0", m_.version), kSignature.size());
    }
    r_.read(m_.name_raw);
    r_.read(m_.comment_raw);
    m_.name = name(m_.name_raw, 7, "model name");
    m_.comment = name(m_.comment_raw, 27, "comment");
    return true;
  }

  bool vertices() {
    begin(kVertices);
    std::size_t n = 0;
    if (!count<std::uint32_t>(n, kPmdVertexSize, "vertex")) return false;
    m_.vertices.resize(n);
    for (PmdVertex& v : m_.vertices) {
      r_.read(v.position);
      r_.read(v.normal);
      r_.read(v.uv);
      r_.read(v.bones);
      r_.read(v.weight);
      r_.read(v.no_edge);
    }
    return true;
  }

  bool faces() {
    begin(kFaces);
    std::size_t n = 0;
    if (!count<std::uint32_t>(n, 2, "face index")) return false;
    if (n % 3 != 0) {
      return fail(fmt::format("face index count {} is not a multiple of 3", n), r_.offset() - 4);
    }
    m_.indices.resize(n);
    if (n != 0) r_.read_bytes(m_.indices.data(), n * 2);  // u16 little-endian, as in memory
    return true;
  }

  bool materials() {
    begin(kMaterials);
    std::size_t n = 0;
    if (!count<std::uint32_t>(n, kPmdMaterialSize, "material")) return false;
    m_.materials.resize(n);
    for (PmdMaterial& mt : m_.materials) {
      const std::size_t at = r_.offset();
      r_.read(mt.diffuse);
      r_.read(mt.specular_power);
      r_.read(mt.specular);
      r_.read(mt.ambient);
      r_.read(mt.toon);
      r_.read(mt.edge);
      r_.read(mt.index_count);
      r_.read(mt.texture_raw);
      mt.texture = name(mt.texture_raw, at + 50, "texture name");
    }
    return true;
  }

  bool bones() {
    begin(kBones);
    std::size_t n = 0;
    if (!count<std::uint16_t>(n, kPmdBoneSize, "bone")) return false;
    m_.bones.resize(n);
    for (PmdBone& b : m_.bones) {
      const std::size_t at = r_.offset();
      r_.read(b.name_raw);
      r_.read(b.parent);
      r_.read(b.tail);
      r_.read(b.type);
      r_.read(b.ik_parent);
      r_.read(b.position);
      b.name = name(b.name_raw, at, "bone name");
    }
    return true;
  }

  bool iks() {
    begin(kIks);
    std::size_t n = 0;
    // IK bone, target, chain length, iterations, limit: 11 bytes before the chain.
    if (!count<std::uint16_t>(n, 11, "IK chain")) return false;
    m_.iks.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      PmdIk& ik = m_.iks[i];
      const std::size_t at = r_.offset();
      std::uint8_t length = 0;
      if (!(r_.read(ik.bone) && r_.read(ik.target) && r_.read(length) &&
            r_.read(ik.iterations) && r_.read(ik.limit)) ||
          !r_.fits(length, 2)) {
        return cut("IK chain", i, n, at);
      }
      ik.chain.resize(length);
      if (length != 0) r_.read_bytes(ik.chain.data(), length * 2u);
    }
    return true;
  }

  bool morphs() {
    begin(kMorphs);
    std::size_t n = 0;
    // Name, vertex count, type: 25 bytes before the vertices.
    if (!count<std::uint16_t>(n, 25, "morph")) return false;
    m_.morphs.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      PmdMorph& mo = m_.morphs[i];
      const std::size_t at = r_.offset();
      std::uint32_t vertices = 0;
      if (!(r_.read(mo.name_raw) && r_.read(vertices) && r_.read(mo.type))) {
        return cut("morph", i, n, at);
      }
      mo.name = name(mo.name_raw, at, "morph name");
      if (!r_.fits(vertices, 16)) {
        return fail(fmt::format("morph {} of {}: vertex count {} needs {} bytes but {} are left",
                                i, n, vertices, std::uint64_t{vertices} * 16, r_.remaining()),
                    at + 20);
      }
      mo.vertices.resize(vertices);
      for (PmdMorphVertex& v : mo.vertices) {
        r_.read(v.index);
        r_.read(v.offset);
      }
    }
    return true;
  }

  bool morph_display() {
    begin(kMorphDisplay);
    std::size_t n = 0;
    if (!count<std::uint8_t>(n, 2, "morph display")) return false;
    m_.morph_display.resize(n);
    if (n != 0) r_.read_bytes(m_.morph_display.data(), n * 2);
    return true;
  }

  bool frame_names() {
    begin(kFrameNames);
    std::size_t n = 0;
    if (!count<std::uint8_t>(n, 50, "display frame name")) return false;
    m_.display_frames.resize(n);
    for (PmdDisplayFrame& f : m_.display_frames) {
      const std::size_t at = r_.offset();
      r_.read(f.name_raw);
      f.name = name(f.name_raw, at, "display frame name");
    }
    return true;
  }

  bool bone_display() {
    begin(kBoneDisplay);
    std::size_t n = 0;
    if (!count<std::uint32_t>(n, 3, "bone display")) return false;
    m_.bone_display.resize(n);
    for (PmdBoneDisplay& d : m_.bone_display) {
      r_.read(d.bone);
      r_.read(d.frame);
    }
    return true;
  }

  // The optional parts: each may be absent when the file ends right before it.
  bool optional() {
    if (r_.at_end()) return true;
    if (!english()) return false;
    if (r_.at_end()) return true;
    if (!toons()) return false;
    if (r_.at_end()) return true;
    begin(kRigid);
    std::size_t n = 0;
    if (!count<std::uint32_t>(n, kPmdRigidBodySize, "rigid body")) return false;
    m_.has_rigid_bodies = true;
    m_.rigid_bodies.resize(n);
    for (PmdRigidBody& rb : m_.rigid_bodies) {
      const std::size_t at = r_.offset();
      r_.read(rb.name_raw);
      r_.read(rb.bone);
      r_.read(rb.group);
      r_.read(rb.no_collision_mask);
      r_.read(rb.shape);
      r_.read(rb.size);
      r_.read(rb.position);
      r_.read(rb.rotation);
      r_.read(rb.mass);
      r_.read(rb.linear_damping);
      r_.read(rb.angular_damping);
      r_.read(rb.restitution);
      r_.read(rb.friction);
      r_.read(rb.mode);
      rb.name = name(rb.name_raw, at, "rigid body name");
    }
    if (r_.at_end()) return true;
    begin(kJoints);
    if (!count<std::uint32_t>(n, kPmdJointSize, "joint")) return false;
    m_.has_joints = true;
    m_.joints.resize(n);
    for (PmdJoint& j : m_.joints) {
      const std::size_t at = r_.offset();
      r_.read(j.name_raw);
      r_.read(j.rigid_a);
      r_.read(j.rigid_b);
      r_.read(j.position);
      r_.read(j.rotation);
      r_.read(j.position_min);
      r_.read(j.position_max);
      r_.read(j.rotation_min);
      r_.read(j.rotation_max);
      r_.read(j.spring_position);
      r_.read(j.spring_rotation);
      j.name = name(j.name_raw, at, "joint name");
    }
    return true;
  }

  bool english() {
    begin(kEnglish);
    const std::size_t at = r_.offset();
    std::uint8_t flag = 0;
    r_.read(flag);  // not at the end: checked by the caller
    m_.has_english = true;
    if (flag == 0) return true;
    if (flag != 1) return fail(fmt::format("English flag {} is not 0 or 1", flag), at);
    m_.english = true;
    // Base morph (index 0) has no English name.
    const std::size_t morphs_en = m_.morphs.empty() ? 0 : m_.morphs.size() - 1;
    const std::uint64_t size = 20u + 256u + 20u * std::uint64_t{m_.bones.size()} +
                               20u * std::uint64_t{morphs_en} +
                               50u * std::uint64_t{m_.display_frames.size()};
    if (!r_.fits(1, size)) {
      return fail(fmt::format("the English block needs {} bytes ({} bones, {} morph names, {} "
                              "display frames) but {} are left",
                              size, m_.bones.size(), morphs_en, m_.display_frames.size(),
                              r_.remaining()),
                  at);
    }
    std::size_t p = r_.offset();
    r_.read(m_.name_en_raw);
    r_.read(m_.comment_en_raw);
    m_.name_en = name(m_.name_en_raw, p, "English model name");
    m_.comment_en = name(m_.comment_en_raw, p + 20, "English comment");
    for (PmdBone& b : m_.bones) {
      p = r_.offset();
      r_.read(b.name_en_raw);
      b.name_en = name(b.name_en_raw, p, "English bone name");
    }
    for (std::size_t i = 1; i < m_.morphs.size(); ++i) {
      p = r_.offset();
      r_.read(m_.morphs[i].name_en_raw);
      m_.morphs[i].name_en = name(m_.morphs[i].name_en_raw, p, "English morph name");
    }
    for (PmdDisplayFrame& f : m_.display_frames) {
      p = r_.offset();
      r_.read(f.name_en_raw);
      f.name_en = name(f.name_en_raw, p, "English display frame name");
    }
    return true;
  }

  bool toons() {
    begin(kToons);
    const std::size_t at = r_.offset();
    if (!r_.fits(10, 100)) {
      return fail(fmt::format("the toon texture list needs 1000 bytes but {} are left",
                              r_.remaining()),
                  at);
    }
    m_.has_toons = true;
    for (std::size_t i = 0; i < 10; ++i) {
      r_.read(m_.toons_raw[i]);
      m_.toons[i] = name(m_.toons_raw[i], at + 100 * i, "toon texture name");
    }
    return true;
  }

  void audit() {
    const std::size_t nv = m_.vertices.size(), nb = m_.bones.size(), no = m_.morphs.size(),
                      nr = m_.rigid_bodies.size();
    auto audit = [&](const char* what, const char* owner, Section s) {
      return IndexAudit(what, owner, kSectionNames[s], section_at_[s]);
    };

    IndexAudit weights = audit("vertex bone indices", "vertex", kVertices);
    for (std::size_t i = 0; i < nv; ++i) {
      weights.check(m_.vertices[i].bones[0], nb, i);
      weights.check(m_.vertices[i].bones[1], nb, i);
    }
    weights.report(warnings_);

    IndexAudit faces = audit("face indices", "face index", kFaces);
    for (std::size_t i = 0; i < m_.indices.size(); ++i)
      if (m_.indices[i] >= nv) faces.check(m_.indices[i], nv, i);
    faces.report(warnings_);

    std::uint64_t drawn = 0;
    for (const PmdMaterial& mt : m_.materials) drawn += mt.index_count;
    if (!m_.materials.empty() && drawn != m_.indices.size()) {
      warnings_.push_back({fmt::format("the materials draw {} face indices but the model has {}",
                                       drawn, m_.indices.size()),
                           kSectionNames[kMaterials], section_at_[kMaterials], 0});
    }

    IndexAudit bones = audit("bone parent/tail indices", "bone", kBones);
    for (std::size_t i = 0; i < nb; ++i) {
      check_bone(bones, m_.bones[i].parent, nb, i);
      check_bone(bones, m_.bones[i].tail, nb, i);
    }
    bones.report(warnings_);

    IndexAudit iks = audit("IK bone indices", "IK chain", kIks);
    for (std::size_t i = 0; i < m_.iks.size(); ++i) {
      const PmdIk& ik = m_.iks[i];
      iks.check(ik.bone, nb, i);
      iks.check(ik.target, nb, i);
      for (std::uint16_t b : ik.chain) iks.check(b, nb, i);
    }
    iks.report(warnings_);

    // The base morph's indices point at model vertices, the others' into the base morph.
    IndexAudit morphs = audit("morph vertex indices", "morph", kMorphs);
    const std::size_t base = no == 0 ? 0 : m_.morphs[0].vertices.size();
    for (std::size_t i = 0; i < no; ++i) {
      const std::size_t limit = i == 0 ? nv : base;
      for (const PmdMorphVertex& v : m_.morphs[i].vertices) morphs.check(v.index, limit, i);
    }
    morphs.report(warnings_);

    IndexAudit shown = audit("morph display indices", "entry", kMorphDisplay);
    for (std::size_t i = 0; i < m_.morph_display.size(); ++i)
      shown.check(m_.morph_display[i], no, i);
    shown.report(warnings_);

    IndexAudit display = audit("bone display bone or frame indices", "entry", kBoneDisplay);
    for (std::size_t i = 0; i < m_.bone_display.size(); ++i) {
      display.check(m_.bone_display[i].bone, nb, i);
      // Frames are numbered from 1; 0 would be MMD's fixed root frame.
      display.check(m_.bone_display[i].frame, m_.display_frames.size() + 1, i);
    }
    display.report(warnings_);

    IndexAudit rigid = audit("rigid body bone indices", "rigid body", kRigid);
    for (std::size_t i = 0; i < nr; ++i) check_bone(rigid, m_.rigid_bodies[i].bone, nb, i);
    rigid.report(warnings_);

    IndexAudit joint = audit("joint rigid body indices", "joint", kJoints);
    for (std::size_t i = 0; i < m_.joints.size(); ++i) {
      joint.check(m_.joints[i].rigid_a, nr, i);
      joint.check(m_.joints[i].rigid_b, nr, i);
    }
    joint.report(warnings_);
  }
};

}  // namespace

bool looks_like_pmd(Bytes data) {
  return data.size() >= kSignature.size() &&
         std::memcmp(data.data(), kSignature.data(), kSignature.size()) == 0;
}

Result<PmdModel> read_pmd(Bytes data, Warnings& warnings) {
  PmdParser parser(data, warnings);
  return parser.run();
}

ModelSummary summarize(const PmdModel& m) {
  ModelSummary s;
  s.format = "PMD 1.0";
  s.encoding = "cp932";
  s.name = m.name;
  s.name_en = m.name_en;
  s.vertices = m.vertices.size();
  s.faces = m.indices.size() / 3;
  s.textures = 0;  // PMD names textures inside the materials
  s.materials = m.materials.size();
  s.bones = m.bones.size();
  s.ik_bones = m.iks.size();
  s.morphs = m.morphs.size();
  s.display_frames = m.display_frames.size();
  s.rigid_bodies = m.rigid_bodies.size();
  s.joints = m.joints.size();
  return s;
}

}  // namespace odoru::formats
