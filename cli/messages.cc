#include "cli/messages.h"

#include <atomic>
#include <cstdlib>

#include "formats/file_io.h"

#ifdef _WIN32
#include <windows.h>
#endif

namespace odoru::cli {
namespace f = odoru::formats;

namespace {
std::atomic<Lang> g_lang{Lang::kEn};
}

Lang system_lang() {
  // ODORU_LANG=ja|en first: a user's (or a test's) choice for one run, where the system's
  // language cannot be changed per program (Windows).
  if (const char* v = std::getenv("ODORU_LANG")) {
    if (auto l = lang_from_name(v)) return *l;
  }
#ifdef _WIN32
  return PRIMARYLANGID(GetUserDefaultUILanguage()) == LANG_JAPANESE ? Lang::kJa : Lang::kEn;
#else
  // POSIX precedence: the first of these that is set decides.
  for (const char* var : {"LC_ALL", "LC_MESSAGES", "LANG"}) {
    const char* v = std::getenv(var);
    if (v != nullptr && *v != '\0') return std::string_view(v).substr(0, 2) == "ja" ? Lang::kJa : Lang::kEn;
  }
  return Lang::kEn;
#endif
}

Lang lang() { return g_lang.load(std::memory_order_relaxed); }
void set_lang(Lang l) { g_lang.store(l, std::memory_order_relaxed); }

std::optional<Lang> lang_from_name(std::string_view name) {
  if (name == "en") return Lang::kEn;
  if (name == "ja") return Lang::kJa;
  return std::nullopt;
}

f::Diagnostic option_error(std::string what) { return f::Diagnostic{std::move(what), "options", 0, 0, f::Problem::kOption}; }

std::string describe(const f::Diagnostic& d, const std::filesystem::path& file) {
  const std::string name = f::path_utf8(file);
  if (lang() == Lang::kEn) return f::describe(d, name);
  using P = f::Problem;
  // Where in the file, for the problems found inside one.
  const std::string where = d.line != 0 ? fmt::format("{}、{} 行目（{} バイト目）", d.section, d.line, d.offset)
                                        : fmt::format("{}、{} バイト目", d.section, d.offset);
  switch (d.problem) {
    case P::kNoSuchFile: return fmt::format("{}: ファイルがありません", name);
    case P::kIsFolder: return fmt::format("{}: フォルダーです。ファイルを指定してください", name);
    case P::kCannotOpen: return fmt::format("{}: 開けません（{}）", name, d.what);
    case P::kLocked:
      return d.section == "write"
                 ? fmt::format("{}: ほかのプログラムがこの出力ファイルを開いています。そちらで閉じてからやり直してください", name)
                 : fmt::format("{}: ほかのプログラムがこのファイルを使用中で読めません。そちらで閉じてからやり直してください", name);
    case P::kTooLarge: return fmt::format("{}: ファイルが大きすぎます（{}）", name, d.what);
    case P::kReadFailed: return fmt::format("{}: 読み込みに失敗しました（{}）", name, d.what);
    case P::kNotThisFormat: return fmt::format("{}: 対応していない種類のファイルです（{}）", name, d.what);
    case P::kCut: return fmt::format("{}: ファイルが途中で切れています（{}: {}）", name, where, d.what);
    case P::kOutputExists:
      return fmt::format("{}: 同じ名前のファイルが既にあります。上書きするには --force を付けてください", name);
    case P::kOutputIsInput: return fmt::format("{}: 出力先が入力ファイルと同じです。odoru は入力ファイルを書き換えません", name);
    case P::kCannotCreate: return fmt::format("{}: ファイルを作成できません（{}）", name, d.what);
    case P::kWriteFailed: return fmt::format("{}: 書き込みに失敗しました。ディスクがいっぱいかもしれません", name);
    case P::kCannotReplace: return fmt::format("{}: 書き込んだファイルをこの名前にできません（{}）", name, d.what);
    case P::kOption: return fmt::format("{}: {}", name, d.what);
    case P::kSettings: return tr(msg::kSettingsFile, name, d.line, d.what);
    case P::kOther: break;
  }
  return fmt::format("{}: 読み込めません（{}: {}）", name, where, d.what);
}

}  // namespace odoru::cli
