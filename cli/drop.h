// Drag-and-drop mode: `odoru FILE...` with no subcommand, as Windows runs a program that files
// are dropped onto. Each motion file becomes `<stem>_<style>.vmd` beside it (BVH input also
// `<stem>.vmd`, the plain conversion, and with style "none" only that; a VMD with style "none"
// becomes `<stem>_none.vmd`); a .pmx / .pmd among the files is the target model.
// Settings a drop cannot pass come from `odoru.toml` beside the executable:
//
//   style = "happy"      # or none, sharp, flowing, lonely, or a preset file's path
//   strength = 1.0
//   part = "paper"       # paper, auto, legs, arms, trunk
//   bpm = 128.0          # the song's tempo; absent: estimated from the motion
//   offset = 0.0         # frame (30 fps) of the first beat
//   keys = "beat"        # or "dense"
//   tolerance = 0.035    # MMD units
//   ik = true
//   model = "C:/MMD/model.pmx"   # used when no model is dropped
//
// Nothing is ever overwritten: a name already taken gets " (2)", " (3)", ... before ".vmd".
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cli/convert.h"
#include "formats/diagnostics.h"

namespace odoru::cli {

struct DropSettings {
  ConvertOptions convert;  // style, strength, part, bpm, keys, tolerance, ik, model
};

// Settings from an odoru.toml; a missing file gives the defaults (style happy). Errors name the
// key and the line.
formats::Result<DropSettings> read_drop_settings(const std::filesystem::path& toml_file);

// `wanted` if no file has that name, else "stem (2).ext", "stem (3).ext", ...
std::filesystem::path fresh_name(const std::filesystem::path& wanted);

// Converts every motion file among `files`; returns 0 when all succeeded, 1 otherwise.
int drop_files(const std::vector<std::filesystem::path>& files, const std::filesystem::path& settings_file);

}  // namespace odoru::cli
