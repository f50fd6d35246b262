#include "cli/analyze.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "cli/beats.h"
#include "cli/common.h"
#include "cli/convert.h"
#include "expressive/style.h"
#include "expressive/tempo.h"
#include "formats/bvh.h"
#include "formats/file_io.h"
#include "formats/vmd.h"
#include "retarget/bone_map.h"
#include "retarget/bvh_source.h"
#include "retarget/mmd_skeleton.h"
#include "retarget/mmd_source.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace rt = odoru::retarget;
namespace ex = odoru::expressive;
namespace fs = std::filesystem;

namespace {

// ---- the SVG plot ------------------------------------------------------------------------

// A plot panel: data x in seconds, y in the panel's unit, mapped into a pixel box.
struct Panel {
  double left, top, width, height;  // pixels
  double x0, x1, y0, y1;            // data range
  double px(double x) const { return left + (x - x0) / (x1 - x0) * width; }
  double py(double y) const { return top + height - (y - y0) / (y1 - y0) * height; }
};

// A "nice" tick step (1, 2 or 5 x 10^k) giving about `count` ticks over `span`.
double tick_step(double span, int count) {
  const double raw = span / count;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * mag) return m * mag;
  return 10 * mag;
}

std::string polyline(const Panel& p, std::span<const double> y, double fps, const char* colour, const char* dash = "") {
  std::string pts;
  for (std::size_t f = 0; f < y.size(); ++f)
    pts += fmt::format("{:.1f},{:.1f} ", p.px(static_cast<double>(f) / fps), p.py(std::clamp(y[f], p.y0, p.y1)));
  return fmt::format("<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"1.2\"{} points=\"{}\"/>\n", colour,
                     *dash ? fmt::format(" stroke-dasharray=\"{}\"", dash) : std::string(), pts);
}

std::string axes(const Panel& p, const std::string& y_label, const std::string& title) {
  std::string s = fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"none\" stroke=\"#000\"/>\n",
                              p.left, p.top, p.width, p.height);
  const double xs = tick_step(p.x1 - p.x0, 10);
  for (double x = std::ceil(p.x0 / xs) * xs; x <= p.x1 + 1e-9; x += xs) {
    s += fmt::format("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#000\"/>"
                     "<text x=\"{0:.1f}\" y=\"{3:.1f}\" font-size=\"11\" text-anchor=\"middle\">{4:g}</text>\n",
                     p.px(x), p.top + p.height, p.top + p.height + 5, p.top + p.height + 17, x);
  }
  const double ys = tick_step(p.y1 - p.y0, 5);
  for (double y = std::ceil(p.y0 / ys) * ys; y <= p.y1 + 1e-9; y += ys) {
    s += fmt::format("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"#000\"/>"
                     "<text x=\"{3:.1f}\" y=\"{4:.1f}\" font-size=\"11\" text-anchor=\"end\">{5:g}</text>\n",
                     p.left - 5, p.py(y), p.left, p.left - 8, p.py(y) + 4, y);
  }
  s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"12\" text-anchor=\"middle\" "
                   "transform=\"rotate(-90 {:.1f} {:.1f})\">{}</text>\n",
                   p.left - 45, p.top + p.height / 2, p.left - 45, p.top + p.height / 2, y_label);
  s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"13\" font-weight=\"bold\">{}</text>\n", p.left,
                   p.top - 8, title);
  s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"12\" text-anchor=\"middle\">time (s, 30 fps frames / 30)</text>\n",
                   p.left + p.width / 2, p.top + p.height + 32);
  return s;
}

std::string legend(const Panel& p, const std::vector<std::pair<std::string, std::string>>& entries) {
  std::string s = fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"190\" height=\"{:.1f}\" fill=\"#fff\" "
                              "fill-opacity=\"0.85\" stroke=\"#999\"/>\n",
                              p.left + p.width - 195, p.top + 4, 15.0 * static_cast<double>(entries.size()) + 6);
  double y = p.top + 14;
  for (const auto& [colour, label] : entries) {
    s += fmt::format("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"{3}\" stroke-width=\"2\"/>"
                     "<text x=\"{4:.1f}\" y=\"{5:.1f}\" font-size=\"11\">{6}</text>\n",
                     p.left + p.width - 190, y, p.left + p.width - 165, colour, p.left + p.width - 160, y + 4, label);
    y += 15;
  }
  return s;
}

// Issue 12: the song under the W curve: its waveform envelope (grey, +-peak), its energy (dB,
// orange, right scale -60..0 dBFS) and the grid's beats (thin lines; bar lines thicker).
std::string song_panel(const Panel& p, const SongView& v) {
  std::string s = axes(p, "waveform (peak, full scale)", "Song: waveform, energy (dBFS, 0 at top, -60 at bottom) and beats");
  if (!v.peak.empty()) {
    std::string up, down;
    // One point per pixel column: the largest peak in it.
    const int columns = static_cast<int>(p.width);
    for (int c = 0; c <= columns; ++c) {
      const double t0 = p.x0 + (p.x1 - p.x0) * c / columns, t1 = p.x0 + (p.x1 - p.x0) * (c + 1) / columns;
      float pk = 0;
      for (long h = std::lround((t0 - v.start_seconds) * v.rate); h < std::lround((t1 - v.start_seconds) * v.rate); ++h)
        if (h >= 0 && h < static_cast<long>(v.peak.size())) pk = std::max(pk, v.peak[static_cast<std::size_t>(h)]);
      up += fmt::format("{:.1f},{:.1f} ", p.left + c, p.py(pk));
      down = fmt::format("{:.1f},{:.1f} ", p.left + c, p.py(-pk)) + down;
    }
    s += fmt::format("<polygon fill=\"#bbb\" stroke=\"none\" points=\"{}{}\"/>\n", up, down);
    std::string energy;
    for (int c = 0; c <= columns; c += 2) {
      const double t = p.x0 + (p.x1 - p.x0) * c / columns;
      const long h = std::lround((t - v.start_seconds) * v.rate);
      if (h < 0 || h >= static_cast<long>(v.energy_db.size())) continue;
      const double db = std::clamp(v.energy_db[static_cast<std::size_t>(h)], -60.0, 0.0);
      energy += fmt::format("{:.1f},{:.1f} ", p.left + c, p.top + p.height * (-db / 60.0));
    }
    s += fmt::format("<polyline fill=\"none\" stroke=\"#d07000\" stroke-width=\"1.2\" points=\"{}\"/>\n", energy);
  }
  for (const BeatMark& m : beat_marks(v.grid, p.x0 * 30, p.x1 * 30)) {
    s += fmt::format("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#2a2\" stroke-width=\"{3}\"/>\n",
                     p.px(m.frame / 30), p.top, p.top + p.height, m.bar ? 1.6 : 0.6);
  }
  s += legend(p, {{"#bbb", "waveform envelope"}, {"#d07000", "energy (RMS, dBFS)"}, {"#2a2", "beats (bars thicker)"}});
  return s;
}

std::string plot_svg(const ex::StyleReport& r, const std::string& title, const SongView& song) {
  const double fps = r.fps;
  const double seconds = std::max(1.0 / fps, static_cast<double>(r.frames > 0 ? r.frames - 1 : 0) / fps);
  const double w_max = std::max(1.0, ex::quantile(r.weight_effort, 0.995) * 1.1);
  Panel top{70, 40, 1000, 220, 0, seconds, 0, w_max};
  double k_lo = 180;
  for (const auto& side : r.knee.side)
    for (std::span<const double> v : {std::span<const double>(side.before_deg), std::span<const double>(side.after_deg)})
      for (double a : v) k_lo = std::min(k_lo, a);
  Panel bottom{70, 330, 1000, 220, 0, seconds, std::floor(k_lo / 10) * 10, 180};
  const bool with_song = song.grid.valid() || !song.peak.empty();
  const int height = with_song ? 880 : 600;
  std::string s = fmt::format("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
                              "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1100\" height=\"{0}\" font-family=\"sans-serif\">\n"
                              "<rect width=\"1100\" height=\"{0}\" fill=\"#fff\"/>\n", height);
  s += axes(top, "Weight Effort W (deg/frame)", fmt::format("{}: Weight Effort of the {} and segments", title, r.part));
  for (std::size_t k = 0; k < r.segments.size(); ++k) {
    const double x = static_cast<double>(r.segments[k].first) / fps;
    if (k > 0)
      s += fmt::format("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#c33\" stroke-dasharray=\"3,3\"/>\n",
                       top.px(x), top.top, top.top + top.height);
    const double mid = 0.5 * (r.segments[k].first + r.segments[k].last) / fps;
    if (k < r.letters.size())
      s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\" fill=\"#c33\" text-anchor=\"middle\">{}</text>\n",
                       top.px(mid), top.top + 12, r.letters[k]);
  }
  s += polyline(top, r.weight_effort, fps, "#1f5fbf");
  s += legend(top, {{"#1f5fbf", "W(f), eq. (1)"}, {"#c33", "segment boundary, filter letter"}});
  s += axes(bottom, "knee angle (deg, 180 = straight)", "Knee angle (thigh-shin) before and after the filter");
  const char* colours[2] = {"#1f5fbf", "#d07000"};
  const char* names[2] = {"left", "right"};
  std::vector<std::pair<std::string, std::string>> entries;
  for (int i = 0; i < 2; ++i) {
    const auto& side = r.knee.side[i];
    if (!side.present) continue;
    s += polyline(bottom, side.before_deg, fps, colours[i], "4,3");
    s += polyline(bottom, side.after_deg, fps, colours[i]);
    entries.push_back({colours[i], fmt::format("{} knee after (dashed: before)", names[i])});
  }
  s += legend(bottom, entries);
  if (with_song) s += song_panel(Panel{70, 620, 1000, 220, 0, seconds, -1, 1}, song);
  s += "</svg>\n";
  return s;
}

}  // namespace

int analyze_file(const fs::path& in, const AnalyzeOptions& o) {
  auto style = load_style(o.style);
  if (!style.ok()) return fail(in, style.error());
  ex::StyleOptions so = style_options(o.strength, o.part, o.bpm, o.beat_offset);
  auto model = load_model_or_default(o.model);
  if (!model.ok()) return fail(o.model, model.error());
  auto take = load_take(in, model.value(), "analyze");
  if (!take.ok()) return fail(in, take.error());
  const rt::Skeleton& skeleton = take.value().skeleton;
  const rt::Motion& motion = take.value().motion;
  so.euler_orders = take.value().orders;

  // The beats (issue 12): the song's, --bpm's, or the motion's when trusted (cli/beats.h).
  std::optional<ex::SongAnalysis> song;
  if (!o.song.empty()) {
    auto s = load_song(o.song);
    if (!s.ok()) return fail(o.song, s.error());
    song = std::move(s.value());
  }
  const GridChoice beats = choose_grid(skeleton, motion, {song ? &*song : nullptr, o.bpm, o.beat_offset, true});
  // The motion's own estimate is reported whatever the grid (and checked by halves).
  const ex::TempoTrust trust = beats.trust ? *beats.trust : ex::check_tempo(skeleton, motion);
  const ex::TempoEstimate& tempo = trust.whole;
  so.estimated_bpm = tempo.bpm;
  so.grid = beats.grid;
  ex::StyleReport r;
  (void)ex::apply_style(skeleton, motion, style.value(), so, &r);  // fills both knees' after_deg

  if (!o.svg.empty()) {
    const std::string svg = plot_svg(r, f::path_utf8(in.filename()), song_view(beats, song ? &*song : nullptr));
    auto done = f::write_file_atomic(o.svg, std::span(reinterpret_cast<const std::uint8_t*>(svg.data()), svg.size()),
                                     o.force ? f::Overwrite::kAllow : f::Overwrite::kRefuse);
    if (!done.ok()) return fail(o.svg, done.error());
  }
  if (o.json) {
    nlohmann::json segs = nlohmann::json::array();
    for (const auto& s : r.segments) segs.push_back({s.first, s.last});
    const nlohmann::json j = {
        {"input", f::path_utf8(in)},
        {"fps", r.fps},
        {"frames", r.frames},
        {"style", style.value().name},
        {"strength", o.strength},
        {"part", r.part},
        {"segments", segs},
        {"letters", r.letters},
        {"weight_effort", r.weight_effort},
        {"weight_effort_unit", "degrees per frame"},
        {"knee_angle", {{"left", r.knee.side[0].before_deg}, {"right", r.knee.side[1].before_deg}}},
        {"knee_angle_after", {{"left", r.knee.side[0].after_deg}, {"right", r.knee.side[1].after_deg}}},
        {"knee_angle_unit", "degrees between thigh and shin, 180 = straight"},
        {"bpm", tempo.bpm},
        {"bpm_confidence", tempo.confidence},
        {"beat_offset", tempo.beat_offset},
        {"beat_source", beats.source},
        // The grid the style's segments were snapped to and cut at (the song's, --bpm's or the
        // motion's when trusted): what convert's report calls bpm; null without a grid.
        {"grid_bpm", beats.grid ? nlohmann::json(beats.grid->bpm) : nlohmann::json(nullptr)},
        {"grid_offset", beats.grid ? nlohmann::json(beats.grid->offset) : nlohmann::json(nullptr)},
        {"beats", beats.grid && beats.grid->measured() ? beats.grid->beats : std::vector<double>{}},
        {"song_offset_seconds", beats.song_offset_seconds},
        {"tempo_trusted", trust.trusted},
        {"half_bpm", {trust.first_half.bpm, trust.second_half.bpm}},
    };
    fmt::print("{}\n", j.dump());
  } else {
    fmt::print("{}: {} frames at {:g} fps\n", f::path_utf8(in), r.frames, r.fps);
    fmt::print("  {}\n", beats.tempo_line);
    fmt::print("  style {}: {} segments at the Weight Effort minima of the {}: {}\n", style.value().name,
               r.segments.size(), r.part, r.letters);
    std::string bounds;
    for (std::size_t k = 1; k < r.segments.size(); ++k) bounds += fmt::format(" {}", r.segments[k].first);
    fmt::print("  boundaries (frames):{}\n", bounds);
    for (int i = 0; i < 2; ++i) {
      const auto& side = r.knee.side[i];
      if (!side.present || side.before_deg.empty()) continue;
      fmt::print("  {} knee: deepest bend {:.1f} deg before, {:.1f} after\n", i == 0 ? "left" : "right",
                 *std::min_element(side.before_deg.begin(), side.before_deg.end()),
                 *std::min_element(side.after_deg.begin(), side.after_deg.end()));
    }
    if (!o.svg.empty()) fmt::print("  plot: {}\n", f::path_utf8(o.svg));
  }
  return 0;
}

}  // namespace odoru::cli
