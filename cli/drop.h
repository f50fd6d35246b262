// Drag-and-drop mode: `odoru FILE...` with no subcommand, as Windows runs a program that files
// are dropped onto in Explorer. Each motion file becomes `<stem>_<style>.vmd` beside it (BVH input
// also `<stem>.vmd`, the plain conversion, and with style "none" only that; a VMD with style
// "none" becomes `<stem>_none.vmd`); a .pmx / .pmd among the files is the target model.
// Settings come from odoru.toml (cli/settings.h). Nothing is ever overwritten: a name already
// taken gets " (2)", " (3)", ... before ".vmd". The conversions run side by side (`threads`),
// with progress on a terminal and a summary table at the end.
#pragma once

#include <filesystem>
#include <vector>

#include "cli/settings.h"

namespace odoru::cli {

// `wanted` if no file has that name, else "stem (2).ext", "stem (3).ext", ...
std::filesystem::path fresh_name(const std::filesystem::path& wanted);

// Converts every motion file among `files`. Returns 0 when all succeeded, 1 when some failed,
// 2 when there was nothing to convert (a usage error).
int drop_files(const std::vector<std::filesystem::path>& files, const Settings& settings);

}  // namespace odoru::cli
