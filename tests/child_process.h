// Running the odoru executable from a test as a user runs it, on Linux and on Windows (under
// Wine in CI): arguments passed one by one (no shell, so any path works, Japanese included),
// stdout and stderr captured together, the exit code, extra environment variables, and a child
// that can be started, waited on and killed.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#ifdef _WIN32
#include <windows.h>
#else
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#endif

namespace odoru::test {

// UTF-8 text of a path and a path of UTF-8 text, the same on both systems (fs::path::string()
// is the ANSI code page on Windows).
inline std::string u8(const std::filesystem::path& p) {
  const std::u8string s = p.u8string();
  return std::string(s.begin(), s.end());
}
inline std::filesystem::path u8path(std::string_view s) { return std::filesystem::path(std::u8string(s.begin(), s.end())); }

inline unsigned long process_id() {
#ifdef _WIN32
  return GetCurrentProcessId();
#else
  return static_cast<unsigned long>(getpid());
#endif
}

// Splits a command line the way a POSIX shell splits words: spaces separate, '...' quotes
// (with '\'' for a quote inside), so tests can keep writing "convert " + quote(path) + " -o ...".
inline std::vector<std::string> split_words(const std::string& line) {
  std::vector<std::string> words;
  std::string word;
  bool in_word = false, quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '\'') quoted = false;
      else word += c;
    } else if (c == '\'') {
      quoted = in_word = true;
    } else if (c == '\\' && i + 1 < line.size()) {
      word += line[++i];
      in_word = true;
    } else if (c == ' ') {
      if (in_word) words.push_back(word);
      word.clear();
      in_word = false;
    } else {
      word += c;
      in_word = true;
    }
  }
  if (in_word) words.push_back(word);
  return words;
}

struct ProcessResult {
  int exit_code = -1;  // -1: it did not end by itself
  std::string output;  // stdout and stderr together, '\r' removed (Windows writes CRLF)
};

using Environment = std::vector<std::pair<std::string, std::string>>;  // name, value ("" unsets)

// Sets the variables for the lifetime of the object (tests run one at a time in a process).
class ScopedEnvironment {
 public:
  explicit ScopedEnvironment(const Environment& env) {
    for (const auto& [name, value] : env) {
      const char* old = std::getenv(name.c_str());
      saved_.push_back({name, old ? std::optional<std::string>(old) : std::nullopt});
      set(name, value.empty() ? std::nullopt : std::optional<std::string>(value));
    }
  }
  ~ScopedEnvironment() {
    for (auto it = saved_.rbegin(); it != saved_.rend(); ++it) set(it->first, it->second);
  }

 private:
  static void set(const std::string& name, const std::optional<std::string>& value) {
#ifdef _WIN32
    const std::wstring n = u8path(name).wstring();
    SetEnvironmentVariableW(n.c_str(), value ? u8path(*value).wstring().c_str() : nullptr);
    _putenv_s(name.c_str(), value ? value->c_str() : "");
#else
    if (value) setenv(name.c_str(), value->c_str(), 1);
    else unsetenv(name.c_str());
#endif
  }
  std::vector<std::pair<std::string, std::optional<std::string>>> saved_;
};

// A started child: its output goes to a file, read when it ends.
class Child {
 public:
  // `cwd`: the folder it starts in (empty: this process's).
  Child(const std::filesystem::path& exe, const std::vector<std::string>& args, const Environment& env = {},
        const std::filesystem::path& cwd = {}) {
    const ScopedEnvironment scoped(env);
    out_file_ = std::filesystem::temp_directory_path() /
                ("odoru-child-" + std::to_string(process_id()) + "-" + std::to_string(counter()++) + ".txt");
#ifdef _WIN32
    // The Windows command line: each argument quoted by CommandLineToArgvW's rules.
    std::wstring cmd = quote_windows(exe.wstring());
    for (const std::string& a : args) cmd += L" " + quote_windows(u8path(a).wstring());
    SECURITY_ATTRIBUTES sa{sizeof sa, nullptr, TRUE};
    HANDLE out = CreateFileW(out_file_.c_str(), GENERIC_WRITE, FILE_SHARE_READ | FILE_SHARE_WRITE, &sa, CREATE_ALWAYS,
                             FILE_ATTRIBUTE_NORMAL, nullptr);
    STARTUPINFOW si{};
    si.cb = sizeof si;
    si.dwFlags = STARTF_USESTDHANDLES;
    si.hStdInput = GetStdHandle(STD_INPUT_HANDLE);
    si.hStdOutput = out;
    si.hStdError = out;
    PROCESS_INFORMATION pi{};
    if (CreateProcessW(nullptr, cmd.data(), nullptr, nullptr, TRUE, 0, nullptr, cwd.empty() ? nullptr : cwd.c_str(), &si,
                       &pi)) {
      process_ = pi.hProcess;
      CloseHandle(pi.hThread);
    }
    CloseHandle(out);
#else
    const int out = ::open(out_file_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out, 1);
      dup2(out, 2);
      if (!cwd.empty() && chdir(cwd.c_str()) != 0) _exit(126);
      std::vector<std::string> all{exe.string()};
      all.insert(all.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (std::string& a : all) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(exe.c_str(), argv.data());
      _exit(127);
    }
    ::close(out);
#endif
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() {
    kill();
    wait();
    std::error_code ec;
    std::filesystem::remove(out_file_, ec);
  }

  // Waits for the end; the exit code and the output.
  ProcessResult wait() {
    ProcessResult r;
#ifdef _WIN32
    if (process_ != nullptr) {
      WaitForSingleObject(process_, INFINITE);
      DWORD code = 0;
      GetExitCodeProcess(process_, &code);
      r.exit_code = killed_ ? -1 : static_cast<int>(code);
      CloseHandle(process_);
      process_ = nullptr;
    }
#else
    if (pid_ > 0) {
      int status = 0;
      waitpid(pid_, &status, 0);
      r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      pid_ = -1;
    }
#endif
    std::FILE* f = std::fopen(out_file_.string().c_str(), "rb");
    if (f != nullptr) {
      char buf[4096];
      for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) r.output.append(buf, n);
      std::fclose(f);
    }
    std::erase(r.output, '\r');
    return r;
  }

  // Ends it at once, as the task manager or a power cut would: no handler of its own runs.
  void kill() {
#ifdef _WIN32
    if (process_ != nullptr && !killed_) {
      TerminateProcess(process_, 9);
      killed_ = true;
    }
#else
    if (pid_ > 0) ::kill(pid_, SIGKILL);
#endif
  }

 private:
  static int& counter() {
    static int n = 0;
    return n;
  }
#ifdef _WIN32
  static std::wstring quote_windows(const std::wstring& a) {
    if (!a.empty() && a.find_first_of(L" \t\"") == std::wstring::npos) return a;
    std::wstring q = L"\"";
    std::size_t backslashes = 0;
    for (wchar_t c : a) {
      if (c == L'\\') {
        ++backslashes;
        continue;
      }
      q.append(c == L'"' ? 2 * backslashes + 1 : backslashes, L'\\');
      backslashes = 0;
      q += c;
    }
    q.append(2 * backslashes, L'\\');
    return q + L"\"";
  }
  HANDLE process_ = nullptr;
  bool killed_ = false;
#else
  pid_t pid_ = -1;
#endif
  std::filesystem::path out_file_;
};

inline ProcessResult run_program(const std::filesystem::path& exe, const std::vector<std::string>& args,
                                 const Environment& env = {}, const std::filesystem::path& cwd = {}) {
  Child c(exe, args, env, cwd);
  return c.wait();
}

// Waits (up to `seconds`) for a file to appear: a child's signal that it reached a point.
inline bool wait_for_file(const std::filesystem::path& p, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  std::error_code ec;
  while (!std::filesystem::exists(p, ec)) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

}  // namespace odoru::test
