// The settings a conversion runs with, and where each came from. Layers, each over the one
// before: odoru's defaults, odoru.toml beside the executable, odoru.toml in the current folder,
// the command line. A drop has no command line to speak of, so odoru.toml is how a drop is set
// up; `odoru config` prints the result.
//
//   style = "happy"      # happy, none, sharp, flowing, lonely, or a preset file's path
//   strength = 1.0       # 0 = none, 1 = the preset, up to 3; "auto": by the song's loudness
//   part = "paper"       # paper, auto, legs, arms, trunk
//   bpm = 128.0          # the song's tempo; absent: estimated from the motion
//   offset = 0.0         # frame (30 fps) of the first beat
//   keys = "beat"        # or "dense"
//   tolerance = 0.035    # MMD units (1 unit = 8 cm)
//   ik = true
//   model = "C:/MMD/model.pmx"   # used when no model is dropped or given
//   lang = "ja"          # or "en"; absent: the system's language
//   threads = 0          # files converted at once in a drop, else threads in a conversion; 0: one per core
//   preview = true       # a drop also writes <stem>_preview.html beside the outputs (odoru preview)
//   song = "song.wav"    # the song (WAV/FLAC/Ogg) the keys go on the beats of (issue 12)
//   feet = "plant"       # or "follow" (convert --feet)
//   up = "auto"          # a BVH's up axis: auto, "+Y" (the file's), "+Z", "-Z", "+X", "-X", "-Y" (convert --up)
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <string_view>

#include "cli/convert.h"
#include "cli/messages.h"
#include "formats/diagnostics.h"

namespace odoru::cli {

enum class Origin { kDefault, kExeToml, kCwdToml, kCommandLine };

inline constexpr std::array<std::string_view, 15> kSettingNames = {
    "style", "strength", "part", "bpm", "offset", "keys", "tolerance", "ik", "model", "lang", "threads", "preview", "song",
    "feet", "up"};

struct Settings {
  ConvertOptions convert;  // style, strength, part, bpm, offset, keys, tolerance, ik, model
  Lang lang = Lang::kEn;
  unsigned threads = 0;  // 0: one per core
  bool preview = false;  // a drop also writes <stem>_preview.html (issue 13)
  std::array<Origin, kSettingNames.size()> origin{};  // by kSettingNames' order
  std::filesystem::path exe_toml, cwd_toml;

  void set_origin(std::string_view key, Origin o);
  Origin origin_of(std::string_view key) const;
};

// Reads the layers below the command line: defaults (style `default_style`: "happy" for a drop,
// "none" for convert; lang from the system), then each odoru.toml that exists. Errors name the
// file (`failed_file`), the key and the line.
formats::Result<Settings> load_settings(const std::filesystem::path& exe_toml, const std::filesystem::path& cwd_toml,
                                        std::string_view default_style, std::filesystem::path& failed_file);

// One odoru.toml's settings over `s` (origin `o` for each key it sets). A missing file changes nothing.
formats::Result<formats::Done> read_settings_file(const std::filesystem::path& toml_file, Origin o, Settings& s);

// The lines `odoru config` prints: every setting, its value, where it came from.
std::string describe_settings(const Settings& s);

// odoru.toml beside the executable and in the current folder.
std::filesystem::path settings_beside(const std::filesystem::path& executable);
std::filesystem::path settings_in_current_folder();

}  // namespace odoru::cli
