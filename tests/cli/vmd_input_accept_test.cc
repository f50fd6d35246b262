// Issue 16 acceptance: MMD dances in, the output keyed like the animator's file and nothing of it
// lost. Every VMD under ../shared/data is converted by the odoru executable, once per file and
// mode, and each written file is measured several ways:
//  - plain, no --model, and plain onto models of every family (PMX 2.0, PMX 2.1, PMD): the
//    output's bone keys against the input file's bytes, key by key; the other sections equal;
//  - --style happy (no --model) and sizing (--source-model sample_model.pmx --model
//    hatsune_miku.pmx): key counts against the input's, IK links the input did not key, and the
//    error of the written file played with IK on against the same conversion with --keys dense
//    (the motion before key placement), by odoru's player/evaluator and by three.js.
// Expected figures of the files are their known contents (MANIFEST.tsv), written out here.
#include <gtest/gtest.h>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <ostream>
#include <set>
#include <string>
#include <vector>

#include "child_process.h"
#include "odoru_bin.h"
#include "formats/pmd.h"
#include "formats/pmx.h"
#include "formats/text.h"
#include "formats/vmd.h"
#include "retarget/key_reduction.h"
#include "retarget/mmd_skeleton.h"
#include "retarget/shell_error.h"
#include "test_data.h"
#include "three_play.h"

namespace {

namespace fs = std::filesystem;
namespace f = odoru::formats;
namespace rt = odoru::retarget;
using odoru::test::u8;

constexpr double kTolerance = rt::kDefaultTolerance;
// three.js's own Bézier solver and float32 key times may pass the tolerance by 3 % (as in
// key_reduction_accept).
constexpr double kThreeMaxMargin = 1.03;

using odoru::test::odoru_bin;
fs::path mmd(const std::string& file) { return odoru::test::shared_data() / "mmd" / file; }

// The known contents (MANIFEST.tsv) of the VMDs with bone keys.
struct Dance {
  const char* file;
  std::size_t bone_keys, bones;
};
const Dance kDances[] = {
    {"MMD-Blender__blender_mmd_tools__test.vmd", 1316, 188},
    {"mmdagent-ex__example__mei_greeting.vmd", 376, 78},
    {"mmdagent-ex__example__walk.vmd", 872, 222},
    {"noname0310__babylon-mmd__physics_toggle_test_yyb10th.vmd", 454, 439},
};
// gtest prints a parameter in the test's listing: the file names, not the struct's bytes (which
// hold addresses, different on every run).
void PrintTo(const Dance& d, std::ostream* os) { *os << d.file; }

// Test names from the file names ("mmdagent_ex__example__walk_vmd"): stable across runs, so
// ctest's discovered names match.
std::string test_name(std::string file) {
  for (char& c : file)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return file;
}
std::string dance_name(const ::testing::TestParamInfo<Dance>& info) { return test_name(info.param.file); }

const char* kPhysicsToggle = "noname0310__babylon-mmd__physics_toggle_test_yyb10th.vmd";

std::string name_of(const f::BoneKey& k) {
  const f::Bytes n = f::text::until_nul(f::Bytes(k.name.data(), k.name.size()));
  return std::string(reinterpret_cast<const char*>(n.data()), n.size());
}

bool same_bytes(const f::BoneKey& a, const f::BoneKey& b) {
  return a.name == b.name && a.frame == b.frame && std::memcmp(a.position.data(), b.position.data(), 12) == 0 &&
         std::memcmp(a.rotation.data(), b.rotation.data(), 16) == 0 && a.interpolation.bytes == b.interpolation.bytes;
}

f::VmdMotion read(const fs::path& p) {
  f::Warnings w;
  auto m = f::read_vmd(odoru::test::slurp(p), w);
  EXPECT_TRUE(m.ok()) << p.string();
  return m.ok() ? m.value() : f::VmdMotion{};
}

rt::MmdSkeleton load(const std::string& file) {
  if (file.empty()) return rt::default_skeleton();
  const auto bytes = odoru::test::slurp(mmd(file));
  f::Warnings w;
  if (f::looks_like_pmd(bytes)) return rt::skeleton_from_pmd(f::read_pmd(bytes, w).value());
  return rt::skeleton_from_pmx(f::read_pmx(bytes, w).value());
}

// One conversion: the written file and what odoru printed.
struct Conversion {
  int exit_code = -1;
  std::string output;
  f::VmdMotion vmd;
  double wall = 0;
};

// Conversions are shared by the tests of this binary: one per (file, mode).
Conversion convert(const std::string& file, const std::string& mode, const std::vector<std::string>& options) {
  static std::mutex lock;
  static std::map<std::string, Conversion> done;
  const std::string key = file + "|" + mode;
  std::lock_guard<std::mutex> g(lock);
  if (auto it = done.find(key); it != done.end()) return it->second;
  const fs::path dir = fs::temp_directory_path() / ("odoru-vmd-input-" + std::to_string(odoru::test::process_id()));
  fs::create_directories(dir);
  const fs::path out = dir / (file + "." + mode + ".vmd");
  std::vector<std::string> args = {"convert", u8(mmd(file)), "-o", u8(out), "--force"};
  args.insert(args.end(), options.begin(), options.end());
  const auto start = std::chrono::steady_clock::now();
  const odoru::test::ProcessResult r = odoru::test::run_program(odoru_bin(), args, {{"LC_ALL", "C"}});
  Conversion run;
  run.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.exit_code = r.exit_code;
  run.output = r.output;
  if (r.exit_code == 0) run.vmd = read(out);
  fs::remove(out);
  std::printf("  odoru convert %s [%s]: exit %d, %zu bone keys, %.1f s\n", file.c_str(), mode.c_str(), r.exit_code,
              run.vmd.bones.size(), run.wall);
  return done[key] = run;
}

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
const std::vector<std::string> kHappy = {"--style", "happy"};
std::vector<std::string> sizing() {
  return {"--source-model", u8(mmd("miu200521358__mlib_go__sample_model.pmx")), "--model",
          u8(mmd("MMD-Blender__blender_mmd_tools__hatsune_miku.pmx"))};
}

void expect_other_sections_equal(const f::VmdMotion& in, const f::VmdMotion& out) {
  ASSERT_EQ(out.morphs.size(), in.morphs.size());
  for (std::size_t i = 0; i < in.morphs.size(); ++i) {
    EXPECT_EQ(out.morphs[i].name, in.morphs[i].name);
    EXPECT_EQ(out.morphs[i].frame, in.morphs[i].frame);
    EXPECT_EQ(out.morphs[i].weight, in.morphs[i].weight);
  }
  ASSERT_EQ(out.cameras.size(), in.cameras.size());
  for (std::size_t i = 0; i < in.cameras.size(); ++i) {
    EXPECT_EQ(out.cameras[i].frame, in.cameras[i].frame);
    EXPECT_EQ(out.cameras[i].interpolation, in.cameras[i].interpolation);
    EXPECT_EQ(out.cameras[i].distance, in.cameras[i].distance);
  }
  ASSERT_EQ(out.lights.size(), in.lights.size());
  for (std::size_t i = 0; i < in.lights.size(); ++i) EXPECT_EQ(out.lights[i].color, in.lights[i].color);
  ASSERT_EQ(out.shadows.size(), in.shadows.size());
  for (std::size_t i = 0; i < in.shadows.size(); ++i) EXPECT_EQ(out.shadows[i].mode, in.shadows[i].mode);
  ASSERT_EQ(out.show_ik.size(), in.show_ik.size());
  for (std::size_t i = 0; i < in.show_ik.size(); ++i) {
    EXPECT_EQ(out.show_ik[i].frame, in.show_ik[i].frame);
    ASSERT_EQ(out.show_ik[i].ik.size(), in.show_ik[i].ik.size());
    for (std::size_t j = 0; j < in.show_ik[i].ik.size(); ++j) {
      EXPECT_EQ(out.show_ik[i].ik[j].name, in.show_ik[i].ik[j].name);
      EXPECT_EQ(out.show_ik[i].ik[j].enabled, in.show_ik[i].ik[j].enabled);
    }
  }
}

std::set<std::string> names(const f::VmdMotion& m) {
  std::set<std::string> s;
  for (const auto& k : m.bones) s.insert(name_of(k));
  return s;
}

// ---- plain -------------------------------------------------------------------------------------

class PlainNoModel : public ::testing::TestWithParam<Dance> {};

// No --model: the VMD is for the dancer's own model; every key comes out as it went in.
TEST_P(PlainNoModel, BoneKeysAreTheInputsByteForByte) {
  ODORU_REAL_FILE(path, std::string("mmd/") + GetParam().file);
  const f::VmdMotion in = read(path);
  ASSERT_EQ(in.bones.size(), GetParam().bone_keys);
  const Conversion r = convert(GetParam().file, "plain", {});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_EQ(r.vmd.bones.size(), GetParam().bone_keys);
  EXPECT_EQ(names(r.vmd).size(), GetParam().bones);
  std::size_t identical = 0;
  for (std::size_t i = 0; i < in.bones.size(); ++i) identical += same_bytes(in.bones[i], r.vmd.bones[i]);
  EXPECT_EQ(identical, in.bones.size());
  expect_other_sections_equal(in, r.vmd);
  // The bones the built-in skeleton lacks are named in the note.
  EXPECT_NE(r.output.find("passed through by name"), std::string::npos) << r.output;
}
INSTANTIATE_TEST_SUITE_P(EveryDance, PlainNoModel, ::testing::ValuesIn(kDances), dance_name);

// Onto a model of each family: the bones it has keep their keys byte for byte (same count, same
// frames); the keys of bones it lacks drop, and the note says how many.
struct OntoModel {
  const char* dance;
  const char* model;
};
void PrintTo(const OntoModel& o, std::ostream* os) { *os << o.dance << " onto " << o.model; }
class PlainOntoModel : public ::testing::TestWithParam<OntoModel> {};
TEST_P(PlainOntoModel, KeysOfTheModelsBonesKeptTheOthersDropWithANote) {
  ODORU_REAL_FILE(path, std::string("mmd/") + GetParam().dance);
  ODORU_REAL_FILE(model_path, std::string("mmd/") + GetParam().model);
  const f::VmdMotion in = read(path);
  const rt::MmdSkeleton model = load(GetParam().model);
  const Conversion r = convert(GetParam().dance, std::string("onto-") + GetParam().model, {"--model", u8(model_path)});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::vector<f::BoneKey> expected;
  std::size_t dropped = 0;
  for (const f::BoneKey& k : in.bones) {
    bool has = false;
    for (const rt::MmdBone& b : model.bones) has = has || f::text::name_matches(f::Bytes(k.name.data(), 15), b.name);
    if (has)
      expected.push_back(k);
    else
      ++dropped;
  }
  ASSERT_EQ(r.vmd.bones.size(), expected.size());
  std::size_t identical = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) identical += same_bytes(expected[i], r.vmd.bones[i]);
  EXPECT_EQ(identical, expected.size());
  expect_other_sections_equal(in, r.vmd);
  if (dropped > 0) {
    EXPECT_NE(r.output.find("their " + std::to_string(dropped) + " keys are dropped"), std::string::npos) << r.output;
  }
  std::printf("  %s onto %s: %zu keys kept byte for byte, %zu dropped\n", GetParam().dance, GetParam().model,
              identical, dropped);
}
INSTANTIATE_TEST_SUITE_P(
    Families, PlainOntoModel,
    ::testing::Values(OntoModel{"mmdagent-ex__example__walk.vmd", "MMD-Blender__blender_mmd_tools__hatsune_miku.pmx"},
                      OntoModel{"MMD-Blender__blender_mmd_tools__test.vmd", "miu200521358__mlib_go__sample_model.pmx"},
                      OntoModel{"mmdagent-ex__example__mei_greeting.vmd",
                                "miu200521358__mlib_go__sample_model_PMX2.1_UTF-8.pmx"},
                      OntoModel{"noname0310__babylon-mmd__physics_toggle_test_yyb10th.vmd",
                                "mmdagent-ex__example__glasses.pmd"}),
    [](const ::testing::TestParamInfo<OntoModel>& p) {
      return test_name(std::string(p.param.dance) + "_onto_" + p.param.model);
    });

// The camera-only file and the damaged one.
TEST(PlainOtherVmds, CameraLightShadowPassThroughAndACutFileIsRefused) {
  ODORU_REAL_FILE(camera, "mmd/59naga__vpvp-vmd__camera.vmd");
  const f::VmdMotion in = read(camera);
  const Conversion r = convert("59naga__vpvp-vmd__camera.vmd", "plain", {});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.vmd.cameras.size(), 2u);
  EXPECT_EQ(r.vmd.lights.size(), 2u);
  EXPECT_EQ(r.vmd.shadows.size(), 2u);
  expect_other_sections_equal(in, r.vmd);
  // issue1.vmd's light count runs past the file: converting would lose the rest, so it is an
  // error naming `odoru rewrite`, and nothing is written.
  const Conversion bad = convert("59naga__vpvp-vmd__issue1.vmd", "plain", {});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.output.find("odoru rewrite"), std::string::npos) << bad.output;
}

// ---- the physics switch ------------------------------------------------------------------------

std::set<std::pair<std::string, std::uint32_t>> physics_off(const f::VmdMotion& m) {
  std::set<std::pair<std::string, std::uint32_t>> s;
  for (const auto& k : m.bones)
    if (k.interpolation.physics_off()) s.insert({name_of(k), k.frame});
  return s;
}

TEST(PhysicsToggle, AllBonesAndTheNinePhysicsOffKeysPlainAndStyled) {
  ODORU_REAL_FILE(path, std::string("mmd/") + kPhysicsToggle);
  const f::VmdMotion in = read(path);
  const auto in_off = physics_off(in);
  ASSERT_EQ(in_off.size(), 9u);  // MANIFEST: 9 keys with 63 0F
  for (const char* mode : {"plain", "happy"}) {
    const Conversion r = convert(kPhysicsToggle, mode, std::string(mode) == "plain" ? std::vector<std::string>{} : kHappy);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(names(r.vmd).size(), 439u) << mode;
    const auto out_off = physics_off(r.vmd);
    // Plain and styled alike: the physics switches stay at the animator's frames (the timing warp
    // moves the other keys, not these: retarget/mmd_source.h, warp_key_frames).
    EXPECT_EQ(out_off, in_off) << mode;
    // The D-bones switch physics off at 60 and keep it to their last keys (80, 100), the take's
    // last frame: the summary names that passage when styled.
    if (std::string(mode) != "plain") {
      EXPECT_NE(r.output.find("where physics is off (frames 60-100)"), std::string::npos) << r.output;
    }
    std::string listed;
    for (const auto& [bone, frame] : out_off) listed += " " + bone + "@" + std::to_string(frame);
    std::printf("  %s: %zu bones, %zu physics-off keys:%s\n", mode, names(r.vmd).size(), out_off.size(), listed.c_str());
  }
}

// ---- styled and sizing: key counts, IK links, the tolerance in two runtimes ---------------------

struct Measured {
  double odoru = 0, three = -1;  // max shell error, MMD units (three: -1 when it did not run)
};

// The frames at which `a` and `b` hold, for every bone of `model`, the same key (value bytes), or
// both none.
std::set<std::uint32_t> frames_keyed_alike(const rt::MmdSkeleton& model, const f::VmdMotion& a, const f::VmdMotion& b,
                                           std::size_t frames) {
  auto index = [&](const f::VmdMotion& m) {
    std::map<std::pair<std::string, std::uint32_t>, const f::BoneKey*> out;
    for (const auto& k : m.bones) out[{name_of(k), k.frame}] = &k;
    return out;
  };
  const auto ia = index(a), ib = index(b);
  std::set<std::string> bones;
  for (const rt::MmdBone& bone : model.bones) bones.insert(std::string(f::text::truncate_raw(bone.name_cp932, 15)));
  std::set<std::uint32_t> out;
  for (std::uint32_t fr = 0; fr < frames; ++fr) {
    bool alike = true;
    for (const std::string& n : bones) {
      const auto ka = ia.find({n, fr}), kb = ib.find({n, fr});
      if ((ka == ia.end()) != (kb == ib.end())) alike = false;
      else if (ka != ia.end() && (std::memcmp(ka->second->position.data(), kb->second->position.data(), 12) != 0 ||
                                  std::memcmp(ka->second->rotation.data(), kb->second->rotation.data(), 16) != 0))
        alike = false;
      if (!alike) break;
    }
    if (alike) out.insert(fr);
  }
  return out;
}

// The written file against the same conversion with --keys dense, both played with IK on.
Measured measure(const Dance& d, const std::string& mode, const std::vector<std::string>& options,
                 const std::string& model_file) {
  const Conversion dense = convert(d.file, mode + "-dense", with(options, {"--keys", "dense"}));
  const Conversion keys = convert(d.file, mode, options);
  EXPECT_EQ(dense.exit_code, 0) << dense.output;
  EXPECT_EQ(keys.exit_code, 0) << keys.output;
  Measured m;
  const rt::MmdSkeleton model = load(model_file);
  const std::size_t frames = f::last_frame(dense.vmd) + 1;
  const rt::ShellError e = rt::measure_shell_error(model, dense.vmd, keys.vmd, frames);
  m.odoru = e.max_error;
  if (!odoru::test::three::unavailable_here() && odoru::test::three::missing().empty()) {
    namespace three = odoru::test::three;
    std::optional<three::TempPmx> written;
    if (model_file.empty()) written.emplace(model, "vi-model");
    const fs::path model_path = model_file.empty() ? written->path : mmd(model_file);
    const three::TempVmd df(dense.vmd, "vi-dense"), kf(keys.vmd, "vi-keys");
    three::Play pd, pk;
    if (three::play(model_path, df.path, frames, pd) && three::play(model_path, kf.path, frames, pk)) {
      const three::Shell all = three::shell(model, pd, pk);
      // Frames where both files hold the same key, byte for byte, on every bone the model has
      // (frame 0 here): any runtime that plays a key's own values there plays the same pose from
      // both. three.js runs its Bézier solver even at a key and its CCD from the straight knee
      // of frame 0 is singular, so its difference there is its own; reported, not held to the
      // tolerance.
      const std::set<std::uint32_t> alike = frames_keyed_alike(model, dense.vmd, keys.vmd, frames);
      three::Play rd, rk;
      rd.indices = pd.indices;
      rk.indices = pk.indices;
      for (std::size_t fr = 0; fr < frames; ++fr) {
        if (alike.count(static_cast<std::uint32_t>(fr))) continue;
        rd.position.push_back(pd.position[fr]);
        rd.rotation.push_back(pd.rotation[fr]);
        rk.position.push_back(pk.position[fr]);
        rk.rotation.push_back(pk.rotation[fr]);
      }
      const three::Shell sh = three::shell(model, rd, rk);
      m.three = sh.max;
      std::printf("  three.js: max %.4f over every frame (at %s frame %zu); %.4f over the %zu frames not keyed alike "
                  "(%zu are), p99 %.4f\n",
                  all.max, all.bone >= 0 ? model.bones[static_cast<std::size_t>(all.bone)].name.c_str() : "-",
                  all.frame, sh.max, frames - alike.size(), alike.size(), sh.p99);
    } else
      ADD_FAILURE() << "three.js could not play " << d.file;
  }
  std::printf("  %s [%s]: %zu -> %zu bone keys (%.2fx), max error odoru %.4f, three.js %.4f (tolerance %.3f) at %s frame %u\n",
              d.file, mode.c_str(), d.bone_keys, keys.vmd.bones.size(),
              static_cast<double>(keys.vmd.bones.size()) / static_cast<double>(d.bone_keys), m.odoru, m.three,
              kTolerance, e.worst_bone_name.c_str(), e.worst_frame);
  return m;
}

// The IK links of `model` that `in` has no key for carry no key in `out`.
std::vector<std::string> keyed_unkeyed_links(const rt::MmdSkeleton& model, const f::VmdMotion& in,
                                             const f::VmdMotion& out) {
  std::vector<std::string> bad;
  for (const rt::MmdBone& ik : model.bones) {
    if (!ik.ik) continue;
    for (const rt::IkLink& l : ik.ik->links) {
      const std::string& name = model.bones[static_cast<std::size_t>(l.bone)].name;
      auto keyed = [&](const f::VmdMotion& m) {
        for (const auto& k : m.bones)
          if (f::text::name_matches(f::Bytes(k.name.data(), 15), name)) return true;
        return false;
      };
      if (!keyed(in) && keyed(out)) bad.push_back(name);
    }
  }
  return bad;
}

class Styled : public ::testing::TestWithParam<Dance> {};
TEST_P(Styled, AtMostOnePointThreeTimesTheKeysAndWithinTheToleranceInBothRuntimes) {
  ODORU_REAL_FILE(path, std::string("mmd/") + GetParam().file);
  const Measured m = measure(GetParam(), "happy", kHappy, "");
  const Conversion r = convert(GetParam().file, "happy", kHappy);
  EXPECT_LE(static_cast<double>(r.vmd.bones.size()), 1.3 * static_cast<double>(GetParam().bone_keys));
  // Nothing dropped without --model: every bone of the input is in the output (with the bones the
  // retarget keys on the built-in skeleton that the input had not keyed).
  const std::set<std::string> out_names = names(r.vmd);
  std::size_t missing = 0;
  for (const std::string& n : names(read(path))) missing += out_names.count(n) == 0;
  EXPECT_EQ(missing, 0u);
  EXPECT_GE(out_names.size(), GetParam().bones);
  EXPECT_LE(m.odoru, kTolerance);
  if (m.three >= 0) {
    EXPECT_LE(m.three, kTolerance * kThreeMaxMargin);
  }
  EXPECT_EQ(keyed_unkeyed_links(rt::default_skeleton(), read(path), r.vmd), std::vector<std::string>{});
}
INSTANTIATE_TEST_SUITE_P(EveryDance, Styled, ::testing::ValuesIn(kDances), dance_name);

class Sizing : public ::testing::TestWithParam<Dance> {};
TEST_P(Sizing, AtMostOnePointFiveTimesTheKeysNoKeyOnAnUnkeyedIkLink) {
  ODORU_REAL_FILE(path, std::string("mmd/") + GetParam().file);
  ODORU_REAL_FILE(miku, "mmd/MMD-Blender__blender_mmd_tools__hatsune_miku.pmx");
  const Measured m = measure(GetParam(), "sizing", sizing(), "MMD-Blender__blender_mmd_tools__hatsune_miku.pmx");
  const Conversion r = convert(GetParam().file, "sizing", sizing());
  EXPECT_LE(static_cast<double>(r.vmd.bones.size()), 1.5 * static_cast<double>(GetParam().bone_keys));
  EXPECT_LE(m.odoru, kTolerance);
  if (m.three >= 0) {
    EXPECT_LE(m.three, kTolerance * kThreeMaxMargin);
  }
  EXPECT_EQ(keyed_unkeyed_links(load("MMD-Blender__blender_mmd_tools__hatsune_miku.pmx"), read(path), r.vmd),
            std::vector<std::string>{});
}
INSTANTIATE_TEST_SUITE_P(EveryDance, Sizing, ::testing::ValuesIn(kDances), dance_name);

}  // namespace
