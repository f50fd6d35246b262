// `odoru learn`: a style preset learned from a Natural and a styled take of the same choreography
// (METHOD.md sections 2-3; expressive/learn.h), written as JSON that `convert --style FILE` reads.
#pragma once

#include <filesystem>
#include <string>

namespace odoru::cli {

struct LearnCliOptions {
  std::string name;   // the preset's name; empty: the output file's stem
  bool force = false; // overwrite the output if it exists
  bool quiet = false;
};

// Returns the exit code: 0 written, 1 failed (nothing written).
int learn_files(const std::filesystem::path& natural, const std::filesystem::path& styled,
                const std::filesystem::path& out, const LearnCliOptions& options);

}  // namespace odoru::cli
