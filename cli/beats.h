// The beat grid a conversion uses (issue 12), chosen in one place for convert, analyze, drops
// and the preview:
//  1. --song: the song's beats (expressive/song_beats.h), the motion aligned to them (the offset
//     from its Weight Effort's accents) unless --offset gives it: with a song, --offset is the
//     motion frame (30 fps) at which the song starts, so song time = (frame - offset) / 30;
//  2. --bpm (and --offset, the frame of the first beat): a constant grid;
//  3. the tempo from the motion, when check_tempo trusts it (expressive/tempo.h);
//  4. none: "tempo unclear: pass --bpm or --song", keys placed freely.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "expressive/song_beats.h"
#include "expressive/tempo.h"
#include "formats/diagnostics.h"
#include "retarget/beat_grid.h"
#include "retarget/canonical.h"

namespace odoru::cli {

// The song read and analysed (the samples are not kept). Errors like a motion file's.
formats::Result<expressive::SongAnalysis> load_song(const std::filesystem::path& file);

struct GridChoice {
  std::optional<retarget::BeatGrid> grid;  // for the keys and the segment cuts; none: free keys
  std::string tempo_line;                  // the summary's tempo line, in the user's language
  std::string source = "none";             // "song", "given", "motion", "none"
  double song_offset_seconds = 0;          // with a song: song time = motion time + this
  bool offset_aligned = false;             // found by alignment (not given)
  double align_score = 0;
  std::optional<expressive::TempoTrust> trust;  // when the motion's tempo was checked
  std::vector<double> strength_curve;      // --strength auto with a song (one per frame)
};

struct GridRequest {
  const expressive::SongAnalysis* song = nullptr;
  std::optional<double> bpm;
  std::optional<double> offset;  // frames at 30 fps (see above)
  bool estimate = true;          // look at the motion's tempo when neither song nor bpm
  bool strength_auto = false;
  double strength = 1;           // the base of --strength auto
  std::size_t threads = 0;       // for the motion's tempo (0: the machine's)
};

// The grid for `motion` (the 30 fps motion, on `skeleton`).
GridChoice choose_grid(const retarget::Skeleton& skeleton, const retarget::Motion& motion, const GridRequest& request);

// What the preview and analyze's plot draw under the W curve: the grid's beats and the song's
// waveform envelope and energy on the motion's clock (empty without a song).
struct SongView {
  retarget::BeatGrid grid;     // valid() false: no grid
  double rate = 100;           // Hz of peak and energy_db
  double start_seconds = 0;    // motion time of peak[0] (= -song offset)
  std::vector<float> peak;     // the waveform's |peak| per hop, 0..1
  std::vector<double> energy_db;  // RMS per hop, dB full scale
};
SongView song_view(const GridChoice& choice, const expressive::SongAnalysis* song);

// The grid's beats from frame `from` to frame `to` (30 fps, both included), in order: each one's
// frame and whether it starts a bar. What analyze's plot and the preview's strip draw (at most
// 100,000 of them).
struct BeatMark {
  double frame = 0;
  bool bar = false;
};
std::vector<BeatMark> beat_marks(const retarget::BeatGrid& grid, double from, double to);

}  // namespace odoru::cli
