// Issue 14: a conversion split across threads (--threads N: the retarget's frames, the key
// reduction's bones, the shell measurements' frames) writes the same bytes as on one thread.
// Real files of ../shared/data, a capture and an MMD dance (the two retarget paths), styled Happy
// with beat keys (every stage runs), converted by the executable as a user runs it. (The range
// 0..64 is CLI11's check, as for the other options.)
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "child_process.h"
#include "odoru_bin.h"
#include "formats/text.h"
#include "formats/vmd.h"
#include "test_data.h"

namespace {

namespace fs = std::filesystem;
namespace f = odoru::formats;
using odoru::test::u8;

using odoru::test::odoru_bin;

fs::path scratch() {
  const fs::path dir = fs::temp_directory_path() / ("odoru-threads-" + std::to_string(odoru::test::process_id()));
  fs::create_directories(dir);
  return dir;
}

// The VMD's bytes converted with `threads` threads.
std::vector<std::uint8_t> convert(const fs::path& in, const fs::path& model, int threads) {
  const fs::path out = scratch() / (in.stem().string() + "_t" + std::to_string(threads) + ".vmd");
  const odoru::test::ProcessResult r = odoru::test::run_program(
      odoru_bin(),
      {"convert", u8(in), "--model", u8(model), "--style", "happy", "-o", u8(out), "--force", "-q", "--threads",
       std::to_string(threads)},
      {{"LC_ALL", "C.UTF-8"}});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  std::vector<std::uint8_t> bytes = odoru::test::slurp(out);
  fs::remove(out);
  return bytes;
}

// `counts` threads (3: more than this machine's cores, blocks of uneven length) against one.
void expect_same_bytes(const fs::path& in, const fs::path& model, std::size_t at_least_keys,
                       const std::vector<int>& counts) {
  const std::vector<std::uint8_t> one = convert(in, model, 1);
  f::Warnings w;
  const auto vmd = f::read_vmd(one, w);
  ASSERT_TRUE(vmd.ok()) << in;
  // A real conversion, reduced to beat keys: many bone keys, fewer than one per frame and bone.
  EXPECT_GE(vmd.value().bones.size(), at_least_keys) << in;
  for (int threads : counts) {
    const std::vector<std::uint8_t> many = convert(in, model, threads);
    ASSERT_EQ(many.size(), one.size()) << in << " with " << threads << " threads";
    EXPECT_TRUE(many == one) << in << ": " << threads << " threads wrote other bytes than one";
  }
}

TEST(ThreadsTest, CaptureOntoPmxIsTheSameBytesOnOneTwoAndThreeThreads) {
  ODORU_REAL_FILE(bvh, "bvh/vicon_6ch_all_joints.bvh");
  ODORU_REAL_FILE(model, "mmd/MMD-Blender__blender_mmd_tools__hatsune_miku.pmx");
  expect_same_bytes(bvh, model, 1000, {2, 3});  // 300 frames, about 4,000 keys
}

// One and two threads only: each odoru run under Wine costs seconds of the CI budget.
TEST(ThreadsTest, MmdDanceOntoAnotherModelIsTheSameBytesOnOneAndTwoThreads) {
  ODORU_REAL_FILE(vmd, "mmd/mmdagent-ex__example__walk.vmd");
  ODORU_REAL_FILE(model, "mmd/miu200521358__mlib_go__sample_model.pmx");
  expect_same_bytes(vmd, model, 500, {2});  // 97 frames, about 870 keys
}

TEST(ThreadsTest, HelpGivesTheOptionInEnglishAndJapanese) {
  const auto en = odoru::test::run_program(odoru_bin(), {"convert", "--help"}, {{"ODORU_LANG", "en"}});
  EXPECT_NE(en.output.find("--threads"), std::string::npos);
  EXPECT_NE(en.output.find("Threads (0: one per core)"), std::string::npos) << en.output;
  const auto ja = odoru::test::run_program(odoru_bin(), {"convert", "--help"},
                                           {{"ODORU_LANG", "ja"}, {"LC_ALL", "C.UTF-8"}});
  EXPECT_NE(ja.output.find("スレッド数（0: コア数）"), std::string::npos) << ja.output;
}

}  // namespace
