// Generates the project's own sample motions (nobody else's data is committed):
//   dance.bvh — a Perfume-style skeleton (same joint names, channel layout, cm, 40 fps) doing a
//               bouncing step at 120 BPM for 8 beats: knees most bent on each beat, arms and hips
//               swinging on a 2-beat period;
//   dance.vmd — an MMD dance on standard bone names at 100 BPM (18 frames a beat), keys on every
//               half beat with eased Bézier curves, a blink morph and a show/IK key.
// Usage: odoru_make_samples OUTPUT_FOLDER. The output is deterministic: a test regenerates it and
// compares with the committed files byte for byte.
#include <cmath>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "formats/bvh.h"
#include "formats/file_io.h"
#include "formats/text.h"
#include "formats/vmd.h"

namespace {

namespace f = odoru::formats;
constexpr double kPi = 3.14159265358979323846;

// Rounded to 4 decimals, as capture software prints them; keeps the file small.
double r4(double v) {
  const double r = std::round(v * 1e4) / 1e4;
  return r == 0 ? 0.0 : r;  // no "-0" in our own sample
}

f::BvhMotion make_bvh() {
  using C = f::BvhChannel;
  const std::vector<C> root_ch = {C::kXposition, C::kYposition, C::kZposition,
                                  C::kYrotation, C::kXrotation, C::kZrotation};
  const std::vector<C> rot_ch = {C::kYrotation, C::kXrotation, C::kZrotation};
  f::BvhMotion m;
  auto add = [&](const char* name, int parent, f::Vec3d offset, bool end = false,
                 f::Vec3d end_offset = {}) {
    f::BvhJoint j;
    j.name = name;
    j.parent = parent;
    j.offset = offset;
    j.channels = parent < 0 ? root_ch : rot_ch;
    j.has_end_site = end;
    j.end_site = end_offset;
    m.joints.push_back(j);
    return static_cast<int>(m.joints.size()) - 1;
  };
  // Offsets in cm, T-pose facing +Z, +X the dancer's left (Perfume's conventions).
  const int hips = add("Hips", -1, {0, 0, 0});
  int c = add("Chest", hips, {0, 10, 0});
  c = add("Chest2", c, {0, 10, 0});
  c = add("Chest3", c, {0, 10, 0});
  const int chest4 = add("Chest4", c, {0, 10, 0});
  const int neck = add("Neck", chest4, {0, 8, 0});
  add("Head", neck, {0, 8, 0}, true, {0, 16, 0});
  const char* sides[2] = {"Left", "Right"};
  for (int side = 0; side < 2; ++side) {
    const double s = side == 0 ? 1.0 : -1.0;
    const std::string n = sides[side];
    const int collar = add((n + "Collar").c_str(), chest4, {3 * s, 5, 0});
    const int shoulder = add((n + "Shoulder").c_str(), collar, {14 * s, 0, 0});
    const int elbow = add((n + "Elbow").c_str(), shoulder, {26 * s, 0, 0});
    add((n + "Wrist").c_str(), elbow, {24 * s, 0, 0}, true, {16 * s, 0, 0});
  }
  for (int side = 0; side < 2; ++side) {
    const double s = side == 0 ? 1.0 : -1.0;
    const std::string n = sides[side];
    const int hip = add((n + "Hip").c_str(), hips, {9 * s, 0, 0});
    const int knee = add((n + "Knee").c_str(), hip, {0, -38, 0});
    const int ankle = add((n + "Ankle").c_str(), knee, {0, -40, 0});
    add((n + "Toe").c_str(), ankle, {0, -5, 12}, true, {0, 0, 5});
  }
  for (std::size_t i = 0, first = 0; i < m.joints.size(); ++i) {
    m.joints[i].first_channel = first;
    first += m.joints[i].channels.size();
  }

  constexpr int kFramesPerBeat = 20;  // 120 BPM at 40 fps
  constexpr int kBeats = 8;
  m.frame_time = 0.025;
  m.frame_count = kFramesPerBeat * kBeats + 1;
  const std::size_t width = m.channel_count();
  m.values.assign(m.frame_count * width, 0.0);
  auto set = [&](std::size_t frame, const char* joint, int channel, double value) {
    for (const f::BvhJoint& j : m.joints) {
      if (j.name == joint) m.values[frame * width + j.first_channel + channel] = r4(value);
    }
  };
  for (std::size_t fr = 0; fr < m.frame_count; ++fr) {
    const double beat = static_cast<double>(fr) / kFramesPerBeat;
    const double down = 0.5 + 0.5 * std::cos(2 * kPi * beat);  // 1 on each beat, 0 between
    const double knee = 10 + 25 * down;                          // degrees of knee flexion
    const double sway = std::sin(kPi * beat);                    // 2-beat period
    const double thigh = 40 * (1 - std::cos(knee * 0.5 * kPi / 180));  // cm the hips drop
    // Root: Xposition Yposition Zposition Yrotation Xrotation Zrotation.
    set(fr, "Hips", 0, 3 * sway);
    set(fr, "Hips", 1, 83 - thigh - 38 * (1 - std::cos(knee * 0.5 * kPi / 180)));
    set(fr, "Hips", 2, 0);
    set(fr, "Hips", 3, 12 * sway);
    set(fr, "Chest", 2, -4 * sway);
    set(fr, "Chest2", 1, 4 * down);
    set(fr, "Neck", 1, -6 * down);
    // Joints: Yrotation Xrotation Zrotation. Knee flexion is +X (the shin swings back); thigh and
    // ankle take half each the other way so the foot stays level.
    for (const char* side : {"Left", "Right"}) {
      const std::string n = side;
      const double s = n == "Left" ? 1.0 : -1.0;
      set(fr, (n + "Hip").c_str(), 1, -knee / 2);
      set(fr, (n + "Knee").c_str(), 1, knee);
      set(fr, (n + "Ankle").c_str(), 1, -knee / 2);
      // Arms down from the T-pose (-Z lowers the left arm) and swinging with the hips.
      set(fr, (n + "Shoulder").c_str(), 2, -s * (55 + 15 * down));
      set(fr, (n + "Shoulder").c_str(), 0, 20 * sway);
      set(fr, (n + "Elbow").c_str(), 0, s * (30 + 25 * down));
      set(fr, (n + "Wrist").c_str(), 2, -s * 10 * sway);
    }
  }
  return m;
}

f::VmdMotion make_vmd() {
  f::VmdMotion m;
  m.model_name = odoru::formats::text::to_field<20>("odoru sample");
  auto name15 = [](const char* utf8) {
    return f::text::to_field<15>(f::text::utf8_to_cp932(utf8).bytes);
  };
  auto quat = [](double ax, double ay, double az, double degrees) {
    const double h = degrees * kPi / 360;
    const double n = std::sqrt(ax * ax + ay * ay + az * az);
    return f::Quatf{static_cast<float>(ax / n * std::sin(h)), static_cast<float>(ay / n * std::sin(h)),
                    static_cast<float>(az / n * std::sin(h)), static_cast<float>(std::cos(h))};
  };
  // Eased curves: translations slow in and out; rotations with a sharp attack.
  const f::Bezier ease{40, 0, 87, 127};
  const f::Bezier attack{10, 60, 60, 127};
  const auto interp = f::BoneInterpolation::make({ease, ease, ease, attack});

  constexpr std::uint32_t kHalfBeat = 9;  // 100 BPM at 30 fps: 18 frames a beat
  constexpr int kHalfBeats = 16;
  const char* bones[] = {"センター", "下半身", "上半身", "頭", "左腕", "右腕", "左足ＩＫ", "右足ＩＫ"};
  for (const char* bone : bones) {
    for (int h = 0; h <= kHalfBeats; ++h) {
      const bool on_beat = h % 2 == 0;
      const double side = (h / 2) % 2 == 0 ? 1.0 : -1.0;  // alternates each beat
      f::BoneKey k;
      k.name = name15(bone);
      k.frame = static_cast<std::uint32_t>(h) * kHalfBeat;
      k.interpolation = interp;
      const std::string b = bone;
      if (b == "センター") {
        k.position = {static_cast<float>(0.6 * side), on_beat ? -0.8f : 0.0f, 0.0f};
      } else if (b == "下半身") {
        k.rotation = quat(0, 1, 0, -8 * side);
      } else if (b == "上半身") {
        k.rotation = quat(0, 1, 0, 10 * side);
      } else if (b == "頭") {
        k.rotation = quat(1, 0, 0, on_beat ? 8 : -3);
      } else if (b == "左腕") {
        k.rotation = quat(0, 0, 1, on_beat ? 20 : -10);
      } else if (b == "右腕") {
        k.rotation = quat(0, 0, 1, on_beat ? -20 : 10);
      } else if (b == "左足ＩＫ") {
        k.position = {side > 0 ? 0.8f : 0.0f, (on_beat || side < 0) ? 0.0f : 0.6f, 0.0f};
      } else {  // 右足ＩＫ
        k.position = {side < 0 ? -0.8f : 0.0f, (on_beat || side > 0) ? 0.0f : 0.6f, 0.0f};
      }
      m.bones.push_back(k);
    }
  }
  for (std::uint32_t frame : {0u, 60u, 63u, 66u}) {
    f::MorphKey k;
    k.name = name15("まばたき");
    k.frame = frame;
    k.weight = frame == 63 ? 1.0f : 0.0f;
    m.morphs.push_back(k);
  }
  f::ShowIkKey ik;
  ik.frame = 0;
  for (const char* n : {"左足ＩＫ", "右足ＩＫ"}) {
    f::IkState s;
    s.name = f::text::to_field<20>(f::text::utf8_to_cp932(n).bytes);
    s.enabled = 1;
    ik.ik.push_back(s);
  }
  m.show_ik.push_back(ik);
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: odoru_make_samples OUTPUT_FOLDER\n");
    return 2;
  }
  const std::filesystem::path out(std::u8string(argv[1], argv[1] + std::strlen(argv[1])));
  const std::string bvh = f::write_bvh(make_bvh());
  const std::vector<std::uint8_t> vmd = f::write_vmd(make_vmd());
  auto a = f::write_file_atomic(out / "dance.bvh",
                                std::span(reinterpret_cast<const std::uint8_t*>(bvh.data()),
                                          bvh.size()),
                                f::Overwrite::kAllow);
  auto b = f::write_file_atomic(out / "dance.vmd", vmd, f::Overwrite::kAllow);
  for (const auto* r : {&a, &b}) {
    if (!r->ok()) {
      std::fprintf(stderr, "error: %s\n", f::describe(r->error()).c_str());
      return 1;
    }
  }
  std::printf("wrote %s (%zu bytes) and %s (%zu bytes)\n",
              f::path_utf8(out / "dance.bvh").c_str(), bvh.size(),
              f::path_utf8(out / "dance.vmd").c_str(), vmd.size());
  return 0;
}
