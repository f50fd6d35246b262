// `odoru preview`: an HTML page that plays a dance before and after the expressive filter side by
// side (stick figures of the canonical skeleton, front and side views), with the segment letters
// on a timeline. Self-contained: one file, no scripts or fonts from anywhere else.
#pragma once

#include <filesystem>

#include "cli/analyze.h"

namespace odoru::cli {

// Uses the model, style, strength, part and beat options of `options`; writes `out` (refused if
// it exists, unless options.force). Returns the exit code.
int preview_file(const std::filesystem::path& in, const std::filesystem::path& out, const AnalyzeOptions& options);

}  // namespace odoru::cli
