// Issue 12's acceptance, the way a user meets it: files converted by odoru's convert (the
// library call the executable makes), the written VMDs read back and played by odoru's MMD
// runtime (VmdPlayer + MmdEvaluator, IK on), and measured:
//  - Perfume A without a song: the tempo is unclear, so the keys are placed freely;
//  - Perfume A --style happy --bpm 128, and samples/natural.bvh (made at 120 BPM) --style happy
//    --song (a drum track made here on the sample's beats): DTW of the output against the plain
//    conversion (both played); "in sync" = frames the path maps to themselves (within half a
//    frame); the longest stretch between two such frames must be at most one bar;
//  - natural.bvh with its song: >= 90 % of keys on quarter beats, and the song's offset found on
//    the sample's beat (frames 0, 15, 30, ...) within a frame;
//  - a damaged song: a clear error, nothing written.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

#include "cli/analyze.h"
#include "cli/convert.h"
#include "cli/drop.h"
#include "cli/settings.h"
#include "cli/messages.h"
#include "expressive/dtw.h"
#include "formats/file_io.h"
#include "formats/song.h"
#include "formats/vmd.h"
#include "retarget/mmd_eval.h"
#include "retarget/mmd_skeleton.h"
#include "test_data.h"

namespace odoru::cli {
namespace {

namespace fs = std::filesystem;
namespace rt = odoru::retarget;
namespace f = odoru::formats;

fs::path work_dir() {
  const fs::path d = fs::temp_directory_path() / "odoru_song_accept";
  fs::create_directories(d);
  return d;
}

void write_bytes(const fs::path& p, const std::vector<std::uint8_t>& b) {
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

// The timing, not the knees: the world positions of the bones above the legs relative to the
// 上半身 bone (the knee filter and the feet change the legs and the centre's height; the timing
// warp moves every bone), per frame of a VMD played on the default skeleton.
Eigen::MatrixXd played(const fs::path& vmd_file, std::size_t frames) {
  const rt::MmdSkeleton& model = rt::default_skeleton();
  f::Warnings w;
  auto vmd = f::read_vmd(odoru::test::slurp(vmd_file), w);
  EXPECT_TRUE(vmd.ok());
  const rt::VmdPlayer player(vmd.value(), model);
  const rt::MmdEvaluator eval(model);
  std::vector<rt::BonePose> local;
  std::vector<std::uint8_t> ik;
  rt::WorldPose pose;
  int upper = -1;
  for (std::size_t b = 0; b < model.bones.size(); ++b)
    if (model.bones[b].name == "上半身") upper = static_cast<int>(b);
  EXPECT_GE(upper, 0);
  std::vector<std::size_t> above;  // 上半身 and its descendants
  for (std::size_t b = 0; b < model.bones.size(); ++b)
    for (int p = static_cast<int>(b); p >= 0; p = model.bones[static_cast<std::size_t>(p)].parent)
      if (p == upper) {
        above.push_back(b);
        break;
      }
  Eigen::MatrixXd m(static_cast<long>(frames), static_cast<long>(3 * above.size()));
  for (std::size_t fr = 0; fr < frames; ++fr) {
    player.sample(static_cast<double>(fr), local, ik);
    eval.evaluate(local, ik, pose);
    const rt::Vec3 origin = pose.position[static_cast<std::size_t>(upper)];
    for (std::size_t k = 0; k < above.size(); ++k)
      m.row(static_cast<long>(fr)).segment<3>(static_cast<long>(3 * k)) = (pose.position[above[k]] - origin).transpose();
  }
  return m;
}

// Longest stretch (seconds at 30 fps) between frames in sync: DTW of the output against the
// input (both played), a frame in sync when the path maps it to itself within half a frame.
struct Sync {
  double longest_seconds = 0;
  int in_sync = 0, frames = 0;
  int from = 0, to = 0;  // the longest stretch
};
// Where the dance holds still, every alignment costs the same and the path may wander: a frame
// also counts in sync when the output there is as close (within 2 %, or 1e-4 units) to the input
// at the same frame as to the input frame the path pairs it with.
Sync measure_sync(const Eigen::MatrixXd& input, const Eigen::MatrixXd& output) {
  const expressive::DtwResult d = expressive::dtw(input, output, {.band = 30});
  const std::vector<double> warp = expressive::measured_warp(d.path, static_cast<int>(input.rows()));
  Sync s;
  s.frames = static_cast<int>(warp.size());
  int last = 0;
  for (int i = 0; i < s.frames; ++i) {
    const double w = warp[static_cast<std::size_t>(i)];
    const auto paired = static_cast<long>(std::lround(w));
    const double own = (output.row(i) - input.row(i)).norm(), theirs = (output.row(paired) - input.row(i)).norm();
    const bool same = own <= 1.02 * theirs + 1e-4;
    if (std::abs(w - i) > 0.5 && !same && i + 1 < s.frames) continue;
    ++s.in_sync;
    if ((i - last) / 30.0 > s.longest_seconds) {
      s.longest_seconds = (i - last) / 30.0;
      s.from = last;
      s.to = i;
    }
    last = i;
  }
  return s;
}

ConvertOutcome convert(const fs::path& in, const fs::path& out, ConvertOptions o) {
  o.force = true;
  o.report = fs::path(out).replace_extension(".json");
  const ConvertOutcome r = convert_one(in, out, o);
  EXPECT_EQ(r.status, 0) << r.err_text;
  return r;
}

std::size_t frames_of(const fs::path& report) { return read_json(report)["frames"].get<std::size_t>(); }

TEST(song_accept_test, perfume_without_a_song_places_keys_freely) {
  ODORU_REAL_FILE(in, "bvh/perfume_A_test.bvh");
  set_lang(Lang::kEn);
  const fs::path out = work_dir() / "perfume_free.vmd";
  const ConvertOutcome r = convert(in, out, {});
  const nlohmann::json j = read_json(fs::path(out).replace_extension(".json"));
  std::printf("  %s", r.out_text.c_str());
  EXPECT_NE(r.out_text.find("tempo unclear: pass --bpm or --song"), std::string::npos);
  EXPECT_EQ(j["bpm_source"], "none");
  EXPECT_EQ(j["on_quarter_beat"].get<double>(), 0.0);
  // The same line in Japanese (the catalogue's pair, with the figures this conversion printed).
  set_lang(Lang::kJa);
  EXPECT_EQ(tr(msg::kTempoUnclear, 1.0, 0.5, 1.0, 1.0, 0.15).rfind("テンポが不明です: --bpm か --song を指定してください", 0), 0u);
  set_lang(Lang::kEn);
}

TEST(song_accept_test, perfume_happy_at_128_bpm_back_in_sync_every_bar) {
  ODORU_REAL_FILE(in, "bvh/perfume_A_test.bvh");
  const fs::path plain = work_dir() / "perfume_plain.vmd", happy = work_dir() / "perfume_happy.vmd";
  ConvertOptions p;
  p.dense_keys = true;
  convert(in, plain, p);
  ConvertOptions h;
  h.style = "happy";
  h.bpm = 128;
  convert(in, happy, h);
  const std::size_t frames = frames_of(fs::path(plain).replace_extension(".json"));
  const Sync s = measure_sync(played(plain, frames), played(happy, frames));
  std::printf("  Perfume A happy --bpm 128: %d of %d frames in sync; longest stretch out of sync %.3f s "
              "(frames %d..%d; one bar = 1.875 s)\n", s.in_sync, s.frames, s.longest_seconds, s.from, s.to);
  EXPECT_LE(s.longest_seconds, 1.875);
}

// A drum track (kick, snare, hats on eighths) whose beats fall on the sample's beats: the sample's
// beat k is at k / 2 s of the motion, the song starts 0.5 s before the motion.
fs::path natural_song() {
  constexpr int kRate = 22050;
  std::vector<float> s(static_cast<std::size_t>(11 * kRate), 0.0f);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 1);
  auto hit = [&](double t, double gain, bool low) {
    const auto i0 = static_cast<long>(std::lround(t * kRate));
    for (long i = 0; i < kRate / 8 && i0 + i < static_cast<long>(s.size()); ++i) {
      const double u = static_cast<double>(i) / kRate;
      // Kick: 60 Hz with the beater's click (the first 5 ms broadband); hats: noise.
      const double v = low ? std::sin(2 * 3.14159265358979 * 60 * u) + (u < 0.005 ? noise(rng) : 0.0) : 0.5 * noise(rng);
      s[static_cast<std::size_t>(i0 + i)] += static_cast<float>(gain * std::exp(-u / (low ? 0.04 : 0.015)) * v);
    }
  };
  for (int k = 0; k < 21; ++k) {
    const double t = 0.5 * k;
    hit(t, 0.5, true);
    if (k % 2 == 1) hit(t, 0.4, false);  // the snare on 2 and 4
    hit(t + 0.25, 0.12, false);
  }
  const fs::path p = work_dir() / "natural_song.wav";
  write_bytes(p, f::write_wav16(s, kRate));
  return p;
}

TEST(song_accept_test, synthetic_dance_on_its_song) {
  const fs::path in = odoru::test::source_dir() / "samples" / "natural.bvh";
  const fs::path song = natural_song();
  const fs::path keyed = work_dir() / "natural_song.vmd", plain = work_dir() / "natural_plain.vmd",
                 happy = work_dir() / "natural_happy.vmd";
  ConvertOptions o;
  o.song = song;
  const ConvertOutcome r = convert(in, keyed, o);
  std::printf("  %s", r.out_text.c_str());
  const nlohmann::json j = read_json(fs::path(keyed).replace_extension(".json"));
  EXPECT_EQ(j["bpm_source"], "song");
  EXPECT_NEAR(j["bpm"].get<double>(), 120, 0.5);
  // The song's beats on the motion's clock: (t_song - offset) * 30 must land on 0, 15, 30, ...
  const double offset_frames = j["song_offset_seconds"].get<double>() * 30;
  const double phase = std::remainder(offset_frames, 15.0);
  std::printf("  natural.bvh: song offset %.3f s found (%.2f frames from the sample's beat); %.1f %% of keys on "
              "quarter beats, error max %.4f, p99 %.4f units\n",
              j["song_offset_seconds"].get<double>(), phase, 100 * j["on_quarter_beat"].get<double>(),
              j["max_error_units"].get<double>(), j["p99_error_units"].get<double>());
  EXPECT_LE(std::abs(phase), 1.0);
  EXPECT_GE(j["on_quarter_beat"].get<double>(), 0.90);
  EXPECT_LE(j["max_error_units"].get<double>(), j["tolerance_units"].get<double>() * 1.0001);
  EXPECT_LE(j["p99_error_units"].get<double>(), 0.03);

  ConvertOptions p;
  p.dense_keys = true;
  convert(in, plain, p);
  ConvertOptions h;
  h.style = "happy";
  h.song = song;
  convert(in, happy, h);
  const std::size_t frames = frames_of(fs::path(plain).replace_extension(".json"));
  const Sync s = measure_sync(played(plain, frames), played(happy, frames));
  std::printf("  natural.bvh happy --song: %d of %d frames in sync; longest stretch %.3f s (one bar = 2 s)\n", s.in_sync,
              s.frames, s.longest_seconds);
  EXPECT_LE(s.longest_seconds, 2.0);
}

TEST(song_accept_test, a_bad_song_writes_nothing) {
  const fs::path in = odoru::test::source_dir() / "samples" / "natural.bvh";
  const fs::path bad = work_dir() / "bad.wav", out = work_dir() / "bad_song.vmd";
  std::vector<std::uint8_t> junk = {'R', 'I', 'F', 'F', 9, 9, 9, 9, 'W', 'A', 'V', 'E', 'j', 'u', 'n', 'k'};
  write_bytes(bad, junk);
  fs::remove(out);
  ConvertOptions o;
  o.song = bad;
  set_lang(Lang::kEn);
  const ConvertOutcome r = convert_one(in, out, o);
  std::printf("  %s", r.err_text.c_str());
  EXPECT_EQ(r.status, 1);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_NE(r.err_text.find("bad.wav"), std::string::npos);
}

// A drop pairs the song beside the dance (natural.wav next to natural.bvh): the drop's VMD is
// byte for byte the one convert --style happy --song writes, and differs from the one without.
TEST(song_accept_test, a_drop_pairs_the_song_beside_the_dance) {
  const fs::path dir = work_dir() / "drop";
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::copy_file(odoru::test::source_dir() / "samples" / "natural.bvh", dir / "natural.bvh");
  fs::copy_file(natural_song(), dir / "natural.wav");
  fs::path failed;
  auto settings = load_settings(dir / "none.toml", dir / "none.toml", "happy", failed);
  ASSERT_TRUE(settings.ok());
  settings.value().convert.quiet = true;
  ASSERT_EQ(drop_files({dir / "natural.bvh"}, settings.value()), 0);
  ASSERT_TRUE(fs::exists(dir / "natural_happy.vmd"));
  ConvertOptions with, without;
  with.style = without.style = "happy";
  with.song = dir / "natural.wav";
  convert(dir / "natural.bvh", dir / "with.vmd", with);
  convert(dir / "natural.bvh", dir / "without.vmd", without);
  const auto dropped = odoru::test::slurp(dir / "natural_happy.vmd");
  EXPECT_EQ(dropped, odoru::test::slurp(dir / "with.vmd"));
  EXPECT_NE(dropped, odoru::test::slurp(dir / "without.vmd"));
  // The same song as FLAC beside the dance (a user's lossless copy): paired the same way, and
  // since FLAC keeps the WAV's 16-bit samples, the same VMD.
  auto wav = f::read_song(odoru::test::slurp(dir / "natural.wav"));
  ASSERT_TRUE(wav.ok());
  auto flac = f::write_song(wav.value().samples, static_cast<int>(wav.value().sample_rate), f::SongEncoding::kFlac16);
  ASSERT_TRUE(flac.ok());
  fs::remove(dir / "natural.wav");
  fs::remove(dir / "natural_happy.vmd");
  fs::remove(dir / "natural.vmd");
  write_bytes(dir / "natural.flac", flac.value());
  ASSERT_EQ(drop_files({dir / "natural.bvh"}, settings.value()), 0);
  EXPECT_EQ(odoru::test::slurp(dir / "natural_happy.vmd"), dropped);
}

// analyze --svg --song: the song's panel with one beat line per beat of the song inside the take
// (natural.bvh: 8 s, beats every 0.5 s from 0: 17, the last at the last frame).
TEST(song_accept_test, analyze_svg_draws_the_song) {
  AnalyzeOptions o;
  o.song = natural_song();
  o.svg = work_dir() / "natural.svg";
  o.force = true;
  ASSERT_EQ(analyze_file(odoru::test::source_dir() / "samples" / "natural.bvh", o), 0);
  const auto bytes = odoru::test::slurp(o.svg);
  const std::string svg(bytes.begin(), bytes.end());
  EXPECT_NE(svg.find("Song: waveform"), std::string::npos);
  std::size_t beats = 0;
  // Beat lines are 0.6 px wide, bar lines 1.6 (the legend's sample line is 2).
  for (const char* line : {"stroke=\"#2a2\" stroke-width=\"0.6\"", "stroke=\"#2a2\" stroke-width=\"1.6\""})
    for (std::size_t at = 0; (at = svg.find(line, at)) != std::string::npos; ++at) ++beats;
  EXPECT_NE(svg.find("<polygon fill=\"#bbb\""), std::string::npos);  // the waveform envelope
  std::printf("  analyze --svg --song: %zu beat lines\n", beats);
  EXPECT_GE(beats, 16u);
  EXPECT_LE(beats, 17u);
}

}  // namespace
}  // namespace odoru::cli
