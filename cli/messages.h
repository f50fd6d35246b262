// The message catalogue: every line a user sees from a drop or `convert`, in English and
// Japanese. The language follows `lang` in odoru.toml (or --lang), else the environment variable
// ODORU_LANG (ja|en), else the Windows UI language (GetUserDefaultUILanguage) or, on Linux,
// LC_ALL / LC_MESSAGES / LANG ("ja..." is Japanese).
// Bone, model and file names stay as they are. The English texts are the ones odoru printed
// before the catalogue existed.
//
// A message is a pair of fmt format strings taking the same arguments in the same order.
#pragma once

#include <fmt/format.h>

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "formats/diagnostics.h"

namespace odoru::cli {

enum class Lang { kEn, kJa };

// The system's language (see above); English unless it is Japanese.
Lang system_lang();
// The language messages are printed in; set once, from the settings, before any work starts.
Lang lang();
void set_lang(Lang l);
// "en" / "ja", or nothing for any other text.
std::optional<Lang> lang_from_name(std::string_view name);

struct Text {
  std::string_view en, ja;
};

template <class... Args>
std::string tr(const Text& t, Args&&... args) {
  return fmt::format(fmt::runtime(lang() == Lang::kJa ? t.ja : t.en), std::forward<Args>(args)...);
}

// A diagnostic as one line in the user's language: "FILE: section at byte N: what" in English
// (formats::describe), in Japanese a sentence chosen by its Problem, the reader's technical
// detail kept in parentheses.
std::string describe(const formats::Diagnostic& d, const std::filesystem::path& file);

// A diagnostic the cli makes itself: its text already in the user's language.
formats::Diagnostic option_error(std::string what);

namespace msg {
// Prefixes.
inline constexpr Text kError{"error: {}\n", "エラー: {}\n"};
inline constexpr Text kWarning{"warning: {}\n", "警告: {}\n"};
inline constexpr Text kOutOfMemory{"error: out of memory\n", "エラー: メモリが足りません\n"};
inline constexpr Text kUsage{"error: {}\nRun with --help for the options.\n",
                             "エラー: コマンドラインが正しくありません: {}\n--help でオプションの一覧を表示します。\n"};
inline constexpr Text kPressEnter{"Press Enter to close this window.", "Enter キーを押すとこのウィンドウを閉じます。"};

// Options and settings.
inline constexpr Text kNoSuchStyle{"--style {}: no such built-in style ({}) and no such file",
                                   "--style {}: そのような組み込みスタイル（{}）もファイルもありません"};
inline constexpr Text kRestFrameBvhOnly{"--rest-frame applies to BVH input only",
                                        "--rest-frame は BVH の入力にだけ使えます"};
inline constexpr Text kRestFramePast{"--rest-frame {} is past the last frame ({})",
                                     "--rest-frame {} が最後のフレーム（{}）より後ろです"};
inline constexpr Text kConvertReads{"convert reads BVH and VMD files; this is neither",
                                    "convert が読めるのは BVH と VMD のファイルです。このファイルはどちらでもありません"};
inline constexpr Text kModelKind{"--model takes a PMX or PMD file", "--model には PMX か PMD のファイルを指定してください"};
inline constexpr Text kDropNothing{"drop BVH or VMD dance files onto odoru (with a .pmx or .pmd model, optionally)",
                                   "BVH か VMD のダンスのファイルを odoru にドロップしてください（.pmx か .pmd のモデルも一緒に置けます）"};
inline constexpr Text kUnknownSetting{"unknown setting \"{}\" (known: {})", "\"{}\" という設定はありません（使える設定: {}）"};
inline constexpr Text kSettingMust{"\"{}\" must be {}", "\"{}\" は{}で指定してください"};
inline constexpr Text kSettingsFile{"{}: line {}: {}", "設定ファイル {} の {} 行目: {}"};

// What a setting must be ("a number from 0 to 3"), for kSettingMust.
inline constexpr Text kMustString{"a string", "文字列"};
inline constexpr Text kMustStrength{"a number from 0 to 3, or \"auto\"", "0 から 3 の数、または \"auto\""};
inline constexpr Text kMustPart{"\"paper\", \"auto\", \"legs\", \"arms\" or \"trunk\"",
                                "\"paper\"、\"auto\"、\"legs\"、\"arms\"、\"trunk\" のどれか"};
inline constexpr Text kMustBpm{"a number from 20 to 400", "20 から 400 の数"};
inline constexpr Text kMustOffset{"a number (frames at 30 fps)", "数（30 fps のフレーム）"};
inline constexpr Text kMustKeys{"\"beat\" or \"dense\"", "\"beat\" か \"dense\""};
inline constexpr Text kMustTolerance{"a positive number (MMD units)", "正の数（MMD の単位）"};
inline constexpr Text kMustBool{"true or false", "true か false"};
inline constexpr Text kMustModel{"a string (a PMX or PMD path)", "文字列（PMX か PMD のパス）"};
inline constexpr Text kMustLang{"\"en\" or \"ja\"", "\"en\" か \"ja\""};
inline constexpr Text kMustThreads{"a whole number from 0 (all cores) to 64", "0（すべてのコア）から 64 の整数"};

// convert: what was read and written.
inline constexpr Text kSourceBvh{"{}: {} joints, {} frames at {:.4g} fps, units {} ({:.3f} m tall), bone names: {}\n",
                                 "{}: 関節 {} 個、{} フレーム（{:.4g} fps）、単位 {}（身長 {:.3f} m）、ボーン名: {}\n"};
inline constexpr Text kSourceVmd{"{}: VMD, {} bone keys, frames 0-{}\n", "{}: VMD、ボーンキー {} 個、フレーム 0-{}\n"};
inline constexpr Text kMapped{"  mapped:{}\n", "  対応付け:{}\n"};
inline constexpr Text kIgnored{"  ignored (no role; their motion reaches the model through their children):{}\n",
                               "  使わないボーン（役割なし。動きは子ボーンを通してモデルに届きます）:{}\n"};
inline constexpr Text kNote{"  note: {}\n", "  注: {}\n"};
inline constexpr Text kDefaultSkeleton{"odoru's default skeleton", "odoru の標準スケルトン"};
inline constexpr Text kWritten{"{}: {} bone keys, {} frames at 30 fps on {} ({}), scale {:.3f} units/m, IK {}\n",
                               "{}: ボーンキー {} 個、{} フレーム（30 fps）、{}（{}）用、縮尺 {:.3f} 単位/m、IK {}\n"};
inline constexpr Text kOn{"on", "オン"};
inline constexpr Text kOff{"off", "オフ"};
inline constexpr Text kStyleLine{"  style {}{} at strength {:.2f}: {} segments cut at the Weight Effort minima of the {}, "
                                 "timing {}, knees x{:.3f} at each deepest bend",
                                 "  スタイル {0}{1}、強さ {2:.2f}: {4} の Weight Effort の極小で {3} 区間に分割、"
                                 "タイミング {5}、膝は深く曲がる所で x{6:.3f}"};
inline constexpr Text kFromPaper{" (the paper's)", "（論文のもの）"};
inline constexpr Text kNotFromPaper{" (not from the paper)", "（論文にはないもの）"};
inline constexpr Text kFeetLine{"; feet: floor penetration {:.2f} cm, toe sliding {:.2f} cm/s (input {:.2f}), body up-down {:.1f} cm (input {:.1f})",
                                "。足: 床へのめり込み {:.2f} cm、つま先の滑り {:.2f} cm/s（入力 {:.2f}）、体の上下 {:.1f} cm（入力 {:.1f}）"};
inline constexpr Text kStyleNothing{"  style {} at strength {:.2f} changes nothing: the plain conversion\n",
                                    "  スタイル {}（強さ {:.2f}）では何も変わりません: 通常の変換です\n"};
inline constexpr Text kTempoGiven{"tempo {:.2f} BPM (given), first beat at frame {:.2f}",
                                  "テンポ {:.2f} BPM（指定）、最初の拍はフレーム {:.2f}"};
inline constexpr Text kTempoEstimated{"tempo {:.2f} BPM (estimated from the motion, confidence {:.2f}), first beat at frame {:.2f}",
                                      "テンポ {:.2f} BPM（動きから推定、確信度 {:.2f}）、最初の拍はフレーム {:.2f}"};
inline constexpr Text kTempoNone{"tempo: none found in the motion; keys placed freely",
                                 "テンポ: 動きから見つかりません。キーは拍に合わせずに置きます"};
inline constexpr Text kKeysLine{"  keys {} -> {} ({:.1f} %), {:.0f} % on quarter beats; error max {:.4f} units "
                                "({:.2f} cm) at {} frame {}, p99 {:.4f} units (tolerance {:.3f})\n",
                                "  キー {} -> {}（{:.1f} %）、{:.0f} % が 4 分の 1 拍の上; 誤差 最大 {:.4f} 単位"
                                "（{:.2f} cm、{} のフレーム {}）、p99 {:.4f} 単位（許容 {:.3f}）\n"};

// Drag and drop: progress and the summary table.
inline constexpr Text kProgress{"file {}/{} {}: {}", "ファイル {}/{} {}: {}"};
inline constexpr Text kStageRead{"reading", "読み込み"};
inline constexpr Text kStageRetarget{"retargeting", "リターゲット"};
inline constexpr Text kStageStyle{"style", "スタイル"};
inline constexpr Text kStageKeys{"placing keys", "キーの配置"};
inline constexpr Text kStageWrite{"writing", "書き込み"};
inline constexpr Text kStageDone{"done", "完了"};
inline constexpr Text kSummaryHead{"file", "ファイル"};
inline constexpr Text kSummaryResult{"result", "結果"};
inline constexpr Text kSummaryOutput{"output", "出力"};
inline constexpr Text kSummaryKeys{"keys", "キー"};
inline constexpr Text kSummaryError{"error (units)", "誤差（単位）"};
inline constexpr Text kResultOk{"ok", "成功"};
inline constexpr Text kResultFailed{"FAILED", "失敗"};
inline constexpr Text kSummaryTotal{"{} of {} conversions written, {} failed\n", "{1} 件中 {0} 件を書き出しました。失敗 {2} 件\n"};

// odoru config.
inline constexpr Text kConfigHead{"Settings in effect (and where each comes from):\n", "有効な設定（とその出どころ）:\n"};
inline constexpr Text kFromDefault{"default", "既定値"};
inline constexpr Text kFromExeToml{"odoru.toml beside the executable ({})", "実行ファイルの横の odoru.toml（{}）"};
inline constexpr Text kFromCwdToml{"odoru.toml in the current folder ({})", "現在のフォルダーの odoru.toml（{}）"};
inline constexpr Text kFromCommandLine{"command line", "コマンドライン"};
inline constexpr Text kFromSystem{"the system's language", "システムの言語"};
inline constexpr Text kUnset{"(unset)", "（未設定）"};
// Issue 12: the song, its beats, the alignment and the no-song trust rule.
inline constexpr Text kSongNoBeat{"no beat found in the song ({:.1f} s of audio)",
                                  "曲から拍が見つかりません（音声 {:.1f} 秒）"};
inline constexpr Text kTempoSong{"tempo {} BPM from the song ({} beats, confidence {:.2f}); the song starts at frame {:.2f} ({})",
                                 "テンポ {} BPM（曲から、拍 {} 個、確信度 {:.2f}）。曲の始まりはフレーム {:.2f}（{}）"};
inline constexpr Text kOffsetAligned{"found by aligning the motion's accents to the beats; --offset overrides",
                                     "動きのアクセントを拍に合わせて求めました。--offset で指定できます"};
inline constexpr Text kOffsetGiven{"given", "指定"};
inline constexpr Text kTempoUnclear{"tempo unclear: pass --bpm or --song (the motion gives {:.2f} BPM at confidence {:.2f}; its halves "
                                    "{:.2f} and {:.2f}; needed: halves within 2 % and confidence {:.2f}); keys placed freely",
                                    "テンポが不明です: --bpm か --song を指定してください（動きからは {:.2f} BPM、確信度 {:.2f}、前半 "
                                    "{:.2f}、後半 {:.2f}。前後半の差 2 % 以内と確信度 {:.2f} 以上が必要）。キーは拍に合わせずに置きます"};
inline constexpr Text kSongRead{"song {}: {:.1f} s", "曲 {}: {:.1f} 秒"};
inline constexpr Text kStrengthAuto{"  strength auto: {:.2f} to {:.2f} by the song's loudness per bar\n",
                                    "  強さ auto: 小節ごとの曲の音量で {:.2f} から {:.2f}\n"};
inline constexpr Text kStrengthAutoNeedsSong{"--strength auto needs a song (--song FILE)",
                                             "--strength auto には曲（--song FILE）が必要です"};
}  // namespace msg

}  // namespace odoru::cli
