#include "cli/beats.h"

#include <fmt/format.h>

#include <cmath>

#include "cli/messages.h"
#include "expressive/weight_effort.h"
#include "formats/file_io.h"
#include "formats/song.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace rt = odoru::retarget;
namespace ex = odoru::expressive;

f::Result<ex::SongAnalysis> load_song(const std::filesystem::path& file) {
  auto bytes = f::read_file(file);
  if (!bytes.ok()) return bytes.error();
  auto song = f::read_song(bytes.value());
  if (!song.ok() && f::looks_like_mp3(bytes.value()) && !f::reads_mp3())
    return f::Diagnostic{tr(msg::kSongMp3NotRead, f::song_formats()), "audio", 0, 0, f::Problem::kOption};
  if (!song.ok()) return song.error();
  ex::SongAnalysis a = ex::analyze_song(song.value());
  if (a.beats.size() < 2) return f::Diagnostic{tr(msg::kSongNoBeat, a.seconds), "audio", 0, 0, f::Problem::kOption};
  return a;
}

namespace {

// The whole body's Weight Effort (every joint weight 1): its minima are the accents aligned.
std::vector<double> body_effort(const rt::Skeleton& s, const rt::Motion& m) {
  return ex::weight_effort_speed(s, m, std::vector<double>(s.joints.size(), 1.0));
}

}  // namespace

GridChoice choose_grid(const rt::Skeleton& skeleton, const rt::Motion& motion, const GridRequest& q) {
  GridChoice c;
  const double fps = motion.fps > 0 ? motion.fps : 30;
  if (q.song) {
    if (q.offset) {
      c.song_offset_seconds = -*q.offset / 30.0;
    } else {
      const ex::Alignment al = ex::align_to_beats(body_effort(skeleton, motion), fps, q.song->beats);
      c.song_offset_seconds = al.offset;
      c.align_score = al.score;
      c.offset_aligned = true;
    }
    c.grid = ex::song_grid(*q.song, c.song_offset_seconds);
    c.source = "song";
    std::string sections;
    for (const ex::TempoSection& s : q.song->sections)
      sections += fmt::format("{}{:.2f}", sections.empty() ? "" : " -> ", s.bpm);
    c.tempo_line = tr(msg::kTempoSong, sections, q.song->beats.size(), q.song->confidence,
                      -c.song_offset_seconds * 30.0,
                      tr(c.offset_aligned ? msg::kOffsetAligned : msg::kOffsetGiven));
    if (q.strength_auto)
      c.strength_curve = ex::strength_from_energy(*q.song, *c.grid, c.song_offset_seconds, motion.frames, fps, q.strength);
    return c;
  }
  if (q.bpm) {
    c.grid = rt::BeatGrid{*q.bpm, q.offset.value_or(0.0)};
    c.source = "given";
    c.tempo_line = tr(msg::kTempoGiven, *q.bpm, q.offset.value_or(0.0));
    return c;
  }
  if (!q.estimate) return c;
  c.trust = ex::check_tempo(skeleton, motion, 60, 200, q.threads);
  const ex::TempoTrust& t = *c.trust;
  if (t.trusted) {
    c.grid = ex::motion_grid(t.whole, fps);
    if (q.offset) c.grid->offset = *q.offset;
    c.source = "motion";
    c.tempo_line = tr(msg::kTempoEstimated, t.whole.bpm, t.whole.confidence, c.grid->offset);
  } else {
    c.tempo_line = tr(msg::kTempoUnclear, t.whole.bpm, t.whole.confidence, t.first_half.bpm, t.second_half.bpm,
                      ex::kTrustedConfidence);
  }
  return c;
}

SongView song_view(const GridChoice& choice, const ex::SongAnalysis* song) {
  SongView v;
  v.grid = choice.grid.value_or(rt::BeatGrid{0, 0});
  if (!song) return v;
  v.rate = song->envelope_rate;
  v.start_seconds = -choice.song_offset_seconds;
  v.peak = song->peak;
  v.energy_db = song->energy_db;
  return v;
}

std::vector<BeatMark> beat_marks(const rt::BeatGrid& grid, double from, double to) {
  std::vector<BeatMark> out;
  if (!grid.valid()) return out;
  const double k0 = std::ceil(grid.position(from)), k1 = std::floor(grid.position(to));
  for (double k = k0; k <= k1 && out.size() < 100000; k += 1)
    out.push_back({grid.frame_at(k), std::fmod(std::abs(k), grid.beats_per_bar) == 0});
  return out;
}

}  // namespace odoru::cli
