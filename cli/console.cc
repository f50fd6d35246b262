#include "cli/console.h"

#include <cstdio>
#include <iostream>
#include <string>
#include <system_error>

#include "formats/file_io.h"

#ifdef _WIN32
#include <windows.h>
#else
#include <unistd.h>
#endif

namespace odoru::cli {
namespace {
bool g_own_console = false;
}

#ifdef _WIN32

namespace {
HANDLE handle_of(Stream s) { return GetStdHandle(s == Stream::kOut ? STD_OUTPUT_HANDLE : STD_ERROR_HANDLE); }
bool is_console(HANDLE h) {
  DWORD mode = 0;
  return h != nullptr && h != INVALID_HANDLE_VALUE && GetConsoleMode(h, &mode) != 0;
}
}  // namespace

void init_console() {
  SetConsoleOutputCP(CP_UTF8);
  SetConsoleCP(CP_UTF8);
  DWORD ids[2];
  g_own_console = GetConsoleProcessList(ids, 2) == 1;
}

void write_text(Stream s, std::string_view utf8) {
  const HANDLE h = handle_of(s);
  if (is_console(h)) {
    const std::wstring w = formats::path_from_utf8(utf8).wstring();
    // The C runtime's buffered bytes first, so the two kinds of output keep their order.
    std::fflush(s == Stream::kOut ? stdout : stderr);
    DWORD written = 0;
    WriteConsoleW(h, w.data(), static_cast<DWORD>(w.size()), &written, nullptr);
    return;
  }
  std::FILE* f = s == Stream::kOut ? stdout : stderr;
  std::fwrite(utf8.data(), 1, utf8.size(), f);
  if (s == Stream::kErr) std::fflush(f);
}

bool is_terminal(Stream s) { return is_console(handle_of(s)); }

bool console_is_own() { return g_own_console; }

std::filesystem::path executable_path(const char*) {
  std::wstring buf(MAX_PATH, L'\0');
  for (;;) {
    const DWORD n = GetModuleFileNameW(nullptr, buf.data(), static_cast<DWORD>(buf.size()));
    if (n == 0) return {};
    if (n < buf.size()) return std::filesystem::path(buf.substr(0, n));
    buf.resize(buf.size() * 2);
  }
}

#else

void init_console() { g_own_console = false; }

void write_text(Stream s, std::string_view utf8) {
  std::FILE* f = s == Stream::kOut ? stdout : stderr;
  std::fwrite(utf8.data(), 1, utf8.size(), f);
  if (s == Stream::kErr) std::fflush(f);
}

bool is_terminal(Stream s) { return isatty(s == Stream::kOut ? 1 : 2) != 0; }

bool console_is_own() { return false; }

std::filesystem::path executable_path(const char* argv0) {
  std::error_code ec;
  std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec || exe.empty()) exe = std::filesystem::absolute(formats::path_from_utf8(argv0 ? argv0 : ""), ec);
  return exe;
}

#endif

void wait_for_enter(std::string_view prompt) {
  write_text(Stream::kOut, prompt);
  std::fflush(stdout);
  std::string line;
  std::getline(std::cin, line);
}

}  // namespace odoru::cli
