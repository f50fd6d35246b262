// `odoru convert`: a BVH or VMD dance onto an MMD model (or odoru's default skeleton), written as
// a VMD that plays with IK on.
#pragma once

#include <filesystem>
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
  bool force = false;
  bool quiet = false;
};

// Returns the exit code: 0 written, 1 failed (nothing written).
// The preset `style` names: a built-in one (happy, none, sharp, flowing, lonely) or a JSON file.
formats::Result<expressive::StylePreset> load_style(const std::string& style);

int convert_file(const std::filesystem::path& in, const std::filesystem::path& out,
                 const ConvertOptions& options);

}  // namespace odoru::cli
