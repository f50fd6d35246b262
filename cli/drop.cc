#include "cli/drop.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <mutex>
#include <set>
#include <span>
#include <system_error>
#include <thread>

#include "cli/common.h"
#include "cli/console.h"
#include "cli/messages.h"
#include "cli/preview.h"
#include "formats/file_io.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace fs = std::filesystem;

namespace {

std::string lower_extension(const fs::path& p) {
  std::string e = f::path_utf8(p.extension());
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

// One output of a drop: the plain or the styled conversion of one motion.
struct Job {
  fs::path in, out;
  ConvertOptions options;
  ConvertOutcome outcome;
};

const Text& stage_text(Stage s) {
  switch (s) {
    case Stage::kRead: return msg::kStageRead;
    case Stage::kRetarget: return msg::kStageRetarget;
    case Stage::kStyle: return msg::kStageStyle;
    case Stage::kKeys: return msg::kStageKeys;
    case Stage::kWrite: return msg::kStageWrite;
  }
  return msg::kStageDone;
}

// Progress on a terminal: one line, redrawn: "[#####.....] file 3/8 dance.bvh: placing keys".
class Progress {
 public:
  Progress(std::size_t jobs, bool on) : jobs_(jobs), on_(on) {}
  void stage(std::size_t job, const fs::path& in, Stage s) {
    if (!on_) return;
    std::lock_guard lock(mutex_);
    draw(tr(msg::kProgress, job + 1, jobs_, f::path_utf8(in.filename()), tr(stage_text(s))));
  }
  // A job has ended: its lines, whole, above the progress line.
  void finished(const ConvertOutcome& r) {
    std::lock_guard lock(mutex_);
    clear_line();
    if (!r.err_text.empty()) write_text(Stream::kErr, r.err_text);
    if (!r.out_text.empty()) write_text(Stream::kOut, r.out_text);
    std::fflush(stdout);
    ++done_;
    if (on_ && done_ < jobs_) draw(tr(msg::kStageDone));
  }
  void clear() {
    std::lock_guard lock(mutex_);
    clear_line();
  }

 private:
  void clear_line() {
    if (!on_ || width_ == 0) return;
    std::string blank(width_ + 2, ' ');
    blank.front() = blank.back() = '\r';
    write_text(Stream::kErr, blank);
    width_ = 0;
  }
  void draw(const std::string& what) {
    constexpr std::size_t kBar = 20;
    const std::size_t filled = jobs_ == 0 ? kBar : kBar * done_ / jobs_;
    std::string line = fmt::format("[{}{}] {}/{} {}", std::string(filled, '#'), std::string(kBar - filled, '.'), done_,
                                   jobs_, what);
    const std::size_t width = line.size();
    if (width < width_) line += std::string(width_ - width, ' ');
    width_ = std::max(width_, width);
    line.insert(line.begin(), '\r');
    write_text(Stream::kErr, line);
  }
  std::size_t jobs_, done_ = 0;
  bool on_;
  std::size_t width_ = 0;
  std::mutex mutex_;
};

// Output names for every job, chosen before any conversion runs, so two jobs never pick the
// same free name and a second drop finds the first one's files taken.
fs::path reserve(const fs::path& wanted, std::set<fs::path>& taken) {
  fs::path p = fresh_name(wanted);
  const std::string stem = f::path_utf8(wanted.stem()), ext = f::path_utf8(wanted.extension());
  for (int k = 2; taken.count(p) != 0; ++k) {
    p = fresh_name(wanted.parent_path() / f::path_from_utf8(fmt::format("{} ({}){}", stem, k, ext)));
  }
  taken.insert(p);
  return p;
}

std::string summary_table(const std::vector<Job>& jobs) {
  struct Row {
    std::string file, result, output, keys, error;
  };
  std::vector<Row> rows;
  rows.push_back({tr(msg::kSummaryHead), tr(msg::kSummaryResult), tr(msg::kSummaryOutput), tr(msg::kSummaryKeys),
                  tr(msg::kSummaryError)});
  for (const Job& j : jobs) {
    const bool ok = j.outcome.status == 0;
    rows.push_back({f::path_utf8(j.in.filename()), tr(ok ? msg::kResultOk : msg::kResultFailed),
                    ok ? f::path_utf8(j.outcome.written.filename()) : "-", ok ? fmt::format("{}", j.outcome.keys) : "-",
                    ok && j.outcome.reduced ? fmt::format("{:.4f}", j.outcome.max_error) : "-"});
  }
  // Column widths in terminal cells: a CJK character takes two.
  auto cells = [](const std::string& s) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < s.size();) {
      const auto b = static_cast<unsigned char>(s[i]);
      const std::size_t len = b < 0x80 ? 1 : b < 0xE0 ? 2 : b < 0xF0 ? 3 : 4;
      n += len >= 3 ? 2 : 1;
      i += len;
    }
    return n;
  };
  std::size_t w[5] = {};
  for (const Row& r : rows) {
    const std::string* c[5] = {&r.file, &r.result, &r.output, &r.keys, &r.error};
    for (int i = 0; i < 5; ++i) w[i] = std::max(w[i], cells(*c[i]));
  }
  std::string out;
  for (const Row& r : rows) {
    const std::string* c[5] = {&r.file, &r.result, &r.output, &r.keys, &r.error};
    std::string line;
    for (int i = 0; i < 5; ++i) {
      line += *c[i];
      if (i < 4) line += std::string(w[i] - cells(*c[i]) + 2, ' ');
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    out += line + "\n";
  }
  return out;
}

// preview = true: for each motion whose conversions all succeeded, <stem>_preview.html beside
// them (a fresh name if taken), the styled VMD just written reused as the page's "after".
void write_drop_previews(const std::vector<fs::path>& motions, const std::vector<Job>& jobs, const ConvertOptions& base) {
  for (const fs::path& in : motions) {
    fs::path before, after, folder, song;
    bool ok = true, any = false;
    for (const Job& j : jobs) {
      if (j.in != in) continue;
      any = true;
      if (!j.options.song.empty()) song = j.options.song;  // the page plays and draws it too
      ok = ok && j.outcome.status == 0;
      folder = j.out.parent_path();
      if (j.options.style != "none") after = j.out;
      else before = j.out;
    }
    if (!ok || !any) continue;
    PreviewOptions o;
    o.convert = base;
    o.filter.model = base.model;
    o.filter.style = base.style;
    o.filter.strength = base.strength;
    o.filter.part = base.part;
    o.filter.bpm = base.bpm;
    o.filter.beat_offset = base.beat_offset;
    o.ik = base.ik;
    o.song = song;
    const fs::path page_path = fresh_name(folder / f::path_from_utf8(f::path_utf8(in.stem()) + "_preview.html"));
    auto page = build_preview(in, page_path, o, before, after);
    if (!page.ok()) {
      write_text(Stream::kErr, error_line(in, page.error()));
      continue;
    }
    for (const std::string& w : page.value().warnings) write_text(Stream::kErr, tr(msg::kWarning, w));
    const std::string& html = page.value().html;
    auto done = f::write_file_atomic(page_path, std::span(reinterpret_cast<const std::uint8_t*>(html.data()), html.size()),
                                     f::Overwrite::kRefuse);
    if (!done.ok()) write_text(Stream::kErr, error_line(page_path, done.error()));
    else write_text(Stream::kOut, tr(msg::kPreviewWritten, f::path_utf8(page_path), f::path_utf8(in.filename()),
                                     page.value().model_name, page.value().style, page.value().frames, html.size()));
  }
}

// Issue 12: the audio a drop pairs with a dance.
bool is_song(const std::string& lower_ext) {
  return lower_ext == ".wav" || lower_ext == ".ogg" || lower_ext == ".flac" || lower_ext == ".opus";
}

// A song with the dance's name beside it (dance.bvh + dance.wav / .ogg / .flac / .opus), or none.
fs::path song_beside(const fs::path& motion) {
  std::error_code ec;
  for (const char* ext : {".wav", ".ogg", ".flac", ".opus", ".WAV", ".OGG", ".FLAC", ".OPUS"}) {
    fs::path p = motion;
    p.replace_extension(ext);
    if (fs::is_regular_file(p, ec)) return p;
  }
  return {};
}

}  // namespace

fs::path fresh_name(const fs::path& wanted) {
  std::error_code ec;
  if (!fs::exists(wanted, ec)) return wanted;
  const std::string stem = f::path_utf8(wanted.stem()), ext = f::path_utf8(wanted.extension());
  for (int k = 2;; ++k) {
    fs::path p = wanted.parent_path() / f::path_from_utf8(fmt::format("{} ({}){}", stem, k, ext));
    if (!fs::exists(p, ec)) return p;
  }
}

int drop_files(const std::vector<fs::path>& files, const Settings& settings) {
  ConvertOptions base = settings.convert;
  std::vector<fs::path> motions;
  for (const fs::path& p : files) {
    const std::string e = lower_extension(p);
    if (e == ".pmx" || e == ".pmd") base.model = p;  // the last model dropped wins
    else if (is_song(e)) base.song = p;           // the song dropped with the dance (issue 12)
    else motions.push_back(p);
  }
  if (motions.empty()) {
    write_text(Stream::kErr, tr(msg::kError, tr(msg::kDropNothing)));
    return 2;
  }
  const bool styled = base.style != "none";
  std::vector<Job> jobs;
  std::set<fs::path> taken;
  for (const fs::path& in : motions) {
    const bool bvh = lower_extension(in) == ".bvh";
    const std::string stem = f::path_utf8(in.stem());
    ConvertOptions with_song = base;
    if (with_song.song.empty()) with_song.song = song_beside(in);
    if (bvh) {
      ConvertOptions plain = with_song;
      plain.style = "none";
      jobs.push_back({in, reserve(in.parent_path() / f::path_from_utf8(stem + ".vmd"), taken), plain, {}});
    }
    // A VMD is always written under its style's name, "none" too (the plain conversion onto the
    // model): "<stem>.vmd" is the input's own name.
    if (styled || !bvh) {
      // A preset file's name ("my_style.json") gives the suffix its stem.
      const std::string suffix = f::path_utf8(f::path_from_utf8(base.style).stem());
      jobs.push_back({in, reserve(in.parent_path() / f::path_from_utf8(stem + "_" + suffix + ".vmd"), taken), with_song, {}});
    }
  }

  // Side by side: each worker takes the next job; a job's lines are printed whole when it ends.
  // The conversions share nothing but read-only data, and each one's result is the same as alone.
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const unsigned workers = static_cast<unsigned>(
      std::min<std::size_t>(jobs.size(), settings.threads == 0 ? cores : settings.threads));
  // The threads left over go into each conversion (one file alone gets them all).
  const unsigned total = settings.threads == 0 ? cores : settings.threads;
  for (Job& j : jobs) j.options.threads = std::max(1u, total / std::max(1u, workers));
  Progress progress(jobs.size(), is_terminal(Stream::kErr));
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < jobs.size();) {
      Job& j = jobs[i];
      j.outcome = convert_one(j.in, j.out, j.options, [&](Stage s) { progress.stage(i, j.in, s); });
      progress.finished(j.outcome);
    }
  };
  std::vector<std::thread> pool;
  for (unsigned w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  progress.clear();

  if (settings.preview) write_drop_previews(motions, jobs, base);

  std::size_t failed = 0;
  for (const Job& j : jobs) failed += j.outcome.status != 0;
  if (jobs.size() > 1) {
    write_text(Stream::kOut, "\n" + summary_table(jobs));
    write_text(Stream::kOut, tr(msg::kSummaryTotal, jobs.size() - failed, jobs.size(), failed));
  }
  return failed == 0 ? 0 : 1;
}

}  // namespace odoru::cli
