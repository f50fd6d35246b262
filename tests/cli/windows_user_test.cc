// What a Windows user meets, tested on both builds (the Windows one under Wine): every bad input
// gives its exact message in English and in Japanese and leaves no output file; a conversion
// killed in the middle of its write leaves the old output and no temporary file; the settings
// and where they came from; a batch drop's summary table. And, in the Linux build, a drop onto
// the Windows odoru.exe (Wine) exactly as Explorer makes it, against the Linux build's output.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "child_process.h"
#include "odoru_bin.h"
#include "formats/file_io.h"
#include "formats/vmd.h"
#include "test_data.h"

#ifndef _WIN32
#include <unistd.h>
#endif

namespace {

namespace fs = std::filesystem;
using odoru::test::u8;
using odoru::test::u8path;

using odoru::test::odoru_bin;

#ifdef _WIN32
// Wine fixes a process's UI language when Wine starts; the Windows build's tests choose it per
// run with ODORU_LANG (the Linux build's WindowsBuild test checks the UI language itself).
const odoru::test::Environment kEnglish{{"ODORU_LANG", "en"}};
const odoru::test::Environment kJapanese{{"ODORU_LANG", "ja"}};
#else
const odoru::test::Environment kEnglish{{"LC_ALL", "C"}};
const odoru::test::Environment kJapanese{{"LC_ALL", "ja_JP.UTF-8"}};
#endif
// For Wine started from Linux: English, and UTF-8 so that Wine reads the Japanese file names.
const odoru::test::Environment kEnglishUtf8{{"LC_ALL", "C.UTF-8"}};

// A fresh folder per test, with a Japanese name (users keep their dances in such folders).
fs::path temp_dir(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::temp_directory_path() /
                       ("odoru-user-" + std::to_string(odoru::test::process_id()) + "-" + info->name()) /
                       u8path("ダンス_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::set<fs::path> files_in(const fs::path& dir) {
  std::set<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) out.insert(e.path().filename());
  return out;
}

void write_bytes(const fs::path& p, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

std::vector<std::uint8_t> head(const fs::path& p, std::size_t n) {
  std::vector<std::uint8_t> b = odoru::test::slurp(p);
  b.resize(std::min(n, b.size()));
  return b;
}

// One bad input: what is run, the exit code, and the whole of what odoru says, in both languages.
struct BadCase {
  std::string name;
  std::vector<std::string> args;
  int exit_code;
  std::string english, japanese;
};

void expect_case(const fs::path& exe, const BadCase& c, const fs::path& dir) {
  SCOPED_TRACE(c.name);
  const std::set<fs::path> before = files_in(dir);
  for (const auto* lang : {&kEnglish, &kJapanese}) {
    const odoru::test::ProcessResult r = odoru::test::run_program(exe, c.args, *lang);
    EXPECT_EQ(r.exit_code, c.exit_code) << r.output;
    EXPECT_EQ(r.output, lang == &kEnglish ? c.english : c.japanese);
    EXPECT_EQ(files_in(dir), before) << "a failed conversion may leave no file behind";
  }
}

TEST(BadInput, EveryCaseSaysWhatInEnglishAndJapaneseAndWritesNothing) {
  const fs::path dir = temp_dir("bad");
  const fs::path samples = odoru::test::source_dir() / "samples";
  const fs::path bvh = dir / u8path("のっち.bvh");
  fs::copy_file(samples / "dance.bvh", bvh);
  const fs::path out = dir / u8path("出力.vmd");
  const std::string in_s = u8(bvh), out_s = u8(out);
  std::vector<BadCase> cases;

  const fs::path missing = dir / u8path("無い.bvh");
  cases.push_back({"missing file", {"convert", u8(missing), "-o", out_s}, 1,
                   "error: " + u8(missing) + ": open at byte 0: no such file\n",
                   "エラー: " + u8(missing) + ": ファイルがありません\n"});
  const fs::path folder = dir / u8path("フォルダー.bvh");
  fs::create_directory(folder);
  cases.push_back({"a folder", {"convert", u8(folder), "-o", out_s}, 1,
                   "error: " + u8(folder) + ": open at byte 0: is a folder, not a file\n",
                   "エラー: " + u8(folder) + ": フォルダーです。ファイルを指定してください\n"});
  // samples/dance.vmd cut at byte 100: the 50-byte header (30 signature + 20 model name), the
  // bone key count (136 keys of 111 bytes = 15096 bytes) at byte 50, and 46 bytes of keys.
  const fs::path cut_vmd = dir / u8path("切れた.vmd");
  write_bytes(cut_vmd, head(samples / "dance.vmd", 100));
  const std::string vmd_detail =
      "count 136 needs 15096 bytes but 46 are left: the count is damaged; this section and everything after it "
      "were dropped; converting the rest would lose part of the dance (odoru rewrite saves what reads)";
  cases.push_back({"truncated VMD", {"convert", u8(cut_vmd), "-o", out_s}, 1,
                   "error: " + u8(cut_vmd) + ": bone keys at byte 50: " + vmd_detail + "\n",
                   "エラー: " + u8(cut_vmd) + ": ファイルが途中で切れています（bone keys、50 バイト目: " + vmd_detail +
                       "）\n"});
  // samples/dance.bvh cut after its 200th line: "Frames: 161" on line 138, "Frame Time" on 139,
  // 61 frames of 72 values (23 joints: 6 root channels + 22 x 3) on lines 140-200, 4392 values.
  const fs::path cut_bvh = dir / u8path("切れた.bvh");
  {
    std::ifstream src(samples / "dance.bvh");
    std::ofstream dst(cut_bvh, std::ios::binary);
    std::string line;
    for (int i = 0; i < 200 && std::getline(src, line); ++i) dst << line << "\n";
  }
  const std::string bvh_detail =
      "Frames: 161 with 72 values per frame cannot fit: each value needs at least 2 bytes and only 15245 bytes "
      "follow (room for at most 105 frames); the data holds 4392 values";
  cases.push_back({"truncated BVH", {"convert", u8(cut_bvh), "-o", out_s}, 1,
                   "error: " + u8(cut_bvh) + ": MOTION at line 138 (byte 2551): " + bvh_detail + "\n",
                   "エラー: " + u8(cut_bvh) + ": ファイルが途中で切れています（MOTION、138 行目（2551 バイト目）: " +
                       bvh_detail + "）\n"});
  cases.push_back({"output is the input", {"convert", in_s, "-o", in_s}, 1,
                   "error: " + in_s + ": write at byte 0: the output is the input; odoru never overwrites an input\n",
                   "エラー: " + in_s + ": 出力先が入力ファイルと同じです。odoru は入力ファイルを書き換えません\n"});
  const fs::path taken = dir / u8path("既にある.vmd");
  std::ofstream(taken) << "keep";
  cases.push_back({"existing output without --force", {"convert", in_s, "-o", u8(taken)}, 1,
                   "error: " + u8(taken) + ": write at byte 0: output exists; pass --force to overwrite it\n",
                   "エラー: " + u8(taken) + ": 同じ名前のファイルが既にあります。上書きするには --force を付けてください\n"});
  cases.push_back({"bad option value", {"convert", in_s, "-o", out_s, "--tolerance", "-1"}, 2,
                   "error: --tolerance: Value -1 is not a positive number\nRun with --help for the options.\n",
                   "エラー: コマンドラインが正しくありません: --tolerance: Value -1 is not a positive number\n"
                   "--help でオプションの一覧を表示します。\n"});
  cases.push_back({"bad style", {"convert", in_s, "-o", out_s, "--style", "joyful"}, 1,
                   "error: " + in_s + ": options at byte 0: --style joyful: no such built-in style (flowing, happy, "
                   "lonely, none, sharp) and no such file\n",
                   "エラー: " + in_s + ": --style joyful: そのような組み込みスタイル（flowing, happy, lonely, none, sharp）も"
                   "ファイルもありません\n"});
  for (const BadCase& c : cases) expect_case(odoru_bin(), c, dir);
  EXPECT_EQ(odoru::test::slurp(taken), std::vector<std::uint8_t>({'k', 'e', 'e', 'p'}));
}

TEST(BadInput, CutModelAndBadSettingsFile) {
  ODORU_REAL_FILE(pmx, "mmd/miu200521358__mlib_go__sample_model.pmx");
  const fs::path dir = temp_dir("model");
  fs::copy_file(odoru::test::source_dir() / "samples" / "dance.bvh", dir / "dance.bvh");
  const fs::path cut_pmx = dir / u8path("モデル.pmx");
  // 20 bytes: "PMX " and the version (8), the global count and its 8 globals (17), then 3 bytes
  // where the model name's 4-byte length should be.
  write_bytes(cut_pmx, head(pmx, 20));
  const std::string out = u8(dir / "out.vmd");
  expect_case(odoru_bin(),
              {"truncated PMX", {"convert", u8(dir / "dance.bvh"), "-o", out, "--model", u8(cut_pmx)}, 1,
               "error: " + u8(cut_pmx) + ": model info at byte 17: model: the file ends where the name length should be\n",
               "エラー: " + u8(cut_pmx) + ": ファイルが途中で切れています（model info、17 バイト目: model: the file ends where "
               "the name length should be）\n"},
              dir);
  // odoru.toml beside the executable: a copy of it in a folder of the test's.
  const fs::path exe = dir / odoru_bin().filename();
  fs::copy_file(odoru_bin(), exe);
  const fs::path toml = dir / "odoru.toml";
  std::ofstream(toml) << "style = \"happy\"\nstrength = \"lots\"\n";
  expect_case(exe,
              {"bad odoru.toml", {u8(dir / "dance.bvh")}, 2,
               "error: " + u8(toml) + ": odoru.toml at line 2 (byte 0): \"strength\" must be a number from 0 to 3, or \"auto\"\n",
               "エラー: 設定ファイル " + u8(toml) + " の 2 行目: \"strength\" は0 から 3 の数、または \"auto\"で指定してください\n"},
              dir);
  std::ofstream(toml) << "lang = \"en\"\n";  // odoru.toml's lang wins over the system's
  const odoru::test::ProcessResult r = odoru::test::run_program(exe, {"convert", u8(dir / "none.bvh"), "-o", out}, kJapanese);
  EXPECT_EQ(r.output, "error: " + u8(dir / "none.bvh") + ": open at byte 0: no such file\n");
}

TEST(BadInput, AFileAnotherProgramHoldsOpen) {
#ifdef _WIN32
  // Windows: another program (MMD, an editor) has the file open without sharing.
  const fs::path dir = temp_dir("locked");
  const fs::path bvh = dir / u8path("使用中.bvh"), out = dir / "out.vmd";
  fs::copy_file(odoru::test::source_dir() / "samples" / "dance.bvh", bvh);
  HANDLE h = CreateFileW(bvh.c_str(), GENERIC_READ, 0, nullptr, OPEN_EXISTING, 0, nullptr);
  ASSERT_NE(h, INVALID_HANDLE_VALUE);
  expect_case(odoru_bin(),
              {"locked input", {"convert", u8(bvh), "-o", u8(out)}, 1,
               "error: " + u8(bvh) + ": open at byte 0: another program has the file open and locked\n",
               "エラー: " + u8(bvh) + ": ほかのプログラムがこのファイルを使用中で読めません。そちらで閉じてからやり直してください\n"},
              dir);
  CloseHandle(h);
  // The output open in another program: --force cannot replace it; the old file stays.
  std::ofstream(out) << "old";
  h = CreateFileW(out.c_str(), GENERIC_READ, FILE_SHARE_READ, nullptr, OPEN_EXISTING, 0, nullptr);
  ASSERT_NE(h, INVALID_HANDLE_VALUE);
  expect_case(odoru_bin(),
              {"locked output", {"convert", u8(bvh), "-o", u8(out), "--force"}, 1,
               "error: " + u8(out) + ": write at byte 0: another program has the output open; close it there and try again\n",
               "エラー: " + u8(out) + ": ほかのプログラムがこの出力ファイルを開いています。そちらで閉じてからやり直してください\n"},
              dir);
  CloseHandle(h);
  EXPECT_EQ(odoru::test::slurp(out), std::vector<std::uint8_t>({'o', 'l', 'd'}));
#else
  // Linux has no mandatory locks: a file open elsewhere reads as usual. The case that stands for
  // it is a file odoru may not read, which root can always read.
  if (geteuid() == 0) {
    std::printf("  (as root every file is readable: the unreadable-file case runs for other users, the locked one on Windows)\n");
    return;
  }
  const fs::path dir = temp_dir("unreadable");
  const fs::path bvh = dir / u8path("読めない.bvh");
  fs::copy_file(odoru::test::source_dir() / "samples" / "dance.bvh", bvh);
  fs::permissions(bvh, fs::perms::none);
  expect_case(odoru_bin(),
              {"unreadable", {"convert", u8(bvh), "-o", u8(dir / "out.vmd")}, 1,
               "error: " + u8(bvh) + ": open at byte 0: cannot open: Permission denied\n",
               "エラー: " + u8(bvh) + ": 開けません（cannot open: Permission denied）\n"},
              dir);
#endif
}

// A conversion killed while it writes (the task manager, a closed window, a power cut) leaves
// the old output as it was and no temporary file: the test hook stops odoru halfway through
// writing (formats/file_io.h), the test kills it with no chance to clean up.
TEST(NeverLosingAFile, KillDuringTheWriteLeavesTheOldOutputAndNoTemporaryFile) {
  const fs::path dir = temp_dir("kill");
  const fs::path bvh = dir / u8path("のっち.bvh"), out = dir / u8path("のっち.vmd");
  fs::copy_file(odoru::test::source_dir() / "samples" / "dance.bvh", bvh);
  std::ofstream(out) << "the old output";
  const fs::path marker = fs::temp_directory_path() / ("odoru-stall-" + std::to_string(odoru::test::process_id()));
  fs::remove(marker);
  {
    odoru::test::Child c(odoru_bin(), {"convert", u8(bvh), "-o", u8(out), "--force"},
                         {{"LC_ALL", "C"}, {odoru::formats::kStallWriteVariable, u8(marker)}});
    ASSERT_TRUE(odoru::test::wait_for_file(marker, 60)) << "odoru never reached its write";
    c.kill();
    c.wait();
  }
  fs::remove(marker);
  EXPECT_EQ(files_in(dir), (std::set<fs::path>{bvh.filename(), out.filename()}));
  std::ifstream in(out);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "the old output");
}

TEST(Settings, ConfigSaysWhereEachSettingComesFrom) {
  const fs::path dir = temp_dir("config");
  const fs::path exe_dir = dir / "exe", work = dir / u8path("作業");
  fs::create_directories(exe_dir);
  fs::create_directories(work);
  const fs::path exe = exe_dir / odoru_bin().filename();
  fs::copy_file(odoru_bin(), exe);
  std::ofstream(exe_dir / "odoru.toml") << "style = \"sharp\"\nstrength = 0.5\n";
  std::ofstream(work / "odoru.toml") << "strength = 2\nmodel = \"m.pmx\"\n";
  const odoru::test::ProcessResult r = odoru::test::run_program(exe, {"config", "--bpm", "120"}, kEnglish, work);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Each line: name, value, where from. The current folder's file is over the executable's, the
  // command line over both; a relative model is relative to its odoru.toml.
  const std::string exe_toml = u8(exe_dir / "odoru.toml"), work_toml = u8(work / "odoru.toml");
  const std::string expected =
      "Settings in effect (and where each comes from):\n"
      "  style      = \"sharp\"                  # odoru.toml beside the executable (" + exe_toml + ")\n"
      "  strength   = 2                        # odoru.toml in the current folder (" + work_toml + ")\n"
      "  part       = (unset)                  # default\n"
      "  bpm        = 120                      # command line\n"
      "  offset     = (unset)                  # default\n"
      "  keys       = \"beat\"                   # default\n"
      "  tolerance  = 0.035                    # default\n"
      "  ik         = true                     # default\n"
      "  model      = \"" + u8(work / "m.pmx") + "\" # odoru.toml in the current folder (" + work_toml + ")\n"
      "  lang       = \"en\"                     # the system's language\n"
      "  threads    = 0                        # default\n"
      "  preview    = false                    # default\n"
      "  song       = (unset)                  # default\n"
      "  feet       = \"plant\"                  # default\n"
      "  up         = \"auto\"                   # default\n";
  EXPECT_EQ(r.output, expected);
  // In Japanese.
  const odoru::test::ProcessResult ja = odoru::test::run_program(exe, {"config"}, kJapanese, work);
  EXPECT_NE(ja.output.find("有効な設定（とその出どころ）:"), std::string::npos) << ja.output;
  EXPECT_NE(ja.output.find("\"sharp\"                  # 実行ファイルの横の odoru.toml（" + exe_toml + "）"),
            std::string::npos) << ja.output;
  EXPECT_NE(ja.output.find("lang       = \"ja\"                     # システムの言語"), std::string::npos) << ja.output;
}

// Many files in one drop: each converted once, in any order of finishing, and one table at the
// end in the order they were dropped.
TEST(DropBatch, ManyFilesEndWithASummaryTable) {
  const fs::path dir = temp_dir("batch");
  const fs::path exe = dir / odoru_bin().filename();
  fs::copy_file(odoru_bin(), exe);
  std::ofstream(dir / "odoru.toml") << "style = \"none\"\n";
  std::vector<std::string> args;
  constexpr int kFiles = 12;
  for (int i = 0; i < kFiles; ++i) {
    const fs::path p = dir / u8path("踊り" + std::to_string(i) + ".bvh");
    fs::copy_file(odoru::test::source_dir() / "samples" / "dance.bvh", p);
    args.push_back(u8(p));
  }
  write_bytes(dir / "broken.bvh", {'H', 'I'});
  args.push_back(u8(dir / "broken.bvh"));
  const odoru::test::ProcessResult r = odoru::test::run_program(exe, args, kEnglish);
  EXPECT_EQ(r.exit_code, 1) << r.output;  // one file failed
  const std::string table = r.output.substr(r.output.find("\nfile "));
  // Column widths in terminal cells (a kanji or kana is two): file 10 ("踊り10.bvh"), result 6,
  // output 10, keys 4; two spaces between columns. dance.bvh on the default skeleton: 474 keys,
  // max error 0.0334 units (the key-reduction figures; 428 and 0.0341 before plant mode moved a
  // standing foot's still point along the foot by its ankle's and toe's speeds, 429 before the
  // key reduction counted a following child's subtree at 0.6 of its reach, 434 and 0.0346
  // before plant mode's standing rule, toe pivot and 0.1 s body low-pass, 451 and 0.0350 before
  // issue 11 first changed the planting, 452 before the reduction's compensation,
  // key_reduction.h step 2b).
  std::string expected = "\nfile        result  output      keys  error (units)\n";
  for (int i = 0; i < kFiles; ++i) {
    const std::string n = std::to_string(i), pad = i < 10 ? "   " : "  ";
    expected += "踊り" + n + ".bvh" + pad + "ok      踊り" + n + ".vmd" + pad + "474   0.0334\n";
  }
  expected += "broken.bvh  FAILED  -           -     -\n";
  expected += "12 of 13 conversions written, 1 failed\n";
  EXPECT_EQ(table, expected);
  for (int i = 0; i < kFiles; ++i) EXPECT_TRUE(fs::exists(dir / u8path("踊り" + std::to_string(i) + ".vmd")));
}

#ifndef _WIN32
// Progress on a terminal only: through `script` (util-linux) odoru's stderr is a terminal and
// shows "[bar] done/total file i/n NAME: stage" lines; into a pipe, not a carriage return.
TEST(DropBatch, ProgressOnATerminalOnly) {
  if (!fs::exists("/usr/bin/script")) ODORU_SKIP_OR_FAIL("/usr/bin/script (util-linux) is absent");
  const fs::path dir = temp_dir("progress");
  std::string cmd = "'" + u8(odoru_bin()) + "'";
  for (int i = 0; i < 2; ++i) {
    const fs::path p = dir / ("d" + std::to_string(i) + ".bvh");
    fs::copy_file(odoru::test::source_dir() / "samples" / "dance.bvh", p);
    cmd += " '" + u8(p) + "'";
  }
  const odoru::test::ProcessResult tty = odoru::test::run_program("/usr/bin/script", {"-qec", cmd, "/dev/null"}, kEnglish);
  EXPECT_EQ(tty.exit_code, 0) << tty.output;
  EXPECT_NE(tty.output.find("[....................] 0/4 file 1/4 d0.bvh: reading"), std::string::npos) << tty.output;
  EXPECT_NE(tty.output.find("d1.bvh: placing keys"), std::string::npos) << tty.output;
  for (const fs::path& f : files_in(dir))
    if (f.extension() == ".vmd") fs::remove(dir / f);
  const odoru::test::ProcessResult pipe = odoru::test::run_program(
      odoru_bin(), {u8(dir / "d0.bvh"), u8(dir / "d1.bvh")}, kEnglish);
  EXPECT_EQ(pipe.exit_code, 0) << pipe.output;
  EXPECT_EQ(pipe.output.find("[...."), std::string::npos) << pipe.output;
  EXPECT_NE(pipe.output.find("4 of 4 conversions written, 0 failed"), std::string::npos) << pipe.output;
}

// The Windows build, as a user meets it: Explorer runs odoru.exe with one argument per dropped
// file, a full Windows path (here Z:, Wine's drive for /). The VMD beside the dance must hold
// what the Linux build writes for the same input and settings.
// Wine, started from here: run again (3 times in all) only when Wine itself dropped the process
// as it started ("wine client error: ... recvmsg: Connection reset by peer", seen twice in about
// 800 Wine runs), never for anything odoru printed.
odoru::test::ProcessResult run_wine(const std::vector<std::string>& args, const odoru::test::Environment& env) {
  const fs::path wine = odoru::test::source_dir() / ".ci/wine-run";
  odoru::test::ProcessResult r;
  for (int attempt = 0; attempt < 3; ++attempt) {
    r = odoru::test::run_program(wine, args, env);
    if (r.output.find("wine client error") == std::string::npos) break;
  }
  return r;
}

std::string windows_path(const fs::path& p) {
  std::string s = "Z:" + u8(fs::absolute(p));
  for (char& c : s)
    if (c == '/') c = '\\';
  return s;
}

// Same keys: names, frames and interpolation bytes equal, values within `tolerance`; returns the
// largest value difference.
double expect_same_keys(const std::vector<std::uint8_t>& w, const std::vector<std::uint8_t>& l, double tolerance) {
  odoru::formats::Warnings warnings;
  auto wv = odoru::formats::read_vmd(w, warnings), lv = odoru::formats::read_vmd(l, warnings);
  EXPECT_TRUE(wv.ok() && lv.ok());
  if (!wv.ok() || !lv.ok()) return 1e300;
  EXPECT_EQ(wv.value().bones.size(), lv.value().bones.size());
  double largest = 0;
  for (std::size_t i = 0; i < std::min(lv.value().bones.size(), wv.value().bones.size()); ++i) {
    const auto &a = wv.value().bones[i], &b = lv.value().bones[i];
    EXPECT_EQ(a.name, b.name) << "key " << i;
    EXPECT_EQ(a.frame, b.frame) << "key " << i;
    EXPECT_EQ(a.interpolation.bytes, b.interpolation.bytes) << "key " << i;
    for (int k = 0; k < 3; ++k) largest = std::max(largest, static_cast<double>(std::abs(a.position[k] - b.position[k])));
    for (int k = 0; k < 4; ++k) largest = std::max(largest, static_cast<double>(std::abs(a.rotation[k] - b.rotation[k])));
  }
  EXPECT_LE(largest, tolerance);
  return largest;
}

// Every capture family of ../shared/data, plain and Happy, onto sample_model: convert on both builds.
TEST(WindowsBuild, EveryCaptureFamilyGivesTheSameKeysAsTheLinuxBuild) {
  const fs::path exe = odoru::test::source_dir() / "build-windows/cli/odoru.exe";
  if (!fs::exists(exe)) ODORU_SKIP_OR_FAIL("the Windows build " << exe.string() << " is absent (bash .ci/windows makes it)");
  ODORU_REAL_FILE(pmx, "mmd/miu200521358__mlib_go__sample_model.pmx");
  const fs::path dir = temp_dir("families");
  for (const char* take : {"perfume_A_test", "cmu_94_01_stefang", "bn1_walk_normal_001", "vicon_6ch_all_joints",
                           "xia_neutral_01_000"}) {
    ODORU_REAL_FILE(bvh, std::string("bvh/") + take + ".bvh");
    for (const char* style : {"none", "happy"}) {
      SCOPED_TRACE(std::string(take) + " " + style);
      const fs::path w = dir / (std::string("w_") + take + style + ".vmd"), l = dir / (std::string("l_") + take + style + ".vmd");
      const std::vector<std::string> args{"convert", u8(bvh), "--model", u8(pmx), "--style", style, "-q", "-o"};
      std::vector<std::string> wa{u8(exe)}, la = args;
      wa.insert(wa.end(), args.begin(), args.end());
      wa.push_back(windows_path(w));
      la.push_back(u8(l));
      ASSERT_EQ(run_wine(wa, kEnglishUtf8).exit_code, 0);
      ASSERT_EQ(odoru::test::run_program(odoru_bin(), la, kEnglish).exit_code, 0);
      const double d = expect_same_keys(odoru::test::slurp(w), odoru::test::slurp(l), 1e-4);
      std::printf("  %s %s: %zu bytes, largest value difference %.2g\n", take, style, odoru::test::slurp(l).size(), d);
    }
  }
}

TEST(WindowsBuild, DropFromExplorerWritesWhatTheLinuxBuildWrites) {
  const fs::path exe = odoru::test::source_dir() / "build-windows/cli/odoru.exe";
  if (!fs::exists(exe)) ODORU_SKIP_OR_FAIL("the Windows build " << exe.string() << " is absent (bash .ci/windows makes it)");
  ODORU_REAL_FILE(pmx, "mmd/miu200521358__mlib_go__sample_model.pmx");
  const fs::path dir = temp_dir("explorer") / u8path("ミク");
  fs::create_directories(dir);
  const fs::path bvh = dir / u8path("のっち.bvh"), model = dir / u8path("モデル.pmx");
  fs::copy_file(odoru::test::source_dir() / "samples" / "dance.bvh", bvh);
  fs::copy_file(pmx, model);
  fs::copy_file(exe, dir.parent_path() / "odoru.exe");
  auto drop = [&] {
    return run_wine({u8(dir.parent_path() / "odoru.exe"), windows_path(bvh), windows_path(model)}, kEnglishUtf8);
  };
  const odoru::test::ProcessResult first = drop();
  ASSERT_EQ(first.exit_code, 0) << first.output;
  // The Linux build, the same input and settings (a drop's: the plain conversion and Happy).
  const fs::path linux_dir = temp_dir("linux");
  for (const char* style : {"none", "happy"}) {
    const odoru::test::ProcessResult r = odoru::test::run_program(
        odoru_bin(), {"convert", u8(bvh), "-o", u8(linux_dir / (std::string(style) + ".vmd")), "--model", u8(model),
                      "--style", style},
        kEnglish);
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  for (const auto& [windows, linux] : {std::pair{u8path("のっち.vmd"), fs::path("none.vmd")},
                                        std::pair{u8path("のっち_happy.vmd"), fs::path("happy.vmd")}}) {
    SCOPED_TRACE(u8(windows));
    ASSERT_TRUE(fs::exists(dir / windows)) << first.output;
    const std::vector<std::uint8_t> w = odoru::test::slurp(dir / windows), l = odoru::test::slurp(linux_dir / linux);
    if (w == l) continue;  // byte-identical
    expect_same_keys(w, l, 1e-4);  // else the same keys, values within 1e-4
  }
  // The language is Windows' UI language: Japanese when Wine starts in a Japanese locale.
  const odoru::test::ProcessResult ja = run_wine(
      {u8(dir.parent_path() / "odoru.exe"), "convert", windows_path(dir / u8path("無い.bvh")), "-o",
       windows_path(dir / "x.vmd")},
      {{"LC_ALL", "ja_JP.UTF-8"}});
  EXPECT_EQ(ja.exit_code, 1);
  EXPECT_EQ(ja.output, "エラー: " + windows_path(dir / u8path("無い.bvh")) + ": ファイルがありません\n");
  // A second drop: new names, the first outputs untouched.
  const std::vector<std::uint8_t> plain = odoru::test::slurp(dir / u8path("のっち.vmd"));
  const odoru::test::ProcessResult second = drop();
  ASSERT_EQ(second.exit_code, 0) << second.output;
  EXPECT_TRUE(fs::exists(dir / u8path("のっち (2).vmd")));
  EXPECT_TRUE(fs::exists(dir / u8path("のっち_happy (2).vmd")));
  EXPECT_EQ(odoru::test::slurp(dir / u8path("のっち.vmd")), plain);
  EXPECT_EQ(odoru::test::slurp(dir / u8path("のっち (2).vmd")), plain);
}
#endif

}  // namespace
