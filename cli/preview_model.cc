#include "cli/preview_model.h"

#include <array>
#include <cmath>
#include <string_view>

#include "formats/byte_io.h"
#include "formats/text.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace rt = odoru::retarget;

namespace {

// PMX 2.0 layout (see formats/pmx.h): UTF-16LE text, no additional UVs, index sizes vertex 4,
// texture 1, material 1, bone 2, morph 1, rigid body 1.
class PmxOut {
 public:
  explicit PmxOut(std::vector<std::uint8_t>& bytes) : w_(bytes) {}
  void text(std::string_view utf8) {
    const std::string u16 = f::text::utf8_to_utf16le(utf8);
    w_.write(static_cast<std::int32_t>(u16.size()));
    w_.write_bytes(u16.data(), u16.size());
  }
  void f32(double v) { w_.write(static_cast<float>(v)); }
  void vec(const rt::Vec3& v) {
    for (int k = 0; k < 3; ++k) f32(v[k]);
  }
  template <class T>
  void put(T v) {
    w_.write(v);
  }

 private:
  f::ByteWriter w_;
};

// Bones drawn: every bone but IK goals and the ones a user never sees move on their own.
bool drawn(const rt::MmdSkeleton& s, int b) {
  const std::string& n = s.bones[b].name;
  if (s.bones[b].ik) return false;
  return n != "全ての親" && n != "センター" && n != "グルーブ" && (s.tail_position(b) - s.bones[b].position).norm() > 1e-3;
}

// One diamond per drawn bone: its head, a ring of four at a fifth of its length and its tail,
// eight flat-shaded triangles (24 vertices). Width: a fifth of the length, at most 0.6 units
// (4.8 cm) so that a long spine bone stays slim.
struct Diamond {
  std::array<rt::Vec3, 6> p;
};
Diamond diamond(const rt::Vec3& head, const rt::Vec3& tail) {
  const rt::Vec3 axis = tail - head;
  const double len = axis.norm();
  const rt::Vec3 d = axis / len;
  const rt::Vec3 helper = std::abs(d.y()) < 0.9 ? rt::Vec3::UnitY() : rt::Vec3::UnitX();
  const rt::Vec3 u = d.cross(helper).normalized(), v = d.cross(u);
  const double r = std::min(0.1 * len, 0.3);
  const rt::Vec3 mid = head + 0.2 * axis;
  return {{head, mid + r * u, mid + r * v, mid - r * u, mid - r * v, tail}};
}

}  // namespace

std::vector<std::uint8_t> bone_mesh_pmx(const rt::MmdSkeleton& s) {
  std::vector<std::uint8_t> bytes;
  PmxOut o(bytes);
  o.put(std::array<char, 4>{'P', 'M', 'X', ' '});
  o.put(2.0f);
  o.put(std::uint8_t{8});
  for (int g : {0, 0, 4, 1, 1, 2, 1, 1}) o.put(static_cast<std::uint8_t>(g));
  o.text(s.model_name.empty() ? "odoru" : s.model_name);
  o.text("odoru default skeleton");
  o.text("odoru preview: one diamond per bone");
  o.text("odoru preview: one diamond per bone");

  std::vector<int> bones;
  for (int b = 0; b < static_cast<int>(s.bones.size()); ++b)
    if (drawn(s, b)) bones.push_back(b);
  // Faces of a diamond (indices into Diamond::p): four from the head, four to the tail.
  constexpr int kFaces[8][3] = {{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {0, 4, 1}, {5, 2, 1}, {5, 3, 2}, {5, 4, 3}, {5, 1, 4}};
  o.put(static_cast<std::int32_t>(bones.size() * 24));
  for (int b : bones) {
    const Diamond dm = diamond(s.bones[b].position, s.tail_position(b));
    for (const auto& face : kFaces) {
      const rt::Vec3 n = (dm.p[face[1]] - dm.p[face[0]]).cross(dm.p[face[2]] - dm.p[face[0]]).normalized();
      for (int k : face) {
        o.vec(dm.p[k]);
        o.vec(n);
        o.f32(0);
        o.f32(0);
        o.put(std::uint8_t{0});  // BDEF1
        o.put(static_cast<std::int16_t>(b));
        o.f32(1);  // edge scale
      }
    }
  }
  o.put(static_cast<std::int32_t>(bones.size() * 24));
  for (std::int32_t i = 0; i < static_cast<std::int32_t>(bones.size() * 24); ++i) o.put(i);
  o.put(std::int32_t{0});  // textures

  o.put(std::int32_t{1});  // one material: orange, double-sided
  o.text("bones");
  o.text("bones");
  for (double c : {0.88, 0.48, 0.22, 1.0}) o.f32(c);
  for (double c : {0.2, 0.2, 0.2}) o.f32(c);
  o.f32(5);
  for (double c : {0.44, 0.24, 0.11}) o.f32(c);
  o.put(std::uint8_t{0x01});
  for (double c : {0.0, 0.0, 0.0, 1.0}) o.f32(c);
  o.f32(0);
  o.put(std::int8_t{-1});  // texture
  o.put(std::int8_t{-1});  // sphere
  o.put(std::uint8_t{0});
  o.put(std::uint8_t{1});  // shared toon
  o.put(std::uint8_t{0});  // toon01.bmp
  o.text("");
  o.put(static_cast<std::int32_t>(bones.size() * 24));

  o.put(static_cast<std::int32_t>(s.bones.size()));
  for (const rt::MmdBone& b : s.bones) {
    o.text(b.name);
    o.text(b.name);
    o.vec(b.position);
    o.put(static_cast<std::int16_t>(b.parent));
    o.put(static_cast<std::int32_t>(b.layer));
    std::uint16_t flags = 0x08 | 0x10;  // visible, operable
    if (b.tail_bone >= 0) flags |= 0x01;
    if (b.rotatable) flags |= 0x02;
    if (b.movable) flags |= 0x04;
    if (b.ik) flags |= 0x20;
    if (b.inherit_parent >= 0 && b.inherit_rotation) flags |= 0x100;
    if (b.inherit_parent >= 0 && b.inherit_translation) flags |= 0x200;
    if (b.fixed_axis) flags |= 0x400;
    if (b.after_physics) flags |= 0x1000;
    o.put(flags);
    if (b.tail_bone >= 0) o.put(static_cast<std::int16_t>(b.tail_bone));
    else o.vec(b.tail_offset);
    if (flags & 0x300) {
      o.put(static_cast<std::int16_t>(b.inherit_parent));
      o.f32(b.inherit_ratio);
    }
    if (b.fixed_axis) o.vec(*b.fixed_axis);
    if (b.ik) {
      o.put(static_cast<std::int16_t>(b.ik->target));
      o.put(static_cast<std::int32_t>(b.ik->loops));
      o.f32(b.ik->limit_angle);
      o.put(static_cast<std::int32_t>(b.ik->links.size()));
      for (const rt::IkLink& l : b.ik->links) {
        o.put(static_cast<std::int16_t>(l.bone));
        o.put(std::uint8_t{l.limited});
        if (l.limited) {
          o.vec(l.min);
          o.vec(l.max);
        }
      }
    }
  }
  for (int section = 0; section < 4; ++section) o.put(std::int32_t{0});  // morphs, frames, rigid, joints
  return bytes;
}

}  // namespace odoru::cli
