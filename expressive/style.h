// Style presets and the whole expressive filter (METHOD.md, DESIGN.md "Expressive filters").
//
// A preset is a small JSON file (expressive/styles/*.json, built into the program):
//   {"name": "happy", "from_paper": true, "about": "...",
//    "weight_effort": "euler" | "speed",          eq. (1) on unwrapped Euler angles, or the
//                                                 robust quaternion angular speed
//    "part": "paper" | "auto" | "legs" | "arms" | "trunk",
//                                                 whose Weight Effort cuts the segments: "paper"
//                                                 is gamma = 1 on the right hip, knee, ankle
//    "segments": {"low_quantile", "window_seconds", "min_rise", "min_seconds"},
//    "timing": {"amount_seconds", "peak_fraction", "min_rate", "start_with": "A" | "B",
//               "pattern": "alternating" | "same"},  letters A, B, A, ... from start_with (the
//                                                 paper's; the default, not written), or
//                                                 start_with on every segment (issue 15)
//    "knee": {"ratio"},                            interior knee angle x ratio at each bend
//    "feet": {"fix": true | false},
//    "posture": {"up_down", "arm", "lean", "head"},  ratios of posture.h (issue 15); 1 each
//                                                 when missing (the built-in presets have none)
//    "provenance": {"date": "2026-12-18T10:00:00Z", "tool": "odoru learn",
//                   "pairs": [{"natural": {"file", "sha256"}, "styled": {"file", "sha256"},
//                              "speed_ratio"}, ...],
//                   "spread": {"knee", "arm", "up_down", "lean", "head", "amount_seconds"}}}
//                                                 where a learned preset came from (optional,
//                                                 written by learn, never read by the filter)
// Every member but "name" is optional; a missing one takes the Happy default.
//
// The filter, on a canonical motion at its own frame rate (the product runs it at 30 fps):
//  1. Weight Effort W of the chosen part, segments at its minima (snapped to the beat grid
//     with a BPM), letters A, B, A, ... (or one letter on every segment);
//  2. the timing warp (time_warp.h) on every joint: boundary frames never move, so the frame
//     count and the song's tempo are kept exactly;
//  3. the knee filter (knee_filter.h) on the warped motion;
//  4. the feet (ground.h) against the warped motion before the knee filter;
//  5. the posture filters (posture.h: arms, lean, head, up-down), when the preset has any.
// strength s scales the timing amount and the knee ratio's distance from 1; s = 0, or the
// "none" preset, returns the input bit for bit.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "expressive/ground.h"
#include "expressive/knee_filter.h"
#include "expressive/posture.h"
#include "expressive/segments.h"
#include "expressive/time_warp.h"
#include "expressive/weight_effort.h"
#include "formats/diagnostics.h"
#include "retarget/canonical.h"

namespace odoru::expressive {

enum class WeightEffortKind : std::uint8_t { kEuler, kSpeed };
enum class PartChoice : std::uint8_t { kPaper, kAuto, kLegs, kArms, kTrunk };

// Where a learned preset came from: one entry per Natural/styled pair it was averaged over.
struct StyleProvenance {
  struct File {
    std::string file;    // file name as given to learn (UTF-8)
    std::string sha256;  // 64 lower-case hex digits
  };
  struct Pair {
    File natural, styled;
    double speed_ratio = 1;  // styled duration / Natural duration over the aligned part
  };
  std::string date;  // ISO 8601 UTC, "2026-12-18T10:00:00Z"
  std::string tool;  // "odoru learn"
  std::vector<Pair> pairs;
  // Spread (standard deviation) of each learned term: over segments / bends for one pair, over
  // pairs when several were averaged. Empty when the preset was not learned.
  std::vector<std::pair<std::string, double>> spread;
  bool empty() const { return date.empty() && tool.empty() && pairs.empty() && spread.empty(); }
};

struct StylePreset {
  std::string name = "happy";
  bool from_paper = true;
  std::string about;
  WeightEffortKind weight_effort = WeightEffortKind::kEuler;
  PartChoice part = PartChoice::kPaper;
  SegmentOptions segments;
  TimingParams timing;
  double knee_ratio = 0.88;
  bool fix_feet = true;
  PostureRatios posture;  // all 1 unless learned (issue 15)
  StyleProvenance provenance;
};

// The built-in presets' names: happy, none, sharp, flowing, lonely.
std::vector<std::string_view> builtin_style_names();
// A built-in preset by name; nullopt when there is none.
std::optional<StylePreset> builtin_style(std::string_view name);
// A preset from JSON text; errors name the member and say what was expected.
formats::Result<StylePreset> parse_style(std::string_view json_text);
std::string_view part_choice_name(PartChoice p);  // "paper", "auto", "legs", "arms", "trunk"
std::optional<PartChoice> part_choice_from_name(std::string_view name);

struct StyleOptions {
  double strength = 1;                 // 0 identity, 1 the preset, > 1 exaggerates
  std::optional<PartChoice> part;      // overrides the preset's
  std::optional<double> bpm;           // with offset: boundaries snap to beats / half beats
  double beat_offset = 0;              // frame of the first beat, at the motion's fps
  // The take's tempo when the caller has estimated it already (estimate_tempo on this motion):
  // part "auto" measures each part's beat on it instead of estimating again. 0: estimated here.
  double estimated_bpm = 0;
  double snap_tolerance_seconds = 0.1;
  // Each joint's Euler order for eq. (1) (a BVH's own channel orders); empty: ZXY for all.
  std::vector<EulerOrder> euler_orders;
  // Issue 12. The beat grid (the song's, --bpm's or a trusted motion estimate): when valid it
  // replaces bpm/beat_offset for the snapping; with a grid (this or bpm's) segments are cut at a
  // bar of it (cut_at_bars) unless cut_at_bars is false.
  std::optional<retarget::BeatGrid> grid;
  bool cut_at_bars = true;
  // --strength auto: the strength per frame of the motion (strength_from_energy); empty: strength.
  std::vector<double> strength_curve;
  // Frame spans [first, last] of the motion whose timing stays as it is: every segment that
  // overlaps one gets no timing warp (strength 0 for filters A/B; the knee and posture filters
  // still apply). Issue 16: where an MMD dance's keys switch a bone's physics off, the animator
  // keyed that bone against the body frame by frame and set the switch on the song's time, so
  // that passage keeps its frames and the switches stay where they were keyed.
  std::vector<std::pair<int, int>> held_timing;
};

struct StyleReport {
  double fps = 30;
  std::size_t frames = 0;
  std::string part;                    // the part whose W cut the segments
  std::array<double, 3> part_strengths = {0, 0, 0};  // legs, arms, trunk (with "auto")
  std::vector<double> weight_effort;   // W per frame of the input (degrees per frame)
  std::vector<Segment> segments;
  std::string letters;                 // one per segment
  std::vector<double> warp;            // input time per output frame
  std::size_t held_segments = 0;       // segments left unwarped by StyleOptions::held_timing
  KneeReport knee;                     // on the warped motion (angles before/after, degrees)
  FeetReport feet;
  PostureReport posture;
  bool identity = false;               // nothing was changed (strength 0 or a neutral preset)
};

// True when `preset` at `strength` changes nothing.
bool is_identity(const StylePreset& preset, double strength);

retarget::Motion apply_style(const retarget::Skeleton& skeleton, const retarget::Motion& motion,
                             const StylePreset& preset, const StyleOptions& options,
                             StyleReport* report = nullptr);

}  // namespace odoru::expressive
