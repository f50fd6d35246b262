// What the subcommands share: printing a diagnostic as the user sees it, and loading a model.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "expressive/style.h"
#include "expressive/weight_effort.h"
#include "formats/diagnostics.h"
#include "retarget/canonical.h"
#include "retarget/mmd_skeleton.h"

namespace odoru::cli {

// "error: FILE: ..." (with the section and byte offset or line) in the user's language.
std::string error_line(const std::filesystem::path& file, const formats::Diagnostic& d);
// "warning: FILE: ..." for each warning.
std::string warning_lines(const std::filesystem::path& file, const formats::Warnings& warnings);
// Prints error_line to stderr; returns 1, the exit code of a failed command.
int fail(const std::filesystem::path& file, const formats::Diagnostic& d);
// Prints warning_lines to stderr.
void warn_all(const std::filesystem::path& file, const formats::Warnings& warnings);
// A PMX or PMD model's skeleton; the reader's warnings go to `warnings`.
formats::Result<retarget::MmdSkeleton> load_model(const std::filesystem::path& path, formats::Warnings& warnings);
// The same, the warnings printed to stderr.
formats::Result<retarget::MmdSkeleton> load_model(const std::filesystem::path& path);
// The same, or odoru's default skeleton for an empty path.
formats::Result<retarget::MmdSkeleton> load_model_or_default(const std::filesystem::path& path);

// The filter's options from the command line's: strength, part (empty: the preset's), and with
// a BPM the beat grid its boundaries snap to (offset: frame of the first beat, default 0).
expressive::StyleOptions style_options(double strength, const std::string& part, std::optional<double> bpm,
                                       std::optional<double> beat_offset);

// A dance as the expressive filter takes it: a BVH resampled to 30 fps (with its channel orders
// for eq. (1)), or a VMD played on `model` (MMD plays at 30 fps); roles assigned. `command`
// names the subcommand in the error for other files.
struct Take {
  retarget::Skeleton skeleton;
  retarget::Motion motion;                     // 30 fps
  std::vector<expressive::EulerOrder> orders;  // BVH channel orders; empty for VMD
};
formats::Result<Take> load_take(const std::filesystem::path& in, const retarget::MmdSkeleton& model,
                                std::string_view command);

}  // namespace odoru::cli
