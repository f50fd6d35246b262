// `odoru convert`: a BVH or VMD dance onto an MMD model (or odoru's default skeleton), written as
// a VMD that plays with IK on.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "expressive/style.h"
#include "formats/diagnostics.h"
#include "retarget/key_reduction.h"

namespace odoru::cli {

struct ConvertOptions {
  std::filesystem::path model;    // PMX or PMD; empty: the built-in default skeleton
  std::filesystem::path map;      // bone map file; empty: built-in tables and the guesser
  std::filesystem::path source_model;  // VMD input: the model the dance was made for
  bool ik = true;                 // --ik on|off
  std::optional<std::size_t> rest_frame;
  bool dense_keys = false;            // --keys dense: one key per frame
  std::optional<double> bpm;          // --bpm; estimated from the motion when unset
  std::optional<double> beat_offset;  // --offset, frames at 30 fps
  double tolerance = retarget::kDefaultTolerance;  // --tolerance, MMD units of shell error
  std::filesystem::path report;       // --report OUT.json
  std::string style = "none";         // --style: a built-in preset's name or a JSON file
  double strength = 1;                // --strength: 0 identity, 1 the preset, > 1 exaggerates
  std::string part;                   // --part paper|auto|legs|arms|trunk; empty: the preset's
  std::filesystem::path song;         // --song: WAV/FLAC/Ogg the dance goes to (issue 12)
  bool strength_auto = false;         // --strength auto: the strength follows the song's loudness
  bool force = false;
  bool quiet = false;
  // Issue 11: capture handling.
  bool keep_calibration_frame = false;  // --keep-calibration-frame: keep an opening T-pose as captured
  bool smooth = false;                  // --smooth: low-pass before dropping to 30 fps
  bool feet_follow = false;             // --feet follow (true) | plant (false, the default)
  std::string up = "auto";              // --up: the BVH's up axis, auto (from the motion) or +Y, +Z, ...
  // Issue 14: threads the conversion's frames and bones are split across (0: the machine's);
  // the output is the same, byte for byte, whatever the count.
  std::size_t threads = 0;
};

// The preset `style` names: a built-in one (happy, none, sharp, flowing, lonely) or a JSON file.
formats::Result<expressive::StylePreset> load_style(const std::string& style);

// The stages of a conversion, for progress: read, retarget, style, keys, write.
enum class Stage { kRead, kRetarget, kStyle, kKeys, kWrite };
using StageListener = std::function<void(Stage)>;

// What a conversion did, for the caller to print: nothing here writes to the console, so
// conversions can run side by side (a drop) and their lines still come out whole.
struct ConvertOutcome {
  int status = 0;               // 0 written, 1 failed (nothing written)
  std::string out_text;         // the summary (stdout), in the user's language
  std::string err_text;         // warnings and the error (stderr)
  std::filesystem::path written;
  std::size_t keys = 0;         // bone keys written
  bool reduced = false;         // keys on the beat grid: max_error is meaningful
  double max_error = 0;         // MMD units, the key reduction's largest error
};

ConvertOutcome convert_one(const std::filesystem::path& in, const std::filesystem::path& out, const ConvertOptions& options,
                           const StageListener& on_stage = {});

// convert_one, printed. Returns the exit code: 0 written, 1 failed (nothing written).
int convert_file(const std::filesystem::path& in, const std::filesystem::path& out,
                 const ConvertOptions& options);

}  // namespace odoru::cli
