// odoru: converts dance motion for MikuMikuDance. This file only wires the subcommands: each
// one's options are declared in one function and handed to the library call in one place.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include "cli/analyze.h"
#include "cli/common.h"
#include "cli/console.h"
#include "cli/convert.h"
#include "cli/drop.h"
#include "cli/inspect.h"
#include "cli/learn.h"
#include "cli/messages.h"
#include "cli/preview.h"
#include "cli/rewrite.h"
#include "cli/settings.h"
#include "retarget/bvh_source.h"
#include "formats/file_io.h"

#ifdef _WIN32
#include <windows.h>
#endif

namespace {

namespace fs = std::filesystem;
namespace cli = odoru::cli;
using odoru::formats::path_from_utf8;

// A number above 0 (CLI11's PositiveNumber prints its range as a 309-digit number).
const CLI::Validator kPositive(
    [](std::string& text) -> std::string {
      double v = 0;
      return CLI::detail::lexical_cast(text, v) && v > 0 ? std::string() : "Value " + text + " is not a positive number";
    },
    "POSITIVE");

// --strength: a number from 0 to 3, or auto.
const CLI::Validator kStrength(
    [](std::string& text) -> std::string {
      double v = 0;
      if (text == "auto" || (CLI::detail::lexical_cast(text, v) && v >= 0 && v <= 3)) return std::string();
      return "Value " + text + " is not a number from 0 to 3 or auto";
    },
    "0..3|auto");

// The settings convert and config take from the command line, over odoru.toml's (cli/settings.h).
struct SettingArgs {
  std::string style, part, keys, ik, model, lang, strength = "1", song, feet, up;
  double bpm = 0, offset = 0, tolerance = 0;
  unsigned threads = 0;
  std::vector<std::pair<std::string, CLI::Option*>> given;  // setting name -> its option

  void add(CLI::App* cmd) {
    auto opt = [&](const char* name, CLI::Option* o) { given.emplace_back(name, o); };
    opt("style", cmd->add_option("--style", style,
                                 "Expressive style: happy (the paper's Happy filter: sharper accents, held "
                                 "anticipation, knees bent to 0.88 of their angle at each bend, a livelier "
                                 "centre of gravity; the song's tempo is kept exactly), none (plain "
                                 "conversion, the default), sharp, flowing, lonely (approximations, NOT from the "
                                 "paper), or a preset JSON file"));
    opt("strength", cmd->add_option("--strength", strength,
                                    "How much of the style: 0 = none, 1 = the preset (default), above 1 exaggerates "
                                    "(up to 3); auto (with --song): per bar by the song's loudness, 0.5 (6 dB under the "
                                    "song's median) to 1.5 (6 dB over)")
                        ->check(kStrength));
    opt("song", cmd->add_option("--song", song,
                                "The song (WAV, FLAC, Ogg Vorbis/Opus; MP3 in the Linux build): keys go on its beats "
                                "(tempo changes followed) and segments are cut at its bars; the motion is aligned to it "
                                "unless --offset gives the frame (30 fps) where the song starts"));
    opt("part", cmd->add_option("--part", part,
                                "Body part whose Weight Effort cuts the dance into beats: paper (the right "
                                "leg's hip, knee and ankle, as the paper), auto (the part with the strongest "
                                "beat), legs, arms, trunk (default: the preset's)")
                    ->check(CLI::IsMember({"paper", "auto", "legs", "arms", "trunk"})));
    opt("keys", cmd->add_option("--keys", keys,
                                "beat: few keys on the song's beat grid with fitted Bézier curves (default); dense: "
                                "one key per frame")
                    ->check(CLI::IsMember({"beat", "dense"})));
    opt("bpm", cmd->add_option("--bpm", bpm, "Song tempo in beats per minute (default: estimated from the motion)")
                   ->check(CLI::Range(20.0, 400.0)));
    opt("offset", cmd->add_option("--offset", offset,
                                  "Frame (30 fps, may be fractional) of the first beat (default: estimated, or 0 with --bpm); "
                                  "with --song, the frame where the song starts (default: found by alignment)"));
    opt("tolerance",
        cmd->add_option("--tolerance", tolerance,
                        "Largest error allowed from reducing keys, in MMD units measured on a shell "
                        "around each bone (1 unit = 8 cm; default 0.035 = 2.8 mm, below what a viewer sees; 99 % of "
                        "errors then stay within about 0.03)")
            ->check(kPositive));
    opt("ik", cmd->add_option("--ik", ik,
                              "on: legs as 足ＩＫ/つま先ＩＫ keys (plays with IK on; default); off: FK legs and a "
                              "show/IK key switching the IKs off")
                  ->check(CLI::IsMember({"on", "off"})));
    opt("model", cmd->add_option("--model", model,
                                 "Target model (PMX or PMD); without it, odoru's built-in standard skeleton"));
    opt("lang", cmd->add_option("--lang", lang, "Language of the messages: en or ja (default: the system's)")
                    ->check(CLI::IsMember({"en", "ja"})));
    opt("threads", cmd->add_option("--threads", threads, cli::tr(cli::msg::kHelpThreads))
                       ->check(CLI::Range(0u, 64u)));
    opt("feet", cmd->add_option("--feet", feet,
                                "plant (default): feet the dancer keeps still stay still on the model, legs bent for it; "
                                "follow: every leg bone as close to the dancer's direction as the knee hinge allows")
                    ->check(CLI::IsMember({"plant", "follow"})));
    opt("up", cmd->add_option("--up", up,
                              "BVH input: the axis the dancer stands along in the file. auto (default): from the motion "
                              "(Z-up exports of 3ds Max or Blender are turned upright, their -Y front to MMD's front); "
                              "+Y keeps the file's axes as BVH has them; +Z, -Z, +X, -X, -Y turn from that axis")
                  ->check(CLI::IsMember(std::vector<std::string>(odoru::retarget::kUpAxes.begin(), odoru::retarget::kUpAxes.end()))));
  }

  // The options given override the settings; each is then marked as from the command line.
  void apply(cli::Settings& s) const {
    cli::ConvertOptions& c = s.convert;
    for (const auto& [name, option] : given) {
      if (option->count() == 0) continue;
      s.set_origin(name, cli::Origin::kCommandLine);
      if (name == "style") c.style = style;
      if (name == "strength") {
        c.strength_auto = strength == "auto";
        if (!c.strength_auto) c.strength = std::stod(strength);
      }
      if (name == "song") c.song = path_from_utf8(song);
      if (name == "part") c.part = part;
      if (name == "keys") c.dense_keys = keys == "dense";
      if (name == "bpm") c.bpm = bpm;
      if (name == "offset") c.beat_offset = offset;
      if (name == "tolerance") c.tolerance = tolerance;
      if (name == "ik") c.ik = ik == "on";
      if (name == "model") c.model = path_from_utf8(model);
      if (name == "lang") s.lang = *cli::lang_from_name(lang);
      if (name == "threads") s.threads = threads;
      if (name == "feet") c.feet_follow = feet == "follow";
      if (name == "up") c.up = up;
    }
  }
};

// The options analyze and preview share with convert's filter: the model a VMD plays on, the
// style, its strength and part, and the beat grid.
struct FilterArgs {
  std::string model, song;
  double bpm = 0;
  double offset = -1e300;  // unset
  void add(CLI::App* cmd, cli::AnalyzeOptions& o) {
    cmd->add_option("--model", model, "VMD input: the model it plays on (PMX or PMD; default: odoru's skeleton)");
    cmd->add_option("--style", o.style, "As convert --style")->capture_default_str();
    cmd->add_option("--strength", o.strength, "As convert --strength")->check(CLI::Range(0.0, 3.0))->capture_default_str();
    cmd->add_option("--part", o.part, "As convert --part")->check(CLI::IsMember({"paper", "auto", "legs", "arms", "trunk"}));
    cmd->add_option("--bpm", bpm, "Song tempo (beats per minute): boundaries snap to beats and half beats")
        ->check(CLI::Range(20.0, 400.0));
    cmd->add_option("--offset", offset,
                    "Frame (30 fps) of the first beat (default 0 with --bpm); with --song, the frame where the song starts "
                    "(default: found by aligning the motion to the song)");
    cmd->add_option("--song", song,
                    "The song (WAV, FLAC, Ogg; MP3 in the Linux build): beats, tempo and energy from it, as convert "
                    "--song (preview: also played in time by the page, linked by relative path)");
  }
  void apply(cli::AnalyzeOptions& o) const {
    if (!model.empty()) o.model = path_from_utf8(model);
    if (bpm > 0) o.bpm = bpm;
    if (offset > -1e299) o.beat_offset = offset;
    if (!song.empty()) o.song = path_from_utf8(song);
  }
};

// One subcommand: its options, declared where they are handed on, and what it does with them.
struct Command {
  CLI::App* cmd = nullptr;
  virtual ~Command() = default;
  virtual int run(cli::Settings& settings) = 0;
};

struct Inspect : Command {
  std::vector<std::string> files;
  bool json = false;
  explicit Inspect(CLI::App& app) {
    cmd = app.add_subcommand("inspect", "Summarise VMD, PMX, PMD or BVH files: counts, names and any damage found");
    cmd->add_option("files", files, "Files to inspect")->required();
    cmd->add_flag("--json", json, "One JSON object per line, one line per file");
  }
  int run(cli::Settings&) override {
    int status = 0;
    for (const std::string& file : files) {
      const nlohmann::json summary = cli::inspect_file(path_from_utf8(file));
      if (summary.contains("error")) status = 1;
      cli::write_text(cli::Stream::kOut, json ? summary.dump() + "\n" : cli::describe_summary(summary));
    }
    return status;
  }
};

struct Rewrite : Command {
  std::string in, out;
  cli::RewriteOptions options;
  explicit Rewrite(CLI::App& app) {
    cmd = app.add_subcommand("rewrite",
                             "Read a VMD or BVH and write it back: byte-identical for a sound VMD; for a damaged file, "
                             "keeps the sections that read cleanly and reports what was dropped");
    cmd->add_option("input", in, "VMD or BVH file to read")->required();
    cmd->add_option("-o,--output", out, "File to write")->required();
    cmd->add_flag("--force", options.force, "Overwrite the output if it exists");
  }
  int run(cli::Settings&) override { return cli::rewrite_file(path_from_utf8(in), path_from_utf8(out), options); }
};

struct Convert : Command {
  std::string in, out, map, source_model, report;
  long long rest_frame = -1;
  bool force = false, quiet = false, keep_calibration = false, smooth = false;
  SettingArgs setting_args;
  explicit Convert(CLI::App& app) {
    cmd = app.add_subcommand("convert", "Convert a BVH or VMD dance into a VMD for an MMD model (or odoru's default "
                                        "skeleton), playing with IK on");
    cmd->add_option("input", in, "BVH or VMD file to convert")->required();
    cmd->add_option("-o,--output", out, "VMD file to write")->required();
    setting_args.add(cmd);
    cmd->add_option("--source-model", source_model,
                    "VMD input: the model (PMX or PMD) the dance was made for; the motion is "
                    "then fitted to --model's proportions (arm stance, hip height, legs)");
    cmd->add_option("--map", map,
                    "Bone map file: one \"source = target\" per line, target a humanoid role "
                    "(leftUpperArm), an MMD bone name (左腕) or none");
    cmd->add_option("--rest-frame", rest_frame,
                    "Source frame (0-based, the file's own frame rate) whose pose is the rest "
                    "pose, instead of the zero pose")
        ->check(CLI::NonNegativeNumber);
    cmd->add_flag("--keep-calibration-frame", keep_calibration,
                  "BVH input: keep an opening calibration T-pose as captured (by default it takes the first "
                  "dance frame's pose, every frame's time kept)");
    cmd->add_flag("--smooth", smooth,
                  "BVH input: low-pass the capture (Gaussian, sigma half a 30 fps frame) before dropping "
                  "from 40/60/120 fps to 30; by default each 30 fps frame is the pose at its own instant");
    cmd->add_option("--report", report, "Write the key reduction's report (JSON) here");
    cmd->add_flag("--force", force, "Overwrite the output (and report) if it exists");
    cmd->add_flag("-q,--quiet", quiet, "Print nothing but errors");
  }
  int run(cli::Settings& settings) override {
    setting_args.apply(settings);
    cli::set_lang(settings.lang);
    cli::ConvertOptions o = settings.convert;
    if (!source_model.empty()) o.source_model = path_from_utf8(source_model);
    if (!map.empty()) o.map = path_from_utf8(map);
    if (rest_frame >= 0) o.rest_frame = static_cast<std::size_t>(rest_frame);
    o.keep_calibration_frame = keep_calibration;
    o.smooth = smooth;
    if (!report.empty()) o.report = path_from_utf8(report);
    o.force = force;
    o.quiet = quiet;
    o.threads = settings.threads;
    return cli::convert_file(path_from_utf8(in), path_from_utf8(out), o);
  }
};

struct Config : Command {
  SettingArgs setting_args;
  explicit Config(CLI::App& app) {
    cmd = app.add_subcommand("config",
                             "Print the settings in effect and where each comes from: default, odoru.toml beside the "
                             "executable, odoru.toml in the current folder, or the command line (the same options as "
                             "convert)");
    setting_args.add(cmd);
  }
  int run(cli::Settings& settings) override {
    setting_args.apply(settings);
    cli::set_lang(settings.lang);
    cli::write_text(cli::Stream::kOut, cli::describe_settings(settings));
    return 0;
  }
};

struct Analyze : Command {
  std::string in, svg;
  cli::AnalyzeOptions options;
  FilterArgs filter_args;
  explicit Analyze(CLI::App& app) {
    cmd = app.add_subcommand("analyze", "Show what the expressive filter sees and does: Weight Effort with the segment "
                                        "boundaries, each segment's filter letter, knee angles before and after, tempo");
    cmd->add_option("input", in, "BVH or VMD file")->required();
    filter_args.add(cmd, options);
    cmd->add_flag("--json", options.json,
                  "Print JSON: fps, frames, segments ([first, last] frames), letters, "
                  "weight_effort (deg/frame per frame), knee_angle and knee_angle_after (left, "
                  "right: degrees per frame), bpm, bpm_confidence, beat_offset (frames): the motion's own tempo "
                  "estimate; beat_source (song, given, motion, none), grid_bpm and grid_offset (frames): "
                  "the grid the segments were snapped to (null without one), beats (the song's beat frames)");
    cmd->add_option("--svg", svg, "Write the plot (W with boundaries; knee angles) as SVG here");
    cmd->add_flag("--force", options.force, "Overwrite the SVG if it exists");
  }
  int run(cli::Settings&) override {
    filter_args.apply(options);
    if (!svg.empty()) options.svg = path_from_utf8(svg);
    return cli::analyze_file(path_from_utf8(in), options);
  }
};

struct Learn : Command {
  std::vector<std::string> takes;
  std::string out;
  cli::LearnCliOptions options;
  explicit Learn(CLI::App& app) {
    cmd = app.add_subcommand("learn", "Learn a style preset from pairs of takes of the same content, a Natural and a "
                                      "styled one (30 fps after loading; of any lengths: a whole-body DTW aligns them "
                                      "first, its speed change is reported, never applied): DTW on the right knee per "
                                      "segment gives the timing filters A/B, the bends give the knee ratio, and the "
                                      "posture ratios (up-down, arm, lean, head) are measured; several pairs are "
                                      "averaged. Writes a preset JSON for convert --style FILE, with the files' names, "
                                      "sha256 and the date");
    cmd->add_option("takes", takes, "Natural 1, styled 1, Natural 2, styled 2, ... (BVH or VMD)")->required();
    cmd->add_option("-o,--output", out, "Preset JSON file to write")->required();
    cmd->add_option("--name", options.name, "The preset's name (default: the output file's stem)");
    cmd->add_flag("--force", options.force, "Overwrite the output if it exists");
    cmd->add_flag("-q,--quiet", options.quiet, "Print nothing but errors");
  }
  int run(cli::Settings&) override {
    std::vector<std::filesystem::path> paths;
    for (const std::string& t : takes) paths.push_back(path_from_utf8(t));
    return cli::learn_files(paths, path_from_utf8(out), options);
  }
};

struct Preview : Command {
  std::string in, out;
  cli::PreviewOptions options;
  FilterArgs filter_args;
  explicit Preview(CLI::App& app) {
    cmd = app.add_subcommand("preview", "Write one HTML page playing the converted dance on the model (three.js, no "
                                        "network), before and after the style side by side; open it in any browser");
    cmd->add_option("input", in, "BVH or VMD file")->required();
    cmd->add_option("-o,--output", out, "HTML file to write")->required();
    filter_args.add(cmd, options.filter);
    cmd->add_flag("--force", options.filter.force, "Overwrite the output if it exists");
  }
  int run(cli::Settings&) override {
    filter_args.apply(options.filter);
    // --song (FilterArgs): the song's beats for the keys, and played in time by the page, linked
    // by relative path, not copied.
    options.song = options.filter.song;
    return cli::preview_file(path_from_utf8(in), path_from_utf8(out), options);
  }
};

constexpr const char* kSubcommands[] = {"inspect", "rewrite", "convert", "config", "analyze", "learn", "preview"};

bool is_subcommand(const std::string& s) {
  for (const char* name : kSubcommands)
    if (s == name) return true;
  return false;
}

int run(const std::vector<std::string>& args) {
  const fs::path exe = cli::executable_path(args.empty() ? "" : args[0].c_str());
  const bool drop = args.size() >= 2 && !is_subcommand(args[1]) && !args[1].empty() && args[1][0] != '-';
  cli::set_lang(cli::system_lang());  // until the settings say otherwise (their own errors too)
  // A drop's style is Happy unless odoru.toml says otherwise; convert's is none.
  fs::path settings_file;
  auto loaded = cli::load_settings(cli::settings_beside(exe), cli::settings_in_current_folder(), drop ? "happy" : "none",
                                   settings_file);
  if (!loaded.ok()) {
    cli::fail(settings_file, loaded.error());
    return 2;
  }
  cli::Settings settings = loaded.value();
  cli::set_lang(settings.lang);

  // Drag-and-drop: files and no subcommand (Explorer passes one path per dropped file).
  if (drop) {
    std::vector<fs::path> files;
    for (std::size_t i = 1; i < args.size(); ++i) files.push_back(path_from_utf8(args[i]));
    return cli::drop_files(files, settings);
  }

  CLI::App app{"odoru (踊る) — dance motion for MikuMikuDance: read, check and convert VMD, PMX, "
               "PMD and BVH files."};
  app.name("odoru");
  app.require_subcommand(1);
  // "/Users/..." and "\\server\..." are paths, not options (CLI11 takes /x for an option on Windows).
  app.allow_windows_style_options(false);
  app.footer("Drag and drop: `odoru FILE...` with no subcommand turns each BVH or VMD dance into "
             "<name>_happy.vmd beside it (a BVH also into <name>.vmd, the plain conversion); a "
             ".pmx or .pmd among the files is the target model; a .wav, .ogg, .flac or .opus among them (or one with a "
             "dance's name beside it) is the song the keys go on the beats of. Settings (style, strength, part, "
             "bpm, offset, keys, tolerance, ik, model, lang, threads, preview, song, feet, up) come from odoru.toml beside the "
             "executable and in the current folder; `odoru config` shows them. "
             "Existing files are never overwritten: a new name gets \" (2)\". "
             "Exit codes: 0 all done, 1 some files failed, 2 usage or settings error.");
  app.set_version_flag("--version", "odoru 0.1.0");
  std::vector<std::unique_ptr<Command>> commands;
  commands.push_back(std::make_unique<Inspect>(app));
  commands.push_back(std::make_unique<Rewrite>(app));
  commands.push_back(std::make_unique<Convert>(app));
  commands.push_back(std::make_unique<Config>(app));
  commands.push_back(std::make_unique<Analyze>(app));
  commands.push_back(std::make_unique<Learn>(app));
  commands.push_back(std::make_unique<Preview>(app));

  try {
    std::vector<std::string> rest(args.rbegin(), args.rend() - 1);  // CLI11 takes them reversed
    app.parse(rest);
  } catch (const CLI::ParseError& e) {
    std::ostringstream out, err;
    if (app.exit(e, out, err) == 0) {  // --help, --version
      cli::write_text(cli::Stream::kOut, out.str());
      return 0;
    }
    // CLI11's own text says which option and why; the frame is in the user's language.
    cli::write_text(cli::Stream::kErr, cli::tr(cli::msg::kUsage, e.what()));
    return 2;
  }
  for (const auto& c : commands)
    if (*c->cmd) return c->run(settings);
  return 2;
}

// run(), with the last word on what escapes it, and the pause a drop from Explorer needs: that
// console window closes the moment the program ends, before anyone has read it.
int run_and_finish(const std::vector<std::string>& args) {
  int status = 1;
  try {
    status = run(args);
  } catch (const std::bad_alloc&) {
    cli::write_text(cli::Stream::kErr, cli::tr(cli::msg::kOutOfMemory));
  } catch (const std::exception& e) {
    cli::write_text(cli::Stream::kErr, cli::tr(cli::msg::kError, e.what()));
  }
  std::fflush(stdout);
  if (cli::console_is_own()) cli::wait_for_enter(cli::tr(cli::msg::kPressEnter));
  return status;
}

}  // namespace

#ifdef _WIN32
// Windows: the command line as UTF-16 (any path, whatever the code page), made UTF-8 for the rest.
int wmain(int argc, wchar_t** argv) {
  cli::init_console();
  std::vector<std::string> args;
  for (int i = 0; i < argc; ++i) args.push_back(odoru::formats::path_utf8(fs::path(argv[i])));
  return run_and_finish(args);
}
#else
// Linux: argv is UTF-8 bytes already; they are kept as they are.
int main(int argc, char** argv) {
  cli::init_console();
  return run_and_finish(std::vector<std::string>(argv, argv + argc));
}
#endif
