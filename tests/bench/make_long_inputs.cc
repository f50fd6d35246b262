// Writes the long inputs of the whole-process benchmarks (issue 14) from the real files of
// ../shared/data, so every figure can be reproduced without files nobody may redistribute:
//
//   long_dance.vmd   every bone and morph key of the shared VMDs, one copy after another (each
//                    copy shifted past the end of the one before, so frames keep rising), repeated
//                    until the file is at least 45 MB — the size of a long hand-keyed dance
//                    collection.
//   perfume_xK.bvh   perfume_A_test.bvh's frames repeated K times under its own hierarchy
//                    (K = 1, 4, 9, 20): 9x is a 5-minute dance (11,700 frames at 40 fps, 8.4 MB),
//                    20x an 18.6 MB capture.
//
// Usage: odoru_make_long_inputs OUT_FOLDER   (prints each file's name, size and contents)
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "formats/vmd.h"

#include "tests/bench/bench_data.h"

namespace {

namespace f = odoru::formats;
namespace fs = std::filesystem;

constexpr std::size_t kVmdTargetBytes = 45'000'000;

bool write_bytes(const fs::path& p, const void* data, std::size_t n) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
  return static_cast<bool>(out);
}

// One "dance": the bone and morph keys of every shared VMD, each file shifted past the last.
bool make_vmd(const fs::path& out_folder) {
  f::VmdMotion dance;
  std::uint32_t shift = 0;
  for (const char* name : {"MMD-Blender__blender_mmd_tools__test.vmd", "mmdagent-ex__example__walk.vmd",
                           "mmdagent-ex__example__mei_greeting.vmd",
                           "noname0310__babylon-mmd__physics_toggle_test_yyb10th.vmd"}) {
    const auto bytes = odoru::bench::slurp(odoru::bench::data_dir() / "mmd" / name);
    f::Warnings w;
    auto m = f::read_vmd(bytes, w);
    if (!m.ok()) {
      std::fprintf(stderr, "cannot read %s\n", name);
      return false;
    }
    for (f::BoneKey k : m.value().bones) {
      k.frame += shift;
      dance.bones.push_back(k);
    }
    for (f::MorphKey k : m.value().morphs) {
      k.frame += shift;
      dance.morphs.push_back(k);
    }
    shift += f::last_frame(m.value()) + 30;
  }
  const std::size_t one = dance.bones.size() * f::kVmdBoneKeySize + dance.morphs.size() * f::kVmdMorphKeySize;
  const std::size_t copies = (kVmdTargetBytes + one - 1) / one;
  f::VmdMotion out;
  out.model_name = {};
  for (std::size_t c = 0; c < copies; ++c) {
    for (f::BoneKey k : dance.bones) {
      k.frame += static_cast<std::uint32_t>(c) * shift;
      out.bones.push_back(k);
    }
    for (f::MorphKey k : dance.morphs) {
      k.frame += static_cast<std::uint32_t>(c) * shift;
      out.morphs.push_back(k);
    }
  }
  const auto bytes = f::write_vmd(out);
  const fs::path p = out_folder / "long_dance.vmd";
  if (!write_bytes(p, bytes.data(), bytes.size())) return false;
  std::printf("%s: %zu bytes, %zu bone keys, %zu morph keys (%zu copies of %zu + %zu keys)\n", p.string().c_str(),
              bytes.size(), out.bones.size(), out.morphs.size(), copies, dance.bones.size(), dance.morphs.size());
  return true;
}

// Perfume A's frame lines repeated `times` times, with the Frames: line saying so.
bool make_bvh(const fs::path& out_folder, int times) {
  const auto bytes = odoru::bench::slurp(odoru::bench::data_dir() / "bvh" / "perfume_A_test.bvh");
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  const std::size_t frames_at = text.find("Frames:");
  const std::size_t time_at = text.find("Frame Time:", frames_at);
  if (frames_at == std::string_view::npos || time_at == std::string_view::npos) return false;
  const std::size_t body = text.find('\n', time_at) + 1;
  const long frames = std::stol(std::string(text.substr(frames_at + 7, time_at - frames_at - 7)));
  std::string_view lines = text.substr(body);
  std::string out(text.substr(0, frames_at));
  out += "Frames: " + std::to_string(frames * times) + "\n";
  out += text.substr(time_at, body - time_at);
  std::string block(lines);
  if (!block.empty() && block.back() != '\n') block += '\n';
  for (int i = 0; i < times; ++i) out += block;
  const fs::path p = out_folder / ("perfume_x" + std::to_string(times) + ".bvh");
  if (!write_bytes(p, out.data(), out.size())) return false;
  std::printf("%s: %zu bytes, %ld frames\n", p.string().c_str(), out.size(), frames * times);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: odoru_make_long_inputs OUT_FOLDER\n");
    return 2;
  }
  const fs::path out_folder = argv[1];
  fs::create_directories(out_folder);
  bool ok = make_vmd(out_folder);
  for (int times : {1, 4, 9, 20}) ok = make_bvh(out_folder, times) && ok;
  return ok ? 0 : 1;
}
