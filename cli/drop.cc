#include "cli/drop.h"

#include <fmt/format.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <system_error>

#include "cli/common.h"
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

fs::path from_utf8(const std::string& s) { return fs::path(std::u8string(s.begin(), s.end())); }

}  // namespace

f::Result<DropSettings> read_drop_settings(const fs::path& toml_file) {
  DropSettings s;
  s.convert.style = "happy";
  std::error_code ec;
  if (!fs::exists(toml_file, ec)) return s;
  auto bytes = f::read_file(toml_file);
  if (!bytes.ok()) return bytes.error();
  const std::string text(bytes.value().begin(), bytes.value().end());
  toml::table t;
  try {
    t = toml::parse(text, f::path_utf8(toml_file));
  } catch (const toml::parse_error& e) {
    return f::Diagnostic{std::string(e.description()), "odoru.toml", 0, e.source().begin.line};
  }
  auto bad = [&](const char* key, const char* expected) {
    const auto* node = t.get(key);
    return f::Diagnostic{fmt::format("\"{}\" must be {}", key, expected), "odoru.toml", 0,
                         node ? node->source().begin.line : 0};
  };
  for (auto&& [key, node] : t) {
    const std::string k(key.str());
    static const char* known[] = {"style", "strength", "part", "bpm", "offset", "keys", "tolerance", "ik", "model"};
    if (std::none_of(std::begin(known), std::end(known), [&](const char* n) { return k == n; }))
      return f::Diagnostic{fmt::format("unknown setting \"{}\" (known: style, strength, part, bpm, offset, keys, "
                                       "tolerance, ik, model)", k), "odoru.toml", 0, node.source().begin.line};
  }
  ConvertOptions& c = s.convert;
  if (t.contains("style")) {
    auto v = t["style"].value<std::string>();
    if (!v) return bad("style", "a string");
    c.style = *v;
  }
  if (t.contains("strength")) {
    auto v = t["strength"].value<double>();
    if (!v || *v < 0 || *v > 3) return bad("strength", "a number from 0 to 3");
    c.strength = *v;
  }
  if (t.contains("part")) {
    auto v = t["part"].value<std::string>();
    if (!v || !expressive::part_choice_from_name(*v)) return bad("part", "\"paper\", \"auto\", \"legs\", \"arms\" or \"trunk\"");
    c.part = *v;
  }
  if (t.contains("bpm")) {
    auto v = t["bpm"].value<double>();
    if (!v || *v < 20 || *v > 400) return bad("bpm", "a number from 20 to 400");
    c.bpm = *v;
  }
  if (t.contains("offset")) {
    auto v = t["offset"].value<double>();
    if (!v) return bad("offset", "a number (frames at 30 fps)");
    c.beat_offset = *v;
  }
  if (t.contains("keys")) {
    auto v = t["keys"].value<std::string>();
    if (!v || (*v != "beat" && *v != "dense")) return bad("keys", "\"beat\" or \"dense\"");
    c.dense_keys = *v == "dense";
  }
  if (t.contains("tolerance")) {
    auto v = t["tolerance"].value<double>();
    if (!v || !(*v > 0)) return bad("tolerance", "a positive number (MMD units)");
    c.tolerance = *v;
  }
  if (t.contains("ik")) {
    auto v = t["ik"].value<bool>();
    if (!v) return bad("ik", "true or false");
    c.ik = *v;
  }
  if (t.contains("model")) {
    auto v = t["model"].value<std::string>();
    if (!v) return bad("model", "a string (a PMX or PMD path)");
    c.model = from_utf8(*v);
  }
  return s;
}

fs::path fresh_name(const fs::path& wanted) {
  std::error_code ec;
  if (!fs::exists(wanted, ec)) return wanted;
  const std::string stem = f::path_utf8(wanted.stem()), ext = f::path_utf8(wanted.extension());
  for (int k = 2;; ++k) {
    fs::path p = wanted.parent_path() / from_utf8(fmt::format("{} ({}){}", stem, k, ext));
    if (!fs::exists(p, ec)) return p;
  }
}

int drop_files(const std::vector<fs::path>& files, const fs::path& settings_file) {
  auto settings = read_drop_settings(settings_file);
  if (!settings.ok()) return fail(settings_file, settings.error());
  ConvertOptions base = settings.value().convert;
  std::vector<fs::path> motions;
  for (const fs::path& p : files) {
    const std::string e = lower_extension(p);
    if (e == ".pmx" || e == ".pmd") base.model = p;  // the last model dropped wins
    else motions.push_back(p);
  }
  if (motions.empty()) {
    fmt::print(stderr, "error: drop BVH or VMD dance files onto odoru (with a .pmx or .pmd model, optionally)\n");
    return 1;
  }
  const bool styled = base.style != "none";
  int status = 0;
  for (const fs::path& in : motions) {
    const std::string e = lower_extension(in);
    const std::string stem = f::path_utf8(in.stem());
    if (e == ".bvh" || !styled) {
      ConvertOptions plain = base;
      plain.style = "none";
      const fs::path out = fresh_name(in.parent_path() / from_utf8(stem + ".vmd"));
      if (e == ".bvh" && convert_file(in, out, plain) != 0) status = 1;
    }
    if (styled) {
      // A preset file's name ("my_style.json") gives the suffix its stem.
      const std::string suffix = f::path_utf8(from_utf8(base.style).stem());
      const fs::path out = fresh_name(in.parent_path() / from_utf8(stem + "_" + suffix + ".vmd"));
      if (convert_file(in, out, base) != 0) status = 1;
    }
  }
  return status;
}

}  // namespace odoru::cli
