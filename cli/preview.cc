#include "cli/preview.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <span>
#include <string>

#include "cli/beats.h"
#include "cli/common.h"
#include "cli/console.h"
#include "cli/convert.h"
#include "cli/messages.h"
#include "cli/preview_model.h"
#include "cli/preview_page.h"
#include "cli/three_js.h"
#include "expressive/style.h"
#include "expressive/tempo.h"
#include "formats/file_io.h"
#include "formats/pmd.h"
#include "formats/pmx.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace rt = odoru::retarget;
namespace ex = odoru::expressive;
namespace fs = std::filesystem;

namespace {

std::string base64(std::span<const std::uint8_t> in) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < in.size(); i += 3) {
    const std::uint32_t n = (std::uint32_t{in[i]} << 16) | (i + 1 < in.size() ? std::uint32_t{in[i + 1]} << 8 : 0) |
                            (i + 2 < in.size() ? std::uint32_t{in[i + 2]} : 0);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < in.size() ? kAlphabet[(n >> 6) & 63] : '=';
    out += i + 2 < in.size() ? kAlphabet[n & 63] : '=';
  }
  return out;
}

// A missing texture is drawn in this grey: a 1x1 PNG of (128, 128, 128), and the same as an
// uncompressed 24-bit TGA for names ending in .tga (three.js reads those with its TGALoader).
constexpr const char* kGreyPng =
    "data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAIAAACQd1PeAAAADElEQVR4nGNoaGgAAAMEAYFL09IQAAAAAElFTkSuQmCC";
std::string grey_tga() {
  std::vector<std::uint8_t> t(18, 0);
  t[2] = 2;                // uncompressed true colour
  t[12] = 1, t[14] = 1;    // 1 x 1
  t[16] = 24;              // bits per pixel
  for (int k = 0; k < 3; ++k) t.push_back(128);
  return "data:application/octet-stream;base64," + base64(t);
}

std::string lower_ascii(std::string s) {
  for (char& c : s)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return s;
}
// The key the page looks a texture up by (see norm() in the page): '\' as '/', ASCII lower case.
std::string texture_key(const std::string& name) {
  std::string k = name;
  for (char& c : k)
    if (c == '\\') c = '/';
  return lower_ascii(k);
}

// What an image's bytes are, from their signature (sph/spa/toon files are BMPs or PNGs under
// another name); TGA has none and goes by its extension.
std::string image_mime(std::span<const std::uint8_t> b, const std::string& key) {
  auto starts = [&](std::initializer_list<std::uint8_t> sig) {
    return b.size() >= sig.size() && std::equal(sig.begin(), sig.end(), b.begin());
  };
  if (starts({0x89, 'P', 'N', 'G'})) return "image/png";
  if (starts({0xFF, 0xD8, 0xFF})) return "image/jpeg";
  if (starts({'B', 'M'})) return "image/bmp";
  if (starts({'G', 'I', 'F', '8'})) return "image/gif";
  if (key.ends_with(".tga")) return "application/octet-stream";
  return "image/bmp";
}

// MMD's shared toon textures (toon01.bmp .. toon10.bmp, toon0.bmp): three.js has its own.
bool shared_toon(const std::string& name) {
  const std::string k = lower_ascii(name);
  return k == "toon0.bmp" || k == "toon00.bmp" ||
         (k.size() == 10 && k.starts_with("toon") && k.ends_with(".bmp") && std::isdigit(static_cast<unsigned char>(k[4])) &&
          std::isdigit(static_cast<unsigned char>(k[5])) && k.substr(4, 2) >= "01" && k.substr(4, 2) <= "10");
}

// The texture files a model's materials use (names as stored, relative to the model).
std::vector<std::string> texture_names(std::span<const std::uint8_t> model) {
  std::vector<std::string> names;
  auto add = [&](const std::string& n) {
    if (!n.empty() && !shared_toon(n) && std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
  };
  f::Warnings ignored;
  if (f::looks_like_pmx(model)) {
    auto pmx = f::read_pmx(model, ignored);
    if (!pmx.ok()) return names;
    const auto& m = pmx.value();
    auto tex = [&](std::int32_t i) {
      if (i >= 0 && i < static_cast<std::int32_t>(m.textures.size())) add(m.textures[i]);
    };
    for (const f::PmxMaterial& mat : m.materials) {
      tex(mat.texture);
      if (mat.sphere_mode == 1 || mat.sphere_mode == 2) tex(mat.sphere);
      if (mat.shared_toon == 0) tex(mat.toon);
    }
  } else if (f::looks_like_pmd(model)) {
    auto pmd = f::read_pmd(model, ignored);
    if (!pmd.ok()) return names;
    const auto& m = pmd.value();
    for (const f::PmdMaterial& mat : m.materials) {
      const std::size_t star = mat.texture.find('*');
      add(mat.texture.substr(0, star));
      if (star != std::string::npos) add(mat.texture.substr(star + 1));
      if (mat.toon < 10 && m.has_toons) add(m.toons[mat.toon]);
    }
  }
  return names;
}

// The file a texture name means, beside the model: each folder and the file matched without
// regard to ASCII case when the exact name is absent (models made on Windows rarely agree with
// their files' case). Empty when there is none.
fs::path find_texture(const fs::path& model_dir, const std::string& name) {
  std::error_code ec;
  fs::path at = model_dir;
  std::string rest = texture_key(name), original = name;
  for (char& c : original)
    if (c == '\\') c = '/';
  std::size_t from = 0;
  while (from <= original.size()) {
    const std::size_t slash = original.find('/', from);
    const std::string part = original.substr(from, slash == std::string::npos ? std::string::npos : slash - from);
    from = slash == std::string::npos ? original.size() + 1 : slash + 1;
    if (part.empty() || part == ".") continue;
    const fs::path exact = at / f::path_from_utf8(part);
    if (fs::exists(exact, ec)) {
      at = exact;
      continue;
    }
    fs::path found;
    for (fs::directory_iterator it(at, ec), end; !ec && it != end; it.increment(ec))
      if (lower_ascii(f::path_utf8(it->path().filename())) == lower_ascii(part)) found = it->path();
    if (found.empty()) return {};
    at = found;
  }
  return fs::is_regular_file(at, ec) ? at : fs::path{};
}

// A URL path (percent-encoded UTF-8, '/' between folders) from the page's folder to `target`.
std::string relative_url(const fs::path& target, const fs::path& page_dir) {
  std::error_code ec;
  const fs::path from = fs::absolute(page_dir.empty() ? fs::path(".") : page_dir, ec);
  fs::path rel = fs::relative(fs::absolute(target, ec), from, ec);
  if (ec || rel.empty()) rel = target.filename();
  std::string out;
  for (unsigned char c : f::path_utf8(rel)) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~' || c == '/') out += static_cast<char>(c);
    else if (c == '\\') out += '/';
    else out += fmt::format("%{:02X}", c);
  }
  return out;
}

// JSON inside a <script> element must not contain "</": every '/' after '<' is escaped.
std::string script_safe(std::string s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '/' && i > 0 && s[i - 1] == '<') out += "\\/";
    else out += s[i];
  }
  return out;
}

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else if (c == '"') out += "&quot;";
    else out += c;
  }
  return out;
}

// A scratch folder for the two conversions, removed when the holder goes.
struct ScratchDir {
  fs::path path;
  ScratchDir() {
    static std::atomic<unsigned> counter{0};
    const auto tick = std::chrono::steady_clock::now().time_since_epoch().count();
    path = fs::temp_directory_path() / fmt::format("odoru-preview-{:x}-{}", static_cast<unsigned long long>(tick), counter++);
    fs::create_directories(path);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// One conversion of `in` for the page (style `style`), its VMD's bytes.
f::Result<std::vector<std::uint8_t>> convert_for_page(const fs::path& in, const PreviewOptions& o, const std::string& style,
                                                      const fs::path& scratch, const char* name) {
  ConvertOptions c = o.convert;
  c.model = o.filter.model;
  c.style = style;
  c.strength = o.filter.strength;
  c.part = o.filter.part;
  c.bpm = o.filter.bpm;
  c.beat_offset = o.filter.beat_offset;
  c.ik = o.ik;
  c.force = true;
  c.quiet = true;
  const fs::path out = scratch / name;
  const ConvertOutcome r = convert_one(in, out, c);
  if (r.status != 0) return f::Diagnostic{tr(msg::kPreviewConvertFailed) + ": " + r.err_text, "convert", 0, 0, f::Problem::kOption};
  return f::read_file(out);
}

// The page's own words, in the user's language.
nlohmann::json page_text() {
  return {{"title", tr(msg::kPageTitle)},       {"before", tr(msg::kPageBefore)},
          {"after", tr(msg::kPageAfter)},       {"play", tr(msg::kPagePlay)},
          {"pause", tr(msg::kPagePause)},       {"frame", tr(msg::kPageFrame)},
          {"input", tr(msg::kPageInput)},       {"model", tr(msg::kPageModel)},
          {"style", tr(msg::kPageStyle)},       {"tempo", tr(msg::kPageTempo)},
          {"tempo_none", tr(msg::kPageTempoNone)}, {"frames", tr(msg::kPageFrames)},
          {"song", tr(msg::kPageSong)},         {"ik", tr(msg::kPageIk)},
          {"physics", tr(msg::kPagePhysics)},   {"segments", tr(msg::kPageSegments)},
          {"effort", tr(msg::kPageEffort)},     {"missing", tr(msg::kPageMissing)},
          {"loading", tr(msg::kPageLoading)},   {"drag", tr(msg::kPageDrag)},
          {"song_wave", tr(msg::kPageSongWave)}};
}

// The strip's beats (30 fps frames inside the motion) and its bar lines, from the grid the
// conversion uses (cli/beats.h: the song's beats, --bpm's, or the motion's trusted tempo).
struct StripBeats {
  std::vector<double> beats, bars;
};
StripBeats strip_beats(const rt::BeatGrid& grid, std::size_t frames) {
  StripBeats out;
  if (frames == 0) return out;
  for (const BeatMark& m : beat_marks(grid, 0, static_cast<double>(frames - 1))) {
    out.beats.push_back(std::round(m.frame * 100) / 100);
    if (m.bar) out.bars.push_back(out.beats.back());
  }
  return out;
}

// The song under the W curve, one value per 30 fps frame of the motion: the waveform's peak
// (0..1) and the energy (dBFS) of the hops that frame covers; empty without a song.
nlohmann::json strip_song(const SongView& v, std::size_t frames) {
  if (v.peak.empty() || v.rate <= 0) return nullptr;
  std::vector<double> peak(frames, 0.0), energy(frames, -120.0);
  for (std::size_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f) / 30.0;
    const long h0 = static_cast<long>(std::floor((t - v.start_seconds) * v.rate));
    const long h1 = std::max(h0 + 1, static_cast<long>(std::floor((t + 1.0 / 30 - v.start_seconds) * v.rate)));
    double p = 0, e = 0;
    int n = 0;
    for (long h = std::max(0L, h0); h < h1 && h < static_cast<long>(v.peak.size()); ++h) {
      p = std::max(p, static_cast<double>(v.peak[static_cast<std::size_t>(h)]));
      if (static_cast<std::size_t>(h) < v.energy_db.size()) {
        e += v.energy_db[static_cast<std::size_t>(h)];
        ++n;
      }
    }
    peak[f] = std::round(p * 1000) / 1000;
    if (n > 0) energy[f] = std::round(e / n * 10) / 10;
  }
  return {{"peak", peak}, {"energy_db", energy}};
}

// The model's bytes and its textures as the page's data (`missing` gets the names not found).
struct ModelData {
  std::vector<std::uint8_t> bytes;
  std::string ext, name;
  nlohmann::json textures = nlohmann::json::object();
  std::vector<std::string> missing;
};
f::Result<ModelData> model_data(const fs::path& model, const rt::MmdSkeleton& skeleton, std::vector<std::string>& warnings) {
  ModelData d;
  d.name = skeleton.model_name;
  if (model.empty()) {
    d.bytes = bone_mesh_pmx(skeleton);
    d.ext = "pmx";
    d.name = tr(msg::kPageDefaultModel);
    return d;
  }
  auto bytes = f::read_file(model);
  if (!bytes.ok()) return bytes.error();
  d.bytes = std::move(bytes.value());
  d.ext = f::looks_like_pmd(d.bytes) ? "pmd" : "pmx";
  if (d.name.empty()) d.name = f::path_utf8(model.filename());
  for (const std::string& name : texture_names(d.bytes)) {
    const std::string key = texture_key(name);
    const fs::path file = find_texture(model.parent_path(), name);
    auto tex = file.empty() ? f::Result<std::vector<std::uint8_t>>(f::Diagnostic{}) : f::read_file(file);
    if (file.empty() || !tex.ok()) {
      d.missing.push_back(name);
      warnings.push_back(tr(msg::kPreviewTextureMissing, name, f::path_utf8(model.parent_path())));
      d.textures[key] = key.ends_with(".tga") ? grey_tga() : kGreyPng;
      continue;
    }
    d.textures[key] = "data:" + image_mime(tex.value(), key) + ";base64," + base64(tex.value());
  }
  return d;
}

std::string fill_page(const nlohmann::json& data, const std::string& title) {
  std::string three;
  for (const ThreeScript& s : three_scripts()) three += fmt::format("<script>/* {} */\n{}\n</script>\n", s.name, s.text);
  std::string page = kPreviewPage;
  auto put = [&](std::string_view key, const std::string& value) {
    const std::size_t p = page.find(key);
    if (p != std::string::npos) page.replace(p, key.size(), value);
  };
  put("%LANG%", lang() == Lang::kJa ? "ja" : "en");
  put("%TITLE%", html_escape(title));
  put("%DATA%", script_safe(data.dump()));  // before %THREE%: the data holds no "%THREE%" then
  const std::size_t p = page.rfind("%THREE%");
  page.replace(p, 7, three);
  return page;
}

}  // namespace

f::Result<PreviewPage> build_preview(const fs::path& in, const fs::path& out, const PreviewOptions& o,
                                     const fs::path& before_vmd, const fs::path& after_vmd) {
  auto style = load_style(o.filter.style);
  if (!style.ok()) return style.error();
  auto skeleton = load_model_or_default(o.filter.model);
  if (!skeleton.ok()) return skeleton.error();
  auto take = load_take(in, skeleton.value(), "preview");
  if (!take.ok()) return take.error();
  const Take& t = take.value();

  // What the filter sees (segments, letters, Weight Effort) and the beats, for the strip: the
  // grid the conversion uses (the song's beats with --song), as analyze draws it.
  ex::StyleOptions so = style_options(o.filter.strength, o.filter.part, o.filter.bpm, o.filter.beat_offset);
  so.euler_orders = t.orders;
  std::optional<ex::SongAnalysis> song;
  if (!o.song.empty()) {
    auto s = load_song(o.song);
    if (!s.ok()) return s.error();
    song = std::move(s.value());
  }
  const GridChoice beats =
      choose_grid(t.skeleton, t.motion, {song ? &*song : nullptr, o.filter.bpm, o.filter.beat_offset, true});
  so.grid = beats.grid;
  if (beats.trust) so.estimated_bpm = beats.trust->whole.bpm;
  const SongView view = song_view(beats, song ? &*song : nullptr);
  const StripBeats strip = strip_beats(view.grid, t.motion.frames);
  const bool bpm_given = beats.source == "given";
  const double bpm = view.grid.valid() ? view.grid.bpm : 0;
  ex::StyleReport report;
  (void)ex::apply_style(t.skeleton, t.motion, style.value(), so, &report);

  ScratchDir scratch;
  auto before = before_vmd.empty() ? convert_for_page(in, o, "none", scratch.path, "before.vmd") : f::read_file(before_vmd);
  if (!before.ok()) return before.error();
  auto after = after_vmd.empty() ? (style.value().name == "none" ? before : convert_for_page(in, o, o.filter.style, scratch.path, "after.vmd"))
                                 : f::read_file(after_vmd);
  if (!after.ok()) return after.error();

  PreviewPage page;
  auto model = model_data(o.filter.model, skeleton.value(), page.warnings);
  if (!model.ok()) return model.error();
  const ModelData& m = model.value();

  nlohmann::json segs = nlohmann::json::array();
  for (const auto& s : report.segments) segs.push_back({s.first, s.last});
  nlohmann::json data = {
      {"text", page_text()},
      {"input", f::path_utf8(in.filename())},
      {"model_name", m.name},
      {"model_ext", m.ext},
      {"model", base64(m.bytes)},
      {"before", base64(before.value())},
      {"after", base64(after.value())},
      {"textures", m.textures},
      {"missing", m.missing},
      {"grey_png", kGreyPng},
      {"grey_tga", grey_tga()},
      {"style", style.value().name},
      {"strength", o.filter.strength},
      {"bpm", bpm},
      {"bpm_given", bpm_given},
      {"bpm_source", tr(beats.source == "song" ? msg::kPageTempoFromSong : msg::kPageTempoEstimated)},
      {"frames", t.motion.frames},
      {"segments", segs},
      {"letters", report.letters},
      {"effort", report.weight_effort},
      {"beats", strip.beats},
      {"bars", strip.bars},
      {"song_wave", strip_song(view, t.motion.frames)},
      {"song", o.song.empty() ? std::string() : relative_url(o.song, out.parent_path())}};
  page.html = fill_page(data, tr(msg::kPageTitle) + ": " + f::path_utf8(in.filename()));
  page.frames = t.motion.frames;
  page.style = style.value().name;
  page.model_name = m.name;
  return page;
}

int preview_file(const fs::path& in, const fs::path& out, const PreviewOptions& o) {
  std::error_code ec;
  if (fs::exists(out, ec) && fs::equivalent(in, out, ec))
    return fail(out, {"the output is the input; odoru never overwrites an input", "write", 0, 0, f::Problem::kOutputIsInput});
  if (!o.song.empty() && !fs::is_regular_file(o.song, ec))
    return fail(o.song, {tr(msg::kPreviewSongMissing, f::path_utf8(o.song)), "song", 0, 0, f::Problem::kOption});
  auto page = build_preview(in, out, o);
  // The song's errors (read and analysed in build_preview) name the song.
  if (!page.ok()) return fail(!o.song.empty() && page.error().section == "audio" ? o.song : in, page.error());
  for (const std::string& w : page.value().warnings) write_text(Stream::kErr, tr(msg::kWarning, w));
  const std::string& html = page.value().html;
  auto done = f::write_file_atomic(out, std::span(reinterpret_cast<const std::uint8_t*>(html.data()), html.size()),
                                   o.filter.force ? f::Overwrite::kAllow : f::Overwrite::kRefuse);
  if (!done.ok()) return fail(out, done.error());
  write_text(Stream::kOut, tr(msg::kPreviewWritten, f::path_utf8(out), f::path_utf8(in.filename()), page.value().model_name,
                      page.value().style, page.value().frames, html.size()));
  return 0;
}

}  // namespace odoru::cli
