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
inline constexpr Text kMustFeet{"\"plant\" or \"follow\"", "\"plant\" か \"follow\""};
inline constexpr Text kMustUp{"\"auto\", \"+Y\", \"+Z\", \"-Z\", \"+X\", \"-X\" or \"-Y\"",
                              "\"auto\"、\"+Y\"、\"+Z\"、\"-Z\"、\"+X\"、\"-X\" か \"-Y\""};
inline constexpr Text kMustKeys{"\"beat\" or \"dense\"", "\"beat\" か \"dense\""};
inline constexpr Text kMustTolerance{"a positive number (MMD units)", "正の数（MMD の単位）"};
inline constexpr Text kMustBool{"true or false", "true か false"};
inline constexpr Text kMustModel{"a string (a PMX or PMD path)", "文字列（PMX か PMD のパス）"};
inline constexpr Text kMustLang{"\"en\" or \"ja\"", "\"en\" か \"ja\""};
inline constexpr Text kMustThreads{"a whole number from 0 (all cores) to 64", "0（すべてのコア）から 64 の整数"};

// convert: what was read and written.
inline constexpr Text kSourceBvh{"{}: {} joints, {} frames at {:.4g} fps, units {} ({:.3f} m tall), bone names: {}\n",
                                 "{}: 関節 {} 個、{} フレーム（{:.4g} fps）、単位 {}（身長 {:.3f} m）、ボーン名: {}\n"};
inline constexpr Text kNamesAfterPrefix{"{} (after the prefix every joint shares, \"{}\")",
                                       "{}（全関節に共通の接頭辞「{}」を除いて）"};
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
inline constexpr Text kKeysLineExact{"  keys {} -> {} ({:.1f} %), {:.0f} % on quarter beats; no error: every frame plays as converted\n",
                                     "  キー {} -> {}（{:.1f} %）、{:.0f} % が 4 分の 1 拍の上; 誤差なし: 全フレームが変換のとおりに再生されます\n"};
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
// Issue 15: odoru learn (several pairs, takes of different lengths, posture terms).
inline constexpr Text kLearnPairs{"learn takes pairs of files, Natural then styled (N1 S1 N2 S2 ...); {} given",
                                  "learn にはファイルを 2 つ 1 組（ナチュラル、スタイル付き: N1 S1 N2 S2 …）で渡してください。{} 個が渡されました"};
inline constexpr Text kLearnFailed{"cannot learn: {}", "学習できません: {}"};
inline constexpr Text kLearnPair{"{} ({} frames at 30 fps) -> {} ({} frames)\n",
                                 "{}（30 fps で {} フレーム）→ {}（{} フレーム）\n"};
inline constexpr Text kLearnAligned{"  aligned first: the styled take lasts {:.3f} x the Natural's (measured, not applied: "
                                    "the tempo is kept); Natural frames {}..{} overlap\n",
                                    "  先に全体を対応付けました: スタイル付きの長さはナチュラルの {:.3f} 倍（測っただけで"
                                    "適用しません。テンポは変えません）。重なるのはナチュラルのフレーム {}..{}\n"};
inline constexpr Text kLearnTiming{"  timing: {} segments ({} used) {}, amount {:.3f} s (spread {:.3f} s; {:.2f} frames), "
                                   "peak at {:.2f} of the segment, letters {}\n",
                                   "  タイミング: 区間 {}（使用 {}）{}、量 {:.3f} 秒（ばらつき {:.3f} 秒、{:.2f} フレーム）、"
                                   "区間の {:.2f} の位置で最大、並び {}\n"};
inline constexpr Text kLearnTimingNotApplied{"  timing not applied: the best A/B alternation explains {:.0f} % of the measured "
                                             "warp (needs {:.0f} %); the segments' median amount was {:.2f} frames\n",
                                             "  タイミングは適用しません: A/B の交互の最良の当てはめでも測ったずれの {:.0f} % しか"
                                             "説明できません（{:.0f} % 必要）。区間の量の中央値は {:.2f} フレームでした\n"};
inline constexpr Text kLearnKnee{"  knee ratio {:.3f} (spread {:.3f}, {} bends)\n",
                                 "  膝の比 {:.3f}（ばらつき {:.3f}、曲げ {} 回）\n"};
inline constexpr Text kLearnPosture{"  posture ratios: up-down {:.3f} (spread {:.3f}), arm {:.3f} (spread {:.3f}, {} elbow "
                                    "bends), lean {:.3f} (spread {:.3f}), head height {:.3f} (spread {:.3f})\n",
                                    "  姿勢の比: 上下動 {:.3f}（ばらつき {:.3f}）、腕 {:.3f}（ばらつき {:.3f}、肘の曲げ {} 回）、"
                                    "背の傾き {:.3f}（ばらつき {:.3f}）、頭の高さ {:.3f}（ばらつき {:.3f}）\n"};
inline constexpr Text kLearnConsistency{"consistency over {} pairs (spread / size of the change; below 0.5 the pairs "
                                        "agree):{}\n",
                                        "{} 組の一致度（ばらつき / 変化の大きさ。0.5 未満なら各組が一致）:{}\n"};
inline constexpr Text kLearnWritten{"{}: learned \"{}\": timing amount {:.3f} s, peak at {:.2f}, letters {}; knee "
                                    "ratio {:.3f}; up-down {:.3f}, arm {:.3f}, lean {:.3f}, head {:.3f}\n",
                                    "{}: 「{}」を学習しました: タイミング量 {:.3f} 秒、{:.2f} の位置で最大、並び {}; "
                                    "膝の比 {:.3f}; 上下動 {:.3f}、腕 {:.3f}、背の傾き {:.3f}、頭 {:.3f}\n"};


// Issue 11: captures that are not Perfume's (calibration frames, inputs that are not a dancer).
inline constexpr Text kCalibrationHeld{
    "  calibration T-pose at the start (source frames 0-{}, then a {:.0f} deg jump into the dance): given frame {}'s "
    "pose, every frame's time kept (--keep-calibration-frame keeps it)\n",
    "  冒頭にキャリブレーション用の T ポーズ（元のフレーム 0-{}、その後ダンスへ {:.0f}° の跳び）: フレーム {} の"
    "ポーズにしました。各フレームの時刻はそのまま（--keep-calibration-frame で残せます）\n"};
inline constexpr Text kCalibrationKept{
    "  calibration T-pose at the start (source frames 0-{}, then a {:.0f} deg jump into the dance): kept "
    "(--keep-calibration-frame)\n",
    "  冒頭にキャリブレーション用の T ポーズ（元のフレーム 0-{}、その後ダンスへ {:.0f}° の跳び）: "
    "そのまま残しました（--keep-calibration-frame）\n"};
inline constexpr Text kNoFrames{"the capture has no frames: nothing to convert",
                                 "キャプチャにフレームがありません: 変換するものがありません"};
inline constexpr Text kNotADancer{
    "no humanoid found: {} joints, mapped:{} ({} limbs); odoru needs the hips and at least two arms or legs. "
    "Name the joints with --map FILE (one \"joint = role\" per line, e.g. \"Thigh_L = leftUpperLeg\")",
    "人型が見つかりません: 関節 {} 個、対応付け:{}（手足 {} 本）。腰と、少なくとも腕か脚が 2 本必要です。"
    "--map ファイル で関節に役割を付けてください（1 行に「関節 = 役割」、例: \"Thigh_L = leftUpperLeg\"）"};
inline constexpr Text kNothingMapped{" nothing", " なし"};
inline constexpr Text kNoLegs{"  no legs in the capture (upper body only): the model's legs stay at rest\n",
                              "  キャプチャに脚がありません（上半身のみ）: モデルの脚は初期姿勢のままです\n"};
inline constexpr Text kUnitsFromTake{"  frame 0 is no standing pose (the figure lies or crouches): the units come from the take's median height\n",
                                    "  フレーム 0 は立ち姿勢ではありません（寝ているかしゃがんでいます）: 単位はテイク全体の身長の中央値から決めました\n"};
inline constexpr Text kNamesShiftJis{"  {} joint names are not UTF-8: read as Shift-JIS (CP932), as Japanese tools write them\n",
                                    "  関節名 {} 個が UTF-8 ではないため、日本語のツールが書く Shift-JIS (CP932) として読みました\n"};
inline constexpr Text kUpTurned{"  the dancer stands along the file's {} axis, not BVH's +Y (a Z-up exporter's axes): turned upright\n",
                                "  ダンサーが BVH の +Y ではなくファイルの {} 軸に沿って立っています（Z 上向きの書き出し）: 立て直しました\n"};
inline constexpr Text kBrokenShin{"  warning: {} looks broken: shin {:.2f} m against thigh {:.2f} m\n",
                                  "  警告: {} の長さがおかしいようです: すね {:.2f} m、もも {:.2f} m\n"};
inline constexpr Text kBrokenToe{"  warning: {} looks broken: {:.2f} m from its ankle\n",
                                 "  警告: {} の位置がおかしいようです: 足首から {:.2f} m\n"};


// Issue 16: MMD dances in, keyed like the animator's file.
inline constexpr Text kKeptKeys{"  keys kept as the input's: {} bone keys on {} bones (the plain conversion onto the dance's own model changes no bone's motion)\n",
                                "  キーは入力のまま: {} 個のボーンキー（{} ボーン）（ダンス自身のモデルへの通常の変換はどのボーンの動きも変えません）\n"};
inline constexpr Text kPassedByName{"{} bones odoru has no role for passed through by name, keys unchanged{}:{}",
                                    "odoru が役割を持たない {} ボーンは名前でそのまま渡しました（キーは変更なし{}）:{}"};
inline constexpr Text kPassedWarped{" (moved by the timing warp)", "、タイミングの変形で移動"};
inline constexpr Text kDroppedBones{"the model lacks {} bones of the dance; their {} keys are dropped:{}",
                                    "モデルにダンスの {} ボーンがないため、その {} 個のキーを落としました:{}"};
inline constexpr Text kLinksKept{"{} IK links keep the dance's keys (they seed the IK solve; the IK bones' keys carry the motion){}:{}",
                                "IK リンク {} 個はダンスのキーのまま（IK の初期値。動きは IK ボーンのキーが運びます{}）:{}"};
inline constexpr Text kUnkeyedLinks{"{} IK links the dance did not key stay unkeyed (the IK solve moves them):{}",
                                    "ダンスがキーを打っていない IK リンク {} 個はキーなしのまま（IK が動かします）:{}"};


// Issue 13: odoru preview (the dance on the model in a browser). The kPage* texts are the page's
// own words, shown in the user's language; they take no arguments.
inline constexpr Text kPreviewTextureMissing{"texture {} is not beside the model ({}): drawn grey",
                                             "テクスチャ {} がモデルの横にありません（{}）: 灰色で描きます"};
inline constexpr Text kPreviewWritten{"{}: {} on {}, before and after style {} side by side ({} frames, {} bytes)\n",
                                      "{}: {} を {} で、スタイル {} の前と後を並べて表示（{} フレーム、{} バイト）\n"};
inline constexpr Text kPreviewConvertFailed{"the conversion for the preview failed", "プレビュー用の変換に失敗しました"};
inline constexpr Text kPreviewSongMissing{"--song {}: no such file", "--song {}: ファイルがありません"};
inline constexpr Text kPageTitle{"odoru preview", "odoru プレビュー"};
inline constexpr Text kPageBefore{"before (no style)", "スタイルなし（前）"};
inline constexpr Text kPageAfter{"after: style", "スタイル適用後:"};
inline constexpr Text kPagePlay{"play", "再生"};
inline constexpr Text kPagePause{"pause", "一時停止"};
inline constexpr Text kPageFrame{"frame", "フレーム"};
inline constexpr Text kPageInput{"dance", "ダンス"};
inline constexpr Text kPageModel{"model", "モデル"};
inline constexpr Text kPageDefaultModel{"odoru's default skeleton (bones drawn as diamonds)",
                                        "odoru の標準スケルトン（ボーンをひし形で表示）"};
inline constexpr Text kPageStyle{"style", "スタイル"};
inline constexpr Text kPageTempo{"tempo", "テンポ"};
inline constexpr Text kPageTempoEstimated{"estimated from the motion", "動きから推定"};
// Issue 12: the preview's tempo from the song's beats.
inline constexpr Text kPageTempoFromSong{"from the song's beats", "曲のビートから"};
inline constexpr Text kPageSongWave{"song: waveform, energy", "曲: 波形・音量"};
inline constexpr Text kPageTempoNone{"none found", "見つかりません"};
inline constexpr Text kPageFrames{"frames (30 fps)", "フレーム数（30 fps）"};
inline constexpr Text kPageSong{"song", "曲"};
inline constexpr Text kPageIk{"IK", "IK"};
inline constexpr Text kPagePhysics{"physics (needs ammo.js, which Debian does not ship: off)",
                                   "物理演算（ammo.js が必要ですが Debian にないため無効）"};
inline constexpr Text kPageSegments{"segments (letters) and beats", "区間（文字）と拍"};
inline constexpr Text kPageEffort{"Weight Effort (degrees per frame)", "Weight Effort（度／フレーム）"};
inline constexpr Text kPageMissing{"textures not found, drawn grey", "見つからず灰色で描いたテクスチャ"};
inline constexpr Text kPageLoading{"loading the model...", "モデルを読み込み中..."};
inline constexpr Text kPageDrag{"drag to turn the camera, wheel or pinch to zoom (both views)",
                                "ドラッグでカメラを回転、ホイールやピンチで拡大縮小（両方の表示）"};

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

// Issue 16 (session 6): a styled MMD dance keeps the timing where its keys switch physics off.
inline constexpr Text kPhysicsTimingHeld{"timing kept as keyed in {} segments, where physics is off (frames {}): the physics switches stay at their frames",
                                         "物理演算 OFF の区間（フレーム {1}）を含む {0} 区間はタイミングを変えず、物理演算の切り替えは元のフレームのまま"};

// Issue 14: threads.
inline constexpr Text kHelpThreads{
    "Threads (0: one per core): a conversion splits its frames and bones across them (the output is the same, "
    "byte for byte, with any count); a batch (drag and drop) converts that many files at once, sharing them",
    "スレッド数（0: コア数）。変換はフレームとボーンをこの数のスレッドに分けて処理します（出力はスレッド数によらずバイト単位で同じ）。"
    "一括変換（ドラッグ＆ドロップ）では同時にこの数のファイルを変換し、スレッドを分け合います"};

// Issue 11: the retarget's notes (retarget::NoteCode), rendered by render_note() in convert.cc.
inline constexpr Text kNoteKeysKeptOut{"keys for \"{}\" kept out: the model has no such bone",
                                       "「{}」のキーは使いません: モデルにそのボーンがありません"};
inline constexpr Text kNoteReferenceFrame{
    "the source's zero-rotation pose is not a standing pose ({}): bones aligned on frame {} (30 fps), the one closest "
    "to standing",
    "元の回転ゼロの姿勢が立ち姿勢ではありません（{}）: 立ち姿勢に最も近いフレーム {}（30 fps）でボーンを合わせました"};
inline constexpr Text kWhyLeg{"a leg does not point down", "脚が下を向いていません"};
inline constexpr Text kWhySpine{"the spine is not upright", "背骨が立っていません"};
inline constexpr Text kWhyArm{"an arm is raised", "腕が上がっています"};
inline constexpr Text kWhyHips{"the hips' left-right line is not horizontal", "腰の左右の線が水平ではありません"};
inline constexpr Text kNoteRoleNotMappedModel{"{} not mapped: the model has no such bone",
                                              "{} は対応付けていません: モデルにそのボーンがありません"};
inline constexpr Text kNoteRoleNotMappedSource{"{} not mapped: the source has no such bone",
                                               "{} は対応付けていません: 元のモーションにその関節がありません"};
inline constexpr Text kNoteLegNotMapped{"{} leg not mapped (missing bones)",
                                        "{} の脚は対応付けていません（ボーンが足りません）"};
inline constexpr Text kNoteHipsNotMapped{"hips not mapped: no 下半身 on the model or no hips in the source",
                                         "腰は対応付けていません: モデルに下半身がないか、元に腰がありません"};
inline constexpr Text kNoteSpineNotMapped{"spine not mapped: 首 or the source's neck is missing",
                                          "背骨は対応付けていません: 首か元の首の関節がありません"};
inline constexpr Text kNoteNoLegsToScale{"no legs to measure: scale is 1:1 in metres",
                                         "測る脚がありません: 縮尺はメートルで 1:1 です"};
inline constexpr Text kNoteNoCenter{"no センター on the model: the root translation goes on 下半身",
                                    "モデルにセンターがありません: 全体の移動は下半身に付けます"};
// Issue 15 (session 7): the timing's letter pattern (one letter on every segment), chosen by the
// whole body in learn's step 5b; convert says the pattern, or that the timing was kept.
inline constexpr Text kTimingKept{"kept (amount 0)", "そのまま（量 0）"};
inline constexpr Text kTimingAllSame{"{} on every segment", "全区間 {}"};
inline constexpr Text kLearnTimingByPose{
    "  timing chosen by the whole body: {} at {:.2f} frames ({:.3f} s); its time map to the styled take (whole-body "
    "DTW) strays {:.3f} frames from a straight line as it is, {:.3f} with the knee's measured warp, {:.3f} with the "
    "chosen timing ({} candidates tried)\n",
    "  タイミングは全身で選びました: {} を {:.2f} フレーム（{:.3f} 秒）; スタイル付きとの時間対応（全身の DTW）の"
    "直線からのずれはそのままで {:.3f} フレーム、膝で測ったずれで {:.3f}、選んだタイミングで {:.3f}（候補 {} 個）\n"};
inline constexpr Text kLearnTimingNoneCloser{
    "  timing not applied: none of the {} candidate timings (both alternations, all A, all B, 0.5-3 frames) brings "
    "the Natural's timing closer to the styled take's than {:.3f} frames from a straight line by whole-body DTW "
    "(the best gives {:.3f}; the knee's measured warp {:.3f})\n",
    "  タイミングは適用しません: 候補 {} 個（交互 2 通り、全区間 A、全区間 B、0.5-3 フレーム）のどれも、全身の DTW "
    "でナチュラルのタイミングをスタイル付きへ直線からのずれ {:.3f} フレームより近づけません（最良で {:.3f}、"
    "膝で測ったずれで {:.3f}）\n"};
// The Windows build's libsndfile has no MP3 codec (.ci/windows-audio): an MP3 song is named as
// such, with what the build reads ({}: e.g. "wav, aiff, flac, ogg").
inline constexpr Text kSongMp3NotRead{
    "MP3 is not read by this build of odoru (it reads {}): convert the song to FLAC, Ogg or WAV",
    "この odoru は MP3 を読めません（読めるのは {}）: 曲を FLAC、Ogg か WAV に変換してください"};
}  // namespace msg

}  // namespace odoru::cli
