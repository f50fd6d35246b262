// odoru: converts dance motion for MikuMikuDance. This file only wires the subcommands.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <new>
#include <string>
#include <vector>

#include "cli/analyze.h"
#include "cli/convert.h"
#include "cli/drop.h"
#include "cli/preview.h"
#include "cli/inspect.h"
#include "cli/learn.h"
#include "cli/rewrite.h"

namespace {

namespace fs = std::filesystem;

// argv is UTF-8 on Linux and macOS; keep the bytes and say so to std::filesystem.
fs::path utf8_path(const std::string& s) {
  return fs::path(std::u8string(s.begin(), s.end()));
}

// The options analyze and preview share with convert's filter: the model a VMD plays on, the
// style, its strength and part, and the beat grid. CLI11 fills these; apply() moves them into
// AnalyzeOptions once parsed.
struct FilterArgs {
  std::string model;
  double bpm = 0;
  double offset = -1e300;  // unset
  void apply(odoru::cli::AnalyzeOptions& o) const {
    if (!model.empty()) o.model = utf8_path(model);
    if (bpm > 0) o.bpm = bpm;
    if (offset > -1e299) o.beat_offset = offset;
  }
};

void add_filter_options(CLI::App* cmd, odoru::cli::AnalyzeOptions& o, FilterArgs& args) {
  cmd->add_option("--model", args.model, "VMD input: the model it plays on (PMX or PMD; default: odoru's skeleton)");
  cmd->add_option("--style", o.style, "As convert --style")->capture_default_str();
  cmd->add_option("--strength", o.strength, "As convert --strength")->check(CLI::Range(0.0, 3.0))->capture_default_str();
  cmd->add_option("--part", o.part, "As convert --part")->check(CLI::IsMember({"paper", "auto", "legs", "arms", "trunk"}));
  cmd->add_option("--bpm", args.bpm, "Song tempo (beats per minute): boundaries snap to beats and half beats")
      ->check(CLI::Range(20.0, 400.0));
  cmd->add_option("--offset", args.offset, "Frame (30 fps) of the first beat (default 0 with --bpm)");
}

// Where odoru.toml is looked for: beside the executable.
fs::path settings_beside_executable(const char* argv0) {
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec || exe.empty()) exe = fs::absolute(utf8_path(argv0), ec);
  return exe.parent_path() / "odoru.toml";
}

int run(int argc, char** argv) {
  // Drag-and-drop: files and no subcommand.
  if (argc >= 2) {
    const std::string first = argv[1];
    const bool subcommand = first == "inspect" || first == "rewrite" || first == "convert" || first == "analyze" || first == "preview" ||
                            first == "learn";
    if (!subcommand && !first.empty() && first[0] != '-') {
      std::vector<fs::path> files;
      for (int i = 1; i < argc; ++i) files.push_back(utf8_path(argv[i]));
      return odoru::cli::drop_files(files, settings_beside_executable(argv[0]));
    }
  }
  CLI::App app{"odoru (踊る) — dance motion for MikuMikuDance: read, check and convert VMD, PMX, "
               "PMD and BVH files."};
  app.require_subcommand(1);
  app.footer("Drag and drop: `odoru FILE...` with no subcommand turns each BVH or VMD dance into "
             "<name>_happy.vmd beside it (a BVH also into <name>.vmd, the plain conversion); a "
             ".pmx or .pmd among the files is the target model. Settings (style, strength, part, "
             "bpm, offset, keys, tolerance, ik, model) come from odoru.toml beside the executable. "
             "Existing files are never overwritten: a new name gets \" (2)\".");
  app.set_version_flag("--version", "odoru 0.1.0");

  std::vector<std::string> inspect_files;
  bool inspect_json = false;
  CLI::App* inspect = app.add_subcommand(
      "inspect", "Summarise VMD, PMX, PMD or BVH files: counts, names and any damage found");
  inspect->add_option("files", inspect_files, "Files to inspect")->required();
  inspect->add_flag("--json", inspect_json, "One JSON object per line, one line per file");

  std::string rewrite_in, rewrite_out;
  odoru::cli::RewriteOptions rewrite_options;
  CLI::App* rewrite = app.add_subcommand(
      "rewrite",
      "Read a VMD or BVH and write it back: byte-identical for a sound VMD; for a damaged file, "
      "keeps the sections that read cleanly and reports what was dropped");
  rewrite->add_option("input", rewrite_in, "VMD or BVH file to read")->required();
  rewrite->add_option("-o,--output", rewrite_out, "File to write")->required();
  rewrite->add_flag("--force", rewrite_options.force, "Overwrite the output if it exists");

  std::string convert_in, convert_out, convert_model, convert_map, convert_source_model,
      convert_ik = "on";
  long long rest_frame = -1;
  std::string convert_report;
  odoru::cli::ConvertOptions convert_options;
  CLI::App* convert = app.add_subcommand(
      "convert", "Convert a BVH or VMD dance into a VMD for an MMD model (or odoru's default "
                 "skeleton), playing with IK on");
  convert->add_option("input", convert_in, "BVH or VMD file to convert")->required();
  convert->add_option("-o,--output", convert_out, "VMD file to write")->required();
  convert->add_option("--model", convert_model,
                      "Target model (PMX or PMD); without it, odoru's built-in standard skeleton");
  convert->add_option("--source-model", convert_source_model,
                      "VMD input: the model (PMX or PMD) the dance was made for; the motion is "
                      "then fitted to --model's proportions (arm stance, hip height, legs)");
  convert->add_option("--map", convert_map,
                      "Bone map file: one \"source = target\" per line, target a humanoid role "
                      "(leftUpperArm), an MMD bone name (左腕) or none");
  convert->add_option("--ik", convert_ik,
                      "on: legs as 足ＩＫ/つま先ＩＫ keys (plays with IK on); off: FK legs and a "
                      "show/IK key switching the IKs off")
      ->check(CLI::IsMember({"on", "off"}));
  convert->add_option("--rest-frame", rest_frame,
                      "Source frame (0-based, the file's own frame rate) whose pose is the rest "
                      "pose, instead of the zero pose")
      ->check(CLI::NonNegativeNumber);
  std::string keys = "beat";
  double bpm = 0, offset = -1e300;
  convert->add_option("--keys", keys,
                      "beat: few keys on the song's beat grid with fitted Bézier curves; dense: "
                      "one key per frame")
      ->check(CLI::IsMember({"beat", "dense"}));
  convert->add_option("--bpm", bpm, "Song tempo in beats per minute (default: estimated from the motion)")
      ->check(CLI::Range(20.0, 400.0));
  convert->add_option("--offset", offset,
                      "Frame (30 fps, may be fractional) of the first beat (default: estimated, or 0 with --bpm)");
  convert->add_option("--tolerance", convert_options.tolerance,
                      "Largest error allowed from reducing keys, in MMD units measured on a shell "
                      "around each bone (1 unit = 8 cm; default 0.035 = 2.8 mm, below what a viewer sees; 99 % of errors then stay within about 0.03)")
      ->check(CLI::PositiveNumber);
  convert->add_option("--style", convert_options.style,
                      "Expressive style: happy (the paper's Happy filter: sharper accents, held "
                      "anticipation, knees bent to 0.88 of their angle at each bend, a livelier "
                      "centre of gravity; the song's tempo is kept exactly), none (plain "
                      "conversion), sharp, flowing, lonely (approximations, NOT from the paper), "
                      "or a preset JSON file")
      ->capture_default_str();
  convert->add_option("--strength", convert_options.strength,
                      "How much of the style: 0 = none, 1 = the preset, above 1 exaggerates")
      ->check(CLI::Range(0.0, 3.0))
      ->capture_default_str();
  convert->add_option("--part", convert_options.part,
                      "Body part whose Weight Effort cuts the dance into beats: paper (the right "
                      "leg's hip, knee and ankle, as the paper), auto (the part with the strongest "
                      "beat), legs, arms, trunk (default: the preset's)")
      ->check(CLI::IsMember({"paper", "auto", "legs", "arms", "trunk"}));
  convert->add_option("--report", convert_report, "Write the key reduction's report (JSON) here");
  convert->add_flag("--force", convert_options.force, "Overwrite the output (and report) if it exists");
  convert->add_flag("-q,--quiet", convert_options.quiet, "Print nothing but errors");

  std::string analyze_in, analyze_svg;
  odoru::cli::AnalyzeOptions analyze_options;
  FilterArgs analyze_args;
  CLI::App* analyze = app.add_subcommand(
      "analyze", "Show what the expressive filter sees and does: Weight Effort with the segment "
                 "boundaries, each segment's filter letter, knee angles before and after, tempo");
  analyze->add_option("input", analyze_in, "BVH or VMD file")->required();
  add_filter_options(analyze, analyze_options, analyze_args);
  analyze->add_flag("--json", analyze_options.json,
                    "Print JSON: fps, frames, segments ([first, last] frames), letters, "
                    "weight_effort (deg/frame per frame), knee_angle and knee_angle_after (left, "
                    "right: degrees per frame), bpm, bpm_confidence, beat_offset (frames)");
  analyze->add_option("--svg", analyze_svg, "Write the plot (W with boundaries; knee angles) as SVG here");
  analyze->add_flag("--force", analyze_options.force, "Overwrite the SVG if it exists");

  std::string learn_natural, learn_styled, learn_out;
  odoru::cli::LearnCliOptions learn_options;
  CLI::App* learn = app.add_subcommand(
      "learn", "Learn a style preset from a Natural and a styled take of the same choreography (30 fps "
               "after loading, same length): DTW on the right knee per segment gives the timing filters "
               "A/B, the knee angles at the bends give the knee ratio; writes a preset JSON for "
               "convert --style FILE");
  learn->add_option("natural", learn_natural, "The Natural take (BVH or VMD)")->required();
  learn->add_option("styled", learn_styled, "The styled take of the same choreography (BVH or VMD)")->required();
  learn->add_option("-o,--output", learn_out, "Preset JSON file to write")->required();
  learn->add_option("--name", learn_options.name, "The preset's name (default: the output file's stem)");
  learn->add_flag("--force", learn_options.force, "Overwrite the output if it exists");
  learn->add_flag("-q,--quiet", learn_options.quiet, "Print nothing but errors");

  std::string preview_in, preview_out;
  odoru::cli::AnalyzeOptions preview_options;
  FilterArgs preview_args;
  CLI::App* preview = app.add_subcommand(
      "preview", "Write an HTML page playing the dance before and after the style side by side "
                 "(stick figures, front and side views; open it in a browser)");
  preview->add_option("input", preview_in, "BVH or VMD file")->required();
  preview->add_option("-o,--output", preview_out, "HTML file to write")->required();
  add_filter_options(preview, preview_options, preview_args);
  preview->add_flag("--force", preview_options.force, "Overwrite the output if it exists");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  if (*inspect) {
    int status = 0;
    for (const std::string& file : inspect_files) {
      const nlohmann::json summary = odoru::cli::inspect_file(utf8_path(file));
      if (summary.contains("error")) status = 1;
      if (inspect_json) {
        fmt::print("{}\n", summary.dump());
      } else {
        fmt::print("{}", odoru::cli::describe_summary(summary));
      }
    }
    return status;
  }
  if (*convert) {
    convert_options.model = convert_model.empty() ? std::filesystem::path() : utf8_path(convert_model);
    convert_options.source_model =
        convert_source_model.empty() ? std::filesystem::path() : utf8_path(convert_source_model);
    convert_options.map = convert_map.empty() ? std::filesystem::path() : utf8_path(convert_map);
    convert_options.ik = convert_ik == "on";
    if (rest_frame >= 0) convert_options.rest_frame = static_cast<std::size_t>(rest_frame);
    convert_options.dense_keys = keys == "dense";
    if (bpm > 0) convert_options.bpm = bpm;
    if (offset > -1e299) convert_options.beat_offset = offset;
    if (!convert_report.empty()) convert_options.report = utf8_path(convert_report);
    return odoru::cli::convert_file(utf8_path(convert_in), utf8_path(convert_out), convert_options);
  }
  if (*analyze) {
    analyze_args.apply(analyze_options);
    if (!analyze_svg.empty()) analyze_options.svg = utf8_path(analyze_svg);
    return odoru::cli::analyze_file(utf8_path(analyze_in), analyze_options);
  }
  if (*learn) {
    return odoru::cli::learn_files(utf8_path(learn_natural), utf8_path(learn_styled), utf8_path(learn_out),
                                   learn_options);
  }
  if (*preview) {
    preview_args.apply(preview_options);
    return odoru::cli::preview_file(utf8_path(preview_in), utf8_path(preview_out), preview_options);
  }
  if (*rewrite) {
    return odoru::cli::rewrite_file(utf8_path(rewrite_in), utf8_path(rewrite_out),
                                    rewrite_options);
  }
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::bad_alloc&) {
    std::fputs("error: out of memory\n", stderr);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  }
  return 1;
}
