// odoru preview's page in a real browser: Debian's chromium, headless, WebGL through SwiftShader,
// from file:// with every host name resolving to nothing (the network off). One page load per
// case (chromium under SwiftShader takes seconds to start): the page's test hook
// (#test=frames:0,100,500;shot:100, see cli/preview_page.h) writes the bones' world positions
// at those frames into the DOM, which chromium dumps, and chromium's own screenshot of frame 100
// is decoded here. Checked against things the page does not compute:
//  - the bones' positions against odoru's MMD evaluator (retarget/mmd_eval) playing the same VMD
//    bytes (taken out of the page) on the same model bytes, IK on: a second, independent MMD
//    runtime (three.js r111's MMDAnimationHelper with CCDIKSolver) in a real browser;
//  - the screenshot's pixels: each view (left: before, right: after) must hold the model, counted
//    as pixels unlike the page's flat background colour. The PNG is decoded here (zlib), not by
//    the page, so it is what the browser actually put on the screen;
//  - the URLs the page requested (performance's resource entries: a failed http(s) request is
//    listed too) and any texture it asked for that was not inlined, with nothing beside the page.
// Linux build only: chromium is a Linux program; the Windows build writes the same page bytes
// (preview_page_test compares them under Wine).
#include <gtest/gtest.h>
#include <zlib.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "child_process.h"
#include "odoru_bin.h"
#include "page_data.h"
#include "formats/pmd.h"
#include "formats/pmx.h"
#include "formats/vmd.h"
#include "retarget/mmd_eval.h"
#include "test_data.h"

namespace {
namespace fs = std::filesystem;
namespace f = odoru::formats;
namespace rt = odoru::retarget;
using json = nlohmann::json;

using odoru::test::odoru_bin;

fs::path chromium() {
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(p)) return p;
  return {};
}

using odoru::test::unbase64;

std::string unescape_html(std::string s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.compare(i, 5, "&amp;") == 0) out += '&', i += 4;
    else if (s.compare(i, 4, "&lt;") == 0) out += '<', i += 3;
    else if (s.compare(i, 4, "&gt;") == 0) out += '>', i += 3;
    else if (s.compare(i, 6, "&nbsp;") == 0) out += ' ', i += 5;
    else out += s[i];
  }
  return out;
}

// The text between `open` (its end) and the next `close`.
std::string between(const std::string& s, const std::string& open, const std::string& close) {
  const std::size_t a = s.find(open);
  if (a == std::string::npos) return {};
  const std::size_t b = s.find(close, a + open.size());
  return b == std::string::npos ? std::string() : s.substr(a + open.size(), b - a - open.size());
}

// A non-interlaced 8-bit RGB or RGBA PNG (what chromium's --screenshot writes), as RGB rows.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  const std::uint8_t* at(int x, int y) const { return &rgb[(static_cast<std::size_t>(y) * width + x) * 3]; }
};
Image decode_png(const std::vector<std::uint8_t>& b) {
  Image img;
  auto be32 = [&](std::size_t p) { return (std::uint32_t{b[p]} << 24) | (b[p + 1] << 16) | (b[p + 2] << 8) | b[p + 3]; };
  if (b.size() < 33 || b[1] != 'P' || b[2] != 'N' || b[3] != 'G') return img;
  const int w = static_cast<int>(be32(16)), h = static_cast<int>(be32(20)), depth = b[24], type = b[25];
  if (depth != 8 || (type != 2 && type != 6) || b[28] != 0) return img;
  const int channels = type == 2 ? 3 : 4;
  std::vector<std::uint8_t> z;
  for (std::size_t p = 8; p + 12 <= b.size();) {
    const std::uint32_t n = be32(p);
    if (p + 12 + n > b.size()) return img;
    if (std::memcmp(&b[p + 4], "IDAT", 4) == 0) z.insert(z.end(), b.begin() + p + 8, b.begin() + p + 8 + n);
    p += 12 + n;
  }
  const std::size_t stride = static_cast<std::size_t>(w) * channels;
  std::vector<std::uint8_t> raw((stride + 1) * h);
  uLongf raw_size = raw.size();
  if (uncompress(raw.data(), &raw_size, z.data(), z.size()) != Z_OK || raw_size != raw.size()) return img;
  std::vector<std::uint8_t> prev(stride, 0), cur(stride);
  img.rgb.resize(static_cast<std::size_t>(w) * h * 3);
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* line = &raw[y * (stride + 1)];
    for (std::size_t i = 0; i < stride; ++i) {
      const int a = i >= static_cast<std::size_t>(channels) ? cur[i - channels] : 0, up = prev[i];
      const int c = i >= static_cast<std::size_t>(channels) ? prev[i - channels] : 0;
      int pred = 0;
      switch (line[0]) {
        case 1: pred = a; break;
        case 2: pred = up; break;
        case 3: pred = (a + up) / 2; break;
        case 4: {
          const int p = a + up - c, pa = std::abs(p - a), pb = std::abs(p - up), pc = std::abs(p - c);
          pred = pa <= pb && pa <= pc ? a : pb <= pc ? up : c;
          break;
        }
        default: break;
      }
      cur[i] = static_cast<std::uint8_t>(line[1 + i] + pred);
    }
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < 3; ++k) img.rgb[(static_cast<std::size_t>(y) * w + x) * 3 + k] = cur[x * channels + k];
    std::swap(prev, cur);
  }
  img.width = w;
  img.height = h;
  return img;
}

struct BrowserRun {
  std::string page;  // the HTML odoru wrote
  json hook;         // the page's test report
  Image shot;
  double wall_seconds = 0;
  std::string log;
};

// Writes the page for `in` on `model` (empty: the default skeleton) alone in a fresh folder and
// opens it once in headless chromium at 1280x720.
BrowserRun open_in_chromium(const fs::path& in, const fs::path& model, const std::string& style, const std::string& tag) {
  BrowserRun r;
  const fs::path dir = fs::temp_directory_path() / ("odoru-preview-browser-" + tag + "-" + std::to_string(odoru::test::process_id()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path page = dir / "preview.html";
  std::vector<std::string> args = {"preview", odoru::test::u8(in), "-o", odoru::test::u8(page), "--style", style};
  if (!model.empty()) args.insert(args.end(), {"--model", odoru::test::u8(model)});
  const auto written = odoru::test::run_program(odoru_bin(), args, {{"LC_ALL", "C"}, {"ODORU_LANG", "en"}});
  r.log = written.output;
  if (written.exit_code != 0) return r;
  std::ifstream pf(page, std::ios::binary);
  r.page.assign(std::istreambuf_iterator<char>(pf), std::istreambuf_iterator<char>());
  const fs::path shot = dir / "shot.png", dom = dir / "dom.html", err = dir / "chromium.log";
  const std::string cmd = "exec timeout 150 " + chromium().string() +
                          " --headless=new --no-sandbox --use-gl=angle --use-angle=swiftshader --enable-unsafe-swiftshader"
                          " '--host-resolver-rules=MAP * ~NOTFOUND' --no-first-run --disable-extensions"
                          " --user-data-dir=" + (dir / "profile").string() +
                          " --virtual-time-budget=1000 --window-size=1280,720 --screenshot=" + shot.string() +
                          " --dump-dom 'file://" + page.string() + "#test=frames:0,100,500;shot:100' > " + dom.string() +
                          " 2> " + err.string();
  const auto t0 = std::chrono::steady_clock::now();
  const auto ran = odoru::test::run_program("/bin/sh", {"-c", cmd});
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.log += "chromium exit " + std::to_string(ran.exit_code);
  std::ifstream df(dom, std::ios::binary);
  const std::string dumped((std::istreambuf_iterator<char>(df)), std::istreambuf_iterator<char>());
  const std::string report = unescape_html(between(dumped, "<pre id=\"odoru-test\" hidden=\"\">", "</pre>"));
  if (!report.empty()) r.hook = json::parse(report, nullptr, false);
  r.shot = decode_png(odoru::test::slurp(shot));
  fs::remove_all(dir);
  return r;
}

// The page's data (<script id="odoru-data">): the model and the two VMDs it plays.
json page_data(const std::string& page) {
  std::string text = between(page, "<script id=\"odoru-data\" type=\"application/json\">", "</script>");
  for (std::size_t p; (p = text.find("<\\/")) != std::string::npos;) text.replace(p, 3, "</");
  return json::parse(text);
}

rt::MmdSkeleton skeleton_of(const std::vector<std::uint8_t>& model) {
  f::Warnings w;
  if (f::looks_like_pmd(model)) return rt::skeleton_from_pmd(f::read_pmd(model, w).value());
  return rt::skeleton_from_pmx(f::read_pmx(model, w).value());
}

// Largest distance (MMD units) between the browser's and odoru's world position of the bones
// named, over frames 0, 100, 500 and both views; `worst` names where.
double compare_bones(const BrowserRun& r, const std::vector<std::string>& names, std::string& worst, int& compared) {
  const json data = page_data(r.page);
  const std::vector<std::uint8_t> model = unbase64(data["model"].get<std::string>());
  const rt::MmdSkeleton skeleton = skeleton_of(model);
  const rt::MmdEvaluator evaluator(skeleton);
  const std::vector<std::string> browser_names = r.hook["bones"].get<std::vector<std::string>>();
  double max_d = 0;
  compared = 0;
  for (int view = 0; view < 2; ++view) {
    f::Warnings w;
    const auto vmd = f::read_vmd(unbase64(data[view == 0 ? "before" : "after"].get<std::string>()), w);
    EXPECT_TRUE(vmd.ok());
    const rt::VmdPlayer player(vmd.value(), skeleton);
    for (int frame : {0, 100, 500}) {
      std::vector<rt::BonePose> local;
      std::vector<std::uint8_t> ik_on;
      player.sample(frame, local, ik_on);
      rt::WorldPose pose;
      evaluator.evaluate(local, ik_on, pose);
      const json& at = r.hook["frames"][std::to_string(frame)][view];
      for (const std::string& name : names) {
        const int mine = skeleton.find(name);
        const auto it = std::find(browser_names.begin(), browser_names.end(), name);
        if (mine < 0 || it == browser_names.end()) continue;
        const json& p = at[it - browser_names.begin()];
        // three.js's space is MMD's with z negated (MMDLoader turns it right-handed).
        const rt::Vec3 theirs(p[0].get<double>(), p[1].get<double>(), -p[2].get<double>());
        const double d = (theirs - pose.position[mine]).norm();
        ++compared;
        if (d > 0.01 && std::getenv("ODORU_PREVIEW_DEBUG"))
          std::printf("%s frame %d view %d: browser %.3f %.3f %.3f odoru %.3f %.3f %.3f\n", name.c_str(), frame, view, theirs.x(),
                      theirs.y(), theirs.z(), pose.position[mine].x(), pose.position[mine].y(), pose.position[mine].z());
        if (d > max_d) {
          max_d = d;
          worst = name + " frame " + std::to_string(frame) + (view == 0 ? " before" : " after");
        }
      }
    }
  }
  return max_d;
}

// Pixels of each view unlike the flat background (sum of |channel difference| over 48: the
// antialiased edge of the floor grid is hidden in test mode, so what remains is the model).
std::array<long, 2> model_pixels(const BrowserRun& r) {
  std::array<long, 2> count{0, 0};
  const std::uint32_t bg = r.hook["background"].get<std::uint32_t>();
  const int bgc[3] = {static_cast<int>(bg >> 16 & 255), static_cast<int>(bg >> 8 & 255), static_cast<int>(bg & 255)};
  for (int v = 0; v < 2; ++v) {
    const json& rect = r.hook["views"][v];
    const int x0 = static_cast<int>(rect[0].get<double>()), y0 = static_cast<int>(rect[1].get<double>());
    const int x1 = x0 + static_cast<int>(rect[2].get<double>()), y1 = y0 + static_cast<int>(rect[3].get<double>());
    // 40 px in from each edge: the view's label sits in its top-left corner.
    for (int y = y0 + 40; y < std::min(y1, r.shot.height) - 4; ++y)
      for (int x = x0 + 4; x < std::min(x1, r.shot.width) - 4; ++x) {
        const std::uint8_t* p = r.shot.at(x, y);
        if (std::abs(p[0] - bgc[0]) + std::abs(p[1] - bgc[1]) + std::abs(p[2] - bgc[2]) > 48) ++count[v];
      }
  }
  return count;
}

const std::vector<std::string> kMainBones = {"センター", "上半身", "首", "頭", "下半身", "左肩", "右肩", "左腕", "右腕",
                                             "左ひじ", "右ひじ", "左手首", "右手首", "左足", "右足", "左ひざ", "右ひざ",
                                             "左足首", "右足首", "左つま先", "右つま先"};

void check_page(const BrowserRun& r, double tolerance, long min_pixels) {
  ASSERT_FALSE(r.page.empty()) << r.log;
  ASSERT_TRUE(r.hook.is_object()) << "no test report in the DOM; " << r.log;
  ASSERT_TRUE(r.hook["errors"].empty()) << r.hook["errors"].dump();
  ASSERT_TRUE(r.hook.contains("frames")) << r.hook.dump();
  // No URL outside the page: failed http(s) requests appear in the resource entries too.
  for (const auto& url : r.hook["resources"]) {
    const std::string u = url.get<std::string>();
    EXPECT_TRUE(u.starts_with("data:") || u.starts_with("blob:")) << "the page requested " << u;
  }
  EXPECT_TRUE(r.hook["not_inlined"].empty()) << r.hook["not_inlined"].dump();

  std::string worst;
  int compared = 0;
  const double d = compare_bones(r, kMainBones, worst, compared);
  EXPECT_GE(compared, 2 * 3 * 15);
  EXPECT_LE(d, tolerance) << "worst: " << worst;

  ASSERT_EQ(r.shot.width, 1280);
  const std::array<long, 2> px = model_pixels(r);
  // The model fills a good part of each view (a 1.6 m figure seen whole, ~60 % of the height).
  EXPECT_GT(px[0], min_pixels);
  EXPECT_GT(px[1], min_pixels);
  std::printf("bones: %d positions, largest difference %.5f units (%s); model pixels before %ld, after %ld; "
              "first frame %.0f ms after navigation; chromium %.1f s; page %zu bytes\n",
              compared, d, worst.c_str(), px[0], px[1], r.hook.value("first_frame_ms", -1.0), r.wall_seconds, r.page.size());
}

const char* missing_prerequisite() {
  if (chromium().empty()) return "chromium is not installed (.ci/deps installs Debian's chromium)";
  return nullptr;
}

// Perfume A (BVH, Xsens-style names) on MMD's Miku (PMX 2.0), happy: the closing note's page.
TEST(PreviewBrowser, PerfumeOnMikuHappyMatchesOdorusEvaluator) {
  if (const char* why = missing_prerequisite()) ODORU_SKIP_OR_FAIL(why);
  ODORU_REAL_FILE(bvh, "bvh/perfume_A_test.bvh");
  ODORU_REAL_FILE(pmx, "mmd/MMD-Blender__blender_mmd_tools__hatsune_miku.pmx");
  const BrowserRun r = open_in_chromium(bvh, pmx, "happy", "miku");
  check_page(r, 0.01, 20000);
}

// CMU 94_01 (cgspeed names, 120 fps, 30 s: frame 500 is inside it) on odoru's default
// skeleton (a mesh of its bones, thinner than a model: fewer pixels), style sharp.
TEST(PreviewBrowser, CmuOnDefaultSkeletonMatchesOdorusEvaluator) {
  if (const char* why = missing_prerequisite()) ODORU_SKIP_OR_FAIL(why);
  ODORU_REAL_FILE(bvh, "bvh/cmu_94_01_stefang.bvh");
  const BrowserRun r = open_in_chromium(bvh, {}, "sharp", "default");
  check_page(r, 0.01, 1500);
}

}  // namespace
