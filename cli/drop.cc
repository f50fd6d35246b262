#include "cli/drop.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <optional>
#include <system_error>
#include <type_traits>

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
  auto line_of = [&](const char* key) {
    const auto* node = t.get(key);
    return node ? node->source().begin.line : 0;
  };
  static constexpr const char* kKnown[] = {"style", "strength",  "part", "bpm",  "offset",
                                           "keys",  "tolerance", "ik",   "model"};
  for (auto&& [key, node] : t) {
    const std::string k(key.str());
    if (std::none_of(std::begin(kKnown), std::end(kKnown), [&](const char* n) { return k == n; }))
      return f::Diagnostic{fmt::format("unknown setting \"{}\" (known: {})", k,
                                       fmt::join(std::begin(kKnown), std::end(kKnown), ", ")),
                           "odoru.toml", 0, node.source().begin.line};
  }
  // Each setting present is read as T and handed to `take`, which stores it and says whether it
  // is acceptable; the first one that is not (or is not a T) is the error. Numbers may be
  // written as integers (bpm = 120); a yes/no or a name must be exactly that (toml++'s value()
  // would take ik = 3 for true).
  std::optional<f::Diagnostic> error;
  auto read = [&]<class T>(const char* key, const char* expected, auto&& take) {
    if (error || !t.contains(key)) return;
    const std::optional<T> v = std::is_same_v<T, double> ? t[key].template value<T>()
                                                         : t[key].template value_exact<T>();
    if (!v || !take(*v))
      error = f::Diagnostic{fmt::format("\"{}\" must be {}", key, expected), "odoru.toml", 0,
                            line_of(key)};
  };
  ConvertOptions& c = s.convert;
  read.operator()<std::string>("style", "a string", [&](const std::string& v) {
    c.style = v;
    return true;
  });
  read.operator()<double>("strength", "a number from 0 to 3", [&](double v) {
    c.strength = v;
    return v >= 0 && v <= 3;
  });
  read.operator()<std::string>("part", "\"paper\", \"auto\", \"legs\", \"arms\" or \"trunk\"",
                               [&](const std::string& v) {
                                 c.part = v;
                                 return expressive::part_choice_from_name(v).has_value();
                               });
  read.operator()<double>("bpm", "a number from 20 to 400", [&](double v) {
    c.bpm = v;
    return v >= 20 && v <= 400;
  });
  read.operator()<double>("offset", "a number (frames at 30 fps)", [&](double v) {
    c.beat_offset = v;
    return true;
  });
  read.operator()<std::string>("keys", "\"beat\" or \"dense\"", [&](const std::string& v) {
    c.dense_keys = v == "dense";
    return v == "beat" || v == "dense";
  });
  read.operator()<double>("tolerance", "a positive number (MMD units)", [&](double v) {
    c.tolerance = v;
    return v > 0;
  });
  read.operator()<bool>("ik", "true or false", [&](bool v) {
    c.ik = v;
    return true;
  });
  read.operator()<std::string>("model", "a string (a PMX or PMD path)", [&](const std::string& v) {
    c.model = from_utf8(v);
    return true;
  });
  if (error) return *error;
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
    const bool bvh = lower_extension(in) == ".bvh";
    const std::string stem = f::path_utf8(in.stem());
    if (bvh) {
      ConvertOptions plain = base;
      plain.style = "none";
      const fs::path out = fresh_name(in.parent_path() / from_utf8(stem + ".vmd"));
      if (convert_file(in, out, plain) != 0) status = 1;
    }
    // A VMD is always written under its style's name, "none" too (the plain conversion onto the
    // model): "<stem>.vmd" is the input's own name.
    if (styled || !bvh) {
      // A preset file's name ("my_style.json") gives the suffix its stem.
      const std::string suffix = f::path_utf8(from_utf8(base.style).stem());
      const fs::path out = fresh_name(in.parent_path() / from_utf8(stem + "_" + suffix + ".vmd"));
      if (convert_file(in, out, base) != 0) status = 1;
    }
  }
  return status;
}

}  // namespace odoru::cli
