// BVH (Biovision Hierarchy), the motion-capture text format: structs that mirror the file, a
// reader that survives any bytes, and a writer whose output reads back to the identical motion.
//
// File: "HIERARCHY", one or more "ROOT name { OFFSET x y z  CHANNELS n names...  children }" trees
// (children are "JOINT name { ... }" or one "End Site { OFFSET x y z }"), then "MOTION",
// "Frames: n", "Frame Time: seconds" and n rows of numbers, one value per channel, the joints'
// channels in file order. Units are the file's: rotations in degrees, positions and offsets in
// whatever length unit the capture used (cm for Perfume, inch-like for CMU). Nothing is converted
// here, rotations are not unwrapped, and the position channels of 6-channel non-root joints are
// kept as values (that they replace OFFSET is the retarget layer's business).
//
// Reader rules:
//  - Keywords are case-sensitive as in the spec (HIERARCHY ROOT JOINT OFFSET CHANNELS MOTION
//    "Frames:" "Frame Time:"), except that "End Site" and "End site" are both accepted. Tokens are
//    separated by spaces, tabs, CR and LF in any mix; a UTF-8 BOM at the start is skipped.
//  - A joint name is the rest of its ROOT/JOINT line up to a '{', trimmed (so names with spaces
//    survive, and "JOINT Hips {" or a whole file on one line also read).
//  - Inside a joint the order is OFFSET, CHANNELS, then children: anything else is an error.
//    CHANNELS must list 3 or 6 distinct known names, in any order; orders may differ per joint.
//  - Several ROOTs are read as several trees (parent -1 each).
//  - Numbers: anything std::from_chars accepts for double plus a leading '+' and a missing leading
//    zero (".0083333", "-.5"), exponents ("1e-05"), "-0" (kept as -0.0). NaN, infinities and
//    values that overflow a double are errors.
//  - Errors (no motion is returned): unknown or misplaced tokens, unbalanced braces, a bad
//    CHANNELS line, "Frames" missing / negative / not an integer / larger than the bytes left can
//    hold, "Frame Time" <= 0 or not finite, a value that is not a number, fewer values than
//    Frames x channels. Each error has the section ("HIERARCHY" or "MOTION"), the byte offset and
//    the 1-based line of the offending token, and says what was expected and what was found.
//  - Warnings (the motion is returned): values after the last frame (ignored; how many),
//    a second End Site in one joint (ignored), two joints with the same name, and data lines whose
//    value count is not the channel count while the total still suffices. The MOTION values are
//    read as one stream in file order, so a frame wrapped over two lines reads correctly; the
//    warning names the first such line and how many there were.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "formats/byte_io.h"
#include "formats/diagnostics.h"

namespace odoru::formats {

enum class BvhChannel : std::uint8_t {
  kXposition,
  kYposition,
  kZposition,  // file length units
  kXrotation,
  kYrotation,
  kZrotation,  // degrees
};

// "Xposition" ... "Zrotation", as written in the file.
std::string_view bvh_channel_name(BvhChannel c);

using Vec3d = std::array<double, 3>;

struct BvhJoint {
  std::string name;                  // the ROOT/JOINT line's rest, trimmed; raw bytes
  int parent = -1;                   // index into BvhMotion::joints; -1 for a ROOT
  Vec3d offset{};                    // OFFSET as in the file, relative to the parent, file units
  std::vector<BvhChannel> channels;  // in the file's order: 3 or 6 of them when read
  std::size_t first_channel = 0;     // index of this joint's first value in a frame row
  bool has_end_site = false;         // an "End Site" child (not a joint: it has no channels)
  Vec3d end_site{};                  // the End Site's OFFSET, file units; zero without one

  friend bool operator==(const BvhJoint&, const BvhJoint&) = default;
};

struct BvhMotion {
  std::vector<BvhJoint> joints;  // file order (depth first); a parent precedes its children
  std::size_t frame_count = 0;   // "Frames:"
  double frame_time = 0;         // "Frame Time:", seconds per frame (0.025 = 40 fps)
  // frame_count x channel_count() values, row-major (frame f, channel c at f * channel_count()
  // + c), exactly as parsed: degrees for rotations, file units for positions.
  std::vector<double> values;
  // Joint names that were not UTF-8, read as Shift-JIS (CP932) into `name` (Japanese tools').
  std::size_t names_shift_jis = 0;

  std::size_t channel_count() const;   // values per frame: sum of the joints' channel counts
  std::size_t end_site_count() const;  // joints with an End Site
  std::span<const double> frame(std::size_t f) const;  // one row; f < frame_count

  friend bool operator==(const BvhMotion&, const BvhMotion&) = default;
};

// True when the bytes start with "HIERARCHY" after an optional UTF-8 BOM and whitespace.
bool looks_like_bvh(Bytes data);

// kSkip checks every value exactly as kKeep does (same errors, same warnings) but stores none:
// `values` comes back empty while frame_count says how many frames the file holds. For
// `odoru inspect`, which prints the counts only.
enum class BvhValues { kKeep, kSkip };
// threads: 0 reads the frame lines of a file with 1 MiB of them or more in one chunk per core (up
// to 8), N > 1 in exactly N chunks whatever the size (for tests), 1 on the calling thread only.
// The result is the same in every case, bit for bit, errors and warnings included.
Result<BvhMotion> read_bvh(Bytes data, Warnings& warnings, BvhValues values = BvhValues::kKeep, unsigned threads = 0);

// Standard layout: tab indentation (capped at 64 tabs), LF line endings, every number in the
// shortest form that reads back to the identical double (bit for bit, -0 included), so
// read_bvh(write_bvh(m)) == m for any m that read_bvh returned.
// The writer takes the frame rows to be laid out joint by joint in index order (first_channel
// is not consulted; read_bvh sets it to exactly that) and writes the trees from the roots (parent
// -1) in index order, children in index order. For a hand-built motion it never reads out of
// bounds: joints whose parent chain does not reach a root are left out with their channels,
// and only the whole frames present in `values` are written (Frames: says how many). Names must
// be non-empty and free of line breaks, values finite, for the output to read back.
std::string write_bvh(const BvhMotion& motion);

}  // namespace odoru::formats
