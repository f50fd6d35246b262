#include "formats/bvh.h"

#include <fast_float/fast_float.h>
#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <initializer_list>
#include <optional>
#include <vector>
#include <system_error>
#include <thread>
#include <unordered_map>
#include <utility>

#include "formats/text.h"

namespace odoru::formats {
namespace {

constexpr std::string_view kChannelNames[6] = {"Xposition", "Yposition", "Zposition",
                                               "Xrotation", "Yrotation", "Zrotation"};

// The largest value a BVH number may have in size: file units or degrees (1000 km in mm, 2.8
// million turns). Beyond it a value is damage, not a capture (a tracking glitch written as
// 1e300): read as it is, one such position made every length and speed of the take meaningless
// (Weight Effort, the floor, the error measure: a conversion 132 cm off, said only in its error).
constexpr double kMaxValue = 1e9;
inline bool in_range(double v) { return std::abs(v) <= kMaxValue; }  // false for NaN too

// BVH whitespace. Other control bytes are not separators: they make a token unreadable.
constexpr bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

std::optional<BvhChannel> channel_from_name(std::string_view s) {
  for (std::size_t i = 0; i < 6; ++i)
    if (s == kChannelNames[i]) return static_cast<BvhChannel>(i);
  return std::nullopt;
}

bool equals_ignoring_case(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const auto lower = [](char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c + 32) : c; };
    if (lower(a[i]) != lower(b[i])) return false;
  }
  return true;
}

// Parses one number starting at `first` (which is not whitespace and not `last`). Accepts what
// fast_float accepts ("-0", ".5", "5.", "1e-05", "1E+5") plus a leading '+'. Returns the end of
// the number, or nullptr when there is none. NaN and infinity parse here; callers reject them.
inline const char* parse_number(const char* first, const char* last, double& out) {
  const char* p = first;
  if (*p == '+') {
    ++p;
    if (p == last || *p == '-' || *p == '+') return nullptr;
  }
  const fast_float::from_chars_result r = fast_float::from_chars(p, last, out);
  if (r.ec != std::errc()) return nullptr;
  return r.ptr;
}

// A token for a message: quoted, control and non-ASCII bytes as \xNN, long ones cut.
std::string quote(std::string_view s) {
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < kMax; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c >= 0x7F || c == '\'') {
      out += fmt::format("\\x{:02X}", c);
    } else {
      out += static_cast<char>(c);
    }
  }
  if (s.size() > kMax) out += "...";
  out += "'";
  return out;
}

// The frame lines of a large file are read in chunks, one per core, when the file is regular:
// every line that holds values holds exactly one frame's worth, every token a number in range.
// That is checked as the chunks are read; anything else (a short line, a bad token, values after
// the last frame) and the parallel pass is thrown away and the one-thread loop reads the file
// again, with its exact messages. The numbers are parsed by the same parse_number either way,
// so the values are bit for bit those of one thread.
constexpr std::size_t kParallelFrom = std::size_t{1} << 20;  // bytes of frame lines

struct Chunk {
  const char* first = nullptr;  // starts a line
  const char* last = nullptr;   // ends just after a line break, or the file's end
  std::vector<double> values;   // chunks after the first, when the values are kept
  std::size_t count = 0;        // values read
  bool clean = true;
};

// Reads one chunk: into `out` (room for `room` values) when given, else into chunk.values when
// `keep`, else only checks and counts.
void read_chunk(Chunk& chunk, std::size_t channels, double* out, std::size_t room, bool keep) {
  const char* p = chunk.first;
  const char* const last = chunk.last;
  std::size_t on_line = 0;
  for (;;) {
    while (p != last) {
      const char c = *p;
      if (c == ' ' || c == '\t' || c == '\r') {
        ++p;
      } else if (c == '\n') {
        if (on_line != 0 && on_line != channels) {
          chunk.clean = false;
          return;
        }
        on_line = 0;
        ++p;
      } else {
        break;
      }
    }
    if (p == last) break;
    double v;
    const char* e = parse_number(p, last, v);
    if (e == nullptr || (e != last && !is_space(*e)) || !in_range(v)) {
      chunk.clean = false;
      return;
    }
    if (out != nullptr) {
      if (chunk.count == room) {
        chunk.clean = false;  // more values than the frames hold
        return;
      }
      out[chunk.count] = v;
    } else if (keep) {
      chunk.values.push_back(v);
    }
    ++chunk.count;
    ++on_line;
    p = e;
  }
  if (on_line != 0 && on_line != channels) chunk.clean = false;
}

struct Token {
  std::string_view text;  // empty at the end of the file
  const char* at;         // where it starts (the end of the data at the end of the file)
};

class Reader {
 public:
  Reader(Bytes data, Warnings& warnings, BvhValues keep, unsigned threads)
      : begin_(reinterpret_cast<const char*>(data.data())),
        end_(begin_ + data.size()),
        p_(begin_),
        warnings_(warnings),
        keep_values_(keep == BvhValues::kKeep),
        threads_(threads) {}

  Result<BvhMotion> run() {
    if (!hierarchy() || !motion()) return std::move(*error_);
    return std::move(m_);
  }

 private:
  // ---- positions and diagnostics ----

  std::uint64_t line_at(const char* at) const {
    return 1 + static_cast<std::uint64_t>(std::count(begin_, at, '\n'));
  }
  std::uint64_t offset_of(const char* at) const { return static_cast<std::uint64_t>(at - begin_); }
  Diagnostic diagnostic(const char* at, std::string what) const {
    return Diagnostic{std::move(what), std::string(section_), offset_of(at), line_at(at)};
  }
  bool fail(const char* at, std::string what) {
    // The messages that say the file ends early are the ones a cut file gives (kCut).
    const bool cut = what.find("the file ends") != std::string::npos;
    error_ = diagnostic(at, std::move(what));
    if (cut) error_->problem = Problem::kCut;
    return false;
  }
  void warn(const char* at, std::string what) {
    warnings_.push_back(diagnostic(at, std::move(what)));
  }

  // A joint name as UTF-8: as it is when it is UTF-8; else read as Shift-JIS (CP932), as
  // Japanese tools write names (下半身, 左ひざ), and counted in names_shift_jis (the program says
  // it in the user's language); bytes neither reads become U+FFFD. Before, such names stayed raw
  // bytes: no table knew them, and the messages quoting them were not UTF-8.
  std::string decoded_name(std::string_view raw) {
    if (text::is_valid_utf8(raw)) return std::string(raw);
    ++m_.names_shift_jis;
    bool invalid = false;
    std::string name =
        text::cp932_to_utf8(text::Bytes(reinterpret_cast<const std::uint8_t*>(raw.data()), raw.size()), &invalid);
    return invalid ? text::repair_utf8(raw) : name;
  }

  static std::string found(const Token& t) {
    return t.text.empty() ? std::string("the end of the file") : quote(t.text);
  }
  // "found 'Offset' (keywords are case-sensitive)" when the token is a keyword in another case.
  static std::string found_keyword(const Token& t, std::initializer_list<std::string_view> kws) {
    std::string s = found(t);
    for (std::string_view k : kws)
      if (t.text != k && equals_ignoring_case(t.text, k)) {
        s += " (keywords are case-sensitive)";
        break;
      }
    return s;
  }

  // ---- tokens ----

  // Whitespace-separated, and a brace is a token of its own even when touching others ("}}}").
  Token next() {
    while (p_ != end_ && is_space(*p_)) ++p_;
    const char* start = p_;
    if (p_ != end_ && (*p_ == '{' || *p_ == '}')) {
      ++p_;
    } else {
      while (p_ != end_ && !is_space(*p_) && *p_ != '{' && *p_ != '}') ++p_;
    }
    return {std::string_view(start, static_cast<std::size_t>(p_ - start)), start};
  }
  Token peek() {
    const char* saved = p_;
    Token t = next();
    p_ = saved;
    return t;
  }

  bool expect(std::string_view keyword, std::string_view context) {
    const Token t = next();
    if (t.text == keyword) return true;
    const std::string shown = keyword == "{" ? std::string("'{'") : std::string(keyword);
    return fail(
        t.at, fmt::format("expected {} {}, found {}", shown, context, found_keyword(t, {keyword})));
  }

  bool number(const Token& t, double& out, std::string_view what) {
    if (!t.text.empty()) {
      const char* last = t.at + t.text.size();
      const char* e = parse_number(t.at, last, out);
      if (e == last && in_range(out)) return true;
    }
    return fail(t.at, fmt::format("expected {} (a finite number, at most 1e9 in size), found {}", what, found(t)));
  }

  // A whole number token ("213", "+6"). Reports negative, fractional and too-large values.
  bool whole_number(const Token& t, std::uint64_t& out, std::string_view what) {
    std::string_view s = t.text;
    if (!s.empty() && s[0] == '+') s.remove_prefix(1);
    if (!s.empty() && s[0] != '-') {
      const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
      if (r.ec == std::errc() && r.ptr == s.data() + s.size()) return true;
      if (r.ec == std::errc::result_out_of_range)
        return fail(t.at, fmt::format("{} {} is too large", what, quote(t.text)));
    }
    double d = 0;
    if (!t.text.empty() && parse_number(t.at, t.at + t.text.size(), d) == t.at + t.text.size()) {
      if (d < 0 || std::signbit(d))
        return fail(t.at, fmt::format("{} {} is negative: expected a whole number >= 0", what,
                                      quote(t.text)));
      return fail(t.at, fmt::format("{} {} is not a whole number", what, quote(t.text)));
    }
    return fail(t.at, fmt::format("expected {} (a whole number), found {}", what, found(t)));
  }

  // ---- HIERARCHY ----

  bool hierarchy() {
    if (end_ - p_ >= 3 && static_cast<unsigned char>(p_[0]) == 0xEF &&
        static_cast<unsigned char>(p_[1]) == 0xBB && static_cast<unsigned char>(p_[2]) == 0xBF)
      p_ += 3;
    Token t = next();
    if (t.text != "HIERARCHY")
      return fail(t.at, fmt::format("expected HIERARCHY at the start of the file, found {}",
                                    found_keyword(t, {"HIERARCHY"})));
    t = next();
    if (t.text != "ROOT")
      return fail(
          t.at, fmt::format("expected ROOT after HIERARCHY, found {}", found_keyword(t, {"ROOT"})));
    for (;;) {
      if (!tree(t)) return false;
      t = next();
      if (t.text == "MOTION") break;
      if (t.text == "ROOT") continue;
      if (t.text == "}")
        return fail(t.at, fmt::format("unbalanced braces: '}}' after root '{}' was closed; "
                                      "expected MOTION or another ROOT",
                                      m_.joints[root_].name));
      return fail(
          t.at, fmt::format("expected MOTION or another ROOT after root '{}', found {}",
                            m_.joints[root_].name, found_keyword(t, {"MOTION", "ROOT", "JOINT"})));
    }
    report_duplicates();
    return true;
  }

  // One ROOT and everything under it; `keyword` is the ROOT token. Iterative, so a deeply
  // nested hostile file cannot overflow the stack.
  bool tree(const Token& keyword) {
    std::vector<int> open;  // joints whose '}' has not been seen, innermost last
    if (!joint(keyword, -1)) return false;
    root_ = m_.joints.size() - 1;
    open.push_back(static_cast<int>(root_));
    while (!open.empty()) {
      // Used only by the error branches, which do not grow m_.joints (that would move names).
      const std::string_view cur = m_.joints[static_cast<std::size_t>(open.back())].name;
      const Token t = next();
      if (t.text == "JOINT") {
        if (!joint(t, open.back())) return false;
        open.push_back(static_cast<int>(m_.joints.size() - 1));
      } else if (t.text == "End") {
        if (!end_site(t, open.back())) return false;
      } else if (t.text == "}") {
        open.pop_back();
      } else if (t.text.empty()) {
        return fail(t.at, fmt::format("unbalanced braces: the file ends inside joint '{}' ({} "
                                      "'{{' not closed); expected '}}'",
                                      cur, open.size()));
      } else {
        return fail(
            t.at, fmt::format("expected JOINT, End Site or '}}' in joint '{}', found {}", cur,
                              found_keyword(t, {"JOINT", "End", "OFFSET", "CHANNELS", "MOTION"})));
      }
    }
    return true;
  }

  // After ROOT/JOINT: the name (rest of the line), '{', OFFSET, CHANNELS.
  bool joint(const Token& keyword, int parent) {
    while (p_ != end_ && (*p_ == ' ' || *p_ == '\t')) ++p_;
    const char* name_at = p_;
    // The name runs to the end of the line or to a '{' ("JOINT Hips {", "ROOT Hips { OFFSET ...").
    while (p_ != end_ && *p_ != '\n' && *p_ != '\r' && *p_ != '{') ++p_;
    std::string_view name(name_at, static_cast<std::size_t>(p_ - name_at));
    while (!name.empty() && (name.back() == ' ' || name.back() == '\t')) name.remove_suffix(1);
    const bool brace = p_ != end_ && *p_ == '{';
    if (brace) ++p_;
    if (name.empty())
      return fail(name_at,
                  fmt::format("expected a joint name after {} on the same line", keyword.text));
    BvhJoint j;
    j.name = decoded_name(name);
    const std::string context = fmt::format("after {} {}", keyword.text, j.name);
    if (!brace && !expect("{", context)) return false;

    j.parent = parent;
    Token t = next();
    if (t.text != "OFFSET")
      return fail(t.at, fmt::format("expected OFFSET in joint '{}', found {}", j.name,
                                    found_keyword(t, {"OFFSET"})));
    for (double& v : j.offset)
      if (!number(next(), v, fmt::format("3 OFFSET values for joint '{}'", j.name))) return false;
    t = next();
    if (t.text != "CHANNELS")
      return fail(t.at, fmt::format("expected CHANNELS after the OFFSET of joint '{}', found {}",
                                    j.name, found_keyword(t, {"CHANNELS"})));
    if (!channels(j)) return false;
    j.first_channel = channel_total_;
    channel_total_ += j.channels.size();

    const auto [it, inserted] = names_.try_emplace(name, static_cast<int>(m_.joints.size()));
    if (!inserted) {
      if (duplicates_++ == 0) {
        first_duplicate_ = {it->second, static_cast<int>(m_.joints.size())};
        first_duplicate_at_ = name_at;
      }
    }
    m_.joints.push_back(std::move(j));
    return true;
  }

  bool channels(BvhJoint& j) {
    const Token count_token = next();
    std::uint64_t count = 0;
    if (!whole_number(count_token, count, fmt::format("the CHANNELS count of joint '{}'", j.name)))
      return false;
    if (count != 3 && count != 6)
      return fail(count_token.at,
                  fmt::format("CHANNELS count {} in joint '{}': expected 3 or 6", count, j.name));
    bool seen[6] = {};
    for (std::uint64_t i = 0; i < count; ++i) {
      const Token t = next();
      const std::optional<BvhChannel> c = channel_from_name(t.text);
      if (!c)
        return fail(t.at, fmt::format("CHANNELS {} in joint '{}': expected channel name {} of {} "
                                      "(Xposition Yposition Zposition Xrotation Yrotation "
                                      "Zrotation), found {}",
                                      count, j.name, i + 1, count, found(t)));
      const auto k = static_cast<std::size_t>(*c);
      if (seen[k])
        return fail(t.at, fmt::format("CHANNELS in joint '{}' lists {} twice", j.name, t.text));
      seen[k] = true;
      j.channels.push_back(*c);
    }
    const Token extra = peek();
    if (channel_from_name(extra.text))
      return fail(extra.at, fmt::format("CHANNELS {} in joint '{}' is followed by more channel "
                                        "names than that: found {}",
                                        count, j.name, quote(extra.text)));
    return true;
  }

  // After "End": "Site" (or "site"), '{', OFFSET x y z, '}'.
  bool end_site(const Token& end, int joint_index) {
    BvhJoint& j = m_.joints[static_cast<std::size_t>(joint_index)];
    const Token site = next();
    if (site.text != "Site" && site.text != "site")
      return fail(site.at, fmt::format("expected 'Site' after 'End' in joint '{}', found {}",
                                       j.name, found(site)));
    const std::string context = fmt::format("after End Site in joint '{}'", j.name);
    if (!expect("{", context)) return false;
    if (!expect("OFFSET", context)) return false;
    Vec3d offset{};
    for (double& v : offset)
      if (!number(next(), v, fmt::format("3 OFFSET values for the End Site of joint '{}'", j.name)))
        return false;
    const Token close = next();
    if (close.text != "}")
      return fail(close.at, fmt::format("expected '}}' closing the End Site of joint '{}', found "
                                        "{}",
                                        j.name, found(close)));
    if (j.has_end_site) {
      if (extra_end_sites_++ == 0) first_extra_end_site_ = {end.at, joint_index};
      return true;
    }
    j.has_end_site = true;
    j.end_site = offset;
    return true;
  }

  void report_duplicates() {
    if (duplicates_ != 0) {
      const auto [a, b] = first_duplicate_;
      warn(first_duplicate_at_,
           fmt::format("joint name '{}' is used by joints {} and {}; {} joint(s) repeat an "
                       "earlier name (all kept)",
                       m_.joints[static_cast<std::size_t>(b)].name, a, b, duplicates_));
    }
    if (extra_end_sites_ != 0) {
      const auto [at, joint_index] = first_extra_end_site_;
      warn(at,
           fmt::format("joint '{}' has a second End Site; {} extra End Site(s) in the file "
                       "were ignored (the first of each joint is kept)",
                       m_.joints[static_cast<std::size_t>(joint_index)].name, extra_end_sites_));
    }
  }

  // ---- MOTION ----

  bool motion() {
    section_ = "MOTION";
    m_.values.clear();

    // "Frames: n" (also "Frames:n").
    Token t = next();
    if (t.text.substr(0, 7) != "Frames:")
      return fail(t.at, fmt::format("expected 'Frames:' after MOTION, found {}",
                                    found_keyword(t, {"Frames:"})));
    Token n = t.text.size() > 7 ? Token{t.text.substr(7), t.at + 7} : next();
    std::uint64_t frames = 0;
    if (!whole_number(n, frames, "the frame count after 'Frames:'")) return false;
    const Token frames_token = n;

    // "Frame Time: seconds".
    t = next();
    if (t.text != "Frame")
      return fail(t.at, fmt::format("expected 'Frame Time:' after the frame count, found {}",
                                    found_keyword(t, {"Frame"})));
    t = next();
    if (t.text.substr(0, 5) != "Time:")
      return fail(t.at, fmt::format("expected 'Time:' after 'Frame', found {}",
                                    found_keyword(t, {"Time:"})));
    n = t.text.size() > 5 ? Token{t.text.substr(5), t.at + 5} : next();
    if (!number(n, m_.frame_time, "the seconds per frame after 'Frame Time:'")) return false;
    if (!(m_.frame_time > 0))
      return fail(n.at, fmt::format("Frame Time {} must be greater than 0 seconds", quote(n.text)));

    // Bound the allocation by the bytes left: every value takes at least 2 bytes ("0 "), the
    // last one maybe 1, so frames * channels <= left / 2 + 1, checked without overflow.
    const std::size_t channels = channel_total_;
    const auto left = static_cast<std::uint64_t>(end_ - p_);
    const std::uint64_t room = left / 2 + 1;  // most values the bytes left can hold
    if (channels != 0 && frames > room / channels) {
      // Too few bytes for the values: say how many there are (counted, nothing allocated).
      std::uint64_t present = 0;
      for (const char* p = p_; p != end_;) {
        while (p != end_ && is_space(*p)) ++p;
        if (p == end_) break;
        ++present;
        while (p != end_ && !is_space(*p)) ++p;
      }
      fail(frames_token.at,
           fmt::format("Frames: {} with {} values per frame cannot fit: each value needs "
                       "at least 2 bytes and only {} bytes follow (room for at most {} "
                       "frames); the data holds {} values",
                       frames, channels, left, room / channels, present));
      error_->problem = Problem::kCut;  // a file cut short, found before the values are read
      return false;
    }
    m_.frame_count = static_cast<std::size_t>(frames);
    const std::size_t total = m_.frame_count * channels;
    if (keep_values_) m_.values.resize(total);
    const bool ok = values(total, channels);
    return ok;
  }

  // The hot loop: whitespace skipping and fast_float straight into the preallocated rows. Lines
  // are counted as they pass so the value count of each data line can be checked for free.
  // The frame lines in parallel chunks (see read_chunk); false when the file is not regular
  // enough for that, or is too small to gain, and then nothing was consumed.
  bool parallel_values(std::size_t total, std::size_t channels) {
    const auto bytes = static_cast<std::size_t>(end_ - p_);
    unsigned n = threads_;
    if (n == 0) n = bytes < kParallelFrom ? 1 : std::clamp(std::thread::hardware_concurrency(), 1u, 8u);
    if (n < 2 || channels == 0) return false;
    std::vector<Chunk> chunks;
    const char* first = p_;
    for (unsigned k = 1; k < n && first != end_; ++k) {
      const char* cut = std::max(first, p_ + bytes / n * k);
      cut = std::find(cut, end_, '\n');
      if (cut == end_) break;
      chunks.push_back({first, cut + 1, {}});
      first = cut + 1;
    }
    if (first != end_) chunks.push_back({first, end_, {}});
    if (chunks.size() < 2) return false;
    double* const out = keep_values_ ? m_.values.data() : nullptr;
    std::vector<std::thread> workers;
    try {
      for (std::size_t i = 1; i < chunks.size(); ++i)
        workers.emplace_back([&chunks, i, channels, this] { read_chunk(chunks[i], channels, nullptr, 0, keep_values_); });
    } catch (const std::system_error&) {
      for (std::thread& w : workers) w.join();
      return false;  // no thread to be had: the one-thread loop reads it
    }
    read_chunk(chunks[0], channels, out, total, false);
    for (std::thread& w : workers) w.join();
    std::size_t sum = 0;
    for (const Chunk& c : chunks) {
      if (!c.clean) return false;
      sum += c.count;
    }
    if (sum != total) return false;
    if (keep_values_) {
      double* at = out + chunks[0].count;
      for (std::size_t i = 1; i < chunks.size(); ++i) at = std::copy(chunks[i].values.begin(), chunks[i].values.end(), at);
    }
    p_ = end_;
    return true;
  }

  bool values(std::size_t total, std::size_t channels) {
    if (parallel_values(total, channels)) return true;
    const char* p = p_;
    const char* const end = end_;
    double* const out = m_.values.data();
    std::size_t got = 0;
    std::uint64_t line = line_at(p);
    std::size_t on_line = 0;      // values read on the current line
    std::uint64_t bad_lines = 0;  // data lines whose value count is not `channels`
    std::uint64_t bad_line = 0;   // the first of them
    std::size_t bad_count = 0;    // and its value count
    const auto check_line = [&] {
      if (on_line != 0 && on_line != channels && bad_lines++ == 0) {
        bad_line = line;
        bad_count = on_line;
      }
    };
    for (;;) {
      while (p != end) {
        const char c = *p;
        if (c == ' ' || c == '\t' || c == '\r') {
          ++p;
        } else if (c == '\n') {
          check_line();
          on_line = 0;
          ++line;
          ++p;
        } else {
          break;
        }
      }
      if (got == total || p == end) break;
      double v;
      const char* e = parse_number(p, end, v);
      if (e == nullptr || (e != end && !is_space(*e)) || !in_range(v)) {
        const char* t = p;
        while (t != end && !is_space(*t)) ++t;
        return fail(p, fmt::format("expected a finite number (at most 1e9 in size) for {}, found {}",
                                   describe_value(got, channels),
                                   quote(std::string_view(p, static_cast<std::size_t>(t - p)))));
      }
      if (keep_values_) out[got] = v;  // else checked and counted only
      ++got;
      ++on_line;
      p = e;
    }
    p_ = p;

    if (got < total) {
      const char* at = end;
      while (at != begin_ && is_space(at[-1])) --at;
      std::string hint;
      if (bad_lines != 0)
        hint = fmt::format("; line {} has {} values, not {}", bad_line, bad_count, channels);
      return fail(at, fmt::format("the file ends after {} of the {} values that Frames: {} x {} "
                                  "channels needs (in {}){}",
                                  got, total, m_.frame_count, channels,
                                  describe_value(got, channels), hint));
    }

    // Whatever follows the last frame is ignored; count it for the warning.
    if (p != end) {
      const char* first = p;
      std::uint64_t extra = 0;
      while (p != end) {
        ++extra;
        while (p != end && !is_space(*p)) ++p;
        while (p != end && is_space(*p)) ++p;
      }
      warn(first, fmt::format("{} value(s) after the last of the {} frames that Frames: says "
                              "were ignored",
                              extra, m_.frame_count));
    } else {
      check_line();  // the last line, when the file does not end with a line break
    }
    if (bad_lines != 0)
      warnings_.push_back({fmt::format("line {} has {} values but a frame has {}; the values were "
                                       "read in order as one stream to fill the {} frames ({} "
                                       "line(s) like this)",
                                       bad_line, bad_count, channels, m_.frame_count, bad_lines),
                           "MOTION", offset_of(line_start(bad_line)), bad_line});
    return true;
  }

  // "frame 12, value 7 of 72 (joint 'Hips' Yrotation)" for the value at index i of the rows.
  std::string describe_value(std::size_t i, std::size_t channels) const {
    const std::size_t f = i / channels, c = i % channels;
    std::string joint;
    for (const BvhJoint& j : m_.joints)
      if (c >= j.first_channel && c < j.first_channel + j.channels.size()) {
        joint = fmt::format(" (joint '{}' {})", j.name,
                            bvh_channel_name(j.channels[c - j.first_channel]));
        break;
      }
    return fmt::format("frame {}, value {} of {}{}", f, c + 1, channels, joint);
  }

  const char* line_start(std::uint64_t line) const {
    const char* p = begin_;
    for (std::uint64_t l = 1; l < line && p != end_; ++p)
      if (*p == '\n') ++l;
    return p;
  }

  const char* const begin_;
  const char* const end_;
  const char* p_;
  Warnings& warnings_;
  const bool keep_values_;  // false: the values are checked and counted, not stored
  const unsigned threads_;  // 0: one per core (up to 8) for large files; else exactly this many
  std::optional<Diagnostic> error_;
  std::string_view section_ = "HIERARCHY";
  BvhMotion m_;
  std::size_t channel_total_ = 0;  // channels of the joints read so far
  std::size_t root_ = 0;           // the ROOT being read, for messages
  // Duplicate names (views into the input, which outlives the reader) and extra End Sites are
  // reported once each, with counts, so a hostile file cannot produce a warning per joint.
  std::unordered_map<std::string_view, int> names_;
  std::uint64_t duplicates_ = 0;
  std::pair<int, int> first_duplicate_{};
  const char* first_duplicate_at_ = nullptr;
  std::uint64_t extra_end_sites_ = 0;
  std::pair<const char*, int> first_extra_end_site_{};
};

}  // namespace

std::string_view bvh_channel_name(BvhChannel c) {
  const auto i = static_cast<std::size_t>(c);
  return i < 6 ? kChannelNames[i] : std::string_view("?");
}

std::size_t BvhMotion::channel_count() const {
  std::size_t n = 0;
  for (const BvhJoint& j : joints) n += j.channels.size();
  return n;
}

std::size_t BvhMotion::end_site_count() const {
  return static_cast<std::size_t>(std::count_if(joints.begin(), joints.end(),
                                                [](const BvhJoint& j) { return j.has_end_site; }));
}

std::span<const double> BvhMotion::frame(std::size_t f) const {
  const std::size_t c = channel_count();
  if (c == 0 || f >= values.size() / c) return {};
  return std::span<const double>(values).subspan(f * c, c);
}

bool looks_like_bvh(Bytes data) {
  std::string_view s(reinterpret_cast<const char*>(data.data()), data.size());
  if (s.substr(0, 3) == "\xEF\xBB\xBF") s.remove_prefix(3);
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  return s.substr(0, 9) == "HIERARCHY";
}

Result<BvhMotion> read_bvh(Bytes data, Warnings& warnings, BvhValues values, unsigned threads) {
  return Reader(data, warnings, values, threads).run();
}

std::string write_bvh(const BvhMotion& m) {
  const std::size_t n = m.joints.size();
  // Children in index order, as index lists (compressed: first child / next sibling).
  std::vector<int> first_child(n, -1), next_sibling(n, -1), last_child(n, -1);
  std::vector<int> roots;
  std::vector<std::size_t> source(n);  // each joint's first value in a row of `values`
  std::size_t row = 0;
  for (std::size_t i = 0; i < n; ++i) {
    source[i] = row;
    row += m.joints[i].channels.size();
    const int p = m.joints[i].parent;
    if (p < 0) {
      roots.push_back(static_cast<int>(i));
    } else if (static_cast<std::size_t>(p) < n && static_cast<std::size_t>(p) != i) {
      const auto pp = static_cast<std::size_t>(p);
      if (first_child[pp] < 0) {
        first_child[pp] = static_cast<int>(i);
      } else {
        next_sibling[static_cast<std::size_t>(last_child[pp])] = static_cast<int>(i);
      }
      last_child[pp] = static_cast<int>(i);
    }
  }
  const std::size_t frames = row == 0 ? 0 : std::min(m.frame_count, m.values.size() / row);

  fmt::memory_buffer out;
  out.reserve(256 + n * 160 + frames * row * 12);
  const auto put = [&](std::string_view s) { out.append(s.data(), s.data() + s.size()); };
  // Indentation is capped: it carries no meaning, and a hostile file nested 20000 deep would
  // otherwise need hundreds of megabytes of tabs. Real skeletons are well under 64 levels deep.
  constexpr std::size_t kMaxIndent = 64;
  const auto indent = [&](std::size_t depth) {
    for (std::size_t d = 0; d < depth && d < kMaxIndent; ++d) out.push_back('\t');
  };
  const auto offset_line = [&](std::size_t depth, const Vec3d& o) {
    indent(depth);
    fmt::format_to(fmt::appender(out), "OFFSET {} {} {}\n", o[0], o[1], o[2]);
  };

  put("HIERARCHY\n");
  std::vector<int> order;  // joints in written order: the frame row layout of the output
  order.reserve(n);
  // Iterative depth-first walk: a node's header on the way down, its End Site and '}' once its
  // last child is done. Each joint sits in one child list, so each is visited once.
  std::vector<std::pair<int, int>> stack;  // (joint, next child to visit)
  for (const int r : roots) {
    stack.emplace_back(r, -2);  // -2: header not written yet
    while (!stack.empty()) {
      auto& [j, child] = stack.back();
      const BvhJoint& joint = m.joints[static_cast<std::size_t>(j)];
      const std::size_t depth = stack.size() - 1;
      if (child == -2) {
        order.push_back(j);
        indent(depth);
        put(joint.parent < 0 ? "ROOT " : "JOINT ");
        put(joint.name);
        put("\n");
        indent(depth);
        put("{\n");
        offset_line(depth + 1, joint.offset);
        indent(depth + 1);
        fmt::format_to(fmt::appender(out), "CHANNELS {}", joint.channels.size());
        for (const BvhChannel c : joint.channels) {
          put(" ");
          put(bvh_channel_name(c));
        }
        put("\n");
        child = first_child[static_cast<std::size_t>(j)];
      }
      if (child >= 0) {
        const int c = child;
        child = next_sibling[static_cast<std::size_t>(c)];
        stack.emplace_back(c, -2);  // invalidates j and child; they are not used again here
        continue;
      }
      if (joint.has_end_site) {
        indent(depth + 1);
        put("End Site\n");
        indent(depth + 1);
        put("{\n");
        offset_line(depth + 2, joint.end_site);
        indent(depth + 1);
        put("}\n");
      }
      indent(depth);
      put("}\n");
      stack.pop_back();
    }
  }

  fmt::format_to(fmt::appender(out), "MOTION\nFrames: {}\nFrame Time: {}\n", frames, m.frame_time);
  for (std::size_t f = 0; f < frames; ++f) {
    const double* r = m.values.data() + f * row;
    bool first = true;
    for (const int j : order) {
      const std::size_t s = source[static_cast<std::size_t>(j)];
      const std::size_t k = m.joints[static_cast<std::size_t>(j)].channels.size();
      for (std::size_t i = 0; i < k; ++i) {
        if (!first) out.push_back(' ');
        first = false;
        fmt::format_to(fmt::appender(out), "{}", r[s + i]);
      }
    }
    out.push_back('\n');
  }
  return fmt::to_string(out);
}

}  // namespace odoru::formats
