// `odoru preview`: one self-contained HTML page that plays the converted dance on the user's own
// model (or odoru's default skeleton, drawn as a mesh of its bones) in any browser, before and
// after the style side by side, with three.js r111 from Debian (embedded at build time, see
// cli/three_js.h) and the model's textures inlined. See cli/preview_page.h for the page.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "cli/analyze.h"
#include "cli/convert.h"
#include "formats/diagnostics.h"

namespace odoru::cli {

struct PreviewOptions {
  AnalyzeOptions filter;       // model, style, strength, part, bpm, offset, force
  std::filesystem::path song;  // --song: linked from the page by relative path (not inlined)
  bool ik = true;              // the conversion's --ik (the page's IK switch starts on)
  // The conversions' other options (map, keys, tolerance...): a drop passes its settings; the
  // model, style, strength, part, bpm, offset and ik above override theirs.
  ConvertOptions convert;
};

struct PreviewPage {
  std::string html;
  std::vector<std::string> warnings;  // one line each, in the user's language (missing textures)
  std::size_t frames = 0;             // 30 fps frames of the converted dance
  std::string style;                  // the preset's name
  std::string model_name;
};

// Builds the page for `in` to be written at `out` (the song's link is relative to out's folder).
// `before_vmd` / `after_vmd`: VMDs already converted without / with the style (a drop's
// outputs), read instead of converting again; empty: converted here.
formats::Result<PreviewPage> build_preview(const std::filesystem::path& in, const std::filesystem::path& out,
                                           const PreviewOptions& options, const std::filesystem::path& before_vmd = {},
                                           const std::filesystem::path& after_vmd = {});

// Builds and writes `out` (refused if it exists, unless options.filter.force). Returns the exit code.
int preview_file(const std::filesystem::path& in, const std::filesystem::path& out, const PreviewOptions& options);

}  // namespace odoru::cli
