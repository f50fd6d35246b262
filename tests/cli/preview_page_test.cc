// odoru preview's page as bytes (both builds; the browser tests are preview_browser_test):
// a drop with `preview = true` writes <stem>_preview.html whose VMDs are the drop's own outputs,
// in the odoru.toml's language; a model's textures are found beside it (sub-folder, '\', any
// ASCII case) and inlined byte for byte, a missing one is named in a warning and drawn grey;
// the default skeleton's mesh is a PMX that odoru's own reader takes, with the skeleton's bones;
// the embedded three.js is Debian's files byte for byte; the Windows build writes the same page.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "child_process.h"
#include "odoru_bin.h"
#include "page_data.h"
#include "formats/pmx.h"
#include "formats/song.h"
#include "formats/vmd.h"
#include "retarget/mmd_skeleton.h"
#include "test_data.h"

namespace {
namespace fs = std::filesystem;
namespace f = odoru::formats;
using json = nlohmann::json;
using odoru::test::u8;
using odoru::test::u8path;

using odoru::test::odoru_bin;

const odoru::test::Environment kEnglish = {{"LC_ALL", "C.UTF-8"}, {"ODORU_LANG", "en"}};

fs::path temp_dir(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("odoru-preview-page-" + tag + "-" + std::to_string(odoru::test::process_id()));
  std::error_code ec;
  fs::remove_all(d, ec);
  fs::create_directories(d);
  return d;
}

std::string text_of(const fs::path& p) {
  const auto b = odoru::test::slurp(p);
  return {b.begin(), b.end()};
}

using odoru::test::unbase64;

json page_data(const std::string& page) {
  const std::string open = "<script id=\"odoru-data\" type=\"application/json\">";
  const std::size_t a = page.find(open), b = page.find("</script>", a);
  EXPECT_NE(a, std::string::npos);
  std::string text = page.substr(a + open.size(), b - a - open.size());
  for (std::size_t p; (p = text.find("<\\/")) != std::string::npos;) text.replace(p, 3, "</");
  return json::parse(text);
}

// A drop onto a BVH with preview = true (and lang = "ja"): the page beside the two VMDs plays
// exactly those VMDs, and speaks Japanese.
TEST(PreviewPage, DropWithPreviewTrueWritesThePageOfItsOwnOutputs) {
  ODORU_REAL_FILE(bvh, "bvh/bn1_walk_normal_001.bvh");
  const fs::path dir = temp_dir("drop");
  const fs::path in = dir / u8path("歩く.bvh");
  fs::copy_file(bvh, in);
  fs::permissions(in, fs::perms::owner_write, fs::perm_options::add);  // the shared files are read-only
  std::ofstream(dir / "odoru.toml") << "preview = true\nstyle = \"happy\"\nlang = \"ja\"\nthreads = 1\n";
  const auto r = odoru::test::run_program(odoru_bin(), {u8(in)}, {{"LC_ALL", "C.UTF-8"}}, dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path page = dir / u8path("歩く_preview.html");
  ASSERT_TRUE(fs::exists(page)) << r.output;
  const std::string html = text_of(page);
  const json d = page_data(html);
  EXPECT_EQ(unbase64(d["before"].get<std::string>()), odoru::test::slurp(dir / u8path("歩く.vmd")));
  EXPECT_EQ(unbase64(d["after"].get<std::string>()), odoru::test::slurp(dir / u8path("歩く_happy.vmd")));
  EXPECT_NE(html.find("<html lang=\"ja\">"), std::string::npos);
  EXPECT_EQ(d["text"]["title"], "odoru プレビュー");
  EXPECT_EQ(d["input"], "歩く.bvh");
  EXPECT_EQ(d["style"], "happy");
  fs::remove_all(dir);
}

// sample_model.pmx names "tex\_12.png" and "tex\_12_Toon.bmp": the first is put beside a copy
// of the model as Tex/_12.PNG (other case, sub-folder) and must come out byte for byte; the
// second is absent: a warning naming it, and the grey texture in its place.
TEST(PreviewPage, TexturesBesideTheModelAreInlinedAndAMissingOneIsNamedAndGrey) {
  ODORU_REAL_FILE(bvh, "bvh/bn1_walk_normal_001.bvh");
  ODORU_REAL_FILE(pmx, "mmd/miu200521358__mlib_go__sample_model.pmx");
  const fs::path dir = temp_dir("textures");
  fs::copy_file(pmx, dir / "model.pmx");
  fs::permissions(dir / "model.pmx", fs::perms::owner_write, fs::perm_options::add);  // read-only, as shared
  fs::create_directories(dir / "Tex");
  const std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n', 1, 2, 3, 4, 5};
  std::ofstream(dir / "Tex" / "_12.PNG", std::ios::binary).write(reinterpret_cast<const char*>(png.data()), png.size());
  const auto r = odoru::test::run_program(
      odoru_bin(), {"preview", u8(bvh), "--model", u8(dir / "model.pmx"), "-o", u8(dir / "p.html"), "--style", "none"}, kEnglish);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("warning: texture tex\\_12_Toon.bmp is not beside the model"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("tex\\_12.png is not"), std::string::npos) << r.output;
  const json d = page_data(text_of(dir / "p.html"));
  const std::string inlined = d["textures"]["tex/_12.png"].get<std::string>();
  const std::string prefix = "data:image/png;base64,";
  ASSERT_EQ(inlined.substr(0, prefix.size()), prefix);
  EXPECT_EQ(unbase64(inlined.substr(prefix.size())), png);
  EXPECT_EQ(d["textures"]["tex/_12_toon.bmp"], d["grey_png"]);
  // Every other texture of the model is absent too: each is listed and named in a warning.
  const auto missing = d["missing"].get<std::vector<std::string>>();
  EXPECT_NE(std::find(missing.begin(), missing.end(), "tex\\_12_Toon.bmp"), missing.end());
  EXPECT_EQ(std::find(missing.begin(), missing.end(), "tex\\_12.png"), missing.end());
  for (const std::string& m : missing) EXPECT_NE(r.output.find("warning: texture " + m + " is not beside"), std::string::npos) << m;
  // The grey: a 1x1 PNG whose one pixel is (128, 128, 128): IHDR 1 x 1, 8-bit RGB.
  const auto grey = unbase64(d["grey_png"].get<std::string>().substr(prefix.size()));
  ASSERT_GT(grey.size(), 24u);
  EXPECT_EQ(grey[19], 1);
  EXPECT_EQ(grey[23], 1);
  fs::remove_all(dir);
}

// No model: the page's model is a PMX odoru's own reader takes, with the default skeleton's
// bones (names, parents, rest positions) and a diamond of 24 vertices per drawn bone.
TEST(PreviewPage, DefaultSkeletonGetsAMeshOfItsBones) {
  ODORU_REAL_FILE(bvh, "bvh/xia_neutral_01_000.bvh");
  const fs::path dir = temp_dir("default");
  const auto r = odoru::test::run_program(odoru_bin(), {"preview", u8(bvh), "-o", u8(dir / "p.html")}, kEnglish);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json d = page_data(text_of(dir / "p.html"));
  EXPECT_EQ(d["model_ext"], "pmx");
  const auto bytes = unbase64(d["model"].get<std::string>());
  f::Warnings w;
  auto pmx = f::read_pmx(bytes, w);
  ASSERT_TRUE(pmx.ok()) << pmx.error().what;
  EXPECT_TRUE(w.empty());
  EXPECT_EQ(pmx.value().globals.encoding, f::PmxEncoding::kUtf16le);  // UTF-16LE: three.js's mmdparser reads no other
  const auto& s = odoru::retarget::default_skeleton();
  ASSERT_EQ(pmx.value().bones.size(), s.bones.size());
  std::size_t ik = 0;
  for (std::size_t i = 0; i < s.bones.size(); ++i) {
    EXPECT_EQ(pmx.value().bones[i].name, s.bones[i].name);
    EXPECT_EQ(pmx.value().bones[i].parent, s.bones[i].parent);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(pmx.value().bones[i].position[k], s.bones[i].position[k], 1e-5);
    ik += s.bones[i].ik.has_value();
  }
  EXPECT_EQ(ik, 4u);  // 足ＩＫ and つま先ＩＫ, both sides
  EXPECT_GT(pmx.value().vertices.size(), 0u);
  EXPECT_EQ(pmx.value().vertices.size() % 24, 0u);
  EXPECT_EQ(pmx.value().indices.size(), pmx.value().vertices.size());
  fs::remove_all(dir);
}

// --song: linked from the page by a relative, percent-encoded UTF-8 path (the audio is not
// copied into the page); a missing song is refused before anything is written.
// A click track at 120 BPM (a click every 0.5 s for 9 s, 22.05 kHz): its beats 15 frames apart.
std::vector<std::uint8_t> click_track_120() {
  constexpr int kRate = 22050;
  std::vector<float> s(static_cast<std::size_t>(9 * kRate), 0.0f);
  for (int k = 0; k < 18; ++k)
    for (int i = 0; i < kRate / 8; ++i) {
      const double u = static_cast<double>(i) / kRate;
      s[static_cast<std::size_t>(k * kRate / 2 + i)] +=
          static_cast<float>(0.5 * std::exp(-u / 0.04) * (std::sin(2 * 3.14159265358979 * 60 * u) + (i % 7 < 3 ? 0.3 : -0.3) * (u < 0.005)));
    }
  return f::write_wav16(s, kRate);
}

// The song is linked (not inlined), by a path relative to the page, and drawn under the W curve:
// the strip's beats are the song's (120 BPM: 15 frames apart), with its waveform and energy one
// value per frame; a song that is not audio is an error naming the song, and nothing is written.
TEST(PreviewPage, SongIsLinkedByRelativePathAndItsBeatsAreDrawn) {
  const fs::path bvh = odoru::test::source_dir() / "samples" / "natural.bvh";
  const fs::path dir = temp_dir("song");
  fs::create_directories(dir / u8path("曲 1"));
  const std::vector<std::uint8_t> audio = click_track_120();
  std::ofstream(dir / u8path("曲 1") / "a.wav", std::ios::binary)
      .write(reinterpret_cast<const char*>(audio.data()), static_cast<std::streamsize>(audio.size()));
  fs::create_directories(dir / "pages");
  const auto r = odoru::test::run_program(
      odoru_bin(), {"preview", u8(bvh), "-o", u8(dir / "pages" / "p.html"), "--song", u8(dir / u8path("曲 1") / "a.wav")}, kEnglish);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string page = text_of(dir / "pages" / "p.html");
  const json d = page_data(page);
  EXPECT_EQ(d["song"], "../%E6%9B%B2%201/a.wav");  // 曲 = E6 9B B2 in UTF-8, space = %20
  // The audio's bytes are not in the page (its 1000 bytes from the middle of the file).
  EXPECT_EQ(page.find(std::string(audio.begin() + 100000, audio.begin() + 101000)), std::string::npos);
  EXPECT_EQ(d["bpm_source"], "from the song's beats");
  EXPECT_NEAR(d["bpm"].get<double>(), 120, 0.5);
  const auto beats = d["beats"].get<std::vector<double>>();
  ASSERT_GE(beats.size(), 10u);
  for (std::size_t k = 1; k < beats.size(); ++k) EXPECT_NEAR(beats[k] - beats[k - 1], 15, 1) << k;
  const auto bars = d["bars"].get<std::vector<double>>();
  ASSERT_GE(bars.size(), 3u);
  EXPECT_NEAR(bars[1] - bars[0], 60, 2);  // 4 beats a bar
  const auto frames = d["frames"].get<std::size_t>();
  const auto peak = d["song_wave"]["peak"].get<std::vector<double>>();
  const auto energy = d["song_wave"]["energy_db"].get<std::vector<double>>();
  ASSERT_EQ(peak.size(), frames);
  ASSERT_EQ(energy.size(), frames);
  // The clicks reach 0.5 x (1 + 0.3) = 0.65 of full scale in the file (0.59 in the hops the page
  // gets), and the song is loud somewhere.
  EXPECT_GT(*std::max_element(peak.begin(), peak.end()), 0.4);
  EXPECT_GT(*std::max_element(energy.begin(), energy.end()), -30);
  std::printf("  preview --song: %.2f BPM from the song, %zu beats (first %.2f, %.2f), %zu bars, peak max %.3f\n",
              d["bpm"].get<double>(), beats.size(), beats[0], beats[1], bars.size(),
              *std::max_element(peak.begin(), peak.end()));

  const std::string fake(200000, 'x');  // stands for a song that is not audio
  std::ofstream(dir / "fake.ogg", std::ios::binary) << fake;
  const auto bad = odoru::test::run_program(
      odoru_bin(), {"preview", u8(bvh), "-o", u8(dir / "b.html"), "--song", u8(dir / "fake.ogg")}, kEnglish);
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.output.find("fake.ogg: audio"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(dir / "b.html"));
  const auto missing = odoru::test::run_program(
      odoru_bin(), {"preview", u8(bvh), "-o", u8(dir / "q.html"), "--song", u8(dir / "none.ogg")}, kEnglish);
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.output.find("no such file"), std::string::npos) << missing.output;
  EXPECT_FALSE(fs::exists(dir / "q.html"));
  fs::remove_all(dir);
}

#ifndef _WIN32
// Debian's three.js files are in the page byte for byte, each in its own <script>.
TEST(PreviewPage, EmbedsDebiansThreeJsFilesUnchanged) {
  const fs::path three = "/usr/share/javascript/three";
  if (!fs::exists(three / "three.min.js")) ODORU_SKIP_OR_FAIL("Debian's libjs-three is not installed (.ci/deps)");
  ODORU_REAL_FILE(bvh, "bvh/xia_neutral_01_000.bvh");
  const fs::path dir = temp_dir("three");
  ASSERT_EQ(odoru::test::run_program(odoru_bin(), {"preview", u8(bvh), "-o", u8(dir / "p.html")}, kEnglish).exit_code, 0);
  const std::string page = text_of(dir / "p.html");
  for (const char* file : {"three.min.js", "examples/js/libs/mmdparser.module.js", "examples/js/loaders/TGALoader.js",
                           "examples/js/loaders/MMDLoader.js", "examples/js/animation/CCDIKSolver.js",
                           "examples/js/animation/MMDAnimationHelper.js", "examples/js/controls/OrbitControls.js"}) {
    const std::string js = text_of(three / file);
    ASSERT_GT(js.size(), 1000u);
    EXPECT_NE(page.find("<script>/* " + std::string(file) + " */\n" + js + "\n</script>"), std::string::npos) << file;
  }
  fs::remove_all(dir);
}

// The Windows odoru.exe (under Wine) writes the page the Linux build writes: every byte but the
// two VMDs, whose keys agree as the convert comparison's do (WindowsBuild tests in
// windows_user_test: same names, frames and curves, values within 1e-4).
TEST(WindowsBuild, PreviewPageIsTheLinuxBuildsPage) {
  const fs::path exe = odoru::test::source_dir() / "build-windows/cli/odoru.exe";
  if (!fs::exists(exe)) ODORU_SKIP_OR_FAIL("the Windows build " << exe.string() << " is absent (bash .ci/windows makes it)");
  ODORU_REAL_FILE(bvh, "bvh/bn1_walk_normal_001.bvh");
  ODORU_REAL_FILE(pmx, "mmd/MMD-Blender__blender_mmd_tools__hatsune_miku.pmx");
  const fs::path dir = temp_dir("wine");
  auto windows_path = [](const fs::path& p) {
    std::string s = "Z:" + u8(fs::absolute(p));
    for (char& c : s)
      if (c == '/') c = '\\';
    return s;
  };
  const std::vector<std::string> args{"preview", "--style", "happy"};
  std::vector<std::string> wa{u8(exe)}, la = args;
  wa.insert(wa.end(), args.begin(), args.end());
  wa.insert(wa.end(), {windows_path(bvh), "--model", windows_path(pmx), "-o", windows_path(dir / "w.html")});
  la.insert(la.end(), {u8(bvh), "--model", u8(pmx), "-o", u8(dir / "l.html")});
  odoru::test::ProcessResult w;
  for (int attempt = 0; attempt < 3; ++attempt) {  // Wine dropping a process as it starts: again
    w = odoru::test::run_program(odoru::test::source_dir() / ".ci/wine-run", wa, kEnglish);
    if (w.output.find("wine client error") == std::string::npos) break;
  }
  ASSERT_EQ(w.exit_code, 0) << w.output;
  ASSERT_EQ(odoru::test::run_program(odoru_bin(), la, kEnglish).exit_code, 0);
  const std::string wp = text_of(dir / "w.html"), lp = text_of(dir / "l.html");
  json wd = page_data(wp), ld = page_data(lp);
  for (const char* vmd : {"before", "after"}) {
    f::Warnings warnings;
    auto a = f::read_vmd(unbase64(wd[vmd].get<std::string>()), warnings), b = f::read_vmd(unbase64(ld[vmd].get<std::string>()), warnings);
    ASSERT_TRUE(a.ok() && b.ok());
    ASSERT_EQ(a.value().bones.size(), b.value().bones.size());
    double largest = 0;
    for (std::size_t i = 0; i < a.value().bones.size(); ++i) {
      EXPECT_EQ(a.value().bones[i].name, b.value().bones[i].name);
      EXPECT_EQ(a.value().bones[i].frame, b.value().bones[i].frame);
      for (int k = 0; k < 4; ++k)
        largest = std::max(largest, static_cast<double>(std::abs(a.value().bones[i].rotation[k] - b.value().bones[i].rotation[k])));
    }
    EXPECT_LE(largest, 1e-4) << vmd;
    wd[vmd] = ld[vmd] = "";
  }
  // The rest of the data: the same, numbers (tempo, beats, Weight Effort: each build's libm)
  // within 1e-9 relative.
  std::function<bool(const json&, const json&)> same = [&](const json& a, const json& b) {
    if (a.is_number() && b.is_number())
      return std::abs(a.get<double>() - b.get<double>()) <= 1e-9 * std::max(1.0, std::abs(b.get<double>()));
    if (a.is_array() && b.is_array()) {
      if (a.size() != b.size()) return false;
      for (std::size_t i = 0; i < a.size(); ++i)
        if (!same(a[i], b[i])) return false;
      return true;
    }
    return a == b;
  };
  for (const auto& [key, value] : ld.items()) EXPECT_TRUE(wd.contains(key) && same(wd[key], value)) << "data \"" << key << "\" differs";
  EXPECT_EQ(wd.size(), ld.size());
  // Outside the data (the page, its words, three.js): identical bytes.
  auto outside = [](const std::string& p) {
    const std::size_t a = p.find("<script id=\"odoru-data\""), b = p.find("</script>", a);
    return p.substr(0, a) + p.substr(b);
  };
  EXPECT_TRUE(outside(wp) == outside(lp)) << "the pages differ outside their data";
  std::printf("Windows and Linux pages: %zu and %zu bytes\n", wp.size(), lp.size());
  fs::remove_all(dir);
}
#endif

}  // namespace
