#include "expressive/style.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <utility>

#include "expressive/builtin_styles.h"  // generated from expressive/styles/*.json

namespace odoru::expressive {
namespace {

using nlohmann::json;

formats::Diagnostic style_error(std::string what) { return {std::move(what), "style preset", 0, 0}; }

// A number member of `obj` into `out`, if present; an error message otherwise empty.
std::string read_number(const json& obj, const char* key, double& out, double lo, double hi) {
  if (!obj.contains(key)) return {};
  const json& v = obj.at(key);
  if (!v.is_number()) return fmt::format("\"{}\" must be a number", key);
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < lo || x > hi) return fmt::format("\"{}\" is {}; expected {} to {}", key, x, lo, hi);
  out = x;
  return {};
}

// "provenance" (informative: checked for shape, never used by the filter).
std::string read_provenance(const json& v, StyleProvenance& out) {
  if (!v.is_object()) return "\"provenance\" must be an object";
  auto text = [](const json& obj, const char* key, std::string& dst) -> std::string {
    if (!obj.contains(key)) return {};
    if (!obj.at(key).is_string()) return fmt::format("\"{}\" must be a string", key);
    dst = obj.at(key).get<std::string>();
    return {};
  };
  std::string e = text(v, "date", out.date);
  if (e.empty()) e = text(v, "tool", out.tool);
  if (e.empty() && v.contains("pairs")) {
    const json& pairs = v.at("pairs");
    if (!pairs.is_array()) return "\"pairs\" must be an array";
    for (const json& item : pairs) {
      if (!item.is_object()) return "each of \"pairs\" must be an object";
      StyleProvenance::Pair pair;
      for (auto [key, file] : {std::pair<const char*, StyleProvenance::File*>{"natural", &pair.natural},
                               std::pair<const char*, StyleProvenance::File*>{"styled", &pair.styled}}) {
        if (!item.contains(key)) continue;
        const json& f = item.at(key);
        if (!f.is_object()) return fmt::format("\"{}\" must be an object", key);
        if (e.empty()) e = text(f, "file", file->file);
        if (e.empty()) e = text(f, "sha256", file->sha256);
      }
      if (e.empty()) e = read_number(item, "speed_ratio", pair.speed_ratio, 0.01, 100);
      if (!e.empty()) return e;
      out.pairs.push_back(pair);
    }
  }
  if (e.empty() && v.contains("spread")) {
    const json& spread = v.at("spread");
    if (!spread.is_object()) return "\"spread\" must be an object";
    for (const auto& [key, value] : spread.items()) {
      if (!value.is_number()) return fmt::format("\"spread\" \"{}\" must be a number", key);
      out.spread.emplace_back(key, value.get<double>());
    }
  }
  return e;
}

}  // namespace

std::vector<std::string_view> builtin_style_names() {
  std::vector<std::string_view> names;
  for (const auto& s : kBuiltinStyles) names.push_back(s.name);
  return names;
}

std::optional<StylePreset> builtin_style(std::string_view name) {
  for (const auto& s : kBuiltinStyles) {
    if (s.name != name) continue;
    auto p = parse_style(s.json);
    if (p.ok()) return p.value();
  }
  return std::nullopt;
}

std::string_view part_choice_name(PartChoice p) {
  switch (p) {
    case PartChoice::kPaper: return "paper";
    case PartChoice::kAuto: return "auto";
    case PartChoice::kLegs: return "legs";
    case PartChoice::kArms: return "arms";
    case PartChoice::kTrunk: return "trunk";
  }
  return "paper";
}

std::optional<PartChoice> part_choice_from_name(std::string_view name) {
  for (PartChoice p : {PartChoice::kPaper, PartChoice::kAuto, PartChoice::kLegs, PartChoice::kArms, PartChoice::kTrunk})
    if (part_choice_name(p) == name) return p;
  return std::nullopt;
}

formats::Result<StylePreset> parse_style(std::string_view text) {
  const json doc = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return style_error("not valid JSON");
  if (!doc.is_object()) return style_error("a style preset is a JSON object");
  StylePreset p;
  if (!doc.contains("name") || !doc.at("name").is_string()) return style_error("\"name\" (a string) is missing");
  p.name = doc.at("name").get<std::string>();
  if (doc.contains("from_paper")) {
    if (!doc.at("from_paper").is_boolean()) return style_error("\"from_paper\" must be true or false");
    p.from_paper = doc.at("from_paper").get<bool>();
  } else {
    p.from_paper = false;
  }
  if (doc.contains("about") && doc.at("about").is_string()) p.about = doc.at("about").get<std::string>();
  if (doc.contains("weight_effort")) {
    const json& v = doc.at("weight_effort");
    if (v == "euler") p.weight_effort = WeightEffortKind::kEuler;
    else if (v == "speed") p.weight_effort = WeightEffortKind::kSpeed;
    else return style_error("\"weight_effort\" must be \"euler\" or \"speed\"");
  }
  if (doc.contains("part")) {
    const json& v = doc.at("part");
    const auto c = v.is_string() ? part_choice_from_name(v.get<std::string>()) : std::nullopt;
    if (!c) return style_error("\"part\" must be \"paper\", \"auto\", \"legs\", \"arms\" or \"trunk\"");
    p.part = *c;
  }
  auto section = [&](const char* key) -> const json* {
    if (!doc.contains(key)) return nullptr;
    return &doc.at(key);
  };
  std::string e;
  if (const json* s = section("segments")) {
    if (!s->is_object()) return style_error("\"segments\" must be an object");
    if (e.empty()) e = read_number(*s, "low_quantile", p.segments.low_quantile, 0, 1);
    if (e.empty()) e = read_number(*s, "window_seconds", p.segments.window_seconds, -1, 60);
    if (e.empty()) e = read_number(*s, "min_rise", p.segments.min_rise, 0, 1);
    if (e.empty()) e = read_number(*s, "min_seconds", p.segments.min_seconds, 0, 60);
  }
  if (const json* t = section("timing"); t && e.empty()) {
    if (!t->is_object()) return style_error("\"timing\" must be an object");
    e = read_number(*t, "amount_seconds", p.timing.amount_seconds, 0, 1);
    if (e.empty()) e = read_number(*t, "peak_fraction", p.timing.peak_fraction, 0.05, 0.95);
    if (e.empty()) e = read_number(*t, "min_rate", p.timing.min_rate, 0.01, 0.99);
    if (e.empty() && t->contains("start_with")) {
      const json& v = t->at("start_with");
      if (v == "A") p.timing.start_with_b = false;
      else if (v == "B") p.timing.start_with_b = true;
      else e = "\"start_with\" must be \"A\" or \"B\"";
    }
    if (e.empty() && t->contains("pattern")) {
      const json& v = t->at("pattern");
      if (v == "alternating") p.timing.pattern = TimingPattern::kAlternating;
      else if (v == "same") p.timing.pattern = TimingPattern::kSame;
      else e = "\"pattern\" must be \"alternating\" or \"same\"";
    }
  }
  if (const json* k = section("knee"); k && e.empty()) {
    if (!k->is_object()) return style_error("\"knee\" must be an object");
    e = read_number(*k, "ratio", p.knee_ratio, 0.5, 1.5);
  }
  if (const json* f = section("feet"); f && e.empty()) {
    if (!f->is_object()) return style_error("\"feet\" must be an object");
    if (f->contains("fix")) {
      if (!f->at("fix").is_boolean()) e = "\"fix\" must be true or false";
      else p.fix_feet = f->at("fix").get<bool>();
    }
  }
  if (const json* q = section("posture"); q && e.empty()) {
    if (!q->is_object()) return style_error("\"posture\" must be an object");
    e = read_number(*q, "up_down", p.posture.up_down, 0.25, 4);
    if (e.empty()) e = read_number(*q, "arm", p.posture.arm, 0.5, 1.5);
    if (e.empty()) e = read_number(*q, "lean", p.posture.lean, 0.25, 4);
    if (e.empty()) e = read_number(*q, "head", p.posture.head, 0.5, 1.5);
  }
  if (const json* v = section("provenance"); v && e.empty()) e = read_provenance(*v, p.provenance);
  if (!e.empty()) return style_error(e);
  return p;
}

bool is_identity(const StylePreset& preset, double strength) {
  return strength <= 0 ||
         (preset.timing.amount_seconds <= 0 && preset.knee_ratio == 1.0 && preset.posture.identity());
}

retarget::Motion apply_style(const retarget::Skeleton& skeleton, const retarget::Motion& motion,
                             const StylePreset& preset, const StyleOptions& options, StyleReport* report) {
  StyleReport local;
  StyleReport& r = report ? *report : local;
  r = StyleReport{};
  r.fps = motion.fps;
  r.frames = motion.frames;

  // 1. Weight Effort of the part, segments, letters.
  const PartChoice choice = options.part.value_or(preset.part);
  std::vector<double> gamma;
  if (choice == PartChoice::kPaper) {
    gamma = paper_weights(skeleton);
    r.part = "right leg (paper)";
  } else {
    BodyPart part = BodyPart::kLegs;
    if (choice == PartChoice::kAuto) {
      part = choose_part(skeleton, motion, options.bpm.value_or(options.estimated_bpm), &r.part_strengths);
    } else {
      part = choice == PartChoice::kArms ? BodyPart::kArms : choice == PartChoice::kTrunk ? BodyPart::kTrunk : BodyPart::kLegs;
    }
    gamma = part_weights(skeleton, part);
    r.part = body_part_name(part);
  }
  r.weight_effort = preset.weight_effort == WeightEffortKind::kEuler
                        ? weight_effort_euler(skeleton, motion, gamma, options.euler_orders)
                        : weight_effort_speed(skeleton, motion, gamma);
  r.segments = find_segments(r.weight_effort, motion.fps, preset.segments);
  // The grid (issue 12): given, or the constant one of --bpm; snapped, then cut at bars.
  std::optional<retarget::BeatGrid> grid = options.grid;
  if (!(grid && grid->valid()) && options.bpm && *options.bpm > 0) {
    grid = retarget::BeatGrid{*options.bpm, options.beat_offset * 30.0 / motion.fps};
  }
  if (grid && grid->valid())
    r.segments = snap_to_beats(r.segments, *grid, {motion.fps, options.snap_tolerance_seconds, true});
  if (options.cut_at_bars && grid && grid->valid()) r.segments = cut_at_bars(r.segments, *grid, motion.fps);
  for (std::size_t k = 0; k < r.segments.size(); ++k) r.letters += filter_letter(filter_for(k, preset.timing));

  const bool curve = !options.strength_curve.empty();
  r.identity = curve ? is_identity(preset, 1.0) : is_identity(preset, options.strength);
  if (r.identity || motion.frames < 2) {
    r.warp.resize(motion.frames);
    for (std::size_t f = 0; f < motion.frames; ++f) r.warp[f] = static_cast<double>(f);
    for (Side side : {Side::kLeft, Side::kRight}) {
      auto& s = r.knee.side[static_cast<int>(side)];
      s.before_deg = knee_angle(skeleton, motion, side);
      s.after_deg = s.before_deg;
      s.present = !s.before_deg.empty();
    }
    return motion;
  }

  // 2. Timing.
  if (curve || !options.held_timing.empty()) {
    // --strength auto: each segment at the strength of its middle frame; a held segment at 0.
    std::vector<double> per_segment;
    for (const Segment& sg : r.segments) {
      double s = curve ? options.strength_curve[std::min<std::size_t>(static_cast<std::size_t>((sg.first + sg.last) / 2),
                                                                      options.strength_curve.size() - 1)]
                       : options.strength;
      bool held = false;
      for (const auto& [first, last] : options.held_timing) held = held || (first <= sg.last && sg.first <= last);
      if (held) {
        s = 0;
        ++r.held_segments;
      }
      per_segment.push_back(s);
    }
    r.warp = TimeWarp(r.segments, motion.fps, preset.timing, per_segment).input_times();
  } else {
    r.warp = timing_warp(r.segments, motion.fps, preset.timing, options.strength);
  }
  retarget::Motion timed = apply_time_warp(motion, r.warp);
  // 3. Knees.
  retarget::Motion out = timed;
  KneeOptions knee_options;
  knee_options.strength_curve = options.strength_curve;
  apply_knee_filter(skeleton, out, preset.knee_ratio, options.strength, &r.knee, knee_options);
  // 4. Feet.
  if (preset.fix_feet && preset.knee_ratio != 1.0) fix_feet(skeleton, timed, out, FeetOptions{}, &r.feet);
  // 5. Posture (learned presets only; all ratios 1 leave `out` untouched).
  apply_posture_filter(skeleton, out, preset.posture, options.strength, &r.posture);
  return out;
}

}  // namespace odoru::expressive
