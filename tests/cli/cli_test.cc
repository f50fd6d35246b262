// The odoru executable, run as a user runs it. Expected counts for the real files are their known
// contents as recorded in ../shared/data/MANIFEST.tsv (written out here, not computed).
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "formats/song.h"
#include "formats/text.h"
#include "formats/vmd.h"
#include "retarget/mmd_eval.h"
#include "retarget/mmd_skeleton.h"
#include "child_process.h"
#include "odoru_bin.h"
#include "test_data.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using odoru::test::u8;

// Test names from the file names: "perfume_A_test_bvh".
std::string test_name(std::string file) {
  for (char& c : file) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return file;
}

struct CliRun {
  int exit_code;
  std::string output;  // stdout and stderr together
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

using odoru::test::odoru_bin;

// odoru with `args` split as a shell would ("inspect " + quote(path)), no shell involved.
CliRun odoru(const std::string& args, const odoru::test::Environment& env = {{"LC_ALL", "C"}}) {
  const odoru::test::ProcessResult r = odoru::test::run_program(odoru_bin(), odoru::test::split_words(args), env);
  return {r.exit_code, r.output};
}

json inspect(const fs::path& file) {
  const CliRun r = odoru("inspect --json " + quote(u8(file)));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return json::parse(r.output);
}

// A fresh folder per test and process: ctest runs the tests in parallel.
fs::path temp_dir(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string test = std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : test) {
    if (c == '/') c = '_';
  }
  const fs::path dir = fs::temp_directory_path() /
                       ("odoru-test-" + std::to_string(odoru::test::process_id()) + "-" + test) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// ---- inspect on every real file -------------------------------------------------------------

struct VmdExpect {
  const char* file;
  const char* model_name;  // nullptr: not recorded in the manifest
  int bone_keys, bones, morph_keys, morphs, camera_keys, light_keys, shadow_keys, ik_keys;
  int last_frame;  // -1: not recorded
  int sections;
};

class InspectVmd : public ::testing::TestWithParam<VmdExpect> {};

TEST_P(InspectVmd, CountsMatchTheManifest) {
  const VmdExpect& e = GetParam();
  ODORU_REAL_FILE(path, std::string("mmd/") + e.file);
  const json s = inspect(path);
  EXPECT_EQ(s["format"], "vmd");
  if (e.model_name) {
    EXPECT_EQ(s["model_name"], e.model_name);
  }
  EXPECT_EQ(s["bone_keys"], e.bone_keys);
  if (e.bones >= 0) {
    EXPECT_EQ(s["bones"], e.bones);
  }
  EXPECT_EQ(s["morph_keys"], e.morph_keys);
  if (e.morphs >= 0) {
    EXPECT_EQ(s["morphs"], e.morphs);
  }
  EXPECT_EQ(s["camera_keys"], e.camera_keys);
  EXPECT_EQ(s["light_keys"], e.light_keys);
  EXPECT_EQ(s["shadow_keys"], e.shadow_keys);
  EXPECT_EQ(s["ik_keys"], e.ik_keys);
  if (e.last_frame >= 0) {
    EXPECT_EQ(s["last_frame"], e.last_frame);
  }
  EXPECT_EQ(s["sections"], e.sections);
}

INSTANTIATE_TEST_SUITE_P(
    RealFiles, InspectVmd,
    ::testing::Values(
        VmdExpect{"59naga__vpvp-vmd__camera.vmd", "カメラ・照明", 0, 0, 0, 0, 2, 2, 2, 0, 1, 6},
        VmdExpect{"59naga__vpvp-vmd__issue1.vmd", "初音ミク", 7, -1, 31, -1, 0, 0, 0, 0, 0, 3},
        VmdExpect{"MMD-Blender__blender_mmd_tools__test.vmd", "GirlsFrontline Qiuhu", 1316, 188,
                  0, 0, 0, 0, 0, 0, 24, 6},
        VmdExpect{"mmdagent-ex__example__mei_greeting.vmd", "Mei", 376, 78, 21, 18, 0, 0, 0, 0,
                  60, 5},
        VmdExpect{"mmdagent-ex__example__walk.vmd", nullptr, 872, 222, 184, 178, 0, 0, 0, 1, 96,
                  6},
        VmdExpect{"noname0310__babylon-mmd__physics_toggle_test_yyb10th.vmd", nullptr, 454, 439,
                  100, 100, 0, 0, 0, 1, -1, 6}),
    [](const auto& p) { return test_name(p.param.file); });

TEST(InspectVmdDetails, Issue1KeepsBonesAndMorphsAndWarnsAtTheLightCount) {
  ODORU_REAL_FILE(path, "mmd/59naga__vpvp-vmd__issue1.vmd");
  const json s = inspect(path);
  ASSERT_EQ(s["warnings"].size(), 1u) << s.dump();
  EXPECT_EQ(s["warnings"][0]["section"], "light keys");
  // Header 50, bone count 4 + 7 x 111, morph count 4 + 31 x 23, camera count 4: byte 1552.
  EXPECT_EQ(s["warnings"][0]["offset"], 1552);
}

TEST(InspectVmdDetails, PhysicsOffKeysAndShowIk) {
  ODORU_REAL_FILE(path, "mmd/noname0310__babylon-mmd__physics_toggle_test_yyb10th.vmd");
  const json s = inspect(path);
  EXPECT_EQ(s["physics_off_keys"], 9);
  EXPECT_EQ(s["ik_states"], 4);  // 左右足ＩＫ, 左右つま先ＩＫ
  ODORU_REAL_FILE(walk, "mmd/mmdagent-ex__example__walk.vmd");
  EXPECT_EQ(inspect(walk)["ik_states"], 6);
}

TEST(InspectVmdDetails, WellFormedFilesHaveNoWarnings) {
  for (const char* f : {"59naga__vpvp-vmd__camera.vmd", "MMD-Blender__blender_mmd_tools__test.vmd",
                        "mmdagent-ex__example__mei_greeting.vmd", "mmdagent-ex__example__walk.vmd",
                        "noname0310__babylon-mmd__physics_toggle_test_yyb10th.vmd"}) {
    ODORU_REAL_FILE(path, std::string("mmd/") + f);
    EXPECT_TRUE(inspect(path)["warnings"].empty()) << f;
  }
}

TEST(InspectModel, HatsuneMikuPmx) {
  ODORU_REAL_FILE(path, "mmd/MMD-Blender__blender_mmd_tools__hatsune_miku.pmx");
  const json s = inspect(path);
  EXPECT_EQ(s["format"], "pmx");
  EXPECT_EQ(s["version"], "2.0");
  EXPECT_EQ(s["encoding"], "utf-16le");
  EXPECT_EQ(s["vertices"], 14590);
  EXPECT_EQ(s["materials"], 17);
  EXPECT_EQ(s["bones"], 122);
  EXPECT_EQ(s["morphs"], 19);
  EXPECT_EQ(s["rigid_bodies"], 45);
  EXPECT_EQ(s["joints"], 27);
  EXPECT_EQ(s["soft_bodies"], 0);
  EXPECT_TRUE(s["warnings"].empty());
}

TEST(InspectModel, SampleModelPmx) {
  ODORU_REAL_FILE(path, "mmd/miu200521358__mlib_go__sample_model.pmx");
  const json s = inspect(path);
  EXPECT_EQ(s["format"], "pmx");
  EXPECT_EQ(s["vertices"], 22744);
  EXPECT_EQ(s["bones"], 160);
  EXPECT_EQ(s["morphs"], 171);
  EXPECT_EQ(s["rigid_bodies"], 0);
  EXPECT_TRUE(s["warnings"].empty());
}

TEST(InspectModel, Pmx21Utf8WithSoftBody) {
  ODORU_REAL_FILE(path, "mmd/miu200521358__mlib_go__sample_model_PMX2.1_UTF-8.pmx");
  const json s = inspect(path);
  EXPECT_EQ(s["version"], "2.1");
  EXPECT_EQ(s["encoding"], "utf-8");
  EXPECT_EQ(s["model_name"], "サンプルモデル迪卢克");
  EXPECT_EQ(s["vertices"], 0);
  EXPECT_EQ(s["bones"], 1);
  EXPECT_EQ(s["soft_bodies"], 1);
  EXPECT_TRUE(s["warnings"].empty());
}

TEST(InspectModel, GlassesPmd) {
  ODORU_REAL_FILE(path, "mmd/mmdagent-ex__example__glasses.pmd");
  const json s = inspect(path);
  EXPECT_EQ(s["format"], "pmd");
  EXPECT_EQ(s["encoding"], "cp932");
  EXPECT_EQ(s["model_name"], "モブメガネ2");
  EXPECT_EQ(s["bones"], 17);
  EXPECT_EQ(s["morphs"], 18);
  EXPECT_EQ(s["rigid_bodies"], 0);
  EXPECT_EQ(s["joints"], 0);
  EXPECT_TRUE(s["warnings"].empty());
}

TEST(InspectText, ShiftJisReadme) {
  ODORU_REAL_FILE(path, "mmd/mmdagent-ex__example__glasses_readme_mobumegane2.txt");
  const json s = inspect(path);
  EXPECT_EQ(s["format"], "text");
  EXPECT_EQ(s["encoding"], "cp932");
}

struct BvhExpect {
  const char* file;
  int joints, end_sites, channels, frames;
  double frame_time;
};

class InspectBvh : public ::testing::TestWithParam<BvhExpect> {};

TEST_P(InspectBvh, CountsMatchTheManifest) {
  const BvhExpect& e = GetParam();
  ODORU_REAL_FILE(path, std::string("bvh/") + e.file);
  const json s = inspect(path);
  EXPECT_EQ(s["format"], "bvh");
  EXPECT_EQ(s["joints"], e.joints);
  EXPECT_EQ(s["end_sites"], e.end_sites);
  EXPECT_EQ(s["channels"], e.channels);
  EXPECT_EQ(s["frames"], e.frames);
  EXPECT_DOUBLE_EQ(s["frame_time"].get<double>(), e.frame_time);
  EXPECT_TRUE(s["warnings"].empty());
}

INSTANTIATE_TEST_SUITE_P(
    RealFiles, InspectBvh,
    ::testing::Values(BvhExpect{"perfume_A_test.bvh", 23, 5, 72, 1300, 0.025},
                      BvhExpect{"bn1_walk_happy_001.bvh", 22, 5, 132, 213, 0.0333333},
                      BvhExpect{"bn1_walk_normal_001.bvh", 22, 5, 132, 195, 0.0333333},
                      BvhExpect{"cmu_94_01_stefang.bvh", 31, 7, 96, 3602, 0.0083333},
                      BvhExpect{"vicon_6ch_all_joints.bvh", 32, 7, 192, 600, 0.0166667},
                      BvhExpect{"xia_neutral_01_000.bvh", 31, 7, 96, 327, 0.008333}),
    [](const auto& p) { return test_name(p.param.file); });

// ---- rewrite ---------------------------------------------------------------------------------

class RewriteVmd : public ::testing::TestWithParam<const char*> {};

TEST_P(RewriteVmd, WellFormedFilesComeBackByteIdentical) {
  ODORU_REAL_FILE(path, std::string("mmd/") + GetParam());
  const fs::path out = temp_dir("rewrite") / "out.vmd";
  const CliRun r = odoru("rewrite " + quote(u8(path)) + " -o " + quote(u8(out)));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("byte-identical"), std::string::npos) << r.output;
  EXPECT_EQ(odoru::test::slurp(out), odoru::test::slurp(path));
}

INSTANTIATE_TEST_SUITE_P(RealFiles, RewriteVmd,
                         ::testing::Values("59naga__vpvp-vmd__camera.vmd",
                                           "MMD-Blender__blender_mmd_tools__test.vmd",
                                           "mmdagent-ex__example__mei_greeting.vmd",
                                           "mmdagent-ex__example__walk.vmd",
                                           "noname0310__babylon-mmd__physics_toggle_test_yyb10th.vmd"),
                         [](const auto& p) { return test_name(p.param); });

TEST(Rewrite, DamagedVmdKeepsWhatReadsCleanlyAndSaysWhatWasDropped) {
  ODORU_REAL_FILE(path, "mmd/59naga__vpvp-vmd__issue1.vmd");
  const fs::path out = temp_dir("damaged") / "repaired.vmd";
  const CliRun r = odoru("rewrite " + quote(u8(path)) + " -o " + quote(u8(out)));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("light keys at byte 1552"), std::string::npos) << r.output;
  // Kept: header, bones, morphs and the camera count: the first 1552 bytes of the original.
  const auto original = odoru::test::slurp(path);
  const auto repaired = odoru::test::slurp(out);
  ASSERT_EQ(repaired.size(), 1552u);
  EXPECT_TRUE(std::equal(repaired.begin(), repaired.end(), original.begin()));
  const json s = inspect(out);
  EXPECT_EQ(s["bone_keys"], 7);
  EXPECT_EQ(s["morph_keys"], 31);
  EXPECT_TRUE(s["warnings"].empty());
}

TEST(Rewrite, BvhReadsBackToTheSameMotion) {
  ODORU_REAL_FILE(path, "bvh/cmu_94_01_stefang.bvh");
  const fs::path out = temp_dir("bvh") / "out.bvh";
  const CliRun r = odoru("rewrite " + quote(u8(path)) + " -o " + quote(u8(out)));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json a = inspect(path), b = inspect(out);
  for (const char* k : {"joints", "end_sites", "channels", "frames", "frame_time"})
    EXPECT_EQ(a[k], b[k]) << k;
  // A second rewrite of the rewritten file is a fixed point.
  const fs::path again = out.parent_path() / "again.bvh";
  ASSERT_EQ(odoru("rewrite " + quote(u8(out)) + " -o " + quote(u8(again))).exit_code, 0);
  EXPECT_EQ(odoru::test::slurp(again), odoru::test::slurp(out));
}

// ---- what must not happen --------------------------------------------------------------------

TEST(CliErrors, MissingFileNamesTheFileAndFails) {
  const CliRun r = odoru("inspect /nonexistent/ダンス.vmd");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("/nonexistent/ダンス.vmd: open at byte 0: no such file"),
            std::string::npos)
      << r.output;
}

TEST(CliErrors, UnreadableInputWritesNothing) {
  const fs::path dir = temp_dir("bad");
  std::ofstream(dir / "bad.vmd", std::ios::binary) << "Vocaloid Motion Data 0002\0junk";
  const fs::path out = dir / "out_should_not_exist.vmd";
  const CliRun r = odoru("rewrite " + quote(u8(dir / "bad.vmd")) + " -o " + quote(u8(out)));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("header at byte"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1)
      << "no temporary file may be left behind";
}

TEST(CliErrors, NeverOverwritesWithoutForceNorTheInput) {
  const fs::path dir = temp_dir("overwrite");
  const fs::path in = odoru::test::source_dir() / "samples" / "dance.vmd";
  const fs::path out = dir / "out.vmd";
  std::ofstream(out) << "keep me";
  CliRun r = odoru("rewrite " + quote(u8(in)) + " -o " + quote(u8(out)));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--force"), std::string::npos) << r.output;
  std::ifstream check(out);
  std::string kept((std::istreambuf_iterator<char>(check)), std::istreambuf_iterator<char>());
  check.close();  // on Windows an open file cannot be replaced (odoru says so: a test of its own)
  EXPECT_EQ(kept, "keep me");
  r = odoru("rewrite " + quote(u8(in)) + " -o " + quote(u8(out)) + " --force");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(odoru::test::slurp(out), odoru::test::slurp(in));
  r = odoru("rewrite " + quote(u8(out)) + " -o " + quote(u8(out)) + " --force");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("never overwrites an input"), std::string::npos) << r.output;
}

TEST(CliErrors, UnknownFormatIsAnError) {
  const fs::path dir = temp_dir("unknown");
  std::ofstream(dir / "x.bin", std::ios::binary) << std::string("\x01\x02\x03\x00", 4);
  const CliRun r = odoru("inspect " + quote(u8(dir / "x.bin")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("not a VMD, PMX, PMD or BVH file"), std::string::npos) << r.output;
}

TEST(CliPaths, JapaneseFolderAndFileNames) {
  const fs::path dir = temp_dir("日本語") / u8"踊る";
  fs::create_directories(dir);
  const fs::path in = dir / u8"サンプル・ダンス.vmd";
  fs::copy_file(odoru::test::source_dir() / "samples" / "dance.vmd", in);
  const json s = inspect(in);
  EXPECT_EQ(s["file"], u8(in));
  EXPECT_EQ(s["format"], "vmd");
  const fs::path out = dir / u8"書き出し.vmd";
  const CliRun r = odoru("rewrite " + quote(u8(in)) + " -o " + quote(u8(out)));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(odoru::test::slurp(out), odoru::test::slurp(in));
}

// ---- the project's own samples ---------------------------------------------------------------

TEST(Samples, DanceVmdHasTheKeysTheGeneratorLays) {
  const json s = inspect(odoru::test::source_dir() / "samples" / "dance.vmd");
  // 8 bones x 17 keys (every half beat of 8 beats at 100 BPM, 9 frames apart, frames 0..144).
  EXPECT_EQ(s["bone_keys"], 8 * 17);
  EXPECT_EQ(s["bones"], 8);
  EXPECT_EQ(s["last_frame"], 144);
  EXPECT_EQ(s["morph_keys"], 4);
  EXPECT_EQ(s["ik_keys"], 1);
  EXPECT_EQ(s["ik_states"], 2);
}

TEST(Samples, DanceBvhIsAPerfumeStyleSkeleton) {
  const json s = inspect(odoru::test::source_dir() / "samples" / "dance.bvh");
  EXPECT_EQ(s["joints"], 23);
  EXPECT_EQ(s["end_sites"], 5);
  EXPECT_EQ(s["channels"], 72);  // 6 on the root + 3 on 22 joints, as Perfume's files
  EXPECT_EQ(s["frames"], 161);   // 8 beats at 120 BPM and 40 fps, both ends included
  EXPECT_DOUBLE_EQ(s["frame_time"].get<double>(), 0.025);
}

// ---- styles (issue 4) -------------------------------------------------------------------------

std::vector<std::uint8_t> bytes_of(const fs::path& p) { return odoru::test::slurp(p); }

// A style that changes nothing writes exactly the plain conversion's bytes, for BVH and VMD input.
TEST(ConvertStyle, StrengthZeroAndNoneAreThePlainConversion) {
  const fs::path dir = temp_dir("style-identity");
  const std::string bvh = quote(u8(odoru::test::source_dir() / "samples" / "dance.bvh"));
  const std::string plain = quote(u8(dir / "plain.vmd"));
  ASSERT_EQ(odoru("convert " + bvh + " -o " + plain).exit_code, 0);
  ASSERT_EQ(odoru("convert " + bvh + " -o " + quote(u8(dir / "none.vmd")) + " --style none").exit_code, 0);
  ASSERT_EQ(odoru("convert " + bvh + " -o " + quote(u8(dir / "zero.vmd")) + " --style happy --strength 0").exit_code, 0);
  ASSERT_EQ(odoru("convert " + bvh + " -o " + quote(u8(dir / "happy.vmd")) + " --style happy").exit_code, 0);
  const auto p = bytes_of(dir / "plain.vmd");
  EXPECT_EQ(bytes_of(dir / "none.vmd"), p);
  EXPECT_EQ(bytes_of(dir / "zero.vmd"), p);
  EXPECT_NE(bytes_of(dir / "happy.vmd"), p);  // and the style does change something
  ODORU_REAL_FILE(walk, "mmd/mmdagent-ex__example__walk.vmd");
  ODORU_REAL_FILE(model, "mmd/miu200521358__mlib_go__sample_model.pmx");
  const std::string common = " --keys dense --model " + quote(u8(model));
  ASSERT_EQ(odoru("convert " + quote(u8(walk)) + " -o " + quote(u8(dir / "wplain.vmd")) + common).exit_code, 0);
  ASSERT_EQ(odoru("convert " + quote(u8(walk)) + " -o " + quote(u8(dir / "wzero.vmd")) + common +
                  " --style happy --strength 0").exit_code, 0);
  EXPECT_EQ(bytes_of(dir / "wzero.vmd"), bytes_of(dir / "wplain.vmd"));
}

// The song's tempo is kept: the styled VMD ends on the plain one's last frame (walk.vmd: its
// keys end at frame 96; Perfume: 1300 frames at 40 fps are 975 at 30 fps, frames 0-974).
TEST(ConvertStyle, HappyKeepsTheFrameCount) {
  ODORU_REAL_FILE(walk, "mmd/mmdagent-ex__example__walk.vmd");
  ODORU_REAL_FILE(perfume, "bvh/perfume_A_test.bvh");
  ODORU_REAL_FILE(model, "mmd/miu200521358__mlib_go__sample_model.pmx");
  const fs::path dir = temp_dir("style-frames");
  CliRun r = odoru("convert " + quote(u8(walk)) + " -o " + quote(u8(dir / "walk.vmd")) +
                   " --style happy --model " + quote(u8(model)));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("style happy (the paper's)"), std::string::npos) << r.output;
  EXPECT_EQ(inspect(dir / "walk.vmd")["last_frame"], 96);
  r = odoru("convert " + quote(u8(perfume)) + " -o " + quote(u8(dir / "perfume.vmd")) +
            " --style happy --keys dense");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(inspect(dir / "perfume.vmd")["last_frame"], 974);
}

// With beat keys, the style's segment boundaries are keys of every keyed bone (the poses the
// timing filter keeps exactly), as listed in the report.
TEST(ConvertStyle, SegmentBoundariesAreKeys) {
  const fs::path dir = temp_dir("style-keys");
  const std::string bvh = quote(u8(odoru::test::source_dir() / "samples" / "natural.bvh"));
  const CliRun r = odoru("convert " + bvh + " -o " + quote(u8(dir / "n.vmd")) + " --style happy --bpm 120 --report " +
                         quote(u8(dir / "r.json")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(dir / "r.json");
  const json rep = json::parse(in);
  ASSERT_GE(rep["segments"].size(), 2u);
  odoru::formats::Warnings w;
  const auto vmd = odoru::formats::read_vmd(odoru::test::slurp(dir / "n.vmd"), w);
  ASSERT_TRUE(vmd.ok());
  std::map<std::string, std::set<std::uint32_t>> frames;
  for (const auto& k : vmd.value().bones)
    frames[std::string(reinterpret_cast<const char*>(k.name.data()), strnlen(reinterpret_cast<const char*>(k.name.data()), k.name.size()))].insert(k.frame);
  ASSERT_FALSE(frames.empty());
  for (std::size_t s = 1; s < rep["segments"].size(); ++s) {
    const auto boundary = rep["segments"][s][0].get<std::uint32_t>();
    for (const auto& [name, keyed] : frames) EXPECT_TRUE(keyed.count(boundary)) << "boundary " << boundary;
  }
}

TEST(ConvertStyle, PresetFilesAndErrors) {
  const fs::path dir = temp_dir("style-files");
  const std::string bvh = quote(u8(odoru::test::source_dir() / "samples" / "dance.bvh"));
  // The built-in happy, written out as a file, gives the same bytes as the name.
  fs::copy_file(odoru::test::source_dir() / "expressive" / "styles" / "happy.json", dir / "mine.json");
  ASSERT_EQ(odoru("convert " + bvh + " -o " + quote(u8(dir / "a.vmd")) + " --style happy").exit_code, 0);
  ASSERT_EQ(odoru("convert " + bvh + " -o " + quote(u8(dir / "b.vmd")) + " --style " +
                  quote(u8(dir / "mine.json"))).exit_code, 0);
  EXPECT_EQ(bytes_of(dir / "a.vmd"), bytes_of(dir / "b.vmd"));
  std::ofstream(dir / "bad.json") << R"({"name": "x", "knee": {"ratio": 7}})";
  CliRun r = odoru("convert " + bvh + " -o " + quote(u8(dir / "c.vmd")) + " --style " + quote(u8(dir / "bad.json")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("\"ratio\" is 7; expected 0.5 to 1.5"), std::string::npos) << r.output;
  r = odoru("convert " + bvh + " -o " + quote(u8(dir / "c.vmd")) + " --style joyful");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("no such built-in style (flowing, happy, lonely, none, sharp)"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "c.vmd"));
}

// analyze --json gives what the issue lists, consistent with the take: natural.bvh is 16 beats
// at 120 BPM, 30 fps (241 frames).
TEST(Analyze, JsonAndSvg) {
  const fs::path dir = temp_dir("analyze");
  const std::string bvh = quote(u8(odoru::test::source_dir() / "samples" / "natural.bvh"));
  const CliRun r = odoru("analyze " + bvh + " --json --svg " + quote(u8(dir / "plot.svg")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json j = json::parse(r.output);
  EXPECT_EQ(j["fps"], 30.0);
  EXPECT_EQ(j["frames"], 241);
  ASSERT_TRUE(j["segments"].is_array());
  ASSERT_GE(j["segments"].size(), 2u);
  EXPECT_EQ(j["segments"].front()[0], 0);
  EXPECT_EQ(j["segments"].back()[1], 240);
  for (std::size_t k = 1; k < j["segments"].size(); ++k) EXPECT_EQ(j["segments"][k][0], j["segments"][k - 1][1]);
  EXPECT_EQ(j["letters"].get<std::string>().size(), j["segments"].size());
  EXPECT_EQ(j["letters"].get<std::string>().substr(0, 2), "AB");
  EXPECT_EQ(j["weight_effort"].size(), 241u);
  EXPECT_EQ(j["knee_angle"]["left"].size(), 241u);
  EXPECT_EQ(j["knee_angle"]["right"].size(), 241u);
  EXPECT_NEAR(j["bpm"].get<double>(), 120.0, 1.0);
  // The motion's tempo is trusted on natural.bvh, so it is the grid; --bpm gives another, which
  // the grid then is while bpm stays the motion's own estimate.
  EXPECT_EQ(j["beat_source"], "motion");
  EXPECT_NEAR(j["grid_bpm"].get<double>(), 120.0, 1.0);
  const json given = json::parse(odoru("analyze " + bvh + " --json --bpm 128 --offset 3").output);
  EXPECT_EQ(given["beat_source"], "given");
  EXPECT_EQ(given["grid_bpm"], 128.0);
  EXPECT_EQ(given["grid_offset"], 3.0);
  EXPECT_NEAR(given["bpm"].get<double>(), 120.0, 1.0);
  std::ifstream in(dir / "plot.svg");
  const std::string svg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("Weight Effort W (deg/frame)"), std::string::npos);
  EXPECT_NE(svg.find("knee angle (deg, 180 = straight)"), std::string::npos);
  EXPECT_NE(svg.find("<polyline"), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
}

// analyze --song with the song in FLAC, Ogg Vorbis, Ogg Opus and (Linux build) MP3, on both builds
// (the Windows one reads them through the codecs .ci/windows-audio builds; one it cannot read
// fails here): 120 BPM clicks from 0.25 s for 10 s (24 kHz, a decaying 1.5 kHz tone each), the
// song starting at frame 0 (--offset 0), give the song's grid: 120 BPM and the beats at
// 30 x (0.25 + 0.5 k) frames, each within 0.6 frames (20 ms, the song tests' bound). The Windows
// build has no MP3 codec: an MP3 (20 silent frames made by hand, as in song_test) is refused
// with a message that says so, in English and Japanese.
TEST(Analyze, SongInFlacOggAndMp3) {
  constexpr int kRate = 24000;
  std::vector<float> clicks(static_cast<std::size_t>(10 * kRate), 0.0f);
  std::vector<double> truth;  // beat frames at 30 fps
  for (int k = 0; 0.25 + 0.5 * k < 9.8; ++k) {
    truth.push_back(30 * (0.25 + 0.5 * k));
    const auto at = static_cast<std::size_t>(std::lround((0.25 + 0.5 * k) * kRate));
    for (std::size_t i = 0; i < kRate / 10 && at + i < clicks.size(); ++i) {
      const double u = static_cast<double>(i) / kRate;
      clicks[at + i] += static_cast<float>(0.6 * std::exp(-u / 0.015) * std::sin(2 * 3.14159265358979 * 1500 * u));
    }
  }
  const fs::path dir = temp_dir("song");
  const std::string bvh = quote(u8(odoru::test::source_dir() / "samples" / "natural.bvh"));
  using E = odoru::formats::SongEncoding;
  std::vector<std::pair<const char*, E>> files = {{"click.flac", E::kFlac16}, {"click.ogg", E::kOggVorbis},
                                                  {"click.opus", E::kOggOpus}};
#ifndef _WIN32
  files.push_back({"click.mp3", E::kMp3});
#endif
  for (const auto& [name, encoding] : files) {
    SCOPED_TRACE(name);
    const auto bytes = odoru::formats::write_song(clicks, kRate, encoding);
    ASSERT_TRUE(bytes.ok()) << bytes.error().what;
    std::ofstream(dir / name, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.value().data()), static_cast<std::streamsize>(bytes.value().size()));
    const CliRun r = odoru("analyze " + bvh + " --json --offset 0 --song " + quote(u8(dir / name)));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json j = json::parse(r.output);
    EXPECT_EQ(j["beat_source"], "song");
    EXPECT_NEAR(j["grid_bpm"].get<double>(), 120.0, 0.5);
    const auto beats = j["beats"].get<std::vector<double>>();
    double worst = 0;
    for (double t : truth) {
      double nearest = 1e9;
      for (double b : beats) nearest = std::min(nearest, std::abs(b - t));
      worst = std::max(worst, nearest);
    }
    std::printf("  %s: %zu bytes, %.2f BPM, %zu beats, worst %.2f frames from the clicks\n", name, bytes.value().size(),
                j["grid_bpm"].get<double>(), beats.size(), worst);
    EXPECT_LE(worst, 0.6);
  }
#ifdef _WIN32
  std::vector<std::uint8_t> mp3;
  for (int k = 0; k < 20; ++k) {
    const std::size_t at = mp3.size();
    mp3.resize(at + 417, 0);
    mp3[at] = 0xff, mp3[at + 1] = 0xfb, mp3[at + 2] = 0x90, mp3[at + 3] = 0xc0;
  }
  const std::string song = u8(dir / "click.mp3");
  std::ofstream(song, std::ios::binary).write(reinterpret_cast<const char*>(mp3.data()), static_cast<std::streamsize>(mp3.size()));
  const CliRun en = odoru("analyze " + bvh + " --json --offset 0 --song " + quote(song), {{"ODORU_LANG", "en"}});
  EXPECT_EQ(en.exit_code, 1);
  EXPECT_EQ(en.output, "error: " + song + ": audio at byte 0: MP3 is not read by this build of odoru (it reads wav, "
                       "aiff, flac, ogg): convert the song to FLAC, Ogg or WAV\n");
  const CliRun ja = odoru("analyze " + bvh + " --json --offset 0 --song " + quote(song), {{"ODORU_LANG", "ja"}});
  EXPECT_EQ(ja.exit_code, 1);
  EXPECT_EQ(ja.output, "エラー: " + song + ": この odoru は MP3 を読めません（読めるのは wav, aiff, flac, ogg）: 曲を FLAC、"
                       "Ogg か WAV に変換してください\n");
#endif
}

}  // namespace

namespace {

TEST(Convert, SampleBvhOntoTheDefaultSkeleton) {
  const fs::path out = temp_dir("convert") / "dance.vmd";
  const CliRun r = odoru("convert " + quote(u8(odoru::test::source_dir() / "samples" / "dance.bvh")) +
                         " -o " + quote(u8(out)) + " --keys dense");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json s = inspect(out);
  // 161 frames at 40 fps are 4 s: 121 frames at 30 fps, a key on each for 25 bones: shoulders,
  // arms, elbows, wrists (8), 首 and 頭, thighs, knees and ankles (6), 下半身, 上半身 and 上半身2,
  // センター and グルーブ, and the four IK bones.
  EXPECT_EQ(s["last_frame"], 120);
  EXPECT_EQ(s["bone_keys"], 25 * 121);
  EXPECT_EQ(s["bones"], 25);
  EXPECT_EQ(s["model_name"], "odoru standard");
  EXPECT_TRUE(s["warnings"].empty());
}

TEST(Convert, BeatKeysStayWithinTheTolerance) {
  const fs::path dir = temp_dir("convert-beat");
  const fs::path out = dir / "dance.vmd";
  const fs::path report = dir / "report.json";
  // samples/dance.bvh is made at 120 BPM with a beat on frame 0.
  const CliRun r = odoru("convert " + quote(u8(odoru::test::source_dir() / "samples" / "dance.bvh")) +
                         " -o " + quote(u8(out)) + " --bpm 120 --offset 0 --report " +
                         quote(u8(report)));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(report);
  const json rep = json::parse(in);
  EXPECT_EQ(rep["bpm"], 120.0);
  EXPECT_EQ(rep["bpm_source"], "given");
  EXPECT_EQ(rep["keys_before"], 25 * 121);  // the dense conversion's keys (see above)
  const json s = inspect(out);
  EXPECT_EQ(rep["keys_after"], s["bone_keys"]);
  EXPECT_LT(s["bone_keys"].get<int>(), 25 * 121);
  EXPECT_LE(rep["max_error_units"].get<double>(), 0.035);  // the tolerance itself: the reducer never exceeds it
  EXPECT_EQ(s["last_frame"], 120);  // the take's length is kept
}

TEST(Convert, IkOffWritesAShowIkKeySwitchingTheLegIksOff) {
  const fs::path out = temp_dir("convert-ik") / "dance.vmd";
  const CliRun r = odoru("convert " + quote(u8(odoru::test::source_dir() / "samples" / "dance.bvh")) +
                         " -o " + quote(u8(out)) + " --ik off");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json s = inspect(out);
  EXPECT_EQ(s["ik_keys"], 1);
  EXPECT_EQ(s["ik_states"], 4);  // 左右足ＩＫ, 左右つま先ＩＫ of the default skeleton
}

TEST(Convert, BadInputsWriteNothing) {
  const fs::path dir = temp_dir("convert-bad");
  const fs::path out = dir / "out_should_not_exist.vmd";
  const std::string bvh = quote(u8(odoru::test::source_dir() / "samples" / "dance.bvh"));
  CliRun r = odoru("convert " + quote(u8(odoru::test::source_dir() / "README.md")) +
                   " -o " + quote(u8(out)));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("convert reads BVH and VMD files"), std::string::npos) << r.output;
  r = odoru("convert " + bvh + " -o " + quote(u8(out)) + " --rest-frame 5000");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--rest-frame 5000 is past the last frame (160)"), std::string::npos) << r.output;
  r = odoru("convert " + bvh + " -o " + quote(u8(out)) + " --model " + bvh);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--model takes a PMX or PMD file"), std::string::npos) << r.output;
  std::ofstream(dir / "map.txt") << "Hips = leftElbowX\n";
  r = odoru("convert " + bvh + " -o " + quote(u8(out)) + " --map " + quote(u8(dir / "map.txt")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("map.txt: bone map at line 1"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
}

// ---- drag and drop ----------------------------------------------------------------------------

// Files dropped on the executable: a BVH gives the plain conversion and the styled one beside
// it, never overwriting; settings come from odoru.toml beside the executable.
TEST(DragAndDrop, BvhGivesPlainAndHappyBesideItNeverOverwriting) {
  const fs::path dir = temp_dir("drop");
  fs::copy_file(odoru::test::source_dir() / "samples" / "dance.bvh", dir / u8"踊り.bvh");
  CliRun r = odoru(quote(u8(dir / u8"踊り.bvh")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / u8"踊り.vmd"));
  EXPECT_TRUE(fs::exists(dir / u8"踊り_happy.vmd"));
  r = odoru(quote(u8(dir / u8"踊り.bvh")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / u8"踊り (2).vmd"));
  EXPECT_TRUE(fs::exists(dir / u8"踊り_happy (2).vmd"));
  // The same bytes as convert with the same settings.
  ASSERT_EQ(odoru("convert " + quote(u8(dir / u8"踊り.bvh")) + " -o " + quote(u8(dir / "c.vmd")) +
                  " --style happy").exit_code, 0);
  EXPECT_EQ(odoru::test::slurp(dir / "c.vmd"), odoru::test::slurp(dir / u8"踊り_happy.vmd"));
}

// A copy of the executable in `dir` (so that odoru.toml beside it is the test's).
fs::path copy_of_odoru(const fs::path& dir) {
  const fs::path exe = dir / odoru_bin().filename();
  fs::copy_file(odoru_bin(), exe, fs::copy_options::overwrite_existing);
  fs::permissions(exe, fs::perms::owner_all);
  return exe;
}

TEST(DragAndDrop, SettingsFromOdoruTomlBesideTheExecutable) {
  const fs::path dir = temp_dir("drop-toml");
  const fs::path exe = copy_of_odoru(dir);
  fs::copy_file(odoru::test::source_dir() / "samples" / "dance.bvh", dir / "dance.bvh");
  auto drop = [&](std::vector<fs::path> files) {
    std::vector<std::string> args;
    for (const fs::path& f : files) args.push_back(u8(f));
    return odoru::test::run_program(exe, args, {{"LC_ALL", "C"}});
  };
  std::ofstream(dir / "odoru.toml") << "style = \"lonely\"\nstrength = 0.5\nkeys = \"dense\"\n";
  odoru::test::ProcessResult r = drop({dir / "dance.bvh"});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("style lonely (not from the paper) at strength 0.50"), std::string::npos) << r.output;
  ASSERT_TRUE(fs::exists(dir / "dance_lonely.vmd"));
  EXPECT_EQ(inspect(dir / "dance_lonely.vmd")["bone_keys"], 25 * 121);  // dense: a key per frame
  // A bad setting names the key and its line, and nothing is written (exit 2: a settings error).
  std::ofstream(dir / "odoru.toml") << "style = \"happy\"\nstrength = \"lots\"\n";
  r = drop({dir / "dance.bvh"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("\"strength\" must be a number from 0 to 3"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("line 2"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "dance_happy.vmd"));
  // style "none": a BVH gives only its plain conversion; a VMD (the sample MMD dance, 8 bones)
  // its plain conversion as <stem>_none.vmd, never nothing.
  fs::copy_file(odoru::test::source_dir() / "samples" / "dance.vmd", dir / "mmd.vmd");
  std::ofstream(dir / "odoru.toml") << "style = \"none\"\n";
  r = drop({dir / "dance.bvh", dir / "mmd.vmd"});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "dance (2).vmd")) << r.output;  // dance.vmd was written above
  EXPECT_FALSE(fs::exists(dir / "dance_none.vmd"));
  ASSERT_TRUE(fs::exists(dir / "mmd_none.vmd")) << r.output;
  EXPECT_GT(inspect(dir / "mmd_none.vmd")["bone_keys"].get<int>(), 0);
  // No silent conversions: 3 is not a yes/no, 5 is not a name; an unknown key says which are known.
  for (const auto& [toml, message] : std::vector<std::pair<std::string, std::string>>{
           {"ik = 3\n", "\"ik\" must be true or false"},
           {"style = 5\n", "\"style\" must be a string"},
           {"feet = \"float\"\n", "\"feet\" must be \"plant\" or \"follow\""},
           {"up = \"Z\"\n", "\"up\" must be \"auto\", \"+Y\", \"+Z\", \"-Z\", \"+X\", \"-X\" or \"-Y\""},
           {"speed = 2\n", "unknown setting \"speed\" (known: style, strength, part, bpm, offset, keys, "
                           "tolerance, ik, model, lang, threads, preview, song, feet, up)"}}) {
    std::ofstream(dir / "odoru.toml") << toml;
    r = drop({dir / "dance.bvh"});
    EXPECT_EQ(r.exit_code, 2) << toml;
    EXPECT_NE(r.output.find(message), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir / "dance_happy.vmd")) << toml;
  }
}

// ---- learn ------------------------------------------------------------------------------------

TEST(Learn, WritesAPresetConvertAcceptsAndNeverOverwritesWithoutForce) {
  const fs::path dir = temp_dir("learn");
  const fs::path samples = odoru::test::source_dir() / "samples";
  const std::string natural = quote(u8(samples / "natural.bvh")), happy = quote(u8(samples / "happy.bvh"));
  const fs::path preset = dir / "mine.json";
  CliRun r = odoru("learn " + natural + " " + happy + " -o " + quote(u8(preset)) + " --name learned-happy");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("16 segments (16 used) ABABABABABABABAB"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("knee ratio 0.880"), std::string::npos) << r.output;
  std::ifstream in(preset);  // closed before odoru replaces the file (Windows refuses an open one)
  const json j = json::parse(in);
  in.close();
  EXPECT_EQ(j["name"], "learned-happy");
  EXPECT_EQ(j["from_paper"], false);
  EXPECT_EQ(j["timing"]["start_with"], "A");
  EXPECT_NEAR(j["knee"]["ratio"].get<double>(), 0.88, 0.01);
  EXPECT_NEAR(j["timing"]["amount_seconds"].get<double>() * 30, 2.0, 0.5);
  // convert takes it.
  const fs::path vmd = dir / "natural_learned.vmd";
  r = odoru("convert " + natural + " --style " + quote(u8(preset)) + " -o " + quote(u8(vmd)));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("style learned-happy"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(vmd));
  // No overwrite without --force: the file is left as it was.
  std::ofstream(preset) << "{\"name\": \"keep\"}";
  r = odoru("learn " + natural + " " + happy + " -o " + quote(u8(preset)));
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("--force"), std::string::npos) << r.output;
  EXPECT_EQ(json::parse(std::ifstream(preset))["name"], "keep");
  r = odoru("learn " + natural + " " + happy + " -o " + quote(u8(preset)) + " --force");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(json::parse(std::ifstream(preset))["name"], "mine");  // the output's stem
  // An odd number of takes is refused, and nothing is written.
  const fs::path other = dir / "other.json";
  r = odoru("learn " + natural + " " + happy + " " + natural + " -o " + quote(u8(other)));
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("pairs of files"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(other));
}

// Issue 15: several pairs averaged, the provenance in the JSON (file names, sha256 as
// sha256sum printed it for the committed samples, which a test regenerates byte for byte; the
// date), the consistency line, and the same in Japanese.
TEST(Learn, SeveralPairsCarryTheirProvenance) {
  const fs::path dir = temp_dir("learn_pairs");
  const fs::path samples = odoru::test::source_dir() / "samples";
  const std::string natural = quote(u8(samples / "natural.bvh")), happy = quote(u8(samples / "happy.bvh"));
  // A u8 literal: a path built from a narrow string is read in the ANSI code page on Windows, which
  // turned these UTF-8 bytes into "äºçµ" before odoru.exe ever saw them (the Wine run's "double
  // encoding" of session 5 was this test's, not odoru's).
  const fs::path preset = dir / u8"二組.json";
  const std::string expected_name = "二組";
  // A Japanese output name: a UTF-8 locale, which Wine needs to pass it to odoru.exe intact.
  CliRun r = odoru("learn " + natural + " " + happy + " " + natural + " " + happy + " -o " + quote(u8(preset)),
                   {{"LC_ALL", "C.UTF-8"}});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("consistency over 2 pairs"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("timing chosen by the whole body: ABAB... at 2.05 frames"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("knee 0.00"), std::string::npos) << r.output;  // the same pair twice: no spread
  std::ifstream in(preset);
  const json j = json::parse(in);
  in.close();
  EXPECT_EQ(j["name"], expected_name);
  const json& pairs = j["provenance"]["pairs"];
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[1]["natural"]["file"], "natural.bvh");
  EXPECT_EQ(pairs[1]["natural"]["sha256"], "2e7c0e8f9fb678d4a85c75e380f9f9405c779af731811c8b8dcbf075057c9bd8");
  EXPECT_EQ(pairs[1]["styled"]["sha256"], "8fb96ecfa6a38767c3e997a3af513f1498dc154cd6182ca341f186b76fc155e7");
  EXPECT_EQ(j["provenance"]["tool"], "odoru learn");
  const std::string date = j["provenance"]["date"];
  ASSERT_EQ(date.size(), 20u) << date;  // 2026-12-18T10:00:00Z
  EXPECT_EQ(date[4], '-');
  EXPECT_EQ(date[10], 'T');
  EXPECT_EQ(date[19], 'Z');
  EXPECT_NEAR(j["knee"]["ratio"].get<double>(), 0.88, 0.01);
  r = odoru("learn " + natural + " " + happy + " -o " + quote(u8(dir / "ja.json")), {{"ODORU_LANG", "ja"}});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("を学習しました"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("膝の比 0.880"), std::string::npos) << r.output;
  // Step 5b (issue 15): the whole body keeps the knee's reading (the generator's 2 frames, read as 2.05).
  EXPECT_NE(r.output.find("タイミングは全身で選びました: ABAB... を 2.05 フレーム"), std::string::npos) << r.output;
  // convert says the timing's pattern, or that it kept the timing (amount 0), in both languages.
  const std::string dance = quote(u8(odoru::test::source_dir() / "samples" / "dance.bvh"));
  for (const auto& [preset_json, en, ja] :
       {std::tuple<std::string, std::string, std::string>{R"({"name": "kept", "timing": {"amount_seconds": 0}})",
                                                          "timing kept (amount 0)", "タイミング そのまま（量 0）"},
        {R"({"name": "allb", "timing": {"start_with": "B", "pattern": "same"}})",
         "timing B on every segment (BBBBBBBBBBBB...)", "タイミング 全区間 B (BBBBBBBBBBBB...)"}}) {
    const fs::path file = dir / "pattern.json";
    std::ofstream(file) << preset_json;
    r = odoru("convert " + dance + " --style " + quote(u8(file)) + " -o " + quote(u8(dir / "p.vmd")) + " --force");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find(en), std::string::npos) << r.output;
    r = odoru("convert " + dance + " --style " + quote(u8(file)) + " -o " + quote(u8(dir / "p.vmd")) + " --force",
              {{"ODORU_LANG", "ja"}});
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find(ja), std::string::npos) << r.output;
  }
  r = odoru("learn " + natural + " -o " + quote(u8(dir / "ja2.json")), {{"ODORU_LANG", "ja"}});
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("2 つ 1 組"), std::string::npos) << r.output;
}

// preview: one self-contained HTML page with both takes' joint positions for every frame
// (natural.bvh: 241 frames, 23 joints, x y z each) and the segments analyze reports.
TEST(Preview, WritesASelfContainedPageWithBothTakes) {
  const fs::path dir = temp_dir("preview");
  const std::string bvh = quote(u8(odoru::test::source_dir() / "samples" / "natural.bvh"));
  const std::string out = quote(u8(dir / "p.html"));
  CliRun r = odoru("preview " + bvh + " -o " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(dir / "p.html");
  const std::string page((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(page.rfind("<!DOCTYPE html>", 0), 0u);
  // Nothing fetched from anywhere: no element with a source or a link (three.js's own text holds
  // URLs in comments and XML namespaces, so "http" alone says nothing; the browser test checks
  // what a browser actually requests).
  EXPECT_EQ(page.find(" src="), std::string::npos);
  EXPECT_EQ(page.find("<link"), std::string::npos);
  const std::string open = "<script id=\"odoru-data\" type=\"application/json\">";
  const auto a = page.find(open);
  ASSERT_NE(a, std::string::npos);
  const auto b = page.find("</script>", a);
  const json d = json::parse(page.substr(a + open.size(), b - a - open.size()));
  EXPECT_EQ(d["frames"], 241);
  EXPECT_EQ(d["style"], "happy");
  EXPECT_EQ(d["model_ext"], "pmx");  // the default skeleton as a mesh of its bones
  EXPECT_GT(d["before"].get<std::string>().size(), 1000u);  // the two VMDs, base64
  EXPECT_NE(d["before"], d["after"]);
  const json analysed = json::parse(odoru("analyze " + bvh + " --json").output);
  EXPECT_EQ(d["letters"], analysed["letters"]);
  EXPECT_EQ(d["segments"], analysed["segments"]);
  r = odoru("preview " + bvh + " -o " + out);  // exists: refused
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--force"), std::string::npos) << r.output;
}

// ---- issue 11: inputs that are not a dancer, calibration frames ------------------------------

// A BVH of `joints` ("NAME PARENT X Y Z" with the parent's index, -1 for the root; cm), 3
// rotation channels each (6 on the root), `frames` frames of zeros but the root's height.
// The root stands `height` file units up along channel `up_channel` (1: Yposition, BVH's up).
std::string tiny_bvh(const std::vector<std::tuple<std::string, int, double, double, double>>& joints, int frames,
                     int up_channel = 1) {
  std::string text = "HIERARCHY\n";
  std::vector<int> depth;
  std::size_t channels = 0;
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const auto& [name, parent, x, y, z] = joints[i];
    // close the open joints that are not ancestors of this one
    while (!depth.empty() && depth.back() != parent) {
      text += "}\n";
      depth.pop_back();
    }
    text += (parent < 0 ? "ROOT " : "JOINT ") + name + "\n{\n  OFFSET " + std::to_string(x) + " " + std::to_string(y) +
            " " + std::to_string(z) + "\n";
    text += parent < 0 ? "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                       : "  CHANNELS 3 Zrotation Xrotation Yrotation\n";
    channels += parent < 0 ? 6 : 3;
    depth.push_back(static_cast<int>(i));
  }
  while (!depth.empty()) {
    text += "}\n";
    depth.pop_back();
  }
  text += "MOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: 0.0333333\n";
  for (int f = 0; f < frames; ++f) {
    for (std::size_t c = 0; c < channels; ++c) text += c == static_cast<std::size_t>(up_channel) ? "90 " : "0 ";
    text += "\n";
  }
  return text;
}

// `bvh` as dir/in.bvh, converted to dir/out.vmd with the options `args`.
CliRun convert_in(const fs::path& dir, const std::string& bvh, const odoru::test::Environment& env,
                  const std::string& args) {
  {
    std::ofstream out(dir / "in.bvh", std::ios::binary);
    out << bvh;
  }
  return odoru("convert " + quote(u8(dir / "in.bvh")) + " -o " + quote(u8(dir / "out.vmd")) + args, env);
}

CliRun convert_text(const std::string& name, const std::string& bvh, const odoru::test::Environment& env,
                    const std::string& more = "") {
  return convert_in(temp_dir(name), bvh, env, " --keys dense" + more);
}

// Japanese: the locale (Linux) and ODORU_LANG (the Windows build under Wine, whose UI language
// is fixed when Wine starts).
const odoru::test::Environment kJa{{"LC_ALL", "ja_JP.UTF-8"}, {"ODORU_LANG", "ja"}};

// Parents come first; the legs' shins are `shin` cm (the thighs 40), the toes `toe_drop` cm
// below the ankles.
std::vector<std::tuple<std::string, int, double, double, double>> body(bool legs, double shin = 40,
                                                                       double toe_drop = 5) {
  std::vector<std::tuple<std::string, int, double, double, double>> j = {
      {"Hips", -1, 0, 0, 0},         {"Spine", 0, 0, 10, 0},          {"Chest", 1, 0, 20, 0},
      {"Neck", 2, 0, 20, 0},         {"Head", 3, 0, 10, 0},           {"LeftShoulder", 2, 5, 18, 0},
      {"LeftArm", 5, 10, 0, 0},      {"LeftForeArm", 6, 25, 0, 0},    {"LeftHand", 7, 25, 0, 0},
      {"RightShoulder", 2, -5, 18, 0}, {"RightArm", 9, -10, 0, 0},    {"RightForeArm", 10, -25, 0, 0},
      {"RightHand", 11, -25, 0, 0}};
  if (legs) {
    const int base = static_cast<int>(j.size());
    j.push_back({"LeftUpLeg", 0, 10, -5, 0});
    j.push_back({"LeftLeg", base, 0, -40, 0});
    j.push_back({"LeftFoot", base + 1, 0, -shin, 0});
    j.push_back({"LeftToeBase", base + 2, 0, -toe_drop, 12});
    j.push_back({"RightUpLeg", 0, -10, -5, 0});
    j.push_back({"RightLeg", base + 4, 0, -40, 0});
    j.push_back({"RightFoot", base + 5, 0, -shin, 0});
    j.push_back({"RightToeBase", base + 6, 0, -toe_drop, 12});
  }
  return j;
}

TEST(ConvertNotADancer, NoHumanoidIsAnErrorListingWhatWasFoundAndPointingToMap) {
  const std::string bvh = tiny_bvh({{"pelvis", -1, 0, 0, 0}, {"stick", 0, 0, 10, 0}, {"tip", 1, 0, 10, 0}}, 3);
  CliRun r = convert_text("no-humanoid", bvh, {{"LC_ALL", "C"}});
  EXPECT_EQ(r.exit_code, 1);
  // The guesser takes "pelvis" for the hips; no limb.
  EXPECT_NE(r.output.find("no humanoid found: 3 joints, mapped: pelvis=hips (0 limbs); odoru needs the hips and at "
                          "least two arms or legs. Name the joints with --map FILE"),
            std::string::npos)
      << r.output;
  r = convert_text("no-humanoid-ja", bvh, kJa);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("人型が見つかりません: 関節 3 個、対応付け: pelvis=hips（手足 0 本）"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--map"), std::string::npos) << r.output;
}

// A HumanIK character's names ("Character1_Hips", ...) map as MotionBuilder's, and the summary
// says the prefix was set aside, in both languages.
TEST(ConvertNotADancer, NamesSharingAPrefixAreMatchedWithoutIt) {
  auto j = body(true);
  for (auto& joint : j) std::get<0>(joint) = "Character1_" + std::get<0>(joint);
  CliRun r = convert_text("prefixed", tiny_bvh(j, 5), {{"LC_ALL", "C"}});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("bone names: motionbuilder (after the prefix every joint shares, \"Character1_\")"),
            std::string::npos) << r.output;
  EXPECT_NE(r.output.find("Character1_LeftArm=leftUpperArm"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("Character1_LeftShoulder=leftShoulder"), std::string::npos) << r.output;
  r = convert_text("prefixed-ja", tiny_bvh(j, 5), kJa);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("ボーン名: motionbuilder（全関節に共通の接頭辞「Character1_」を除いて）"), std::string::npos)
      << r.output;
}

// A BVH's text with its joints renamed (ROOT/JOINT lines; the names may hold spaces).
std::string renamed_joints(std::string text, const std::map<std::string, std::string>& names) {
  std::string out;
  std::size_t at = 0;
  while (at < text.size()) {
    std::size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(at, end - at);
    at = end + 1;
    const std::size_t kw = line.find_first_not_of(" \t");
    for (const char* key : {"ROOT ", "JOINT "}) {
      if (kw == std::string::npos || line.compare(kw, std::strlen(key), key) != 0) continue;
      std::string name = line.substr(kw + std::strlen(key));
      while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
      const auto it = names.find(name);
      if (it != names.end()) line = line.substr(0, kw + std::strlen(key)) + it->second;
    }
    out += line + "\n";
    if (line.rfind("MOTION", 0) == 0) {
      out += text.substr(std::min(at, text.size()));
      break;
    }
  }
  return out;
}

// CMU's take under the names other capture systems give the same joints (SMPL's, as AIST++'s
// dances are converted; 3ds Max Biped's, with spaces; OptiTrack Motive's; Unreal's mannequin's;
// Kinect's (ShoulderLeft the upper arm, HipLeft the thigh; CMU's collar and chest keep theirs);
// MMD's own Japanese names in Shift-JIS, as Japanese tools write them), each joint named by what
// the system means by it: convert writes the very VMD it writes for the file's own names, and
// names the system it recognised (and, in both languages, that the names were Shift-JIS).
// Before, SMPL's and Kinect's converted without legs, Biped's and the Shift-JIS one were refused (no
// humanoid; the message quoted raw Shift-JIS bytes), OptiTrack's lost its arms and Unreal's its
// neck and toes.
TEST(ConvertFamilies, CmuUnderOtherSystemsNamesConvertsToTheSameVmd) {
  ODORU_REAL_FILE(path, "bvh/cmu_94_01_stefang.bvh");
  std::string text;
  {
    const auto bytes = odoru::test::slurp(path);
    text.assign(bytes.begin(), bytes.end());
  }
  using Names = std::map<std::string, std::string>;
  // The sided joints, {S} Left/Right, {X} L/R, {s} l/r.
  auto sided = [](std::vector<std::pair<std::string, std::string>> pattern) {
    Names n;
    for (int side = 0; side < 2; ++side)
      for (auto [from, to] : pattern) {
        for (auto* str : {&from, &to})
          for (const auto& [k, v] : {std::pair<std::string, std::string>{"{S}", side ? "Right" : "Left"},
                                     {"{X}", side ? "R" : "L"}, {"{s}", side ? "r" : "l"},
                                     {"{J}", side ? "右" : "左"}})
            for (std::size_t at; (at = str->find(k)) != std::string::npos;) str->replace(at, k.size(), v);
        n[from] = to;
      }
    return n;
  };
  auto with = [](Names a, const Names& b) {
    a.insert(b.begin(), b.end());
    return a;
  };
  const std::vector<std::tuple<std::string, std::string, Names>> systems = {
      {"smpl", "smpl",
       with({{"Hips", "Pelvis"}, {"lowerback", "Spine1"}, {"Chest", "Spine2"}, {"Chest2", "Spine3"},
             {"lowerneck", "Neck"}, {"Neck", "Neck1"}},
            sided({{"{S}Hip", "{X}_Hip"}, {"{S}Knee", "{X}_Knee"}, {"{S}Ankle", "{X}_Ankle"},
                   {"{S}Toe", "{X}_Foot"}, {"{S}Collar", "{X}_Collar"}, {"{S}Shoulder", "{X}_Shoulder"},
                   {"{S}Elbow", "{X}_Elbow"}, {"{S}Wrist", "{X}_Wrist"}, {"{s}hand", "{X}_Hand"}}))},
      {"biped", "3dsmax-biped",
       with({{"Hips", "Bip01 Pelvis"}, {"lowerback", "Bip01 Spine"}, {"Chest", "Bip01 Spine1"},
             {"Chest2", "Bip01 Spine2"}, {"lowerneck", "Bip01 Neck"}, {"Neck", "Bip01 Neck1"},
             {"Head", "Bip01 Head"}},
            sided({{"{S}Hip", "Bip01 {X} Thigh"}, {"{S}Knee", "Bip01 {X} Calf"}, {"{S}Ankle", "Bip01 {X} Foot"},
                   {"{S}Toe", "Bip01 {X} Toe0"}, {"{S}Collar", "Bip01 {X} Clavicle"},
                   {"{S}Shoulder", "Bip01 {X} UpperArm"}, {"{S}Elbow", "Bip01 {X} Forearm"},
                   {"{S}Wrist", "Bip01 {X} Hand"}, {"{s}hand", "Bip01 {X} Finger0"},
                   {"{X}Fingers", "Bip01 {X} Finger1"}, {"{X}Thumb", "Bip01 {X} Finger2"}}))},
      {"optitrack", "optitrack",
       with({{"Hips", "Hip"}, {"lowerback", "Ab"}, {"lowerneck", "Neck"}, {"Neck", "Neck2"}},
            sided({{"{S}Hip", "{X}Thigh"}, {"{S}Knee", "{X}Shin"}, {"{S}Ankle", "{X}Foot"}, {"{S}Toe", "{X}Toe"},
                   {"{S}Collar", "{X}Shoulder"}, {"{S}Shoulder", "{X}UArm"}, {"{S}Elbow", "{X}FArm"},
                   {"{S}Wrist", "{X}Hand"}}))},
      {"unreal", "unreal",
       with({{"Hips", "pelvis"}, {"lowerback", "spine_01"}, {"Chest", "spine_02"}, {"Chest2", "spine_03"},
             {"lowerneck", "neck_01"}, {"Neck", "neck_02"}, {"Head", "head"}},
            sided({{"{S}Hip", "thigh_{s}"}, {"{S}Knee", "calf_{s}"}, {"{S}Ankle", "foot_{s}"}, {"{S}Toe", "ball_{s}"},
                   {"{S}Collar", "clavicle_{s}"}, {"{S}Shoulder", "upperarm_{s}"}, {"{S}Elbow", "lowerarm_{s}"},
                   {"{S}Wrist", "hand_{s}"}}))},
      {"kinect", "kinect",
       with({{"Hips", "SpineBase"}, {"lowerback", "SpineMid"}, {"Chest2", "SpineShoulder"}, {"lowerneck", "Neck"},
             {"Neck", "Neck1"}},
            sided({{"{S}Hip", "Hip{S}"}, {"{S}Knee", "Knee{S}"}, {"{S}Ankle", "Ankle{S}"}, {"{S}Toe", "Foot{S}"},
                   {"{S}Shoulder", "Shoulder{S}"}, {"{S}Elbow", "Elbow{S}"}, {"{S}Wrist", "Wrist{S}"},
                   {"{s}hand", "Hand{S}"}, {"{X}Fingers", "HandTip{S}"}, {"{X}Thumb", "Thumb{S}"}}))},
      // MMD's own names, as a Japanese tool writes them: in Shift-JIS (encoded below).
      {"mmd-shift-jis", "mmd",
       with({{"Hips", "下半身"}, {"lowerback", "上半身"}, {"Chest", "上半身2"}, {"Chest2", "上半身3"},
             {"lowerneck", "首"}, {"Head", "頭"}},
            sided({{"{S}Hip", "{J}足"}, {"{S}Knee", "{J}ひざ"}, {"{S}Ankle", "{J}足首"}, {"{S}Toe", "{J}つま先"},
                   {"{S}Collar", "{J}肩"}, {"{S}Shoulder", "{J}腕"}, {"{S}Elbow", "{J}ひじ"},
                   {"{S}Wrist", "{J}手首"}}))}};
  // Converted as a user would (--keys dense: every frame's pose, the reduction adds nothing here).
  auto convert = [](const std::string& name, const std::string& bvh, std::vector<std::uint8_t>& vmd) {
    const fs::path dir = temp_dir(name);
    CliRun r = convert_in(dir, bvh, {{"LC_ALL", "C"}}, " --keys dense");
    if (r.exit_code == 0) vmd = bytes_of(dir / "out.vmd");
    return r;
  };
  std::vector<std::uint8_t> own_vmd;
  const CliRun own = convert("family-cmu", text, own_vmd);
  ASSERT_EQ(own.exit_code, 0) << own.output;
  ASSERT_GT(own_vmd.size(), 100000u);
  for (const auto& [id, convention, names] : systems) {
    std::string renamed = renamed_joints(text, names);
    ASSERT_NE(renamed, text) << id;
    const bool shift_jis = id == "mmd-shift-jis";
    if (shift_jis) {
      const auto cp932 = odoru::formats::text::utf8_to_cp932(renamed);
      ASSERT_TRUE(cp932.lossless);
      renamed = cp932.bytes;
      ASSERT_FALSE(odoru::formats::text::is_valid_utf8(renamed));
    }
    std::vector<std::uint8_t> vmd;
    const CliRun r = convert("family-" + id, renamed, vmd);
    ASSERT_EQ(r.exit_code, 0) << id << ": " << r.output;
    EXPECT_NE(r.output.find("bone names: " + convention), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("not mapped"), std::string::npos) << r.output;
    EXPECT_TRUE(vmd == own_vmd) << id << ": " << r.output;
    if (shift_jis) {
      EXPECT_NE(r.output.find("22 joint names are not UTF-8: read as Shift-JIS (CP932)"), std::string::npos) << r.output;
      EXPECT_NE(r.output.find("下半身=hips"), std::string::npos) << r.output;
      const CliRun ja = convert_text("family-ja", renamed, kJa);
      EXPECT_NE(ja.output.find("関節名 22 個が UTF-8 ではないため、日本語のツールが書く Shift-JIS (CP932) として読みました"),
                std::string::npos) << ja.output;
    }
  }
}

// The scale convert's summary reports ("scale S units/m"), 0 when it says none.
double scale_of(const std::string& out) {
  const auto at = out.find(" units/m");
  const auto from = out.rfind("scale ", at);
  return at == std::string::npos || from == std::string::npos ? 0.0 : std::atof(out.c_str() + from + 6);
}

// body(true) as a Z-up exporter writes it: every offset (x, y, z) at (x, -z, y), the root 90 cm
// up along Z (its Zposition channel), 5 frames.
std::string z_up_figure() {
  auto j = body(true);
  for (auto& joint : j) {
    auto& [name, parent, x, y, z] = joint;
    const double up = y;
    y = -z;
    z = up;
  }
  return tiny_bvh(j, 5, 2);
}

// A capture written with Z up (3ds Max's and Blender's axes: every offset (x, y, z) of the Y-up
// figure at (x, -z, y), the root 90 cm up along Z): turned upright and said so, the scale the
// Y-up figure's (read from its height); --up +Y keeps the file's axes (the figure lies: its
// height along Y is its depth, and it is scaled as a 1.65 m figure would be).
TEST(ConvertNotADancer, AZUpCaptureIsTurnedUprightAndSaysSo) {
  const CliRun y = convert_text("y-up", tiny_bvh(body(true), 5), {{"LC_ALL", "C"}});
  ASSERT_EQ(y.exit_code, 0) << y.output;
  EXPECT_EQ(y.output.find("turned upright"), std::string::npos) << y.output;
  const std::string z_up = z_up_figure();
  CliRun r = convert_text("z-up", z_up, {{"LC_ALL", "C"}});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("the dancer stands along the file's +Z axis, not BVH's +Y"), std::string::npos) << r.output;
  EXPECT_GT(scale_of(y.output), 0);
  EXPECT_NEAR(scale_of(r.output), scale_of(y.output), 0.002 * scale_of(y.output)) << r.output;
  r = convert_text("z-up-ja", z_up, kJa);
  EXPECT_NE(r.output.find("ファイルの +Z 軸に沿って立っています"), std::string::npos) << r.output;
  r = convert_text("z-up-kept", z_up, {{"LC_ALL", "C"}}, " --up +Y");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("turned upright"), std::string::npos) << r.output;
  EXPECT_GT(std::abs(scale_of(r.output) - scale_of(y.output)), 0.05 * scale_of(y.output)) << r.output;
}

// A take that opens lying face up (its first 2 of 6 frames: the root turned a quarter about X,
// 15 cm over the floor): frame 0's height fits no unit, so the units come from the take's median
// pose, said in both languages, and the scale is the standing figure's (before: "scaled", the
// lying figure's 0.2 m read as 1.65 m).
TEST(ConvertNotADancer, ATakeOpeningLyingDownTakesItsUnitsFromTheTake) {
  std::string standing = tiny_bvh(body(true), 6);
  const CliRun y = convert_text("standing", standing, {{"LC_ALL", "C"}});
  ASSERT_EQ(y.exit_code, 0) << y.output;
  EXPECT_EQ(y.output.find("no standing pose"), std::string::npos) << y.output;
  // Root channels: Xposition Yposition Zposition Zrotation Xrotation Yrotation.
  std::string lying = standing;
  std::size_t at = lying.find("Frame Time:");
  ASSERT_NE(at, std::string::npos);
  for (int f = 0; f < 2; ++f) {
    at = lying.find('\n', at) + 1;
    lying.replace(at, std::string("0 90 0 0 0 ").size(), "0 15 0 0 90 ");
  }
  CliRun r = convert_text("lying", lying, {{"LC_ALL", "C"}});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("units cm"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("frame 0 is no standing pose (the figure lies or crouches): the units come from the take's "
                          "median height"),
            std::string::npos)
      << r.output;
  EXPECT_GT(scale_of(y.output), 0);
  EXPECT_NEAR(scale_of(r.output), scale_of(y.output), 0.002 * scale_of(y.output)) << r.output;
  r = convert_text("lying-ja", lying, kJa);
  EXPECT_NE(r.output.find("単位はテイク全体の身長の中央値から決めました"), std::string::npos) << r.output;
}

// A drop has no command line: --feet and --up come from odoru.toml as well. feet = "follow"
// gives the drop the VMD `convert --feet follow` writes (and not the planted one); up = "+Y"
// keeps a Z-up capture's axes as `convert --up +Y` does (no turn said).
TEST(DragAndDrop, FeetAndUpFromOdoruToml) {
  const fs::path dir = temp_dir("drop-feet-up");
  const fs::path exe = copy_of_odoru(dir);
  fs::copy_file(odoru::test::source_dir() / "samples" / "dance.bvh", dir / "dance.bvh");
  auto drop = [&](const fs::path& file) { return odoru::test::run_program(exe, {u8(file)}, {{"LC_ALL", "C"}}); };
  std::ofstream(dir / "odoru.toml") << "style = \"none\"\nfeet = \"follow\"\n";
  odoru::test::ProcessResult r = drop(dir / "dance.bvh");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_TRUE(fs::exists(dir / "dance.vmd")) << r.output;
  const std::string in = quote(u8(dir / "dance.bvh"));
  ASSERT_EQ(odoru("convert " + in + " -o " + quote(u8(dir / "follow.vmd")) + " --feet follow").exit_code, 0);
  ASSERT_EQ(odoru("convert " + in + " -o " + quote(u8(dir / "plant.vmd"))).exit_code, 0);
  const auto dropped = odoru::test::slurp(dir / "dance.vmd");
  EXPECT_EQ(dropped, odoru::test::slurp(dir / "follow.vmd"));
  EXPECT_NE(dropped, odoru::test::slurp(dir / "plant.vmd"));
  std::ofstream(dir / "lying.bvh", std::ios::binary) << z_up_figure();
  std::ofstream(dir / "odoru.toml") << "style = \"none\"\nup = \"+Y\"\n";
  r = drop(dir / "lying.bvh");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("turned upright"), std::string::npos) << r.output;
  std::ofstream(dir / "odoru.toml") << "style = \"none\"\n";
  r = drop(dir / "lying.bvh");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("turned upright"), std::string::npos) << r.output;
}

TEST(ConvertNotADancer, ZeroFramesIsAnError) {
  CliRun r = convert_text("zero-frames", tiny_bvh(body(true), 0), {{"LC_ALL", "C"}});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("the capture has no frames: nothing to convert"), std::string::npos) << r.output;
  r = convert_text("zero-frames-ja", tiny_bvh(body(true), 0), kJa);
  EXPECT_NE(r.output.find("キャプチャにフレームがありません"), std::string::npos) << r.output;
}

// One frame (a pose, not a dance): converted with beat keys, every key kept and nothing to err,
// which the keys line says as such (before: "error max 0.0000 units (0.00 cm) at  frame 0").
TEST(ConvertNotADancer, OneFrameIsAPoseWithNoError) {
  for (const auto& [name, env, said] :
       {std::tuple{"one-frame", odoru::test::Environment{{"LC_ALL", "C"}}, "no error: every frame plays as converted"},
        std::tuple{"one-frame-ja", kJa, "誤差なし: 全フレームが変換のとおりに再生されます"}}) {
    const CliRun r = convert_in(temp_dir(name), tiny_bvh(body(true), 1), env, "");  // beat keys
    EXPECT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find(said), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find(" at  frame"), std::string::npos) << r.output;
  }
}

TEST(ConvertNotADancer, UpperBodyOnlyConvertsWithTheLegsAtRestAndSaysSo) {
  CliRun r = convert_text("no-legs", tiny_bvh(body(false), 5), {{"LC_ALL", "C"}});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("no legs in the capture (upper body only): the model's legs stay at rest"), std::string::npos)
      << r.output;
  r = convert_text("no-legs-ja", tiny_bvh(body(false), 5), kJa);
  EXPECT_NE(r.output.find("キャプチャに脚がありません（上半身のみ）"), std::string::npos) << r.output;
}

TEST(ConvertNotADancer, BrokenProportionsAreWarnedAboutByJointName) {
  // Shins of 200 cm under 40 cm thighs: five times. The figure (340 cm) is taller than any
  // unit makes a person, so it is scaled to 1.65 m: the lengths are read back, their ratio is 5.
  CliRun r = convert_text("broken", tiny_bvh(body(true, 200), 5), {{"LC_ALL", "C"}});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const std::string left = "warning: LeftFoot looks broken: shin ";
  const auto at = r.output.find(left);
  ASSERT_NE(at, std::string::npos) << r.output;
  double shin = 0, thigh = 0;
  ASSERT_EQ(std::sscanf(r.output.c_str() + at + left.size(), "%lf m against thigh %lf m", &shin, &thigh), 2);
  EXPECT_NEAR(shin / thigh, 5.0, 0.05);
  EXPECT_NE(r.output.find("warning: RightFoot looks broken"), std::string::npos) << r.output;
  r = convert_text("broken-ja", tiny_bvh(body(true, 200), 5), kJa);
  EXPECT_NE(r.output.find("警告: LeftFoot の長さがおかしいようです: すね "), std::string::npos) << r.output;
}

// Issue 11 item 6: broken proportions (shins 5x the thighs, toes 1 m below the ankles) are
// warned about, and the figure, standing still (every rotation zero), still stands on the floor:
// the written VMD played on the default skeleton with IK on (odoru's MMD evaluator) has both
// toes on the model's rest toe height and both ankles at their rest height (a flat foot on the
// floor, neither floating nor sunk), at every frame.
TEST(ConvertNotADancer, BrokenProportionsKeepTheFeetOnTheFloor) {
  const fs::path dir = temp_dir("broken-feet");
  {
    std::ofstream out(dir / "in.bvh", std::ios::binary);
    out << tiny_bvh(body(true, 200, 100), 5);
  }
  CliRun r = odoru("convert " + quote(u8(dir / "in.bvh")) + " -o " + quote(u8(dir / "out.vmd")) + " --keys dense",
                   {{"LC_ALL", "C"}});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  // The 100 cm toe drop is 0.42 m once the 3.9 m figure is scaled to 1.65 m: under the 0.5 m
  // the toe warning asks for, so only the shins are warned about here.
  EXPECT_NE(r.output.find("warning: LeftFoot looks broken: shin "), std::string::npos) << r.output;
  odoru::formats::Warnings w;
  auto vmd = odoru::formats::read_vmd(odoru::test::slurp(dir / "out.vmd"), w);
  ASSERT_TRUE(vmd.ok());
  const odoru::retarget::MmdSkeleton model = odoru::retarget::default_skeleton();
  const odoru::retarget::VmdPlayer player(vmd.value(), model);
  const odoru::retarget::MmdEvaluator eval(model);
  std::vector<odoru::retarget::BonePose> local;
  std::vector<std::uint8_t> ik;
  odoru::retarget::WorldPose pose;
  const double cm = 1.0 / 8.0;  // MMD units per centimetre
  double worst_toe = 0, worst_ankle = 0;
  for (std::uint32_t fr = 0; fr <= player.last_frame(); ++fr) {
    player.sample(fr, local, ik);
    eval.evaluate(local, ik, pose);
    for (const char* b : {"左つま先", "右つま先"}) {
      const int i = model.find(b);
      ASSERT_GE(i, 0);
      worst_toe = std::max(worst_toe, std::abs(pose.position[i].y() - model.bones[i].position.y()) / cm);
    }
    for (const char* b : {"左足首", "右足首"}) {
      const int i = model.find(b);
      ASSERT_GE(i, 0);
      worst_ankle = std::max(worst_ankle, std::abs(pose.position[i].y() - model.bones[i].position.y()) / cm);
    }
  }
  std::printf("  %u frames: toes at most %.4f cm, ankles at most %.4f cm from their rest heights\n",
              player.last_frame() + 1, worst_toe, worst_ankle);
  EXPECT_LE(worst_toe, 0.01);
  EXPECT_LE(worst_ankle, 0.5);
}

// The retarget's notes come through the message catalogue (issue 11): a figure whose zero pose
// has both arms straight up is aligned on its frame closest to standing, and says so, in English
// and in Japanese.
TEST(ConvertNotADancer, RetargetNotesAreSaidInTheUsersLanguage) {
  auto joints = body(true);
  for (auto& [name, parent, x, y, z] : joints)
    if (name == "LeftForeArm" || name == "LeftHand" || name == "RightForeArm" || name == "RightHand") {
      x = 0;
      y = 25;
    }
  const std::string bvh = tiny_bvh(joints, 5);
  CliRun r = convert_text("arms-up", bvh, {{"LC_ALL", "C"}});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("note: the source's zero-rotation pose is not a standing pose (an arm is raised): bones "
                          "aligned on frame 0 (30 fps), the one closest to standing"),
            std::string::npos)
      << r.output;
  r = convert_text("arms-up-ja", bvh, kJa);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("注: 元の回転ゼロの姿勢が立ち姿勢ではありません（腕が上がっています）: 立ち姿勢に最も近いフレーム 0"
                          "（30 fps）でボーンを合わせました"),
            std::string::npos)
      << r.output;
}

// Perfume A opens with a one-frame calibration T-pose (MANIFEST.tsv): said and held by default,
// kept with --keep-calibration-frame; frame 0's arms then differ between the two VMDs.
TEST(ConvertCalibration, PerfumesTPoseFrameIsReportedAndHeldUnlessKept) {
  ODORU_REAL_FILE(perfume, "bvh/perfume_A_test.bvh");
  const fs::path dir = temp_dir("calibration");
  const std::string in = quote(u8(perfume));
  CliRun r = odoru("convert " + in + " -o " + quote(u8(dir / "held.vmd")) + " --keys dense");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("calibration T-pose at the start (source frames 0-0, then a "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("given frame 1's pose, every frame's time kept"), std::string::npos) << r.output;
  r = odoru("convert " + in + " -o " + quote(u8(dir / "kept.vmd")) + " --keys dense --keep-calibration-frame");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("kept (--keep-calibration-frame)"), std::string::npos) << r.output;
  r = odoru("convert " + in + " -o " + quote(u8(dir / "ja.vmd")) + " --keys dense", kJa);
  EXPECT_NE(r.output.find("冒頭にキャリブレーション用の T ポーズ"), std::string::npos) << r.output;
  odoru::formats::Warnings w;
  auto held = odoru::formats::read_vmd(odoru::test::slurp(dir / "held.vmd"), w);
  auto kept = odoru::formats::read_vmd(odoru::test::slurp(dir / "kept.vmd"), w);
  ASSERT_TRUE(held.ok());
  ASSERT_TRUE(kept.ok());
  ASSERT_EQ(held.value().bones.size(), kept.value().bones.size());
  // The arms (their keys depend on the source's upper body only, not on the feet's planning over
  // the take): only frame 0 changes (40 fps, no smoothing to spread it).
  const auto arm = odoru::formats::text::to_field<15>(odoru::formats::text::utf8_to_cp932("左腕").bytes);
  std::size_t differ_at_0 = 0, differ_later = 0, arm_keys = 0;
  for (std::size_t i = 0; i < held.value().bones.size(); ++i) {
    const auto& a = held.value().bones[i];
    const auto& b = kept.value().bones[i];
    if (a.name != arm) continue;
    ++arm_keys;
    if (a.rotation != b.rotation) ++(a.frame == 0 ? differ_at_0 : differ_later);
  }
  EXPECT_GT(arm_keys, 900u);
  EXPECT_EQ(differ_at_0, 1u);
  EXPECT_EQ(differ_later, 0u);
}

}  // namespace
