// What the subcommands share: printing a diagnostic as the user sees it, and loading a model.
#pragma once

#include <filesystem>

#include "formats/diagnostics.h"
#include "retarget/mmd_skeleton.h"

namespace odoru::cli {

// Prints "error: FILE: ..." (with the section and byte offset or line) to stderr; returns 1,
// the exit code of a failed command.
int fail(const std::filesystem::path& file, const formats::Diagnostic& d);
// Prints each warning as "warning: FILE: ..." to stderr.
void warn_all(const std::filesystem::path& file, const formats::Warnings& warnings);
// A PMX or PMD model's skeleton; the reader's warnings go to stderr.
formats::Result<retarget::MmdSkeleton> load_model(const std::filesystem::path& path);

}  // namespace odoru::cli
