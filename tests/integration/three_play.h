// three.js r171's MMD runtime (tests/integration/three/play.mjs, in node) as a second player for
// the tests: plays a VMD on a PMX and hands back every bone's world position and rotation per
// frame, and the shell error between two such plays measured here (not with odoru's player,
// evaluator or shell code). Used by tests/integration/three_test.cc and by the key-reduction
// acceptance (tests/retarget/key_reduction_test.cc).
#pragma once

#include <gtest/gtest.h>
#ifndef _WIN32
#include <sys/wait.h>
#include <unistd.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "byte_builder.h"
#include "child_process.h"
#include "formats/text.h"
#include "formats/vmd.h"
#include "retarget/mmd_skeleton.h"
#include "test_data.h"

namespace odoru::test::three {

// Why three.js cannot run in this build, or nullptr: node is a Linux program, which the Windows
// build (running under Wine) cannot start; the Linux build makes the comparison on the same bytes.
inline const char* unavailable_here() {
#ifdef _WIN32
  return "the three.js comparison runs in the Linux build (node is a Linux program; this is the Windows build)";
#else
  return nullptr;
#endif
}

inline std::filesystem::path dir() { return odoru::test::source_dir() / "tests/integration/three"; }

// Runs a shell command, returns its stdout; `status` gets its exit status (-1 if killed).
inline std::string run(const std::string& cmd, int& status) {
#ifdef _WIN32
  (void)cmd;
  status = -1;
  return {};
#else
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  if (p == nullptr) {
    status = -1;
    return out;
  }
  char buf[65536];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int s = pclose(p);
  status = WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  return out;
#endif
}

// Empty when node and the pinned three are there, else what is missing.
inline std::string missing() {
  int status = 0;
  run("node --version > /dev/null 2>&1", status);
  if (status != 0) return "node is not installed (.ci/deps installs it); the three.js comparison cannot run";
  if (!std::filesystem::exists(dir() / "node_modules/three/package.json"))
    return "three.js is not installed: run `npm ci` in " + dir().string();
  return {};
}

// Writes a VMD where node can read it; removed when the holder goes.
struct TempVmd {
  TempVmd(const formats::VmdMotion& m, const std::string& tag)
      : path(std::filesystem::temp_directory_path() /
             ("odoru-three-" + tag + "-" + std::to_string(odoru::test::process_id()) + ".vmd")) {
    const std::vector<std::uint8_t> file = formats::write_vmd(m);
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(file.data()), static_cast<std::streamsize>(file.size()));
  }
  ~TempVmd() { std::filesystem::remove(path); }
  TempVmd(const TempVmd&) = delete;
  TempVmd& operator=(const TempVmd&) = delete;
  std::filesystem::path path;
};

// A PMX 2.0 (UTF-16LE, no mesh) holding `model`'s bones as they are: so three can play a VMD made
// for a skeleton that has no file, odoru's default one. Each field as PMX 2.0 lays it out.
inline std::vector<std::uint8_t> pmx_of(const retarget::MmdSkeleton& model) {
  odoru::test::ByteBuilder w;
  auto text = [&](const std::string& utf8) {
    const std::string u16 = formats::text::utf8_to_utf16le(utf8);
    w.i32(static_cast<std::int32_t>(u16.size()));
    w.raw(u16);
  };
  auto v3 = [&](const retarget::Vec3& v) {
    w.v3(static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z()));
  };
  auto bone = [&](int i) { w.put(static_cast<std::int16_t>(i)); };  // bone index size 2
  w.b.reserve(1 << 16);  // (also keeps GCC 12 from a false -Wstringop-overflow on the first insert)
  w.raw("PMX ");
  w.f32(2.0f);
  w.u8(8);
  for (int g : {0, 0, 1, 1, 1, 2, 1, 1}) w.u8(static_cast<std::uint8_t>(g));  // UTF-16LE, no extra UV, index sizes
  text(model.model_name.empty() ? "odoru test model" : model.model_name);
  text("");
  text("written by tests/integration/three_play.h");
  text("");
  for (int section = 0; section < 4; ++section) w.i32(0);  // vertices, faces, textures, materials
  w.i32(static_cast<std::int32_t>(model.bones.size()));
  for (const retarget::MmdBone& b : model.bones) {
    text(b.name);
    text("");
    v3(b.position);
    bone(b.parent);
    w.i32(b.layer);
    int flags = 0x0008 | 0x0010;  // visible, operable
    if (b.tail_bone >= 0) flags |= 0x0001;
    if (b.rotatable) flags |= 0x0002;
    if (b.movable) flags |= 0x0004;
    if (b.ik) flags |= 0x0020;
    if (b.inherit_local) flags |= 0x0080;
    if (b.inherit_parent >= 0 && b.inherit_rotation) flags |= 0x0100;
    if (b.inherit_parent >= 0 && b.inherit_translation) flags |= 0x0200;
    if (b.fixed_axis) flags |= 0x0400;
    if (b.after_physics) flags |= 0x1000;
    w.u16(static_cast<std::uint16_t>(flags));
    if (flags & 0x0001) bone(b.tail_bone);
    else v3(b.tail_offset);
    if (flags & 0x0300) {
      bone(b.inherit_parent);
      w.f32(static_cast<float>(b.inherit_ratio));
    }
    if (flags & 0x0400) v3(*b.fixed_axis);
    if (b.ik) {
      bone(b.ik->target);
      w.i32(b.ik->loops);
      w.f32(static_cast<float>(b.ik->limit_angle));
      w.i32(static_cast<std::int32_t>(b.ik->links.size()));
      for (const retarget::IkLink& l : b.ik->links) {
        bone(l.bone);
        w.u8(l.limited ? 1 : 0);
        if (l.limited) {
          v3(l.min);
          v3(l.max);
        }
      }
    }
  }
  for (int section = 0; section < 4; ++section) w.i32(0);  // morphs, display frames, rigid bodies, joints
  return w.b;
}

// pmx_of written where node can read it; removed when the holder goes.
struct TempPmx {
  TempPmx(const retarget::MmdSkeleton& model, const std::string& tag)
      : path(std::filesystem::temp_directory_path() /
             ("odoru-three-" + tag + "-" + std::to_string(odoru::test::process_id()) + ".pmx")) {
    const std::vector<std::uint8_t> file = pmx_of(model);
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(file.data()), static_cast<std::streamsize>(file.size()));
  }
  ~TempPmx() { std::filesystem::remove(path); }
  TempPmx(const TempPmx&) = delete;
  TempPmx& operator=(const TempPmx&) = delete;
  std::filesystem::path path;
};

// Every bone's world position and rotation at every frame 0..frames-1, as three plays the file.
struct Play {
  std::vector<int> indices;                                // model bone of each column
  std::vector<std::vector<retarget::Vec3>> position;       // [frame][column]
  std::vector<std::vector<retarget::Quat>> rotation;
};

// Key times as float32 (as three stores them); the model's own IK loop counts unless `extra`
// says otherwise. False when node fails or prints something else than the frames asked for.
inline bool play(const std::filesystem::path& model, const std::filesystem::path& vmd, std::size_t frames,
                 Play& out, const std::string& extra = "") {
  std::string cmd = "node '" + (dir() / "play.mjs").string() + "' '" + model.string() + "' '" + vmd.string() +
                    "' --frames 0.." + std::to_string(frames - 1) + " --float32-time --rotations " + extra +
                    " 2>/dev/null";
  int status = 0;
  const std::string text = run(cmd, status);
  if (status != 0) return false;
  const nlohmann::json played = nlohmann::json::parse(text);
  out.indices = played["indices"].get<std::vector<int>>();
  for (const auto& row : played["positions"]) {
    auto& r = out.position.emplace_back();
    for (const auto& p : row) r.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  }
  for (const auto& row : played["rotations"]) {
    auto& r = out.rotation.emplace_back();
    for (const auto& q : row)
      r.emplace_back(q[3].get<double>(), q[0].get<double>(), q[1].get<double>(), q[2].get<double>());
  }
  return out.position.size() == frames && out.rotation.size() == frames;
}

// The shell error of two plays of the same model, computed here from three's poses: for every
// bone at every frame the farthest of the six points at +-d along the bone's local axes, d = the
// bone's length to its tail at rest, at least 1 unit.
struct Shell {
  double max = 0;
  double p99 = 0;  // value at rank ceil(0.99 (n - 1)) of the ascending (bone, frame) errors
  int bone = -1;
  std::size_t frame = 0;
  std::size_t samples = 0;
};
inline Shell shell(const retarget::MmdSkeleton& model, const Play& ref, const Play& cand) {
  Shell out;
  std::vector<double> all;
  for (std::size_t fr = 0; fr < ref.position.size() && fr < cand.position.size(); ++fr) {
    for (std::size_t i = 0; i < ref.indices.size(); ++i) {
      const int b = ref.indices[i];
      const double len = (model.tail_position(b) - model.bones[static_cast<std::size_t>(b)].position).norm();
      const double d = std::isfinite(len) ? std::max(1.0, len) : 1.0;
      const Eigen::Matrix3d ra = ref.rotation[fr][i].normalized().toRotationMatrix();
      const Eigen::Matrix3d rb = cand.rotation[fr][i].normalized().toRotationMatrix();
      double worst = 0;
      for (int k = 0; k < 3; ++k)
        for (double sign : {-1.0, 1.0}) {
          const retarget::Vec3 a = ref.position[fr][i] + sign * d * ra.col(k);
          const retarget::Vec3 c = cand.position[fr][i] + sign * d * rb.col(k);
          worst = std::max(worst, (a - c).norm());
        }
      all.push_back(worst);
      if (worst > out.max) {
        out.max = worst;
        out.bone = b;
        out.frame = fr;
      }
    }
  }
  out.samples = all.size();
  if (!all.empty()) {
    const auto k = static_cast<std::ptrdiff_t>(std::ceil(0.99 * static_cast<double>(all.size() - 1)));
    std::nth_element(all.begin(), all.begin() + k, all.end());
    out.p99 = all[static_cast<std::size_t>(k)];
  }
  return out;
}

}  // namespace odoru::test::three

// Skips (fails under CI=true) when node or three.js is missing, saying which.
// In the Windows build nothing is missing: three.js is simply not there to run (the Linux build
// runs it); the tests go on with their own checks and say so (unavailable_here).
#define ODORU_NEED_THREE()                                                     \
  do {                                                                         \
    if (::odoru::test::three::unavailable_here()) break;                       \
    const std::string odoru_three_missing = ::odoru::test::three::missing();   \
    if (!odoru_three_missing.empty()) ODORU_SKIP_OR_FAIL(odoru_three_missing); \
  } while (0)
