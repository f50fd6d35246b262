#include "formats/file_io.h"

#include <fmt/format.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <system_error>

namespace odoru::formats {
namespace fs = std::filesystem;

std::string path_utf8(const fs::path& path) {
  const std::u8string s = path.u8string();
  return std::string(s.begin(), s.end());
}

Result<std::vector<std::uint8_t>> read_file(const fs::path& path) {
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (ec || !fs::exists(status)) {
    return Diagnostic{"no such file", "open", 0, 0};
  }
  if (fs::is_directory(status)) return Diagnostic{"is a folder, not a file", "open", 0, 0};
  std::ifstream in(path, std::ios::binary);
  if (!in) return Diagnostic{fmt::format("cannot open: {}", std::strerror(errno)), "open", 0, 0};
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) return Diagnostic{"cannot tell the file's size", "open", 0, 0};
  if (static_cast<std::uintmax_t>(size) > kMaxInputBytes) {
    return Diagnostic{fmt::format("file is {} bytes; odoru reads at most {}", size, kMaxInputBytes),
                      "open", 0, 0};
  }
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.seekg(0, std::ios::beg);
  if (!bytes.empty() && !in.read(reinterpret_cast<char*>(bytes.data()), size)) {
    return Diagnostic{"read failed", "open", static_cast<std::uint64_t>(in.gcount()), 0};
  }
  return bytes;
}

Result<Done> write_file_atomic(const fs::path& path, std::span<const std::uint8_t> bytes,
                               Overwrite overwrite) {
  std::error_code ec;
  if (overwrite == Overwrite::kRefuse && fs::exists(path, ec)) {
    return Diagnostic{"output exists; pass --force to overwrite it", "write", 0, 0};
  }
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::random_device rd;
  const fs::path tmp =
      folder / fmt::format(".{}.{:08x}.tmp", path_utf8(path.filename()), rd());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      return Diagnostic{fmt::format("cannot create a file in {}: {}", path_utf8(folder),
                                    std::strerror(errno)),
                        "write", 0, 0};
    }
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      out.close();
      fs::remove(tmp, ec);
      return Diagnostic{"write failed (disk full?)", "write", 0, 0};
    }
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignore;
    fs::remove(tmp, ignore);
    return Diagnostic{fmt::format("cannot rename into place: {}", ec.message()), "write", 0, 0};
  }
  return Done{};
}

}  // namespace odoru::formats
