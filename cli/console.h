// The console as a user meets it, on Linux and on Windows: UTF-8 text that shows right in a
// Japanese Windows console, a "press Enter" pause when the window was opened just for this run
// (a drop from Explorer), progress only on a terminal, and the program's own path.
#pragma once

#include <fmt/format.h>

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace odoru::cli {

enum class Stream { kOut, kErr };

// Call first thing: UTF-8 console code page on Windows, records whether this process owns its
// console window (GetConsoleProcessList() == 1: Explorer started us for a drop).
void init_console();

// Writes UTF-8 text: to a Windows console as UTF-16 (WriteConsoleW, which every Windows console
// shows right whatever its code page), elsewhere as the bytes themselves.
void write_text(Stream s, std::string_view utf8);

template <class... Args>
void say(fmt::format_string<Args...> f, Args&&... args) {
  write_text(Stream::kOut, fmt::format(f, std::forward<Args>(args)...));
}
template <class... Args>
void say_err(fmt::format_string<Args...> f, Args&&... args) {
  write_text(Stream::kErr, fmt::format(f, std::forward<Args>(args)...));
}

// True when the stream is a terminal (a console window on Windows), not a file or a pipe.
bool is_terminal(Stream s);

// True when the console window exists only for this run (Windows, a drop from Explorer): it
// closes as soon as the program ends, so the program must wait before ending.
bool console_is_own();
// Prints `prompt` and waits for Enter (or the end of input).
void wait_for_enter(std::string_view prompt);

// The running executable's path (for odoru.toml beside it).
std::filesystem::path executable_path(const char* argv0);

}  // namespace odoru::cli
