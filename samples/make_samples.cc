// Generates the project's own sample motions (nobody else's data is committed):
//   dance.bvh   — a Perfume-style skeleton (same joint names, channel layout, cm, 40 fps) doing a
//                 bouncing step at 120 BPM for 8 beats: knees most bent on each beat, arms and
//                 hips swinging on a 2-beat period;
//   dance.vmd   — an MMD dance on standard bone names at 100 BPM (18 frames a beat), keys on every
//                 half beat with eased Bézier curves, a blink morph and a show/IK key;
//   natural.bvh — the ground truth's Natural take: a Perfume-style skeleton (thigh and shin 40 cm
//                 each, so a leg posed hip -k/2, knee +k, ankle -k/2 keeps its ankle under its hip
//                 and its foot flat) doing a stepping dance at 120 BPM, 30 fps, 16 beats
//                 (241 frames, beats on frames 0, 15, 30, ...). u = frame / 15 (beats),
//                 c = (1 + cos(pi u)) / 2; knee flexion k_L = 8 + 40 c^2 degrees (most bent,
//                 48, on even beats), k_R = 8 + 40 (1 - c)^2 (on odd beats): the bent leg lifts
//                 its foot (up to 6.7 cm), the straighter one stands; the hips' height is set so
//                 the standing toe tip is exactly on the floor (y = 0): 5 cm + 80 cm x
//                 max(cos(k_L / 2), cos(k_R / 2)). Arms swing and the chest sways over two
//                 beats. Every channel has zero velocity on each beat (the dancer is still there:
//                 the Weight Effort's minima are the beats);
//   happy.bvh   — the same choreography made Happy with known parameters, computed here
//                 analytically (not by odoru's filters):
//                 * knee angle: the interior knee angle (180 - k) is multiplied by
//                   r(t) = 0.88 at each knee's most bent beats and 1 at its straightest beats
//                   (left: 0.88 on even beats, 1 on odd; right the other way), linear in frame
//                   count between them; hip and ankle take -k/2 each as in Natural, the hips'
//                   height follows the same standing rule (so the body goes lower);
//                 * timing: Happy frame f shows Natural's pose at time w(f), per segment between
//                   beats k and k + 1 (15 frames): x = (f - 15 k) / 15,
//                   w = f + s_k D g(x), g(x) = (729 / 16) x^2 (1 - x)^4 (0 at both ends with zero
//                   slope, peak 1 at x = 1/3), D = 2 frames, s_k = +1 on even segments (filter A:
//                   steep start, up to 2 frames ahead at a third of the beat, paid back by the
//                   beat's end) and -1 on odd ones (filter B: gentle start, up to 2 frames
//                   behind). Slopes stay within 0.36..1.64: monotone. The beats (segment
//                   boundaries) are unchanged: the tempo is exactly Natural's.
// Usage: odoru_make_samples OUTPUT_FOLDER. The output is deterministic: a test regenerates it and
// compares with the committed files byte for byte.
#include <algorithm>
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

// Perfume's joint names and channel layout, offsets in cm, T-pose facing +Z, +X the dancer's
// left; thigh and shin lengths in cm. Frames are left empty.
f::BvhMotion perfume_skeleton(double thigh_cm, double shin_cm) {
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
    const int knee = add((n + "Knee").c_str(), hip, {0, -thigh_cm, 0});
    const int ankle = add((n + "Ankle").c_str(), knee, {0, -shin_cm, 0});
    add((n + "Toe").c_str(), ankle, {0, -5, 12}, true, {0, 0, 5});
  }
  for (std::size_t i = 0, first = 0; i < m.joints.size(); ++i) {
    m.joints[i].first_channel = first;
    first += m.joints[i].channels.size();
  }
  return m;
}

// Sets one channel of a frame, rounded (r4); `channel` counts in the joint's channel list.
void set_channel(f::BvhMotion& m, std::size_t frame, const std::string& joint, int channel,
                 double value) {
  const std::size_t width = m.channel_count();
  for (const f::BvhJoint& j : m.joints) {
    if (j.name == joint) m.values[frame * width + j.first_channel + static_cast<std::size_t>(channel)] = r4(value);
  }
}

f::BvhMotion make_bvh() {
  f::BvhMotion m = perfume_skeleton(38, 40);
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

// ---- natural.bvh / happy.bvh: the ground truth of the Happy filters (parameters at the top) ----

constexpr double kStepFps = 30;
constexpr int kStepFramesPerBeat = 15;  // 120 BPM at 30 fps
constexpr int kStepBeats = 16;
constexpr double kHappyKneeRatio = 0.88;  // interior knee angle at the most bent beats
constexpr double kHappyWarpFrames = 2;    // D: frames gained (A) or lost (B) at a third of a beat

// The timing warp's bump: 0 with zero slope at both ends, peak 1 at x = 1/3.
double warp_bump(double x) { return 729.0 / 16.0 * x * x * std::pow(1 - x, 4); }

// Happy frame -> Natural time (frames): A on even segments, B on odd ones.
double happy_source_time(int frame) {
  const int segment = std::min(frame / kStepFramesPerBeat, kStepBeats - 1);
  const double x = static_cast<double>(frame - segment * kStepFramesPerBeat) / kStepFramesPerBeat;
  const double sign = segment % 2 == 0 ? 1.0 : -1.0;
  return frame + sign * kHappyWarpFrames * warp_bump(x);
}

// The interior-angle ratio at Natural time t for a knee most bent on even beats (left) or odd
// beats (right): the ratio at its minima, 1 at its maxima, linear in frame count between.
double knee_ratio(double t, bool left) {
  const double m = std::fmod(t / kStepFramesPerBeat, 2.0);  // 0..2 beats
  const double bent = left ? std::abs(1 - m) : 1 - std::abs(1 - m);  // 1 at the knee's minima
  return 1 - (1 - kHappyKneeRatio) * bent;
}

// One frame of the stepping dance at Natural time t (frames, fractional for Happy); `happy`
// deepens the knees as documented.
void step_pose(f::BvhMotion& m, std::size_t frame, double t, bool happy) {
  const double u = t / kStepFramesPerBeat;  // beats
  const double c = 0.5 + 0.5 * std::cos(kPi * u);  // 1 on even beats, 0 on odd ones
  const double swing = std::cos(kPi * u);          // two-beat period, still on each beat
  const double down = c * c + (1 - c) * (1 - c);   // 1 on each beat, 1/2 half way
  double knee[2] = {8 + 40 * c * c, 8 + 40 * (1 - c) * (1 - c)};  // flexion, degrees
  if (happy) {
    for (int k = 0; k < 2; ++k) knee[k] = 180 - knee_ratio(t, k == 0) * (180 - knee[k]);
  }
  // The standing (straighter) leg's toe tip on the floor: ankle 5 cm up, legs 2 x 40 cm.
  const double leg = 80 * std::max(std::cos(knee[0] * kPi / 360), std::cos(knee[1] * kPi / 360));
  set_channel(m, frame, "Hips", 1, 5 + leg);
  set_channel(m, frame, "Chest", 2, -4 * swing);
  set_channel(m, frame, "Chest2", 1, 3 * down);
  set_channel(m, frame, "Chest3", 0, 6 * swing);
  set_channel(m, frame, "Neck", 1, -4 * down);
  for (int k = 0; k < 2; ++k) {
    const std::string n = k == 0 ? "Left" : "Right";
    const double s = k == 0 ? 1.0 : -1.0;
    set_channel(m, frame, n + "Hip", 1, -knee[k] / 2);
    set_channel(m, frame, n + "Knee", 1, knee[k]);
    set_channel(m, frame, n + "Ankle", 1, -knee[k] / 2);
    // Arms down from the T-pose, swinging forward and back in opposition to each other.
    set_channel(m, frame, n + "Shoulder", 2, -s * (62 + 8 * down));
    set_channel(m, frame, n + "Shoulder", 0, -s * 25 * swing);
    set_channel(m, frame, n + "Elbow", 0, s * (25 + 20 * down));
    set_channel(m, frame, n + "Wrist", 2, -s * 8 * swing);
  }
}

f::BvhMotion make_step_dance(bool happy) {
  f::BvhMotion m = perfume_skeleton(40, 40);
  m.frame_time = 1 / kStepFps;
  m.frame_count = kStepFramesPerBeat * kStepBeats + 1;
  m.values.assign(m.frame_count * m.channel_count(), 0.0);
  for (std::size_t fr = 0; fr < m.frame_count; ++fr) {
    const int frame = static_cast<int>(fr);
    step_pose(m, fr, happy ? happy_source_time(frame) : frame, happy);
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
  const std::string natural = f::write_bvh(make_step_dance(false));
  const std::string happy = f::write_bvh(make_step_dance(true));
  auto bytes = [](const std::string& text) {
    return std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
  };
  struct Output {
    const char* name;
    std::span<const std::uint8_t> data;
  };
  const Output outputs[] = {{"dance.bvh", bytes(bvh)},
                            {"dance.vmd", vmd},
                            {"natural.bvh", bytes(natural)},
                            {"happy.bvh", bytes(happy)}};
  for (const Output& o : outputs) {
    auto r = f::write_file_atomic(out / o.name, o.data, f::Overwrite::kAllow);
    if (!r.ok()) {
      std::fprintf(stderr, "error: %s\n", f::describe(r.error()).c_str());
      return 1;
    }
    std::printf("wrote %s (%zu bytes)\n", f::path_utf8(out / o.name).c_str(), o.data.size());
  }
  return 0;
}
