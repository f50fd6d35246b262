#include "cli/learn.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <ctime>
#include <span>
#include <string>
#include <utility>

#include "cli/common.h"
#include "cli/console.h"
#include "cli/messages.h"
#include "expressive/learn.h"
#include "expressive/sha256.h"
#include "expressive/weight_effort.h"
#include "formats/file_io.h"
#include "retarget/mmd_skeleton.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace rt = odoru::retarget;
namespace ex = odoru::expressive;
namespace fs = std::filesystem;

namespace {

// The current time, ISO 8601 UTC to the second ("2026-12-18T10:00:00Z").
std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
#ifdef _WIN32
  gmtime_s(&tm, &t);
#else
  gmtime_r(&t, &tm);
#endif
  return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}Z", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour,
                     tm.tm_min, tm.tm_sec);
}

// The timing's pattern as the messages print it: "ABAB...", "BABA...", "A on every segment", ...
std::string pattern_name(const ex::TimingParams& t) {
  if (t.pattern == ex::TimingPattern::kSame) return tr(msg::kTimingAllSame, t.start_with_b ? 'B' : 'A');
  return ex::timing_pattern_name(t);
}

double spread_of(const ex::LearnReport& rep, const char* key) {
  for (const auto& [k, v] : rep.spread)
    if (k == key) return v;
  return 0;
}

// One pair: loaded, learned, its provenance filled in. Prints its summary unless quiet.
f::Result<ex::StylePreset> learn_pair(const fs::path& natural, const fs::path& styled, const std::string& name,
                                      const LearnCliOptions& o) {
  ex::StyleProvenance::Pair pair;
  for (auto [path, file] : {std::pair<const fs::path*, ex::StyleProvenance::File*>{&natural, &pair.natural},
                            std::pair<const fs::path*, ex::StyleProvenance::File*>{&styled, &pair.styled}}) {
    auto bytes = f::read_file(*path);
    if (!bytes.ok()) return bytes.error();
    file->file = f::path_utf8(path->filename());
    file->sha256 = ex::sha256_hex(bytes.value());
  }
  auto nat = load_take(natural, rt::default_skeleton(), "learn");
  if (!nat.ok()) return nat.error();
  auto sty = load_take(styled, rt::default_skeleton(), "learn");
  if (!sty.ok()) return sty.error();

  ex::LearnOptions lo;
  lo.name = name;
  lo.natural_label = pair.natural.file;
  lo.styled_label = pair.styled.file;
  lo.euler_orders = nat.value().orders;
  ex::LearnReport rep;
  auto preset = ex::learn_style(nat.value().skeleton, nat.value().motion, sty.value().skeleton, sty.value().motion,
                                lo, &rep);
  if (!preset.ok()) return option_error(tr(msg::kLearnFailed, preset.error().what));
  ex::StylePreset p = std::move(preset.value());
  pair.speed_ratio = rep.global.speed_ratio;
  p.provenance.pairs = {pair};
  if (!o.quiet) {
    std::size_t used = 0;
    for (const ex::LearnSegment& s : rep.per_segment) used += s.used ? 1 : 0;
    say("{}", tr(msg::kLearnPair, pair.natural.file, nat.value().motion.frames, pair.styled.file,
                       sty.value().motion.frames));
    if (rep.global.done)
      say("{}", tr(msg::kLearnAligned, rep.global.speed_ratio, rep.global.first, rep.global.last));
    // Step 5's (the knee's) reading: its fitted amount before the variance gate, its alternation.
    say("{}", tr(msg::kLearnTiming, rep.segments.size(), used, rep.letters, rep.knee_amount_frames / rep.fps,
                       spread_of(rep, "amount_seconds"), rep.knee_amount_frames, p.timing.peak_fraction,
                       pattern_name(rep.knee_timing)));
    if (p.timing.amount_seconds == 0 && rep.median_amount_frames > 0 && rep.timing_explained < lo.min_timing_explained)
      say("{}", tr(msg::kLearnTimingNotApplied, 100 * rep.timing_explained, 100 * lo.min_timing_explained,
                   rep.median_amount_frames));
    if (!rep.timing_candidates.empty()) {
      if (rep.timing_confirmed)
        say("{}", tr(msg::kLearnTimingByPose, pattern_name(p.timing), rep.amount_frames, p.timing.amount_seconds,
                     rep.timing_residual_plain, rep.timing_residual_measured, rep.timing_residual_chosen,
                     rep.timing_candidates.size()));
      else
        say("{}", tr(msg::kLearnTimingNoneCloser, rep.timing_candidates.size(), rep.timing_residual_plain,
                     std::min_element(rep.timing_candidates.begin(), rep.timing_candidates.end(),
                                      [](const auto& a, const auto& b) { return a.residual < b.residual; })
                         ->residual,
                     rep.timing_residual_measured));
    }
    say("{}", tr(msg::kLearnKnee, p.knee_ratio, spread_of(rep, "knee"), rep.bends.size()));
    say("{}", tr(msg::kLearnPosture, p.posture.up_down, spread_of(rep, "up_down"), p.posture.arm,
                       spread_of(rep, "arm"), rep.arm_bends, p.posture.lean, spread_of(rep, "lean"), p.posture.head,
                       spread_of(rep, "head")));
  }
  return p;
}

}  // namespace

int learn_files(const std::vector<fs::path>& takes, const fs::path& out, const LearnCliOptions& o) {
  if (takes.size() < 2 || takes.size() % 2 != 0)
    return fail(out, option_error(tr(msg::kLearnPairs, takes.size())));
  std::error_code ec;
  for (const fs::path& in : takes)
    if (fs::exists(out, ec) && fs::equivalent(in, out, ec))
      return fail(out, {"the output is an input; odoru never overwrites an input", "write", 0, 0, f::Problem::kOutputIsInput});
  if (!o.force && fs::exists(out, ec))
    return fail(out, {"the output exists; pass --force to overwrite it", "write", 0, 0, f::Problem::kOutputExists});

  const std::string name = o.name.empty() ? f::path_utf8(out.stem()) : o.name;
  std::vector<ex::StylePreset> learned;
  for (std::size_t k = 0; k + 1 < takes.size(); k += 2) {
    auto p = learn_pair(takes[k], takes[k + 1], name, o);
    if (!p.ok()) return fail(takes[k], p.error());
    learned.push_back(std::move(p.value()));
  }
  std::vector<std::pair<std::string, double>> consistency;
  ex::StylePreset preset = ex::average_presets(learned, name, &consistency);
  preset.provenance.date = utc_now();
  preset.provenance.tool = "odoru learn";

  const std::string json = ex::style_to_json(preset);
  auto done = f::write_file_atomic(out, std::span(reinterpret_cast<const std::uint8_t*>(json.data()), json.size()),
                                   o.force ? f::Overwrite::kAllow : f::Overwrite::kRefuse);
  if (!done.ok()) return fail(out, done.error());
  if (!o.quiet) {
    if (learned.size() > 1) {
      std::string terms;
      for (const auto& [key, value] : consistency) terms += fmt::format(" {} {:.2f}", key, value);
      say("{}", tr(msg::kLearnConsistency, learned.size(), terms));
    }
    const ex::StylePreset& p = preset;
    say("{}", tr(msg::kLearnWritten, f::path_utf8(out), p.name, p.timing.amount_seconds, p.timing.peak_fraction,
                       pattern_name(p.timing), p.knee_ratio, p.posture.up_down, p.posture.arm,
                       p.posture.lean, p.posture.head));
  }
  return 0;
}

}  // namespace odoru::cli
