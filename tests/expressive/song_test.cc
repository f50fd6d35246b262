// Issue 12: the song. Synthetic songs made here (clicks and drums at known beat times: a steady
// tempo, a tempo change, a swing, a quiet verse and a loud chorus), written as WAV bytes (a click
// song also as FLAC, Ogg Vorbis, Ogg Opus and, in the Linux build, MP3) and read back through
// libsndfile as a user's file would be; their beats and tempos against the times they were made
// with; what each build reads; a synthetic dance made on those beats with a known offset,
// recovered; segments cut at a bar; --strength auto's mapping; the reader on bad bytes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "expressive/song_beats.h"
#include "expressive/style.h"
#include "expressive/weight_effort.h"
#include "formats/song.h"
#include "takes.h"

namespace odoru::expressive {
namespace {

namespace r = odoru::retarget;
constexpr double kPi = 3.14159265358979323846;
constexpr int kRate = 22050;

// Beat times (s): `bpm` from `start`, then `bpm2` from beat `change` on (0: no change).
std::vector<double> beat_times(double bpm, double seconds, double start, double bpm2 = 0, int change = 0) {
  std::vector<double> t;
  double at = start;
  for (int k = 0; at < seconds - 0.05; ++k) {
    t.push_back(at);
    at += 60 / (change > 0 && k >= change ? bpm2 : bpm);
  }
  return t;
}

// A drum hit at `t`: a decaying tone (kick: 60 Hz, snare/click: noise + 1.8 kHz), `gain` full scale,
// into samples at `rate` Hz.
void hit(std::vector<float>& s, double t, double gain, bool low, std::mt19937& rng, int rate) {
  std::normal_distribution<double> noise(0, 1);
  const auto i0 = static_cast<long>(std::lround(t * rate));
  for (long i = 0; i < rate / 8; ++i) {
    const long at = i0 + i;
    if (at < 0 || at >= static_cast<long>(s.size())) break;
    const double u = static_cast<double>(i) / rate;
    const double env = std::exp(-u / (low ? 0.04 : 0.015));
    const double v = low ? std::sin(2 * kPi * 60 * u) : 0.5 * noise(rng) + 0.5 * std::sin(2 * kPi * 1800 * u);
    s[static_cast<std::size_t>(at)] += static_cast<float>(gain * env * v);
  }
}

enum class Groove { kClick, kDrums, kSwing };

// The samples of a song on `beats` at `rate` Hz: clicks on every beat, or drums (kick 1 and 3,
// snare 2 and 4, a softer hat on every eighth; swung: the off-beat hat at 2/3 of the beat).
// Quiet noise under it all.
std::vector<float> song_samples(const std::vector<double>& beats, double seconds, Groove g, double gain = 0.5,
                                double loud_from = 1e9, double loud_gain = 0.5, int rate = kRate) {
  std::vector<float> s(static_cast<std::size_t>(seconds * rate), 0.0f);
  std::mt19937 rng(7);
  std::normal_distribution<double> floor_noise(0, 0.003);
  for (float& v : s) v = static_cast<float>(floor_noise(rng));
  for (std::size_t k = 0; k < beats.size(); ++k) {
    const double a = beats[k] >= loud_from ? loud_gain : gain;
    const double next = k + 1 < beats.size() ? beats[k + 1] : beats[k] + (beats[k] - beats[k - 1]);
    if (g == Groove::kClick) {
      hit(s, beats[k], a, false, rng, rate);
      continue;
    }
    hit(s, beats[k], a, k % 2 == 0, rng, rate);
    hit(s, beats[k], 0.25 * a, false, rng, rate);
    const double off = g == Groove::kSwing ? 2.0 / 3 : 0.5;
    hit(s, beats[k] + off * (next - beats[k]), 0.25 * a, false, rng, rate);
  }
  return s;
}

// The song on `beats` (song_samples) through the WAV writer and libsndfile, as a user's file.
formats::Song make_song(const std::vector<double>& beats, double seconds, Groove g, double gain = 0.5,
                        double loud_from = 1e9, double loud_gain = 0.5) {
  const std::vector<float> s = song_samples(beats, seconds, g, gain, loud_from, loud_gain);
  const std::vector<std::uint8_t> wav = formats::write_wav16(s, kRate);
  auto song = formats::read_song(wav);
  EXPECT_TRUE(song.ok()) << (song.ok() ? "" : song.error().what);
  return song.ok() ? song.value() : formats::Song{};
}

// Worst |detected - true| over the true beats from 1 s in to 1 s before the end, and the count
// of detected beats there that are on no true beat (within 60 ms).
struct BeatCheck {
  double worst = 0;
  int extra = 0, missed = 0;
};
BeatCheck check_beats(const std::vector<double>& truth, const std::vector<double>& got, double seconds) {
  BeatCheck c;
  auto nearest = [](const std::vector<double>& v, double t) {
    double best = 1e9;
    for (double x : v) best = std::min(best, std::abs(x - t));
    return best;
  };
  for (double t : truth) {
    if (t < 1 || t > seconds - 1) continue;
    const double d = nearest(got, t);
    if (d > 0.06) ++c.missed;
    else c.worst = std::max(c.worst, d);
  }
  for (double t : got)
    if (t >= 1 && t <= seconds - 1 && nearest(truth, t) > 0.06) ++c.extra;
  return c;
}

std::string fmt_bpm(double bpm) {
  char b[32];
  std::snprintf(b, sizeof b, " %.2f", bpm);
  return b;
}

struct Case {
  const char* name;
  std::vector<double> beats;
  double seconds;
  Groove groove;
  std::vector<double> bpms;  // expected sections' tempos
};

std::vector<Case> cases() {
  return {
      {"click 128 BPM", beat_times(128, 24, 0.40), 24, Groove::kClick, {128}},
      {"drums 96 BPM", beat_times(96, 24, 0.25), 24, Groove::kDrums, {96}},
      {"drums 120 -> 100 BPM", beat_times(120, 30, 0.30, 100, 28), 30, Groove::kDrums, {120, 100}},
      {"swing 110 BPM", beat_times(110, 24, 0.50), 24, Groove::kSwing, {110}},
      // Fast songs, as many of MMD's are. Before: the 185 and 200 BPM clicks read at half (92.5,
      // 100: the prior halves what the comb cannot tell from its half), the 170 BPM drums at 2/3
      // (113.33: hats on the eighths).
      {"click 185 BPM", beat_times(185, 24, 0.30), 24, Groove::kClick, {185}},
      {"click 200 BPM", beat_times(200, 24, 0.30), 24, Groove::kClick, {200}},
      {"drums 170 BPM", beat_times(170, 24, 0.30), 24, Groove::kDrums, {170}},
  };
}

TEST(song_test, synthetic_songs_beats_and_tempo) {
  for (const Case& c : cases()) {
    const formats::Song song = make_song(c.beats, c.seconds, c.groove);
    const SongAnalysis a = analyze_song(song);
    const BeatCheck bc = check_beats(c.beats, a.beats, c.seconds);
    std::string tempos;
    for (const auto& s : a.sections) tempos += " " + std::to_string(s.bpm) + " (" + std::to_string(s.beats) + " beats)";
    std::printf("  %-22s %zu beats found (%zu made), worst %.1f ms, missed %d, extra %d, confidence %.2f; sections:%s\n",
                c.name, a.beats.size(), c.beats.size(), 1000 * bc.worst, bc.missed, bc.extra, a.confidence, tempos.c_str());
    EXPECT_LE(bc.worst, 0.020) << c.name;
    EXPECT_EQ(bc.missed, 0) << c.name;
    EXPECT_EQ(bc.extra, 0) << c.name;
    ASSERT_EQ(a.sections.size(), c.bpms.size()) << c.name;
    for (std::size_t i = 0; i < c.bpms.size(); ++i) EXPECT_NEAR(a.sections[i].bpm, c.bpms[i], 0.5) << c.name;
  }
}

// One song of a case, read from a file of `bytes` bytes: its beats and tempos against the case's.
void expect_beats(const Case& c, const char* format, const formats::Song& song, std::size_t bytes) {
  const SongAnalysis a = analyze_song(song);
  const BeatCheck bc = check_beats(c.beats, a.beats, c.seconds);
  std::string tempos;
  for (const auto& sec : a.sections) tempos += fmt_bpm(sec.bpm);
  std::printf("  %-22s %-10s %7zu bytes: %zu beats found (%zu made), worst %.1f ms, missed %d, extra %d; sections:%s\n",
              c.name, format, bytes, a.beats.size(), c.beats.size(), 1000 * bc.worst, bc.missed, bc.extra, tempos.c_str());
  EXPECT_LE(bc.worst, 0.020);
  EXPECT_EQ(bc.missed, 0);
  EXPECT_EQ(bc.extra, 0);
  ASSERT_EQ(a.sections.size(), c.bpms.size());
  for (std::size_t i = 0; i < c.bpms.size(); ++i) EXPECT_NEAR(a.sections[i].bpm, c.bpms[i], 0.5);
}

// The formats a user's song comes in besides WAV: FLAC, Ogg Vorbis, Ogg Opus and, in the Linux
// build, MP3 (Debian's libsndfile has mpg123 and lame; the Windows build's has not), encoded by
// libsndfile from the samples of the 128 BPM click song above and read back through
// read_song as a user's file is: the beats and tempo it was made on, within the WAV cases'
// bounds (20 ms, 0.5 BPM). Each build must read each of them: the Windows build reads them
// through the codecs .ci/windows-audio builds, and one missing fails here, it does not skip.
// 24 kHz, a rate Opus takes (8, 12, 16, 24, 48 kHz); the same samples in WAV are the reference
// row. FLAC is lossless: its samples are the ones odoru's own WAV writer gives, within one 16-bit
// step.
TEST(song_test, flac_ogg_opus_mp3_songs_beats_and_tempo) {
  constexpr int kCodecRate = 24000;
  struct Encoding {
    const char* name;
    formats::SongEncoding encoding;
  };
  std::vector<Encoding> encodings = {{"FLAC", formats::SongEncoding::kFlac16},
                                     {"Ogg Vorbis", formats::SongEncoding::kOggVorbis},
                                     {"Ogg Opus", formats::SongEncoding::kOggOpus}};
#ifndef _WIN32
  encodings.push_back({"MP3", formats::SongEncoding::kMp3});
#endif
  const Case c = cases()[0];  // 128 BPM clicks, 24 s
  const std::vector<float> samples = song_samples(c.beats, c.seconds, c.groove, 0.5, 1e9, 0.5, kCodecRate);
  const std::vector<std::uint8_t> wav_bytes = formats::write_wav16(samples, kCodecRate);
  const auto wav = formats::read_song(wav_bytes);
  ASSERT_TRUE(wav.ok());
  expect_beats(c, "WAV", wav.value(), wav_bytes.size());  // the reference: the same samples in WAV
  for (const Encoding& e : encodings) {
    SCOPED_TRACE(std::string(c.name) + ", " + e.name);
    const auto bytes = formats::write_song(samples, kCodecRate, e.encoding);
    ASSERT_TRUE(bytes.ok()) << bytes.error().what;
    const auto song = formats::read_song(bytes.value());
    ASSERT_TRUE(song.ok()) << song.error().what;
    EXPECT_EQ(song.value().sample_rate, kCodecRate);
    EXPECT_EQ(song.value().channels, 1);
    ASSERT_EQ(song.value().samples.size(), samples.size());  // every codec's delay is taken off
    if (e.encoding == formats::SongEncoding::kFlac16) {
      float worst = 0;
      for (std::size_t i = 0; i < samples.size(); ++i)
        worst = std::max(worst, std::abs(song.value().samples[i] - wav.value().samples[i]));
      EXPECT_LE(worst, 1.01f / 32768) << "FLAC against odoru's WAV of the same samples";
    }
    expect_beats(c, e.name, song.value(), bytes.value().size());
  }
}

// What each build reads, from libsndfile's own list of formats (a codec missing from the build
// drops its container from the list): FLAC and Ogg everywhere, MP3 in the Linux build only.
// An MP3 the build cannot read is named as one. The MP3 here is made by hand: 20 silent frames
// of MPEG-1 Layer III, 128 kbit/s, 44.1 kHz, mono (header FF FB 90 C0; 144 x 128000 / 44100 =
// 417 bytes a frame, no padding; zero side information, so no audio data): 20 x 1152 = 23040
// samples of silence where MP3 is read.
TEST(song_test, formats_each_build_reads_and_mp3) {
  std::vector<std::uint8_t> mp3;
  for (int k = 0; k < 20; ++k) {
    const std::size_t at = mp3.size();
    mp3.resize(at + 417, 0);
    mp3[at] = 0xff, mp3[at + 1] = 0xfb, mp3[at + 2] = 0x90, mp3[at + 3] = 0xc0;
  }
  EXPECT_TRUE(formats::looks_like_mp3(mp3));
  EXPECT_FALSE(formats::looks_like_mp3(formats::write_wav16(std::vector<float>(100, 0.0f), kRate)));
  const auto song = formats::read_song(mp3);
#ifdef _WIN32
  EXPECT_EQ(formats::song_formats(), "wav, aiff, flac, ogg");
  EXPECT_FALSE(formats::reads_mp3());
  ASSERT_FALSE(song.ok());
  EXPECT_EQ(song.error().what, "an MP3 file, which this build does not read (it reads wav, aiff, flac, ogg)");
  EXPECT_EQ(song.error().problem, formats::Problem::kNotThisFormat);
  EXPECT_FALSE(formats::write_song(std::vector<float>(2400, 0.0f), 24000, formats::SongEncoding::kMp3).ok());
#else
  EXPECT_EQ(formats::song_formats(), "wav, aiff, flac, ogg, mp3");
  EXPECT_TRUE(formats::reads_mp3());
  ASSERT_TRUE(song.ok()) << song.error().what;
  EXPECT_EQ(song.value().sample_rate, 44100);
  EXPECT_EQ(song.value().channels, 1);
  ASSERT_EQ(song.value().samples.size(), 20u * 1152);
  EXPECT_EQ(*std::max_element(song.value().samples.begin(), song.value().samples.end()), 0.0f);
  EXPECT_EQ(*std::min_element(song.value().samples.begin(), song.value().samples.end()), 0.0f);
#endif
}

// A dance on given beat times (motion seconds): the knees bend and straighten once a beat,
// holding still on the beat (the phase runs slowly there: psi = u - 0.8 sin(2 pi u) / (2 pi))
// and turning fast between beats: a dancer who hits the beat and holds it.
r::Motion dance_on(const test::Body& b, const std::vector<double>& beats, double seconds) {
  r::Motion m;
  m.fps = 30;
  const auto frames = static_cast<std::size_t>(seconds * 30);
  m.resize(frames, b.skeleton.joints.size());
  for (std::size_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f) / 30;
    const r::BeatGrid g = r::grid_from_beat_times(beats, 1, r::BeatSource::kSong);
    const double u = g.position(t * 30);
    const double frac = u - std::floor(u);
    const double psi = frac - 0.8 * std::sin(2 * kPi * frac) / (2 * kPi);
    const double bend = 0.5 - 0.5 * std::cos(2 * kPi * psi);  // 0 on the beat, 1 between
    for (int s = 0; s < 2; ++s) {
      m.rotation(f, static_cast<std::size_t>(b.upper_leg[s])) = r::Quat(Eigen::AngleAxisd(-0.3 * bend, r::Vec3::UnitX()));
      m.rotation(f, static_cast<std::size_t>(b.lower_leg[s])) = r::Quat(Eigen::AngleAxisd(0.6 * bend, r::Vec3::UnitX()));
    }
    m.root_position(f, static_cast<std::size_t>(b.hips)) = r::Vec3(0, 0.95 - 0.05 * bend, 0);
  }
  return m;
}

std::vector<double> whole_body_effort(const r::Skeleton& s, const r::Motion& m) {
  return weight_effort_speed(s, m, std::vector<double>(s.joints.size(), 1.0));
}

TEST(song_test, synthetic_dance_offset_recovered) {
  const test::Body body = test::make_body();
  // song time = motion time + offset. Steady tempo: the offset is known only modulo a beat, so it
  // is made below half a beat; with the tempo change it is whole.
  struct Align {
    const char* name;
    std::vector<double> song_beats;
    double seconds, offset;
  };
  const std::vector<Align> list = {
      {"128 BPM, +0.137 s", beat_times(128, 24, 0.40), 24, 0.137},
      {"96 BPM, -0.210 s", beat_times(96, 24, 0.25), 24, -0.210},
      {"120 -> 100 BPM, +1.730 s", beat_times(120, 30, 0.30, 100, 28), 30, 1.730},
  };
  for (const Align& c : list) {
    const formats::Song song = make_song(c.song_beats, c.seconds, Groove::kDrums);
    const SongAnalysis a = analyze_song(song);
    std::vector<double> motion_beats;
    for (double t : c.song_beats) motion_beats.push_back(t - c.offset);
    const r::Motion m = dance_on(body, motion_beats, c.seconds - 3);
    const Alignment al = align_to_beats(whole_body_effort(body.skeleton, m), 30, a.beats);
    std::printf("  %-26s offset found %+.4f s (made %+.4f): %.2f frames off, score %.2f\n", c.name, al.offset, c.offset,
                30 * std::abs(al.offset - c.offset), al.score);
    EXPECT_LE(std::abs(al.offset - c.offset) * 30, 1.0) << c.name;
  }
}

TEST(song_test, segments_cut_at_one_bar) {
  // By hand: 120 BPM at 30 fps, a beat = 15 frames, a bar = 60; offset 5 (frames). One segment
  // 0..299 (10 s) is cut at the beat nearest its middle (149.5 -> beat at 140 or 155: 155 is
  // 5.5 away, 140 9.5: 155), then 0..155 at the beat nearest 77.5 (80), 155..299 near 227
  // (230), then 0..80 (beats 5..80 span 5 beats + 5 frames) near 40 (35), 80..155 fits (75
  // frames = 5 beats > 4: near 117.5, 110 or 125 -> 125 is 7.5, 110 7.5: the rounder of the
  // position...). Rather than hand-trace every step, the rule is checked on its outcome, and
  // one level by hand:
  const r::BeatGrid g{120, 5};
  const std::vector<Segment> one = {{0, 299}};
  const std::vector<Segment> cut = cut_at_bars(one, g, 30);
  ASSERT_GE(cut.size(), 5u);
  // Level one by hand: the first cut is at frame 155, so it is a boundary.
  bool has155 = false;
  for (const Segment& s : cut) {
    has155 = has155 || s.first == 155;
    EXPECT_LE(s.length(), 60) << s.first << ".." << s.last;                 // <= a bar of frames
    if (s.first > 0) {
      EXPECT_EQ((s.first - 5) % 15, 0) << s.first;  // every cut on a beat
    }
  }
  EXPECT_TRUE(has155);
  EXPECT_EQ(cut.front().first, 0);
  EXPECT_EQ(cut.back().last, 299);
  // A segment of exactly a bar stays whole.
  EXPECT_EQ(cut_at_bars(std::vector<Segment>{{5, 65}}, g, 30).size(), 1u);
  // A tempo change: beats every 15 frames to 120, then every 30 (60 BPM): bars of 60 then 120 frames.
  r::BeatGrid changing;
  for (double f = 0; f <= 120; f += 15) changing.beats.push_back(f);
  for (double f = 150; f <= 600; f += 30) changing.beats.push_back(f);
  changing.bpm = 60;
  const std::vector<Segment> slow = cut_at_bars(std::vector<Segment>{{0, 599}}, changing, 30);
  for (const Segment& s : slow) {
    const double beats_spanned = changing.position(s.last) - changing.position(s.first);
    EXPECT_LE(beats_spanned, 4.0 + 1e-9) << s.first << ".." << s.last;
  }
  // Without a grid: unchanged.
  EXPECT_EQ(cut_at_bars(one, r::BeatGrid{0, 0}, 30), one);
}

TEST(song_test, strength_auto_follows_the_loudness) {
  // 120 BPM drums, a quiet verse (0.08) for 16 s then a loud chorus (0.6, +17.5 dB).
  const std::vector<double> beats = beat_times(120, 32, 0.0);
  const formats::Song song = make_song(beats, 32, Groove::kDrums, 0.08, 16.0, 0.6);
  const SongAnalysis a = analyze_song(song);
  const r::BeatGrid grid = song_grid(a, 0);
  const std::size_t frames = 30 * 31;
  const std::vector<double> s = strength_from_energy(a, grid, 0, frames, 30);
  // The verse's bars (frames 30..450) and the chorus's (510..900): bounded, and ordered.
  const double verse = s[300], chorus = s[700];
  std::printf("  strength: verse %.2f, chorus %.2f\n", verse, chorus);
  EXPECT_LT(verse, chorus);
  // By hand: the chorus is 17.5 dB above the verse, so the song's middle loudness (halfway between
  // its quiet and loud quartile bars, one in each part) is 8.75 dB from both, past the 6 dB clamp:
  // exactly 0.5 and 1.5 (on every build: session 5's Windows run gave 1.50 where Linux gave 1.01).
  EXPECT_NEAR(verse, 0.5, 1e-12);
  EXPECT_NEAR(chorus, 1.5, 1e-12);
  // Never a jump inside a bar: changes only on bar lines (every 4 beats = 60 frames, +-1 frame).
  for (std::size_t f = 1; f < frames; ++f) {
    if (s[f] == s[f - 1]) continue;
    const double bar_pos = grid.position(static_cast<double>(f)) / 4;
    EXPECT_NEAR(bar_pos, std::round(bar_pos), 1.0 / 60) << "frame " << f;
  }
  // Through the filter: the chorus's knees bend deeper and its timing moves further.
  const test::Body body = test::make_body();
  std::vector<double> mb(beats);
  const r::Motion m = dance_on(body, mb, 31);
  StyleOptions o;
  o.grid = grid;
  o.strength_curve = s;
  StyleReport rep;
  (void)apply_style(body.skeleton, m, *builtin_style("happy"), o, &rep);
  double verse_shift = 0, chorus_shift = 0;
  for (std::size_t f = 30; f < 450; ++f) verse_shift = std::max(verse_shift, std::abs(rep.warp[f] - static_cast<double>(f)));
  for (std::size_t f = 510; f < 900; ++f) chorus_shift = std::max(chorus_shift, std::abs(rep.warp[f] - static_cast<double>(f)));
  const auto& ratio = rep.knee.side[0].target_ratio;
  const double verse_ratio = *std::min_element(ratio.begin() + 30, ratio.begin() + 450);
  const double chorus_ratio = *std::min_element(ratio.begin() + 510, ratio.begin() + 900);
  std::printf("  timing shift verse %.2f, chorus %.2f frames; knee ratio verse %.3f, chorus %.3f\n", verse_shift,
              chorus_shift, verse_ratio, chorus_ratio);
  EXPECT_GT(chorus_shift, verse_shift * 1.5);
  EXPECT_LT(chorus_ratio, verse_ratio);  // further from 1 = stronger
}

TEST(song_test, reader_survives_bad_bytes) {
  const std::vector<std::uint8_t> empty;
  EXPECT_FALSE(formats::read_song(empty).ok());
  std::vector<std::uint8_t> junk(1000);
  std::mt19937 rng(3);
  for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
  EXPECT_FALSE(formats::read_song(junk).ok());
  // A WAV cut anywhere, and with its bytes flipped: never a crash; an error or a shorter song.
  std::vector<float> tone(kRate / 2);
  for (std::size_t i = 0; i < tone.size(); ++i) tone[i] = static_cast<float>(0.5 * std::sin(0.05 * static_cast<double>(i)));
  const std::vector<std::uint8_t> wav = formats::write_wav16(tone, kRate);
  auto whole = formats::read_song(wav);
  ASSERT_TRUE(whole.ok());
  EXPECT_EQ(whole.value().samples.size(), tone.size());
  EXPECT_NEAR(whole.value().samples[100], tone[100], 1e-4);
  for (std::size_t cut : {std::size_t{0}, std::size_t{4}, std::size_t{12}, std::size_t{40}, std::size_t{44}, std::size_t{45}, wav.size() / 2}) {
    std::vector<std::uint8_t> part(wav.begin(), wav.begin() + static_cast<long>(cut));
    auto s = formats::read_song(part);
    if (s.ok()) {
      EXPECT_LE(s.value().samples.size(), tone.size());
    }
  }
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<std::uint8_t> bad = wav;
    for (int k = 0; k < 4; ++k) bad[rng() % 64] = static_cast<std::uint8_t>(rng());
    auto s = formats::read_song(bad);
    if (s.ok()) {
      EXPECT_LE(s.value().seconds(), formats::kMaxSongSeconds);
    }
  }
  // A header announcing an absurd length is refused before allocating: sample rate 1000 Hz and
  // a data size of 4 GB -> 2e9 samples = 555 hours.
  std::vector<std::uint8_t> huge = formats::write_wav16(tone, 1000);
  huge[40] = huge[41] = huge[42] = huge[43] = 0xff;
  huge[4] = huge[5] = huge[6] = huge[7] = 0xff;
  auto h = formats::read_song(huge);
  if (h.ok()) {
    EXPECT_LE(h.value().samples.size(), tone.size());
  }
}

}  // namespace
}  // namespace odoru::expressive
