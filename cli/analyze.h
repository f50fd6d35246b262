// `odoru analyze`: what the expressive filter sees in a dance and what it does to it — the
// Weight Effort curve with the segment boundaries (the paper's Fig. 2), the knee angles before
// and after (Figs. 5-6), each segment's filter letter and the tempo — as text, JSON or an SVG plot.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

namespace odoru::cli {

struct AnalyzeOptions {
  std::filesystem::path model;   // VMD input: the model it plays on; empty: the default skeleton
  std::string style = "happy";   // preset whose filter is analysed
  double strength = 1;
  std::string part;              // empty: the preset's
  std::optional<double> bpm;     // boundaries snap to beats / half beats
  std::optional<double> beat_offset;  // with song: the frame (30 fps) where the song starts
  std::filesystem::path song;         // issue 12: beats, waveform and energy from it
  bool json = false;             // JSON on stdout
  std::filesystem::path svg;     // write the plot here
  bool force = false;
};

// Returns the exit code: 0 done, 1 failed.
int analyze_file(const std::filesystem::path& in, const AnalyzeOptions& options);

}  // namespace odoru::cli
