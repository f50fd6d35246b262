// `odoru rewrite`: read a VMD or BVH and write it back. Byte-identical for well-formed VMDs; for a
// damaged file, the sections that read cleanly are kept and what was dropped is reported.
#pragma once

#include <filesystem>

namespace odoru::cli {

struct RewriteOptions {
  bool force = false;  // overwrite an existing output
};

// Returns the process exit code: 0 written, 1 failed (nothing written).
int rewrite_file(const std::filesystem::path& in, const std::filesystem::path& out,
                 const RewriteOptions& options);

}  // namespace odoru::cli
