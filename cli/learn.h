// `odoru learn`: a style preset learned from one or more Natural/styled pairs of the same content
// (METHOD.md sections 2-3; expressive/learn.h: takes of different lengths are aligned first),
// written as JSON that `convert --style FILE` reads, with where it came from (file names,
// sha256, date).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace odoru::cli {

struct LearnCliOptions {
  std::string name;   // the preset's name; empty: the output file's stem
  bool force = false; // overwrite the output if it exists
  bool quiet = false;
};

// `takes`: Natural 1, styled 1, Natural 2, styled 2, ... (an even count, 2 or more). Several
// pairs are learned one by one and averaged (expressive::average_presets).
// Returns the exit code: 0 written, 1 failed (nothing written).
int learn_files(const std::vector<std::filesystem::path>& takes, const std::filesystem::path& out,
                const LearnCliOptions& options);

}  // namespace odoru::cli
