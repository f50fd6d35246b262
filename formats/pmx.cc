#include "formats/pmx.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string_view>
#include <utility>

#include "formats/index_audit.h"
#include "formats/text.h"

namespace odoru::formats {
namespace {

constexpr std::string_view kSignature = "PMX ";
constexpr std::size_t kVersionOffset = 4;

using detail::IndexAudit;

class PmxParser {
 public:
  PmxParser(Bytes data, Warnings& warnings) : r_(data), warnings_(warnings) {}

  Result<PmxModel> run() {
    if (!header() || !info() || !vertices() || !faces() || !textures() || !materials() ||
        !bones() || !morphs() || !display_frames() || !rigid_bodies() || !joints() ||
        (m_.version == PmxVersion::k21 && !soft_bodies())) {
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
  // Where each section starts, for the range warnings given after reading.
  enum Section { kVertices, kFaces, kTextures, kMaterials, kBones, kMorphs, kFrames, kRigid,
                 kJoints, kSoft, kSectionCount };
  static constexpr const char* kSectionNames[kSectionCount] = {
      "vertices", "faces", "textures", "materials", "bones", "morphs", "display frames",
      "rigid bodies", "joints", "soft bodies"};

  ByteReader r_;
  Warnings& warnings_;
  PmxModel m_;
  Diagnostic error_;
  const char* section_ = "header";
  std::size_t section_at_[kSectionCount] = {};
  // The record being read, for error messages: "bone 12 of 122".
  const char* item_ = "";
  std::size_t item_index_ = 0, item_count_ = 0;
  bool warned_text_ = false;
  bool warned_qdef_ = false;

  bool fail(std::string what, std::size_t offset) {
    // The messages that say the file ends early are the ones a cut file gives (kCut).
    const bool cut = what.find("the file ends") != std::string::npos;
    error_ = Diagnostic{std::move(what), section_, offset, 0, cut ? Problem::kCut : Problem::kOther};
    return false;
  }
  std::string where() const {
    return item_count_ == 0 ? std::string(item_)
                            : fmt::format("{} {} of {}", item_, item_index_, item_count_);
  }
  // A record that ran out of bytes.
  bool cut(std::size_t record_at) {
    return fail(fmt::format("{} starting here is cut: the file ends at byte {}", where(),
                            r_.offset() + r_.remaining()),
                record_at);
  }
  void begin(Section s) {
    section_ = kSectionNames[s];
    section_at_[s] = r_.offset();
    item_ = "";
    item_count_ = 0;
  }
  void item(const char* kind, std::size_t i, std::size_t n) {
    item_ = kind;
    item_index_ = i;
    item_count_ = n;
  }

  // An i32 record count; fails unless `count` records of at least `min_size` bytes fit.
  bool count(std::size_t& out, std::uint64_t min_size, const char* what) {
    const std::size_t at = r_.offset();
    std::int32_t n = 0;
    if (!r_.read(n)) {
      return fail(fmt::format("{}: the file ends where the {} count should be", where(), what),
                  at);
    }
    if (n < 0) return fail(fmt::format("{}: {} count {} is negative", where(), what, n), at);
    if (!r_.fits(static_cast<std::uint64_t>(n), min_size)) {
      return fail(fmt::format("{}: {} count {} needs at least {} bytes but {} are left", where(),
                              what, n, static_cast<std::uint64_t>(n) * min_size, r_.remaining()),
                  at);
    }
    out = static_cast<std::size_t>(n);
    return true;
  }

  bool text(std::string& out, const char* field) {
    const std::size_t at = r_.offset();
    std::int32_t len = 0;
    if (!r_.read(len)) {
      return fail(fmt::format("{}: the file ends where the {} length should be", where(), field),
                  at);
    }
    if (len < 0) return fail(fmt::format("{}: {} length {} is negative", where(), field, len), at);
    Bytes b;
    if (!r_.view(static_cast<std::size_t>(len), b)) {
      return fail(fmt::format("{}: {} length {} is more than the {} bytes left", where(), field,
                              len, r_.remaining()),
                  at);
    }
    if (b.empty()) {
      out.clear();
      return true;
    }
    bool invalid = false;
    if (m_.globals.encoding == PmxEncoding::kUtf16le) {
      out = text::utf16le_to_utf8(b, &invalid);
    } else {
      out.assign(reinterpret_cast<const char*>(b.data()), b.size());
      if (!text::is_valid_utf8(out)) {
        invalid = true;
        out = text::repair_utf8(out);
      }
    }
    if (invalid && !warned_text_) {
      warned_text_ = true;
      warnings_.push_back(
          {fmt::format("{}: {} \"{}\" is not valid {} (shown with U+FFFD); later bad texts are "
                       "not reported",
                       where(), field, out,
                       m_.globals.encoding == PmxEncoding::kUtf16le ? "UTF-16LE" : "UTF-8"),
           section_, at, 0});
    }
    return true;
  }

  bool names(std::string& name, std::string& name_en) {
    return text(name, "name") && text(name_en, "English name");
  }

  // A signed index of `size` bytes (1, 2 or 4); -1 means none.
  bool index(std::int32_t& out, std::uint8_t size) {
    switch (size) {
      case 1: {
        std::int8_t v;
        if (!r_.read(v)) return false;
        out = v;
        return true;
      }
      case 2: {
        std::int16_t v;
        if (!r_.read(v)) return false;
        out = v;
        return true;
      }
      default: return r_.read(out);
    }
  }
  // A vertex index: unsigned when 1 or 2 bytes, signed when 4.
  bool vertex_index(std::int32_t& out) {
    switch (m_.globals.vertex_index_size) {
      case 1: {
        std::uint8_t v;
        if (!r_.read(v)) return false;
        out = v;
        return true;
      }
      case 2: {
        std::uint16_t v;
        if (!r_.read(v)) return false;
        out = v;
        return true;
      }
      default: return r_.read(out);
    }
  }

  std::uint8_t vsz() const { return m_.globals.vertex_index_size; }
  std::uint8_t tsz() const { return m_.globals.texture_index_size; }
  std::uint8_t msz() const { return m_.globals.material_index_size; }
  std::uint8_t bsz() const { return m_.globals.bone_index_size; }
  std::uint8_t osz() const { return m_.globals.morph_index_size; }
  std::uint8_t rsz() const { return m_.globals.rigid_index_size; }
  bool is21() const { return m_.version == PmxVersion::k21; }

  // ---- header -------------------------------------------------------------------------------

  bool header() {
    section_ = "header";
    const Bytes data = r_.rest();
    if (!looks_like_pmx(data)) {
      fail("not a PMX file: expected \"PMX \" at the start", 0);
      error_.problem = Problem::kNotThisFormat;
      return false;
    }
    r_.skip(kSignature.size());
    float v = 0;
    if (!r_.read(v)) return fail("the file ends inside the version", kVersionOffset);
    // 2.1 is stored as 66 66 06 40 = 2.0999999: compare with a tolerance.
    if (std::fabs(v - 2.0f) < 1e-4f) {
      m_.version = PmxVersion::k20;
    } else if (std::fabs(v - 2.1f) < 1e-4f) {
      m_.version = PmxVersion::k21;
    } else {
      return fail(fmt::format("version {} is not 2.0 or 2.1", v), kVersionOffset);
    }
    m_.version_value = v;

    section_ = "globals";
    const std::size_t at = r_.offset();
    std::uint8_t n = 0;
    if (!r_.read(n)) return fail("the file ends where the global count should be", at);
    if (n < 8) return fail(fmt::format("global count {} is less than 8", n), at);
    std::array<std::uint8_t, 8> g{};
    if (!r_.read(g)) return fail(fmt::format("the file ends inside the {} globals", n), at + 1);
    PmxGlobals& gl = m_.globals;
    if (g[0] > 1) {
      return fail(fmt::format("text encoding {} is not 0 (UTF-16LE) or 1 (UTF-8)", g[0]), at + 1);
    }
    gl.encoding = static_cast<PmxEncoding>(g[0]);
    if (g[1] > 4) return fail(fmt::format("additional UV count {} is more than 4", g[1]), at + 2);
    gl.additional_uvs = g[1];
    static constexpr const char* kIndexNames[6] = {"vertex", "texture", "material",
                                                   "bone",   "morph",   "rigid body"};
    for (int k = 0; k < 6; ++k) {
      const std::uint8_t s = g[2 + k];
      if (s != 1 && s != 2 && s != 4) {
        return fail(fmt::format("{} index size {} is not 1, 2 or 4", kIndexNames[k], s),
                    at + 3 + static_cast<std::size_t>(k));
      }
    }
    gl.vertex_index_size = g[2];
    gl.texture_index_size = g[3];
    gl.material_index_size = g[4];
    gl.bone_index_size = g[5];
    gl.morph_index_size = g[6];
    gl.rigid_index_size = g[7];
    if (n > 8) {
      gl.extra.resize(n - 8u);
      if (!r_.read_bytes(gl.extra.data(), gl.extra.size())) {
        return fail(fmt::format("the file ends inside the {} globals", n), at + 9);
      }
      warnings_.push_back({fmt::format("{} global bytes after the eight known ones were kept but "
                                       "not understood",
                                       n - 8),
                           "globals", at + 9, 0});
    }
    return true;
  }

  bool info() {
    section_ = "model info";
    item_ = "model";
    item_count_ = 0;
    return text(m_.name, "name") && text(m_.name_en, "English name") &&
           text(m_.comment, "comment") && text(m_.comment_en, "English comment");
  }

  // ---- vertices -----------------------------------------------------------------------------

  bool vertices() {
    begin(kVertices);
    // The smallest vertex: position, normal, uv, additional UVs, type, one bone, edge scale.
    const std::uint64_t min = 32u + 16u * m_.globals.additional_uvs + 1u + bsz() + 4u;
    std::size_t n = 0;
    if (!count(n, min, "vertex")) return false;
    m_.vertices.resize(n);
    const std::uint8_t b = bsz();
    const int uvs = m_.globals.additional_uvs;
    for (std::size_t i = 0; i < n; ++i) {
      PmxVertex& v = m_.vertices[i];
      const std::size_t at = r_.offset();
      bool ok = r_.read(v.position) && r_.read(v.normal) && r_.read(v.uv);
      for (int k = 0; ok && k < uvs; ++k) ok = r_.read(v.additional_uv[static_cast<std::size_t>(k)]);
      std::uint8_t type = 0;
      if (!ok || !r_.read(type)) {
        item("vertex", i, n);
        return cut(at);
      }
      switch (type) {
        case 0:  // BDEF1
          ok = index(v.bones[0], b);
          break;
        case 1:  // BDEF2
          ok = index(v.bones[0], b) && index(v.bones[1], b) && r_.read(v.weights[0]);
          v.weights[1] = 1.0f - v.weights[0];
          break;
        case 2:  // BDEF4
        case 4:  // QDEF (2.1), the same bytes
          ok = index(v.bones[0], b) && index(v.bones[1], b) && index(v.bones[2], b) &&
               index(v.bones[3], b) && r_.read(v.weights);
          if (type == 4 && !is21() && !warned_qdef_) {
            warned_qdef_ = true;
            warnings_.push_back({fmt::format("vertex {} uses QDEF weights, a PMX 2.1 feature, in "
                                             "a 2.0 file; read like BDEF4",
                                             i),
                                 section_, at, 0});
          }
          break;
        case 3:  // SDEF
          ok = index(v.bones[0], b) && index(v.bones[1], b) && r_.read(v.weights[0]) &&
               r_.read(v.sdef_c) && r_.read(v.sdef_r0) && r_.read(v.sdef_r1);
          v.weights[1] = 1.0f - v.weights[0];
          break;
        default:
          item("vertex", i, n);
          return fail(fmt::format("{}: weight type {} is not 0-4 (BDEF1, BDEF2, BDEF4, SDEF, "
                                  "QDEF)",
                                  where(), type),
                      r_.offset() - 1);
      }
      v.weight_type = static_cast<PmxWeightType>(type);
      if (!ok || !r_.read(v.edge_scale)) {
        item("vertex", i, n);
        return cut(at);
      }
    }
    return true;
  }

  bool faces() {
    begin(kFaces);
    const std::uint8_t s = vsz();
    std::size_t n = 0;
    if (!count(n, s, "face index")) return false;
    if (n % 3 != 0) {
      return fail(fmt::format("face index count {} is not a multiple of 3", n), r_.offset() - 4);
    }
    Bytes b;
    r_.view(n * s, b);  // fits: checked by count()
    m_.indices.resize(n);
    std::uint32_t* out = m_.indices.data();
    if (s == 4) {
      if (n != 0) std::memcpy(out, b.data(), b.size());  // i32 kept as its bit pattern
    } else if (s == 2) {
      for (std::size_t i = 0; i < n; ++i) {
        std::uint16_t v;
        std::memcpy(&v, b.data() + 2 * i, 2);
        out[i] = v;
      }
    } else {
      for (std::size_t i = 0; i < n; ++i) out[i] = b[i];
    }
    return true;
  }

  bool textures() {
    begin(kTextures);
    std::size_t n = 0;
    if (!count(n, 4, "texture")) return false;
    m_.textures.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      item("texture", i, n);
      if (!text(m_.textures[i], "path")) return false;
    }
    return true;
  }

  bool materials() {
    begin(kMaterials);
    const std::uint8_t t = tsz();
    // Two names, 65 bytes of colours and flags, two texture indices, sphere mode, toon flag,
    // a one-byte shared toon, memo length, index count.
    const std::uint64_t min = 8u + 65u + 2u * t + 3u + 8u;
    std::size_t n = 0;
    if (!count(n, min, "material")) return false;
    m_.materials.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      PmxMaterial& mt = m_.materials[i];
      item("material", i, n);
      const std::size_t at = r_.offset();
      if (!names(mt.name, mt.name_en)) return false;
      const bool ok = r_.read(mt.diffuse) && r_.read(mt.specular) && r_.read(mt.specular_power) &&
                      r_.read(mt.ambient) && r_.read(mt.flags) && r_.read(mt.edge_color) &&
                      r_.read(mt.edge_size) && index(mt.texture, t) && index(mt.sphere, t) &&
                      r_.read(mt.sphere_mode) && r_.read(mt.shared_toon);
      if (!ok) return cut(at);
      if (mt.shared_toon == 1) {
        std::uint8_t toon = 0;
        if (!r_.read(toon)) return cut(at);
        mt.toon = toon;
      } else if (mt.shared_toon == 0) {
        if (!index(mt.toon, t)) return cut(at);
      } else {
        return fail(fmt::format("{}: shared toon flag {} is not 0 or 1", where(), mt.shared_toon),
                    r_.offset() - 1);
      }
      if (!text(mt.memo, "memo")) return false;
      if (!r_.read(mt.index_count)) return cut(at);
    }
    return true;
  }

  // ---- bones --------------------------------------------------------------------------------

  bool bones() {
    begin(kBones);
    const std::uint8_t b = bsz();
    // Two names, position, parent, layer, flags, and a tail given as a bone index.
    const std::uint64_t min = 8u + 12u + b + 4u + 2u + b;
    std::size_t n = 0;
    if (!count(n, min, "bone")) return false;
    m_.bones.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      PmxBone& bn = m_.bones[i];
      item("bone", i, n);
      const std::size_t at = r_.offset();
      if (!names(bn.name, bn.name_en)) return false;
      bool ok = r_.read(bn.position) && index(bn.parent, b) && r_.read(bn.layer) &&
                r_.read(bn.flags);
      if (ok) ok = bn.has(PmxBone::kTailIsBone) ? index(bn.tail_bone, b) : r_.read(bn.tail_offset);
      if (ok && (bn.flags & (PmxBone::kInheritRotation | PmxBone::kInheritTranslation)))
        ok = index(bn.inherit_parent, b) && r_.read(bn.inherit_ratio);
      if (ok && bn.has(PmxBone::kFixedAxis)) ok = r_.read(bn.fixed_axis);
      if (ok && bn.has(PmxBone::kLocalAxes)) ok = r_.read(bn.local_x) && r_.read(bn.local_z);
      if (ok && bn.has(PmxBone::kExternalParent)) ok = r_.read(bn.external_key);
      if (!ok) return cut(at);
      if (bn.has(PmxBone::kIk)) {
        PmxIk& ik = bn.ik;
        if (!index(ik.target, b) || !r_.read(ik.loop_count) || !r_.read(ik.limit_angle))
          return cut(at);
        std::size_t links = 0;
        if (!count(links, b + 1u, "IK link")) return false;
        ik.links.resize(links);
        for (PmxIkLink& l : ik.links) {
          if (!index(l.bone, b) || !r_.read(l.has_limit)) return cut(at);
          if (l.has_limit && !(r_.read(l.limit_min) && r_.read(l.limit_max))) return cut(at);
        }
      }
    }
    return true;
  }

  // ---- morphs -------------------------------------------------------------------------------

  template <class T, class ReadOne>
  bool offsets(std::vector<T>& out, std::uint64_t size, std::size_t at, ReadOne read_one) {
    std::size_t n = 0;
    if (!count(n, size, "offset")) return false;
    out.resize(n);
    for (T& o : out)
      if (!read_one(o)) return cut(at);  // `size` is the exact record size, so this cannot fail
    return true;
  }

  bool morphs() {
    begin(kMorphs);
    std::size_t n = 0;
    if (!count(n, 8u + 1u + 1u + 4u, "morph")) return false;
    m_.morphs.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      PmxMorph& mo = m_.morphs[i];
      item("morph", i, n);
      const std::size_t at = r_.offset();
      if (!names(mo.name, mo.name_en)) return false;
      std::uint8_t type = 0;
      if (!r_.read(mo.panel) || !r_.read(type)) return cut(at);
      if (type > 10) {
        return fail(fmt::format("{}: morph type {} is not 0-10", where(), type), r_.offset() - 1);
      }
      if (type >= 9 && !is21()) {
        warnings_.push_back({fmt::format("{}: morph type {} ({}) is a PMX 2.1 feature in a 2.0 "
                                         "file; read as 2.1 defines it",
                                         where(), type, type == 9 ? "flip" : "impulse"),
                             section_, r_.offset() - 1, 0});
      }
      mo.type = static_cast<PmxMorphType>(type);
      bool ok = true;
      switch (mo.type) {
        case PmxMorphType::kGroup:
        case PmxMorphType::kFlip:
          ok = offsets(mo.group, osz() + 4u, at, [&](PmxGroupOffset& o) {
            return index(o.morph, osz()) && r_.read(o.weight);
          });
          break;
        case PmxMorphType::kVertex:
          ok = offsets(mo.vertex, vsz() + 12u, at, [&](PmxVertexOffset& o) {
            return vertex_index(o.vertex) && r_.read(o.offset);
          });
          break;
        case PmxMorphType::kBone:
          ok = offsets(mo.bone, bsz() + 28u, at, [&](PmxBoneOffset& o) {
            return index(o.bone, bsz()) && r_.read(o.translation) && r_.read(o.rotation);
          });
          break;
        case PmxMorphType::kUv:
        case PmxMorphType::kUv1:
        case PmxMorphType::kUv2:
        case PmxMorphType::kUv3:
        case PmxMorphType::kUv4:
          ok = offsets(mo.uv, vsz() + 16u, at, [&](PmxUvOffset& o) {
            return vertex_index(o.vertex) && r_.read(o.offset);
          });
          break;
        case PmxMorphType::kMaterial:
          ok = offsets(mo.material, msz() + 113u, at, [&](PmxMaterialOffset& o) {
            return index(o.material, msz()) && r_.read(o.operation) && r_.read(o.diffuse) &&
                   r_.read(o.specular) && r_.read(o.specular_power) && r_.read(o.ambient) &&
                   r_.read(o.edge_color) && r_.read(o.edge_size) && r_.read(o.texture_tint) &&
                   r_.read(o.sphere_tint) && r_.read(o.toon_tint);
          });
          break;
        case PmxMorphType::kImpulse:
          ok = offsets(mo.impulse, rsz() + 25u, at, [&](PmxImpulseOffset& o) {
            return index(o.rigid, rsz()) && r_.read(o.local) && r_.read(o.velocity) &&
                   r_.read(o.torque);
          });
          break;
      }
      if (!ok) return false;
    }
    return true;
  }

  bool display_frames() {
    begin(kFrames);
    std::size_t n = 0;
    if (!count(n, 8u + 1u + 4u, "display frame")) return false;
    m_.display_frames.resize(n);
    const std::uint64_t min_element = 1u + std::min(bsz(), osz());
    for (std::size_t i = 0; i < n; ++i) {
      PmxDisplayFrame& f = m_.display_frames[i];
      item("display frame", i, n);
      const std::size_t at = r_.offset();
      if (!names(f.name, f.name_en)) return false;
      if (!r_.read(f.special)) return cut(at);
      std::size_t elements = 0;
      if (!count(elements, min_element, "element")) return false;
      f.elements.resize(elements);
      for (PmxDisplayElement& e : f.elements) {
        if (!r_.read(e.type)) return cut(at);
        if (e.type > 1) {
          return fail(fmt::format("{}: element type {} is not 0 (bone) or 1 (morph)", where(),
                                  e.type),
                      r_.offset() - 1);
        }
        if (!index(e.index, e.type == 0 ? bsz() : osz())) return cut(at);
      }
    }
    return true;
  }

  // ---- physics ------------------------------------------------------------------------------

  bool rigid_bodies() {
    begin(kRigid);
    std::size_t n = 0;
    if (!count(n, 8u + bsz() + 1u + 2u + 1u + 36u + 20u + 1u, "rigid body")) return false;
    m_.rigid_bodies.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      PmxRigidBody& rb = m_.rigid_bodies[i];
      item("rigid body", i, n);
      const std::size_t at = r_.offset();
      if (!names(rb.name, rb.name_en)) return false;
      const bool ok = index(rb.bone, bsz()) && r_.read(rb.group) &&
                      r_.read(rb.no_collision_mask) && r_.read(rb.shape) && r_.read(rb.size) &&
                      r_.read(rb.position) && r_.read(rb.rotation) && r_.read(rb.mass) &&
                      r_.read(rb.linear_damping) && r_.read(rb.angular_damping) &&
                      r_.read(rb.restitution) && r_.read(rb.friction) && r_.read(rb.mode);
      if (!ok) return cut(at);
    }
    return true;
  }

  bool joints() {
    begin(kJoints);
    std::size_t n = 0;
    if (!count(n, 8u + 1u + 2u * rsz() + 96u, "joint")) return false;
    m_.joints.resize(n);
    std::size_t odd_types = 0;
    for (std::size_t i = 0; i < n; ++i) {
      PmxJoint& j = m_.joints[i];
      item("joint", i, n);
      const std::size_t at = r_.offset();
      if (!names(j.name, j.name_en)) return false;
      const bool ok = r_.read(j.type) && index(j.rigid_a, rsz()) && index(j.rigid_b, rsz()) &&
                      r_.read(j.position) && r_.read(j.rotation) && r_.read(j.position_min) &&
                      r_.read(j.position_max) && r_.read(j.rotation_min) &&
                      r_.read(j.rotation_max) && r_.read(j.spring_position) &&
                      r_.read(j.spring_rotation);
      if (!ok) return cut(at);
      if (j.type > (is21() ? 5 : 0) && odd_types++ == 0) {
        warnings_.push_back({fmt::format("{}: joint type {} is not defined in PMX {} (0{}); kept",
                                         where(), j.type, is21() ? "2.1" : "2.0",
                                         is21() ? "-5" : " only"),
                             section_, at, 0});
      }
    }
    return true;
  }

  bool soft_bodies() {
    begin(kSoft);
    // Names, shape, material, group, mask, flags, five 4-byte values, 12 + 6 floats, 4 ints,
    // 3 floats, anchor and pin counts.
    const std::uint64_t min = 8u + 1u + msz() + 1u + 2u + 1u + 20u + 48u + 24u + 16u + 12u + 8u;
    std::size_t n = 0;
    if (!count(n, min, "soft body")) return false;
    m_.soft_bodies.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      PmxSoftBody& sb = m_.soft_bodies[i];
      item("soft body", i, n);
      const std::size_t at = r_.offset();
      if (!names(sb.name, sb.name_en)) return false;
      const bool ok = r_.read(sb.shape) && index(sb.material, msz()) && r_.read(sb.group) &&
                      r_.read(sb.no_collision_mask) && r_.read(sb.flags) &&
                      r_.read(sb.bending_link_distance) && r_.read(sb.cluster_count) &&
                      r_.read(sb.total_mass) && r_.read(sb.collision_margin) &&
                      r_.read(sb.aero_model) && r_.read(sb.config) && r_.read(sb.cluster) &&
                      r_.read(sb.iterations) && r_.read(sb.stiffness);
      if (!ok) return cut(at);
      std::size_t anchors = 0;
      if (!count(anchors, rsz() + vsz() + 1u, "anchor")) return false;
      sb.anchors.resize(anchors);
      for (PmxSoftAnchor& a : sb.anchors) {
        if (!index(a.rigid, rsz()) || !vertex_index(a.vertex) || !r_.read(a.near_mode))
          return cut(at);
      }
      std::size_t pins = 0;
      if (!count(pins, vsz(), "pin vertex")) return false;
      sb.pins.resize(pins);
      for (std::int32_t& p : sb.pins)
        if (!vertex_index(p)) return cut(at);
    }
    return true;
  }

  // ---- after reading: indices against their tables ------------------------------------------

  void audit() {
    const std::size_t nv = m_.vertices.size(), nt = m_.textures.size(),
                      nm = m_.materials.size(), nb = m_.bones.size(), no = m_.morphs.size(),
                      nr = m_.rigid_bodies.size();
    auto audit = [&](const char* what, const char* owner, Section s) {
      return IndexAudit(what, owner, kSectionNames[s], section_at_[s]);
    };

    IndexAudit weights = audit("vertex weight bone indices", "vertex", kVertices);
    static constexpr std::size_t kBonesUsed[5] = {1, 2, 4, 2, 4};  // by weight type
    for (std::size_t i = 0; i < nv; ++i) {
      const PmxVertex& v = m_.vertices[i];
      const std::size_t used = kBonesUsed[static_cast<std::size_t>(v.weight_type)];
      for (std::size_t k = 0; k < used; ++k) weights.check(v.bones[k], nb, i);
    }
    weights.report(warnings_);

    IndexAudit faces = audit("face indices", "face index", kFaces);
    for (std::size_t i = 0; i < m_.indices.size(); ++i) {
      if (m_.indices[i] >= nv) faces.check(m_.indices[i], nv, i, false);
    }
    faces.report(warnings_);

    IndexAudit tex = audit("material texture indices", "material", kMaterials);
    std::uint64_t drawn = 0;
    for (std::size_t i = 0; i < nm; ++i) {
      const PmxMaterial& mt = m_.materials[i];
      tex.check(mt.texture, nt, i);
      tex.check(mt.sphere, nt, i);
      if (mt.shared_toon == 0) tex.check(mt.toon, nt, i);
      drawn += static_cast<std::uint64_t>(std::max(mt.index_count, 0));
    }
    tex.report(warnings_);
    if (nm != 0 && drawn != m_.indices.size()) {
      warnings_.push_back({fmt::format("the materials draw {} face indices but the model has {}",
                                       drawn, m_.indices.size()),
                           kSectionNames[kMaterials], section_at_[kMaterials], 0});
    }

    IndexAudit bones = audit("bone indices", "bone", kBones);
    for (std::size_t i = 0; i < nb; ++i) {
      const PmxBone& b = m_.bones[i];
      bones.check(b.parent, nb, i);
      if (b.has(PmxBone::kTailIsBone)) bones.check(b.tail_bone, nb, i);
      if (b.flags & (PmxBone::kInheritRotation | PmxBone::kInheritTranslation))
        bones.check(b.inherit_parent, nb, i);
      if (b.has(PmxBone::kIk)) {
        bones.check(b.ik.target, nb, i);
        for (const PmxIkLink& l : b.ik.links) bones.check(l.bone, nb, i);
      }
    }
    bones.report(warnings_);

    IndexAudit morphs = audit("morph offset indices", "morph", kMorphs);
    for (std::size_t i = 0; i < no; ++i) {
      const PmxMorph& mo = m_.morphs[i];
      for (const PmxGroupOffset& o : mo.group) morphs.check(o.morph, no, i);
      for (const PmxVertexOffset& o : mo.vertex) morphs.check(o.vertex, nv, i, false);
      for (const PmxBoneOffset& o : mo.bone) morphs.check(o.bone, nb, i);
      for (const PmxUvOffset& o : mo.uv) morphs.check(o.vertex, nv, i, false);
      for (const PmxMaterialOffset& o : mo.material) morphs.check(o.material, nm, i);
      for (const PmxImpulseOffset& o : mo.impulse) morphs.check(o.rigid, nr, i);
    }
    morphs.report(warnings_);

    IndexAudit frames = audit("display frame element indices", "display frame", kFrames);
    for (std::size_t i = 0; i < m_.display_frames.size(); ++i) {
      for (const PmxDisplayElement& e : m_.display_frames[i].elements)
        frames.check(e.index, e.type == 0 ? nb : no, i, false);
    }
    frames.report(warnings_);

    IndexAudit rigid = audit("rigid body bone indices", "rigid body", kRigid);
    for (std::size_t i = 0; i < nr; ++i) rigid.check(m_.rigid_bodies[i].bone, nb, i);
    rigid.report(warnings_);

    IndexAudit joint = audit("joint rigid body indices", "joint", kJoints);
    for (std::size_t i = 0; i < m_.joints.size(); ++i) {
      joint.check(m_.joints[i].rigid_a, nr, i);
      joint.check(m_.joints[i].rigid_b, nr, i);
    }
    joint.report(warnings_);

    IndexAudit soft = audit("soft body material, rigid body or vertex indices", "soft body", kSoft);
    for (std::size_t i = 0; i < m_.soft_bodies.size(); ++i) {
      const PmxSoftBody& sb = m_.soft_bodies[i];
      soft.check(sb.material, nm, i);
      for (const PmxSoftAnchor& a : sb.anchors) {
        soft.check(a.rigid, nr, i);
        soft.check(a.vertex, nv, i, false);
      }
      for (std::int32_t p : sb.pins) soft.check(p, nv, i, false);
    }
    soft.report(warnings_);
  }
};

}  // namespace

bool looks_like_pmx(Bytes data) {
  return data.size() >= kSignature.size() &&
         std::memcmp(data.data(), kSignature.data(), kSignature.size()) == 0;
}

Result<PmxModel> read_pmx(Bytes data, Warnings& warnings) {
  PmxParser parser(data, warnings);
  return parser.run();
}

ModelSummary summarize(const PmxModel& m) {
  ModelSummary s;
  s.format = m.version == PmxVersion::k21 ? "PMX 2.1" : "PMX 2.0";
  s.encoding = m.globals.encoding == PmxEncoding::kUtf8 ? "UTF-8" : "UTF-16LE";
  s.name = m.name;
  s.name_en = m.name_en;
  s.vertices = m.vertices.size();
  s.faces = m.indices.size() / 3;
  s.textures = m.textures.size();
  s.materials = m.materials.size();
  s.bones = m.bones.size();
  for (const PmxBone& b : m.bones) s.ik_bones += b.has(PmxBone::kIk) ? 1 : 0;
  s.morphs = m.morphs.size();
  s.display_frames = m.display_frames.size();
  s.rigid_bodies = m.rigid_bodies.size();
  s.joints = m.joints.size();
  s.soft_bodies = m.soft_bodies.size();
  return s;
}

}  // namespace odoru::formats
