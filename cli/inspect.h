// `odoru inspect`: what a file holds, for people (one paragraph) or tools (one JSON object).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

namespace odoru::cli {

// Reads and summarises one file. On a read error the object has "error" and no counts.
nlohmann::json inspect_file(const std::filesystem::path& path);

// The same summary as a few lines of text.
std::string describe_summary(const nlohmann::json& summary);

}  // namespace odoru::cli
