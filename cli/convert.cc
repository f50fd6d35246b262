#include "cli/convert.h"

#include "cli/common.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <span>
#include <string>
#include <system_error>

#include "formats/bvh.h"
#include "formats/file_io.h"
#include "formats/pmd.h"
#include "formats/pmx.h"
#include "formats/vmd.h"
#include "retarget/bone_map.h"
#include "expressive/tempo.h"
#include "expressive/style.h"
#include "retarget/bvh_source.h"
#include "retarget/key_reduction.h"
#include "retarget/mmd_source.h"
#include "retarget/mmd_skeleton.h"
#include "retarget/retarget.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace rt = odoru::retarget;
namespace fs = std::filesystem;


f::Result<expressive::StylePreset> load_style(const std::string& style) {
  if (auto builtin = expressive::builtin_style(style)) return *builtin;
  const fs::path path(std::u8string(style.begin(), style.end()));
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    std::string names;
    for (auto n : expressive::builtin_style_names()) names += fmt::format("{}{}", names.empty() ? "" : ", ", n);
    return f::Diagnostic{fmt::format("--style {}: no such built-in style ({}) and no such file", style, names),
                         "options", 0, 0};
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

int convert_file(const fs::path& in, const fs::path& out, const ConvertOptions& o) {
  std::error_code ec;
  if (fs::exists(out, ec) && fs::equivalent(in, out, ec)) {
    return fail(out, {"the output is the input; odoru never overwrites an input", "write", 0, 0});
  }
  if (!o.force && fs::exists(out, ec)) {
    return fail(out, {"output exists; pass --force to overwrite it", "write", 0, 0});
  }

  // Target skeleton.
  rt::MmdSkeleton model_skeleton;
  const rt::MmdSkeleton* target = &rt::default_skeleton();
  if (!o.model.empty()) {
    auto m = load_model(o.model);
    if (!m.ok()) return fail(o.model, m.error());
    model_skeleton = std::move(m.value());
    target = &model_skeleton;
  }

  std::vector<rt::MapEntry> user_map;
  if (!o.map.empty()) {
    auto bytes = f::read_file(o.map);
    if (!bytes.ok()) return fail(o.map, bytes.error());
    const std::string text(bytes.value().begin(), bytes.value().end());
    auto parsed = rt::parse_bone_map(text);
    if (!parsed.ok()) return fail(o.map, parsed.error());
    user_map = std::move(parsed.value());
  }

  auto style = load_style(o.style);
  if (!style.ok()) return fail(in, style.error());
  expressive::StylePreset preset = style.value();
  expressive::StyleOptions filter_options = style_options(o.strength, o.part, o.bpm, o.beat_offset);
  const bool styled = !expressive::is_identity(preset, o.strength);
  expressive::StyleReport style_report;

  auto bytes = f::read_file(in);
  if (!bytes.ok()) return fail(in, bytes.error());
  f::Warnings warnings;
  rt::RetargetOptions ro;
  ro.ik = o.ik;
  rt::RetargetResult result;
  f::VmdMotion vmd;
  std::string source_summary;
  rt::MapReport map;
  // The canonical motion the tempo is estimated from (only when keys go on a beat grid and no
  // --bpm is given).
  const bool estimate = !o.dense_keys && !o.bpm;
  expressive::TempoEstimate tempo;
  if (f::looks_like_vmd(bytes.value())) {
    // An MMD dance: played on the target model as MMD plays it, then written back as dense keys
    // with the legs' IK recomputed. Morph, camera, light and shadow keys pass through.
    auto input = f::read_vmd(bytes.value(), warnings);
    if (!input.ok()) return fail(in, input.error());
    warn_all(in, warnings);
    if (o.rest_frame) return fail(in, {"--rest-frame applies to BVH input only", "options", 0, 0});
    if (o.source_model.empty() && !styled) {
      result = rt::bake_vmd(input.value(), *target, ro);
      if (estimate) {
        const rt::MmdSource as_played = rt::mmd_to_canonical(input.value(), *target);
        tempo = expressive::estimate_tempo(as_played.skeleton, as_played.motion);
      }
    } else {
      // Onto another model's proportions, or through the expressive filter: played on the model
      // it was made for, then retargeted like a capture (the filtered legs come out as 足ＩＫ
      // keys); bones without a humanoid role carry over by name.
      rt::MmdSkeleton source_model_skeleton;
      const rt::MmdSkeleton* made_for = target;
      if (!o.source_model.empty()) {
        auto source_model = load_model(o.source_model);
        if (!source_model.ok()) return fail(o.source_model, source_model.error());
        source_model_skeleton = std::move(source_model.value());
        made_for = &source_model_skeleton;
      }
      const rt::MmdSource source = rt::mmd_to_canonical(input.value(), *made_for);
      rt::Skeleton skeleton = source.skeleton;
      map = rt::assign_roles(skeleton, user_map);
      if (estimate) tempo = expressive::estimate_tempo(skeleton, source.motion);
      filter_options.estimated_bpm = tempo.bpm;
      const rt::Motion motion =
          styled ? expressive::apply_style(skeleton, source.motion, preset, filter_options, &style_report) : source.motion;
      ro.source_on_mmd_ground = true;
      result = rt::retarget(skeleton, motion, *target, ro);
      rt::pass_through(source, *made_for, *target, result.scale * rt::kMetresPerMmdUnit, result);
    }
    vmd = rt::to_vmd(result, *target);
    vmd.morphs = input.value().morphs;
    vmd.cameras = input.value().cameras;
    vmd.lights = input.value().lights;
    vmd.shadows = input.value().shadows;
    if (o.ik) vmd.show_ik = input.value().show_ik;
    source_summary = fmt::format("{}: VMD, {} bone keys, frames 0-{}", f::path_utf8(in),
                                 input.value().bones.size(), f::last_frame(input.value()));
  } else if (f::looks_like_bvh(bytes.value())) {
    auto bvh = f::read_bvh(bytes.value(), warnings);
    if (!bvh.ok()) return fail(in, bvh.error());
    warn_all(in, warnings);
    rt::BvhSource source = rt::bvh_to_canonical(bvh.value());
    map = rt::assign_roles(source.skeleton, user_map);
    if (o.rest_frame && *o.rest_frame >= source.motion.frames) {
      return fail(in, {fmt::format("--rest-frame {} is past the last frame ({})", *o.rest_frame,
                                   source.motion.frames == 0 ? 0 : source.motion.frames - 1),
                       "options", 0, 0});
    }
    const rt::Motion at30 = rt::resample(source.skeleton, source.motion, 30.0);
    if (o.rest_frame) {
      // The rest frame is given in the source's frames; the 30 fps frame at the same time.
      ro.rest_frame = static_cast<std::size_t>(
          std::llround(static_cast<double>(*o.rest_frame) * 30.0 / source.motion.fps));
    }
    if (estimate) tempo = expressive::estimate_tempo(source.skeleton, at30);
    filter_options.estimated_bpm = tempo.bpm;
    if (styled) {
      filter_options.euler_orders = expressive::bvh_euler_orders(bvh.value());
      const rt::Motion filtered = expressive::apply_style(source.skeleton, at30, preset, filter_options, &style_report);
      result = rt::retarget(source.skeleton, filtered, *target, ro);
    } else {
      result = rt::retarget(source.skeleton, at30, *target, ro);
    }
    vmd = rt::to_vmd(result, *target);
    source_summary = fmt::format("{}: {} joints, {} frames at {:.4g} fps, units {} ({:.3f} m tall), bone names: {}",
                                 f::path_utf8(in), source.skeleton.joints.size(), source.motion.frames,
                                 source.motion.fps, source.unit, source.height, map.convention);
  } else {
    return fail(in, {"convert reads BVH and VMD files; this is neither", "signature", 0, 0});
  }
  // Keys on the song's beat (issue 5): fitted Béziers on grid subdivisions, the error measured
  // independently on the model.
  rt::ReductionReport reduction;
  std::string tempo_line;
  double bpm = 0, offset = 0;
  if (!o.dense_keys) {
    if (o.bpm) {
      bpm = *o.bpm;
      offset = o.beat_offset.value_or(0.0);
      tempo_line = fmt::format("tempo {:.2f} BPM (given), first beat at frame {:.2f}", bpm, offset);
    } else if (tempo.bpm > 0) {
      bpm = tempo.bpm;
      offset = o.beat_offset.value_or(tempo.beat_offset);  // estimated on the 30 fps motion
      tempo_line = fmt::format("tempo {:.2f} BPM (estimated from the motion, confidence {:.2f}), "
                               "first beat at frame {:.2f}", bpm, tempo.confidence, offset);
    } else {
      tempo_line = "tempo: none found in the motion; keys placed freely";
    }
    rt::ReductionOptions ropt;
    if (bpm > 0) ropt.grid = rt::BeatGrid{bpm, offset};
    ropt.tolerance = o.tolerance;
    // The expressive filter's segment boundaries are keys too: the poses it keeps exactly.
    if (styled)
      for (std::size_t k = 1; k < style_report.segments.size(); ++k)
        ropt.forced_frames.push_back(static_cast<std::uint32_t>(style_report.segments[k].first));
    vmd = rt::reduce_keys(result, *target, ropt, reduction, vmd);
  }
  const std::vector<std::uint8_t> file = f::write_vmd(vmd);
  auto done = f::write_file_atomic(out, file, o.force ? f::Overwrite::kAllow : f::Overwrite::kRefuse);
  if (!done.ok()) return fail(out, done.error());

  if (!o.quiet) {
    fmt::print("{}\n", source_summary);
    std::string mapped;
    for (const auto& [name, role] : map.mapped) mapped += fmt::format(" {}={}", name, rt::role_name(role));
    if (!mapped.empty()) fmt::print("  mapped:{}\n", mapped);
    if (!map.ignored.empty() && !f::looks_like_vmd(bytes.value())) {
      std::string ignored;
      for (const auto& n : map.ignored) ignored += " " + n;
      fmt::print("  ignored (no role; their motion reaches the model through their children):{}\n", ignored);
    }
    for (const auto& p : map.problems) fmt::print("  note: {}\n", p);
    for (const auto& n : result.notes) fmt::print("  note: {}\n", n);
    fmt::print("{}: {} bone keys, {} frames at 30 fps on {} ({}), scale {:.3f} units/m, IK {}\n",
               f::path_utf8(out), vmd.bones.size(), result.track.frames,
               o.model.empty() ? std::string("odoru's default skeleton") : f::path_utf8(o.model),
               target->model_name, result.scale, o.ik ? "on" : "off");
    if (styled) {
      fmt::print("  style {}{} at strength {:.2f}: {} segments cut at the Weight Effort minima of the {}, "
                 "timing {}, knees x{:.3f} at each deepest bend",
                 preset.name, preset.from_paper ? " (the paper's)" : " (not from the paper)",
                 o.strength, style_report.segments.size(), style_report.part,
                 style_report.letters.size() > 12 ? style_report.letters.substr(0, 12) + "..." : style_report.letters,
                 style_report.knee.ratio);
      if (preset.fix_feet && style_report.knee.ratio != 1.0)
        fmt::print("; feet: floor penetration {:.2f} cm, toe sliding {:.2f} cm/s (input {:.2f}), body up-down {:.1f} cm (input {:.1f})",
                   style_report.feet.after.penetration_max_cm, style_report.feet.after.sliding_cm_per_s,
                   style_report.feet.before.sliding_cm_per_s, style_report.feet.after.root_height_range_cm,
                   style_report.feet.before.root_height_range_cm);
      fmt::print("\n");
    } else if (o.style != "none") {
      fmt::print("  style {} at strength {:.2f} changes nothing: the plain conversion\n", preset.name, o.strength);
    }
    if (!o.dense_keys) {
      fmt::print("  {}\n", tempo_line);
      fmt::print("  keys {} -> {} ({:.1f} %), {:.0f} % on quarter beats; error max {:.4f} units "
                 "({:.2f} cm) at {} frame {}, p99 {:.4f} units (tolerance {:.3f})\n",
                 reduction.keys_before, reduction.keys_after,
                 reduction.keys_before ? 100.0 * static_cast<double>(reduction.keys_after) /
                                             static_cast<double>(reduction.keys_before)
                                       : 0.0,
                 100 * reduction.on_quarter_beat, reduction.max_error, reduction.max_error * 8,
                 reduction.worst_bone, reduction.worst_frame, reduction.p99_error, o.tolerance);
    }
  }
  if (!o.report.empty()) {
    nlohmann::json report = {
        {"input", f::path_utf8(in)},
        {"output", f::path_utf8(out)},
        {"frames", result.track.frames},
        {"keys", o.dense_keys ? "dense" : "beat"},
        {"bpm", bpm},
        {"bpm_source", o.bpm ? "given" : (tempo.bpm > 0 ? "estimated" : "none")},
        {"bpm_confidence", tempo.confidence},
        {"beat_offset", offset},
        {"tolerance_units", o.tolerance},
        {"keys_before", o.dense_keys ? vmd.bones.size() : reduction.keys_before},
        {"keys_after", vmd.bones.size()},
        {"max_error_units", reduction.max_error},
        {"max_error_cm", reduction.max_error * 8},
        {"p99_error_units", reduction.p99_error},
        {"worst_bone", reduction.worst_bone},
        {"worst_frame", reduction.worst_frame},
        {"on_quarter_beat", reduction.on_quarter_beat},
        {"scale_units_per_metre", result.scale},
        {"style", styled ? preset.name : std::string("none")},
        {"strength", o.strength},
    };
    if (styled) {
      nlohmann::json segs = nlohmann::json::array();
      for (const auto& sg : style_report.segments) segs.push_back({sg.first, sg.last});
      report["segments"] = segs;
      report["letters"] = style_report.letters;
    }
    const std::string text = report.dump(2) + "\n";
    auto written = f::write_file_atomic(o.report, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()),
                                        o.force ? f::Overwrite::kAllow : f::Overwrite::kRefuse);
    if (!written.ok()) return fail(o.report, written.error());
  }
  return 0;
}

}  // namespace odoru::cli
