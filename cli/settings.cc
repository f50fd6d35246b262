#include "cli/settings.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <toml++/toml.h>

#include <algorithm>
#include <optional>
#include <system_error>
#include <type_traits>

#include "formats/file_io.h"
#include "retarget/bvh_source.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace fs = std::filesystem;

namespace {

std::size_t index_of(std::string_view key) {
  return static_cast<std::size_t>(std::find(kSettingNames.begin(), kSettingNames.end(), key) - kSettingNames.begin());
}

f::Diagnostic settings_error(std::string what, std::uint64_t line) {
  return f::Diagnostic{std::move(what), "odoru.toml", 0, line, f::Problem::kSettings};
}

}  // namespace

void Settings::set_origin(std::string_view key, Origin o) {
  const std::size_t i = index_of(key);
  if (i < origin.size()) origin[i] = o;
}

Origin Settings::origin_of(std::string_view key) const {
  const std::size_t i = index_of(key);
  return i < origin.size() ? origin[i] : Origin::kDefault;
}

fs::path settings_beside(const fs::path& executable) { return executable.parent_path() / "odoru.toml"; }

fs::path settings_in_current_folder() {
  std::error_code ec;
  const fs::path cwd = fs::current_path(ec);
  return ec ? fs::path("odoru.toml") : cwd / "odoru.toml";
}

f::Result<f::Done> read_settings_file(const fs::path& toml_file, Origin origin, Settings& s) {
  std::error_code ec;
  if (toml_file.empty() || !fs::exists(toml_file, ec)) return f::Done{};
  auto bytes = f::read_file(toml_file);
  if (!bytes.ok()) return bytes.error();
  const std::string text(bytes.value().begin(), bytes.value().end());
  toml::table t;
  try {
    t = toml::parse(text, f::path_utf8(toml_file));
  } catch (const toml::parse_error& e) {
    return settings_error(std::string(e.description()), e.source().begin.line);
  }
  auto line_of = [&](std::string_view key) {
    const auto* node = t.get(key);
    return node ? node->source().begin.line : 0;
  };
  for (auto&& [key, node] : t) {
    if (index_of(key.str()) >= kSettingNames.size())
      return settings_error(tr(msg::kUnknownSetting, key.str(), fmt::join(kSettingNames, ", ")), node.source().begin.line);
  }
  // Each setting present is read as T and handed to `take`, which stores it and says whether it
  // is acceptable; the first one that is not (or is not a T) is the error. Numbers may be
  // written as integers (bpm = 120); a yes/no or a name must be exactly that (toml++'s value()
  // would take ik = 3 for true).
  std::optional<f::Diagnostic> error;
  auto read = [&]<class T>(std::string_view key, const Text& expected, auto&& take) {
    if (error || !t.contains(key)) return;
    const std::optional<T> v = std::is_same_v<T, double> ? t[key].template value<T>() : t[key].template value_exact<T>();
    if (!v || !take(*v)) {
      error = settings_error(tr(msg::kSettingMust, key, tr(expected)), line_of(key));
      return;
    }
    s.set_origin(key, origin);
  };
  ConvertOptions& c = s.convert;
  read.operator()<std::string>("style", msg::kMustString, [&](const std::string& v) {
    // A preset file named relative to the settings file's folder, like model (a drop's current
    // folder is wherever Explorer puts it); a built-in style's name stays a name.
    const fs::path p = f::path_from_utf8(v);
    const bool file = !expressive::builtin_style(v) && p.is_relative();
    c.style = file ? f::path_utf8(toml_file.parent_path() / p) : v;
    return true;
  });
  if (t.contains("strength") && t["strength"].is_string()) {
    read.operator()<std::string>("strength", msg::kMustStrength, [&](const std::string& v) {
      c.strength_auto = v == "auto";
      return c.strength_auto;
    });
  } else {
    read.operator()<double>("strength", msg::kMustStrength, [&](double v) {
      c.strength = v;
      c.strength_auto = false;
      return v >= 0 && v <= 3;
    });
  }
  read.operator()<std::string>("song", msg::kMustString, [&](const std::string& v) {
    // Relative to the settings file's folder, like model.
    const fs::path p = f::path_from_utf8(v);
    c.song = p.is_relative() ? toml_file.parent_path() / p : p;
    return true;
  });
  read.operator()<std::string>("part", msg::kMustPart, [&](const std::string& v) {
    c.part = v;
    return expressive::part_choice_from_name(v).has_value();
  });
  read.operator()<double>("bpm", msg::kMustBpm, [&](double v) {
    c.bpm = v;
    return v >= 20 && v <= 400;
  });
  read.operator()<double>("offset", msg::kMustOffset, [&](double v) {
    c.beat_offset = v;
    return true;
  });
  read.operator()<std::string>("keys", msg::kMustKeys, [&](const std::string& v) {
    c.dense_keys = v == "dense";
    return v == "beat" || v == "dense";
  });
  read.operator()<double>("tolerance", msg::kMustTolerance, [&](double v) {
    c.tolerance = v;
    return v > 0;
  });
  read.operator()<bool>("ik", msg::kMustBool, [&](bool v) {
    c.ik = v;
    return true;
  });
  read.operator()<std::string>("model", msg::kMustModel, [&](const std::string& v) {
    // A relative model path is relative to the settings file's folder, not to wherever the
    // program happens to be started from.
    const fs::path p = f::path_from_utf8(v);
    c.model = p.is_relative() ? toml_file.parent_path() / p : p;
    return true;
  });
  read.operator()<std::string>("lang", msg::kMustLang, [&](const std::string& v) {
    const auto l = lang_from_name(v);
    if (l) s.lang = *l;
    return l.has_value();
  });
  read.operator()<std::int64_t>("threads", msg::kMustThreads, [&](std::int64_t v) {
    s.threads = static_cast<unsigned>(std::clamp<std::int64_t>(v, 0, 64));
    return v >= 0 && v <= 64;
  });
  read.operator()<bool>("preview", msg::kMustBool, [&](bool v) {
    s.preview = v;
    return true;
  });
  read.operator()<std::string>("feet", msg::kMustFeet, [&](const std::string& v) {
    c.feet_follow = v == "follow";
    return v == "plant" || v == "follow";
  });
  read.operator()<std::string>("up", msg::kMustUp, [&](const std::string& v) {
    c.up = v;
    return std::find(retarget::kUpAxes.begin(), retarget::kUpAxes.end(), v) != retarget::kUpAxes.end();
  });
  if (error) return *error;
  return f::Done{};
}

f::Result<Settings> load_settings(const fs::path& exe_toml, const fs::path& cwd_toml, std::string_view default_style,
                                  fs::path& failed_file) {
  Settings s;
  s.convert.style = std::string(default_style);
  s.lang = system_lang();
  s.exe_toml = exe_toml;
  s.cwd_toml = cwd_toml;
  std::error_code ec;
  failed_file = exe_toml;
  auto exe = read_settings_file(exe_toml, Origin::kExeToml, s);
  if (!exe.ok()) return exe.error();
  failed_file = cwd_toml;
  // The same file twice (odoru started from its own folder) is one layer.
  if (!fs::exists(cwd_toml, ec) || !fs::exists(exe_toml, ec) || !fs::equivalent(exe_toml, cwd_toml, ec)) {
    auto cwd = read_settings_file(cwd_toml, Origin::kCwdToml, s);
    if (!cwd.ok()) return cwd.error();
  }
  return s;
}

std::string describe_settings(const Settings& s) {
  const ConvertOptions& c = s.convert;
  auto value = [&](std::string_view key) -> std::string {
    if (key == "style") return fmt::format("\"{}\"", c.style);
    if (key == "strength") return c.strength_auto ? std::string("\"auto\"") : fmt::format("{}", c.strength);
    if (key == "song") return c.song.empty() ? tr(msg::kUnset) : fmt::format("\"{}\"", f::path_utf8(c.song));
    if (key == "part") return c.part.empty() ? tr(msg::kUnset) : fmt::format("\"{}\"", c.part);
    if (key == "bpm") return c.bpm ? fmt::format("{}", *c.bpm) : tr(msg::kUnset);
    if (key == "offset") return c.beat_offset ? fmt::format("{}", *c.beat_offset) : tr(msg::kUnset);
    if (key == "keys") return c.dense_keys ? "\"dense\"" : "\"beat\"";
    if (key == "tolerance") return fmt::format("{}", c.tolerance);
    if (key == "ik") return c.ik ? "true" : "false";
    if (key == "model") return c.model.empty() ? tr(msg::kUnset) : fmt::format("\"{}\"", f::path_utf8(c.model));
    if (key == "lang") return s.lang == Lang::kJa ? "\"ja\"" : "\"en\"";
    if (key == "preview") return s.preview ? "true" : "false";
    if (key == "feet") return c.feet_follow ? "\"follow\"" : "\"plant\"";
    if (key == "up") return fmt::format("\"{}\"", c.up);
    return fmt::format("{}", s.threads);
  };
  std::string out = tr(msg::kConfigHead);
  for (std::string_view key : kSettingNames) {
    std::string from;
    switch (s.origin_of(key)) {
      case Origin::kDefault: from = key == "lang" ? tr(msg::kFromSystem) : tr(msg::kFromDefault); break;
      case Origin::kExeToml: from = tr(msg::kFromExeToml, f::path_utf8(s.exe_toml)); break;
      case Origin::kCwdToml: from = tr(msg::kFromCwdToml, f::path_utf8(s.cwd_toml)); break;
      case Origin::kCommandLine: from = tr(msg::kFromCommandLine); break;
    }
    out += fmt::format("  {:<10} = {:<24} # {}\n", key, value(key), from);
  }
  return out;
}

}  // namespace odoru::cli
