#include "cli/convert.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <span>
#include <string>
#include <system_error>
#include <optional>
#include <tuple>
#include <utility>

#include "cli/beats.h"
#include "cli/common.h"
#include "cli/console.h"
#include "cli/messages.h"
#include "expressive/style.h"
#include "expressive/tempo.h"
#include "formats/bvh.h"
#include "formats/file_io.h"
#include "formats/pmd.h"
#include "formats/pmx.h"
#include "formats/vmd.h"
#include "retarget/bone_map.h"
#include "retarget/bvh_source.h"
#include "retarget/key_reduction.h"
#include "retarget/mmd_skeleton.h"
#include "retarget/mmd_source.h"
#include "retarget/retarget.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace rt = odoru::retarget;
namespace fs = std::filesystem;

f::Result<expressive::StylePreset> load_style(const std::string& style) {
  if (auto builtin = expressive::builtin_style(style)) return *builtin;
  const fs::path path = f::path_from_utf8(style);
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    std::string names;
    for (auto n : expressive::builtin_style_names()) names += fmt::format("{}{}", names.empty() ? "" : ", ", n);
    return option_error(tr(msg::kNoSuchStyle, style, names));
  }
  auto bytes = f::read_file(path);
  if (!bytes.ok()) return bytes.error();
  auto preset = expressive::parse_style(std::string_view(reinterpret_cast<const char*>(bytes.value().data()),
                                                         bytes.value().size()));
  if (!preset.ok()) {
    f::Diagnostic d = preset.error();
    d.what = fmt::format("{}: {}", f::path_utf8(path), d.what);
    return d;
  }
  return preset;
}

namespace {

// A retarget note in the user's language (retarget::NoteCode lists the arguments).
std::string render_note(const rt::Note& n) {
  auto arg = [&](std::size_t i) { return i < n.args.size() ? n.args[i] : std::string(); };
  switch (n.code) {
    case rt::NoteCode::kText: return arg(0);
    case rt::NoteCode::kKeysKeptOut: return tr(msg::kNoteKeysKeptOut, arg(0));
    case rt::NoteCode::kReferenceFrame: {
      const std::string& why = arg(0);
      const std::string reason = why == "leg"     ? tr(msg::kWhyLeg)
                                 : why == "spine" ? tr(msg::kWhySpine)
                                 : why == "arm"   ? tr(msg::kWhyArm)
                                 : why == "hips"  ? tr(msg::kWhyHips)
                                                  : why;
      return tr(msg::kNoteReferenceFrame, reason, arg(1));
    }
    case rt::NoteCode::kRoleNotMapped:
      return tr(arg(1) == "model" ? msg::kNoteRoleNotMappedModel : msg::kNoteRoleNotMappedSource, arg(0));
    case rt::NoteCode::kLegNotMapped: return tr(msg::kNoteLegNotMapped, arg(0));
    case rt::NoteCode::kHipsNotMapped: return tr(msg::kNoteHipsNotMapped);
    case rt::NoteCode::kSpineNotMapped: return tr(msg::kNoteSpineNotMapped);
    case rt::NoteCode::kNoLegsToScale: return tr(msg::kNoteNoLegsToScale);
    case rt::NoteCode::kNoCenter: return tr(msg::kNoteNoCenter);
  }
  return rt::english(n);
}

// A failure: the file it concerns and what went wrong.
struct Failure {
  fs::path file;
  f::Diagnostic diagnostic;
};

// Everything the conversion made, before keys are placed and the file is written.
struct Converted {
  rt::RetargetResult result;
  f::VmdMotion vmd;
  bool vmd_input = false;
  bool styled = false;
  std::string source_line;  // what was read, for the summary
  rt::MapReport map;
  expressive::TempoEstimate tempo;  // estimated only when keys go on a beat grid without --bpm
  GridChoice beats;                 // the grid of the keys and the segment cuts (cli/beats.h)
  expressive::StylePreset preset;
  expressive::StyleReport style_report;
  // VMD input (issue 16). kept_keys: the output's bone keys are the input's (the plain
  // conversion onto the dance's own model). Otherwise the reduction's seeds and the keys passed
  // through by name (ReductionOptions::seed_frames, fixed_keys).
  bool kept_keys = false;
  std::size_t kept_bones = 0;
  rt::ReductionOptions seeds;
};

// How the keys were placed.
struct Keys {
  rt::ReductionReport reduction;
  std::string tempo_line;
  double bpm = 0, offset = 0;
};

// The output may be neither an input nor an existing file (unless --force).
std::optional<Failure> check_output(const fs::path& in, const fs::path& out, const ConvertOptions& o) {
  std::error_code ec;
  if (fs::exists(out, ec) && fs::equivalent(in, out, ec))
    return Failure{out, {"the output is the input; odoru never overwrites an input", "write", 0, 0, f::Problem::kOutputIsInput}};
  if (!o.force && fs::exists(out, ec))
    return Failure{out, {"output exists; pass --force to overwrite it", "write", 0, 0, f::Problem::kOutputExists}};
  return std::nullopt;
}

// A VMD whose reader dropped data (a cut file): converting it would silently lose the rest of
// the dance, so it is an error here (`odoru rewrite` is the tool that saves the readable part).
std::optional<f::Diagnostic> first_cut(const f::Warnings& warnings) {
  for (const f::Diagnostic& w : warnings)
    if (w.problem == f::Problem::kCut) return w;
  return std::nullopt;
}

// Names for a note: the first 12, then how many more.
std::string name_list(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t i = 0; i < names.size() && i < 12; ++i) s += " " + names[i];
  if (names.size() > 12) s += fmt::format(" (+{})", names.size() - 12);
  return s;
}

// The plain conversion of an MMD dance onto its own model (no --source-model, no style, IK on,
// keys on the beat): nothing changes a bone's motion, so the output's bone keys are the input's,
// byte for byte — every bone without --model, the model's bones with it (the others drop, and a
// note says so). Everything else of the file passes through too.
void keep_keys(const f::VmdMotion& input, const rt::MmdSkeleton& target, const ConvertOptions& o, Converted& c) {
  const rt::input_keys::Kept kept = rt::input_keys::keep_input_keys(input, target, o.model.empty());
  c.kept_keys = true;
  c.kept_bones = kept.bones;
  c.vmd = input;
  c.vmd.bones = kept.keys;
  if (!o.model.empty()) c.vmd.model_name = rt::to_vmd(rt::RetargetResult{}, target).model_name;
  c.result.track.frames = input.bones.empty() && input.morphs.empty() ? 0 : f::last_frame(input) + 1;
  c.result.scale = 1.0 / rt::kMetresPerMmdUnit;
  if (!kept.by_name.empty())
    c.result.notes.push_back(tr(msg::kPassedByName, kept.by_name.size(), "", name_list(kept.by_name)));
  if (!kept.dropped.empty())
    c.result.notes.push_back(tr(msg::kDroppedBones, kept.dropped.size(), kept.dropped_keys, name_list(kept.dropped)));
}

// Sizing or a style: the bones the retarget leaves to the input pass through by name (warped,
// scaled); the others are reduced later starting from the input's key frames (place_keys).
void seed_from_input(const f::VmdMotion& input, const rt::MmdSkeleton& target, const ConvertOptions& o,
                     Converted& c) {
  const std::vector<double>& warp = c.styled ? c.style_report.warp : std::vector<double>{};
  const double ratio = c.result.scale * rt::kMetresPerMmdUnit;
  std::vector<std::string> unkeyed;
  rt::input_keys::PassedByName passed =
      rt::input_keys::pass_by_name(input, target, o.model.empty(), warp, ratio, c.result, unkeyed);
  rt::input_keys::seed_reduction(input, target, warp, c.result, c.seeds);
  c.seeds.fixed_keys = std::move(passed.keys);
  if (!passed.names.empty())
    c.result.notes.push_back(tr(msg::kPassedByName, passed.names.size(), c.styled ? tr(msg::kPassedWarped) : "",
                                name_list(passed.names)));
  if (!passed.links.empty())
    c.result.notes.push_back(tr(msg::kLinksKept, passed.links.size(), c.styled ? tr(msg::kPassedWarped) : "",
                                name_list(passed.links)));
  if (!passed.dropped.empty())
    c.result.notes.push_back(
        tr(msg::kDroppedBones, passed.dropped.size(), passed.dropped_keys, name_list(passed.dropped)));
  if (!unkeyed.empty()) c.result.notes.push_back(tr(msg::kUnkeyedLinks, unkeyed.size(), name_list(unkeyed)));
}

// The chosen grid into the filter: its beats snap and cut the segments; --strength auto's curve.
void set_beats(Converted& c, expressive::StyleOptions& filter_options) {
  if (c.beats.trust) c.tempo = c.beats.trust->whole;
  filter_options.estimated_bpm = c.tempo.bpm;
  filter_options.grid = c.beats.grid;
  filter_options.strength_curve = c.beats.strength_curve;
}

// An MMD dance (issue 16: the output keyed like the animator's file). Plain onto the dance's own
// model (IK on, keys on the beat): the input's bone keys, unchanged (keep_keys). --ik off or
// --keys dense without sizing or style: played on the model as MMD plays it, written back as
// dense keys (bake_vmd). Sizing (--source-model) or a style: retargeted like a capture; bones it
// does not key pass through by name, the others are reduced from the input's key frames
// (seed_from_input, place_keys). Morph, camera, light, shadow and show/IK keys pass through.
f::Result<Converted> convert_vmd(const f::VmdMotion& input, const fs::path& in, const expressive::StylePreset& preset,
                                 const rt::MmdSkeleton& target,
                                 const std::vector<rt::MapEntry>& user_map, const ConvertOptions& o, const GridRequest& beats,
                                 const StageListener& on_stage, std::string& err_text, fs::path& blame) {
  Converted c;
  c.vmd_input = true;
  if (o.rest_frame) return option_error(tr(msg::kRestFrameBvhOnly));
  c.preset = preset;
  c.styled = !expressive::is_identity(preset, o.strength);
  rt::RetargetOptions ro;
  ro.ik = o.ik;
  ro.threads = o.threads;
  expressive::StyleOptions filter_options = style_options(o.strength, o.part, o.bpm, o.beat_offset);
  if (on_stage) on_stage(Stage::kRetarget);
  c.source_line = tr(msg::kSourceVmd, f::path_utf8(in), input.bones.size(), f::last_frame(input));
  if (o.source_model.empty() && !c.styled && o.ik && !o.dense_keys) {
    keep_keys(input, target, o, c);
    return c;
  }
  if (o.source_model.empty() && !c.styled) {
    c.result = rt::bake_vmd(input, target, ro);
    if (!o.dense_keys) {
      const rt::MmdSource as_played = rt::mmd_to_canonical(input, target);
      c.beats = choose_grid(as_played.skeleton, as_played.motion, beats);
    }
  } else {
    // Onto another model's proportions, or through the expressive filter: played on the model
    // it was made for, then retargeted like a capture (the filtered legs come out as 足ＩＫ
    // keys); bones without a humanoid role carry over by name.
    rt::MmdSkeleton source_model_skeleton;
    const rt::MmdSkeleton* made_for = &target;
    if (!o.source_model.empty()) {
      f::Warnings w;
      auto source_model = load_model(o.source_model, w);
      err_text += warning_lines(o.source_model, w);
      if (!source_model.ok()) {
        blame = o.source_model;
        return source_model.error();
      }
      source_model_skeleton = std::move(source_model.value());
      made_for = &source_model_skeleton;
    }
    const rt::MmdSource source = rt::mmd_to_canonical(input, *made_for);
    rt::Skeleton skeleton = source.skeleton;
    c.map = rt::assign_roles(skeleton, user_map);
    c.beats = choose_grid(skeleton, source.motion, beats);
    set_beats(c, filter_options);
    rt::Motion motion = source.motion;
    if (c.styled) {
      if (on_stage) on_stage(Stage::kStyle);
      // Passages with physics off keep their timing (the switches stay at their frames).
      filter_options.held_timing = rt::input_keys::physics_off_spans(input, f::last_frame(input));
      motion = expressive::apply_style(skeleton, source.motion, c.preset, filter_options, &c.style_report);
    }
    ro.source_on_mmd_ground = true;
    c.result = rt::retarget(skeleton, motion, target, ro);
    if (c.styled && c.style_report.held_segments > 0) {
      std::string spans;
      for (const auto& [first, last] : filter_options.held_timing)
        spans += (spans.empty() ? "" : ", ") + std::to_string(first) + "-" + std::to_string(last);
      c.result.notes.push_back(tr(msg::kPhysicsTimingHeld, c.style_report.held_segments, spans));
    }
    seed_from_input(input, target, o, c);
  }
  c.vmd = rt::to_vmd(c.result, target);
  // With --keys dense these are the file's keys of the bones passed by name; otherwise place_keys
  // writes them (ReductionOptions::fixed_keys).
  c.vmd.bones.insert(c.vmd.bones.end(), c.seeds.fixed_keys.begin(), c.seeds.fixed_keys.end());
  c.vmd.morphs = input.morphs;
  c.vmd.cameras = input.cameras;
  c.vmd.lights = input.lights;
  c.vmd.shadows = input.shadows;
  if (o.ik) c.vmd.show_ik = input.show_ik;
  return c;
}

// Whether a capture is a dancer odoru can convert (issue 11): some frames, the hips and at least
// two limbs (an arm: upper and lower arm; a leg: thigh and shin). The error lists what was
// found and points to --map.
std::optional<f::Diagnostic> not_a_dancer(const rt::BvhSource& source, const rt::MapReport& map) {
  const rt::Skeleton& s = source.skeleton;
  if (source.motion.frames == 0) return option_error(tr(msg::kNoFrames));
  int limbs = 0;
  for (auto [a, b] : {std::pair{rt::Role::kLeftUpperArm, rt::Role::kLeftLowerArm},
                      std::pair{rt::Role::kRightUpperArm, rt::Role::kRightLowerArm},
                      std::pair{rt::Role::kLeftUpperLeg, rt::Role::kLeftLowerLeg},
                      std::pair{rt::Role::kRightUpperLeg, rt::Role::kRightLowerLeg}})
    if (s.find(a) >= 0 && s.find(b) >= 0) ++limbs;
  if (s.find(rt::Role::kHips) >= 0 && limbs >= 2) return std::nullopt;
  std::string found;
  for (const auto& [name, role] : map.mapped) found += fmt::format(" {}={}", name, rt::role_name(role));
  return option_error(tr(msg::kNotADancer, s.joints.size(), found.empty() ? tr(msg::kNothingMapped) : found, limbs));
}

// What the summary says about a capture that converts but is not a whole, sound dancer: no legs
// (they stay at rest), or bone lengths no body has (by joint name).
std::string dancer_warnings(const rt::BvhSource& source) {
  const rt::Skeleton& s = source.skeleton;
  std::string out;
  if (s.find(rt::Role::kLeftUpperLeg) < 0 && s.find(rt::Role::kRightUpperLeg) < 0) out += tr(msg::kNoLegs);
  auto length = [&](rt::Role child) {  // metres from the joint's parent at rest
    const int j = s.find(child);
    return j >= 0 ? s.joints[j].offset.norm() : 0.0;
  };
  for (auto [thigh, knee, ankle, toes] :
       {std::tuple{rt::Role::kLeftUpperLeg, rt::Role::kLeftLowerLeg, rt::Role::kLeftFoot, rt::Role::kLeftToes},
        std::tuple{rt::Role::kRightUpperLeg, rt::Role::kRightLowerLeg, rt::Role::kRightFoot, rt::Role::kRightToes}}) {
    (void)thigh;
    const double thigh_m = length(knee), shin_m = length(ankle), foot_m = length(toes);
    // A body's shin is 0.8-1.2 of its thigh and its toes sit 10-20 cm from the ankle: 3x and
    // 0.5 m are far outside any dancer, and inside what a broken export gives.
    if (thigh_m > 0 && shin_m > 0 && (shin_m > 3 * thigh_m || thigh_m > 3 * shin_m))
      out += tr(msg::kBrokenShin, s.joints[s.find(ankle)].name, shin_m, thigh_m);
    if (foot_m > 0.5) out += tr(msg::kBrokenToe, s.joints[s.find(toes)].name, foot_m);
  }
  return out;
}

// A calibration T-pose opening the capture (issue 11): found, reported, and unless
// --keep-calibration-frame given the first dance frame's pose (times kept), so the VMD does not
// snap out of a T-pose. Returns the summary line, empty when there is none.
std::string calibration_line(rt::BvhSource& source, const ConvertOptions& o) {
  const rt::CalibrationFrames cal = rt::find_calibration_frames(source.skeleton, source.motion);
  if (cal.count == 0) return {};
  if (o.keep_calibration_frame) return tr(msg::kCalibrationKept, cal.count - 1, cal.jump_deg);
  rt::hold_first_dance_frame(source.motion, cal.count);
  return tr(msg::kCalibrationHeld, cal.count - 1, cal.jump_deg, cal.count);
}

// A capture: resampled to 30 fps, through the style, retargeted onto the model.
f::Result<Converted> convert_bvh(f::BvhMotion& bvh, const fs::path& in, const expressive::StylePreset& preset,
                                 const rt::MmdSkeleton& target,
                                 const std::vector<rt::MapEntry>& user_map, const ConvertOptions& o, const GridRequest& beats,
                                 const StageListener& on_stage) {
  Converted c;
  c.preset = preset;
  c.styled = !expressive::is_identity(preset, o.strength);
  rt::BvhSource source = rt::bvh_to_canonical(bvh);
  // Read into the source's motion: the file's values go (the 5-minute dance's are 6.7 MB); its
  // joints and channels stay (the style reads their Euler orders).
  std::vector<double>().swap(bvh.values);
  c.map = rt::assign_roles(source.skeleton, user_map);
  rt::stand_upright(source, o.up);
  if (auto problem = not_a_dancer(source, c.map)) return *problem;
  if (o.rest_frame && *o.rest_frame >= source.motion.frames) {
    return option_error(tr(msg::kRestFramePast, *o.rest_frame, source.motion.frames == 0 ? 0 : source.motion.frames - 1));
  }
  const std::string calibration = calibration_line(source, o);
  rt::RetargetOptions ro;
  ro.ik = o.ik;
  ro.threads = o.threads;
  ro.plant_feet = !o.feet_follow;
  rt::Motion at30 = rt::resample(source.skeleton, source.motion, 30.0, o.smooth);
  // Resampled: the source rate's poses go (15 MB for the 5-minute dance at 40 fps); its frame
  // count and rate stay for the summary and --rest-frame.
  std::vector<rt::Quat>().swap(source.motion.rotations);
  std::vector<rt::Vec3>().swap(source.motion.root_positions);
  if (o.rest_frame) {
    // The rest frame is given in the source's frames; the 30 fps frame at the same time.
    ro.rest_frame =
        static_cast<std::size_t>(std::llround(static_cast<double>(*o.rest_frame) * 30.0 / source.motion.fps));
  }
  expressive::StyleOptions filter_options = style_options(o.strength, o.part, o.bpm, o.beat_offset);
  if (!o.dense_keys || c.styled) c.beats = choose_grid(source.skeleton, at30, beats);
  set_beats(c, filter_options);
  if (c.styled) {
    if (on_stage) on_stage(Stage::kStyle);
    filter_options.euler_orders = expressive::bvh_euler_orders(bvh);
    const rt::Motion filtered = expressive::apply_style(source.skeleton, at30, c.preset, filter_options, &c.style_report);
    at30 = rt::Motion{};  // styled: the plain poses (11 MB) go before the retarget's arrays come
    if (on_stage) on_stage(Stage::kRetarget);
    c.result = rt::retarget(source.skeleton, filtered, target, ro);
  } else {
    if (on_stage) on_stage(Stage::kRetarget);
    c.result = rt::retarget(source.skeleton, at30, target, ro);
  }
  c.vmd = rt::to_vmd(c.result, target);
  c.source_line = tr(msg::kSourceBvh, f::path_utf8(in), source.skeleton.joints.size(), source.motion.frames,
                     source.motion.fps, source.unit, source.height,
                     c.map.prefix.empty() ? c.map.convention : tr(msg::kNamesAfterPrefix, c.map.convention, c.map.prefix));
  if (bvh.names_shift_jis) c.source_line += tr(msg::kNamesShiftJis, bvh.names_shift_jis);
  if (source.units_from_take) c.source_line += tr(msg::kUnitsFromTake);
  if (source.up != "+Y") c.source_line += tr(msg::kUpTurned, source.up);
  c.source_line += calibration + dancer_warnings(source);
  return c;
}

// Keys on the song's beat (issue 5): fitted Béziers on grid subdivisions, the error measured
// independently on the model. With --keys dense, one key per frame as converted.
Keys place_keys(Converted& c, const rt::MmdSkeleton& target, const ConvertOptions& o) {
  Keys k;
  if (o.dense_keys || c.kept_keys) return k;
  // The grid chosen before the style (cli/beats.h): the song's beats, --bpm, or a trusted
  // motion tempo; none: keys placed freely ("tempo unclear").
  k.tempo_line = c.beats.tempo_line;
  rt::ReductionOptions ropt = c.seeds;  // VMD input: its key frames and bones passed by name
  if (c.beats.grid && c.beats.grid->valid()) {
    ropt.grid = *c.beats.grid;
    k.bpm = c.beats.grid->bpm;
    k.offset = c.beats.grid->offset;
  }
  ropt.tolerance = o.tolerance;
  // The expressive filter's segment boundaries are keys too: the poses it keeps exactly.
  // (Not for VMD input: its own key frames are the keys there, more only where the error wants.)
  if (c.styled && !c.vmd_input)
    for (std::size_t i = 1; i < c.style_report.segments.size(); ++i)
      ropt.forced_frames.push_back(static_cast<std::uint32_t>(c.style_report.segments[i].first));
  ropt.threads = o.threads;
  // c.vmd is the dense conversion (to_vmd, then the bones passed by name): the reference as is;
  // c.result's poses are freed once read (only its frame count and notes are used after).
  c.vmd = rt::reduce_dense_vmd(c.result, target, ropt, k.reduction, std::move(c.vmd));
  return k;
}

// The style line's timing: the segments' letters (the first 12), "A on every segment" for a
// one-letter preset, or "kept" when the preset's amount is 0 (no warp, whatever the letters).
std::string timing_said(const expressive::TimingParams& t, const std::string& letters) {
  if (!(t.amount_seconds > 0)) return tr(msg::kTimingKept);
  const std::string shown = letters.size() > 12 ? letters.substr(0, 12) + "..." : letters;
  if (t.pattern == expressive::TimingPattern::kSame)
    return fmt::format("{} ({})", tr(msg::kTimingAllSame, t.start_with_b ? 'B' : 'A'), shown);
  return shown;
}

// The summary a user reads: what came in, how it was mapped, what went out.
std::string summary(const Converted& c, const Keys& k, const fs::path& out, const rt::MmdSkeleton& target,
                    const ConvertOptions& o) {
  std::string s = c.source_line;
  std::string mapped;
  for (const auto& [name, role] : c.map.mapped) mapped += fmt::format(" {}={}", name, rt::role_name(role));
  if (!mapped.empty()) s += tr(msg::kMapped, mapped);
  if (!c.map.ignored.empty() && !c.vmd_input) {
    std::string ignored;
    for (const auto& n : c.map.ignored) ignored += " " + n;
    s += tr(msg::kIgnored, ignored);
  }
  for (const auto& p : c.map.problems) s += tr(msg::kNote, p);
  for (const auto& n : c.result.notes) s += tr(msg::kNote, render_note(n));
  s += tr(msg::kWritten, f::path_utf8(out), c.vmd.bones.size(), c.result.track.frames,
          o.model.empty() ? tr(msg::kDefaultSkeleton) : f::path_utf8(o.model), target.model_name, c.result.scale,
          tr(o.ik ? msg::kOn : msg::kOff));
  const expressive::StyleReport& r = c.style_report;
  if (c.styled) {
    s += tr(msg::kStyleLine, c.preset.name, tr(c.preset.from_paper ? msg::kFromPaper : msg::kNotFromPaper), o.strength,
            r.segments.size(), r.part, timing_said(c.preset.timing, r.letters), r.knee.ratio);
    if (c.preset.fix_feet && r.knee.ratio != 1.0)
      s += tr(msg::kFeetLine, r.feet.after.penetration_max_cm, r.feet.after.sliding_cm_per_s,
              r.feet.before.sliding_cm_per_s, r.feet.after.root_height_range_cm, r.feet.before.root_height_range_cm);
    s += "\n";
  } else if (o.style != "none") {
    s += tr(msg::kStyleNothing, c.preset.name, o.strength);
  }
  if (c.kept_keys) {
    s += tr(msg::kKeptKeys, c.vmd.bones.size(), c.kept_bones);
  } else if (!o.dense_keys) {
    const rt::ReductionReport& red = k.reduction;
    s += fmt::format("  {}\n", k.tempo_line);
    const double kept =
        red.keys_before ? 100.0 * static_cast<double>(red.keys_after) / static_cast<double>(red.keys_before) : 0.0;
    // No bone errs at all (a one-frame take, a motion that holds still): no place to name.
    if (red.worst_bone.empty() && red.max_error == 0)
      s += tr(msg::kKeysLineExact, red.keys_before, red.keys_after, kept, 100 * red.on_quarter_beat);
    else
      s += tr(msg::kKeysLine, red.keys_before, red.keys_after, kept, 100 * red.on_quarter_beat, red.max_error,
              red.max_error * 8, red.worst_bone, red.worst_frame, red.p99_error, o.tolerance);
  }
  return s;
}

// --report: the figures as JSON (keys stay English: it is for programs).
std::string report_json(const Converted& c, const Keys& k, const fs::path& in, const fs::path& out,
                        const ConvertOptions& o) {
  const rt::ReductionReport& red = k.reduction;
  nlohmann::json report = {
      {"input", f::path_utf8(in)},
      {"output", f::path_utf8(out)},
      {"frames", c.result.track.frames},
      {"keys", c.kept_keys ? "kept" : o.dense_keys ? "dense" : "beat"},
      {"bpm", k.bpm},
      {"bpm_source", c.beats.source},
      {"song_offset_seconds", c.beats.song_offset_seconds},
      {"beats", c.beats.grid ? c.beats.grid->beats.size() : 0},
      {"bpm_confidence", c.tempo.confidence},
      {"beat_offset", k.offset},
      {"tolerance_units", o.tolerance},
      {"keys_before", o.dense_keys || c.kept_keys ? c.vmd.bones.size() : red.keys_before},
      {"keys_after", c.vmd.bones.size()},
      {"max_error_units", red.max_error},
      {"max_error_cm", red.max_error * 8},
      {"p99_error_units", red.p99_error},
      {"worst_bone", red.worst_bone},
      {"worst_frame", red.worst_frame},
      {"on_quarter_beat", red.on_quarter_beat},
      {"scale_units_per_metre", c.result.scale},
      {"style", c.styled ? c.preset.name : std::string("none")},
      {"strength", o.strength},
  };
  if (c.styled) {
    nlohmann::json segs = nlohmann::json::array();
    for (const auto& sg : c.style_report.segments) segs.push_back({sg.first, sg.last});
    report["segments"] = segs;
    report["letters"] = c.style_report.letters;
  }
  return report.dump(2) + "\n";
}

f::Result<std::vector<rt::MapEntry>> load_user_map(const fs::path& map) {
  if (map.empty()) return std::vector<rt::MapEntry>{};
  auto bytes = f::read_file(map);
  if (!bytes.ok()) return bytes.error();
  const std::string text(bytes.value().begin(), bytes.value().end());
  return rt::parse_bone_map(text);
}

}  // namespace

ConvertOutcome convert_one(const fs::path& in, const fs::path& out, const ConvertOptions& o, const StageListener& on_stage) {
  ConvertOutcome outcome;
  auto failed = [&](const fs::path& file, const f::Diagnostic& d) {
    outcome.err_text += error_line(file, d);
    outcome.status = 1;
    return outcome;
  };
  if (auto bad = check_output(in, out, o)) return failed(bad->file, bad->diagnostic);
  if (on_stage) on_stage(Stage::kRead);

  // Target skeleton.
  rt::MmdSkeleton model_skeleton;
  const rt::MmdSkeleton* target = &rt::default_skeleton();
  if (!o.model.empty()) {
    f::Warnings w;
    auto m = load_model(o.model, w);
    outcome.err_text += warning_lines(o.model, w);
    if (!m.ok()) return failed(o.model, m.error());
    model_skeleton = std::move(m.value());
    target = &model_skeleton;
  }
  auto user_map = load_user_map(o.map);
  if (!user_map.ok()) return failed(o.map, user_map.error());
  // The style once, before the input is read (a misspelt style is reported first, as before).
  auto style = load_style(o.style);
  if (!style.ok()) return failed(in, style.error());

  auto bytes = f::load_file(in);
  if (!bytes.ok()) return failed(in, bytes.error());
  f::Warnings warnings;
  // The beats: the song's (read before the dance, so a bad song writes nothing), --bpm's, or
  // the motion's when it can be trusted (cli/beats.h).
  std::optional<expressive::SongAnalysis> song;
  if (!o.song.empty()) {
    auto s = load_song(o.song);
    if (!s.ok()) return failed(o.song, s.error());
    song = std::move(s.value());
  } else if (o.strength_auto) {
    return failed(in, option_error(tr(msg::kStrengthAutoNeedsSong)));
  }
  const GridRequest beats{song ? &*song : nullptr, o.bpm, o.beat_offset, !o.dense_keys && !o.bpm, o.strength_auto,
                          o.strength, o.threads};
  f::Result<Converted> converted = f::Diagnostic{};
  fs::path blame = in;  // the file a conversion error is about
  if (f::looks_like_vmd(bytes.value())) {
    auto input = f::read_vmd(bytes.value(), warnings);
    bytes = f::FileBytes{};  // decoded: the file's pages go back before the conversion's arrays come
    if (!input.ok()) return failed(in, input.error());
    if (auto cut = first_cut(warnings)) {
      cut->what += "; converting the rest would lose part of the dance (odoru rewrite saves what reads)";
      return failed(in, *cut);
    }
    outcome.err_text += warning_lines(in, warnings);
    converted = convert_vmd(input.value(), in, style.value(), *target, user_map.value(), o, beats, on_stage, outcome.err_text, blame);
  } else if (f::looks_like_bvh(bytes.value())) {
    auto bvh = f::read_bvh(bytes.value(), warnings, f::BvhValues::kKeep, static_cast<unsigned>(o.threads));
    bytes = f::FileBytes{};
    if (!bvh.ok()) return failed(in, bvh.error());
    outcome.err_text += warning_lines(in, warnings);
    converted = convert_bvh(bvh.value(), in, style.value(), *target, user_map.value(), o, beats, on_stage);
  } else {
    return failed(in, {tr(msg::kConvertReads), "signature", 0, 0, f::Problem::kNotThisFormat});
  }
  if (!converted.ok()) return failed(blame, converted.error());
  Converted& c = converted.value();

  if (!o.dense_keys && on_stage) on_stage(Stage::kKeys);
  const Keys keys = place_keys(c, *target, o);

  if (on_stage) on_stage(Stage::kWrite);
  const std::vector<std::uint8_t> file = f::write_vmd(c.vmd);
  const f::Overwrite overwrite = o.force ? f::Overwrite::kAllow : f::Overwrite::kRefuse;
  auto done = f::write_file_atomic(out, file, overwrite);
  if (!done.ok()) return failed(out, done.error());
  outcome.written = out;
  outcome.keys = c.vmd.bones.size();
  outcome.reduced = !o.dense_keys;
  outcome.max_error = keys.reduction.max_error;
  if (!o.quiet) outcome.out_text = summary(c, keys, out, *target, o);
  if (!o.report.empty()) {
    const std::string text = report_json(c, keys, in, out, o);
    auto written = f::write_file_atomic(
        o.report, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()), overwrite);
    if (!written.ok()) return failed(o.report, written.error());
  }
  return outcome;
}

int convert_file(const fs::path& in, const fs::path& out, const ConvertOptions& o) {
  const ConvertOutcome r = convert_one(in, out, o);
  if (!r.err_text.empty()) write_text(Stream::kErr, r.err_text);
  if (!r.out_text.empty()) write_text(Stream::kOut, r.out_text);
  return r.status;
}

}  // namespace odoru::cli
