#include "cli/inspect.h"

#include <fmt/format.h>

#include <cctype>
#include <optional>
#include <string>

#include "formats/bvh.h"
#include "formats/file_io.h"
#include "formats/pmd.h"
#include "formats/pmx.h"
#include "formats/text.h"
#include "formats/vmd.h"

namespace odoru::cli {
namespace {

using nlohmann::json;
namespace f = odoru::formats;
namespace text = odoru::formats::text;

json warnings_json(const f::Warnings& warnings) {
  json list = json::array();
  for (const f::Diagnostic& w : warnings) {
    json item = {{"what", w.what}, {"section", w.section}, {"offset", w.offset}};
    if (w.line != 0) item["line"] = w.line;
    list.push_back(item);
  }
  return list;
}

template <std::size_t N>
std::string name_utf8(const std::array<std::uint8_t, N>& field, std::size_t size = N) {
  return text::cp932_to_utf8(text::until_nul(f::Bytes(field.data(), size)));
}

json summarise_vmd(const f::VmdCensus& c) {
  return {
      {"format", "vmd"},
      {"version", c.version == f::VmdVersion::kV2 ? "0002" : "file"},
      {"model_name", name_utf8(c.model_name, c.model_name_size())},
      {"bone_keys", c.bone_keys},
      {"morph_keys", c.morph_keys},
      {"camera_keys", c.camera_keys},
      {"light_keys", c.light_keys},
      {"shadow_keys", c.shadow_keys},
      {"ik_keys", c.ik_keys},
      {"bones", c.bones},
      {"morphs", c.morphs},
      {"ik_states", c.ik_states},  // distinct IK bones switched by the show/IK keys
      {"physics_off_keys", c.physics_off_keys},
      {"last_frame", c.last_frame},
      {"sections", c.sections},
  };
}

json summarise_model(const f::ModelSummary& s, const char* format, const char* version) {
  std::string encoding = s.encoding;
  for (char& c : encoding) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return {{"format", format},
          {"version", version},
          {"model_name", s.name},
          {"model_name_en", s.name_en},
          {"encoding", encoding},
          {"vertices", s.vertices},
          {"faces", s.faces},
          {"textures", s.textures},
          {"materials", s.materials},
          {"bones", s.bones},
          {"ik_bones", s.ik_bones},
          {"morphs", s.morphs},
          {"display_frames", s.display_frames},
          {"rigid_bodies", s.rigid_bodies},
          {"joints", s.joints},
          {"soft_bodies", s.soft_bodies}};
}

json summarise_bvh(const f::BvhMotion& m) {
  json roots = json::array();
  for (const f::BvhJoint& j : m.joints)
    if (j.parent < 0) roots.push_back(j.name);
  return {{"format", "bvh"},
          {"version", ""},
          {"joints", m.joints.size()},
          {"end_sites", m.end_site_count()},
          {"channels", m.channel_count()},
          {"frames", m.frame_count},
          {"frame_time", m.frame_time},
          {"roots", roots}};
}

// A readme beside a model (MMD distributions ship them in Shift_JIS): say what it is rather
// than refuse it.
json summarise_text(f::Bytes bytes) {
  const std::string_view s(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  std::size_t lines = 0;
  for (char c : s) lines += c == '\n';
  if (!s.empty() && s.back() != '\n') ++lines;
  return {{"format", "text"},
          {"encoding", text::is_valid_utf8(s) ? "utf-8" : "cp932"},
          {"lines", lines}};
}

bool looks_like_text(f::Bytes bytes) {
  for (std::uint8_t b : bytes) {
    if (b == 0) return false;
    if (b < 0x20 && b != '\n' && b != '\r' && b != '\t') return false;
  }
  return !bytes.empty();
}

}  // namespace

json inspect_file(const std::filesystem::path& path) {
  json out = {{"file", f::path_utf8(path)}};
  auto bytes = f::load_file(path);
  if (!bytes.ok()) {
    out["error"] = f::describe(bytes.error(), f::path_utf8(path));
    return out;
  }
  const f::Bytes data = bytes.value().bytes();
  f::Warnings warnings;
  json summary;
  std::optional<f::Diagnostic> error;
  if (f::looks_like_vmd(data)) {
    auto r = f::census_vmd(data, warnings);  // counted in place: inspect decodes no key
    if (r.ok()) summary = summarise_vmd(r.value()); else error = r.error();
  } else if (f::looks_like_pmx(data)) {
    auto r = f::read_pmx(data, warnings);
    if (r.ok()) {
      summary = summarise_model(f::summarize(r.value()), "pmx",
                                r.value().version == f::PmxVersion::k21 ? "2.1" : "2.0");
    } else {
      error = r.error();
    }
  } else if (f::looks_like_pmd(data)) {
    auto r = f::read_pmd(data, warnings);
    if (r.ok()) summary = summarise_model(f::summarize(r.value()), "pmd", "1.0"); else error = r.error();
  } else if (f::looks_like_bvh(data)) {
    auto r = f::read_bvh(data, warnings, f::BvhValues::kSkip);  // inspect prints no value
    if (r.ok()) summary = summarise_bvh(r.value()); else error = r.error();
  } else if (looks_like_text(data)) {
    summary = summarise_text(data);
  } else {
    error = f::Diagnostic{"not a VMD, PMX, PMD or BVH file (unknown signature)", "signature", 0,
                          0};
  }
  if (error) {
    out["error"] = f::describe(*error, f::path_utf8(path));
    return out;
  }
  out.update(summary);
  out["bytes"] = data.size();
  out["warnings"] = warnings_json(warnings);
  return out;
}

std::string describe_summary(const json& s) {
  if (s.contains("error")) return fmt::format("{}\n  error: {}\n", s.value("file", ""),
                                              s["error"].get<std::string>());
  std::string out = fmt::format("{}: {} {}", s["file"].get<std::string>(),
                                s["format"].get<std::string>(), s.value("version", std::string()));
  if (s.contains("model_name")) out += fmt::format(", model \"{}\"", s["model_name"].get<std::string>());
  out += fmt::format(", {} bytes\n", s["bytes"].get<std::size_t>());
  std::string counts;
  for (auto it = s.begin(); it != s.end(); ++it) {
    if (!it.value().is_number()) continue;
    if (it.key() == "bytes") continue;
    if (!counts.empty()) counts += ", ";
    counts += fmt::format("{} {}", it.key(), it.value().dump());
  }
  if (!counts.empty()) out += "  " + counts + "\n";
  for (const auto& w : s["warnings"]) {
    out += fmt::format("  warning: {} at byte {}", w["section"].get<std::string>(),
                       w["offset"].get<std::uint64_t>());
    if (w.contains("line")) out += fmt::format(" (line {})", w["line"].get<std::uint64_t>());
    out += fmt::format(": {}\n", w["what"].get<std::string>());
  }
  return out;
}

}  // namespace odoru::cli
