// Key reduction: dense per-frame bone poses -> a sparse VMD whose keys sit on the song's beat
// grid, with fitted Bézier curves, and an error measured independently on the model.
//
// Units: MMD's (1 unit = 8 cm), frames at 30 fps, radians.
//
// The beat grid. A beat lasts P = 1800 / bpm frames (rarely a whole number); level s (0 beat,
// 1 half, 2 quarter, 3 eighth) holds the frames round(offset + k P / 2^s) for every integer k.
// Levels nest (a beat frame is also a half-beat frame, ...). A frame's level is the coarsest
// one holding it.
//
// What reduce_keys does:
//  1. Per keyed bone (RetargetResult::track.keyed), mandatory keys: its first and last frame and
//     every ReductionOptions::forced_frames frame inside the motion (every frame for the
//     ReductionOptions::dense_bones).
//  2. Between them, greedily: from each key, the farthest next key whose span meets the bone's
//     budget, looked for among the 1/4-beat grid frames first (between that reach and 70 % of
//     it a frame of a coarser level wins: keys on the beat where it costs nothing), then among
//     the 1/8-beat frames, and on any frame only when no grid frame works. A span meets the
//     budget when its four channels — X, Y, Z translation and R rotation (a slerp along the
//     short arc, as MMD plays it), each with its own fitted curve (bezier_fit.h) — stay within
//     it at every interior frame. Quaternion signs are made continuous first.
// 2b. Compensation: a child follows its parent as played. A keyed rotation is relative to the
//     parent, so bones reduced each against its own dense rotations err independently and the
//     errors add up along a chain (センター .. 手首 and the fingers: up to eight bones), which
//     forces every bone of the chain below its share. Instead the bones are reduced parents
//     first, and a keyed bone whose nearest keyed ancestor is plain FK takes as its target the
//     rotation that gives its dense world rotation under that ancestor *as played* (the
//     ancestor's keys and curves): target = E dense, E = played^-1 target of the ancestor, per
//     frame. Its keys then undo the ancestor's rotation error for all it moves, and that error
//     reaches the child's subtree mostly as the displacement of the child's origin: the
//     ancestor's bookkeeping (step 3) counts the child's own shell, and the child's subtree at
//     0.6 of its reach from the child's origin (counting only the shell let the ancestor err so
//     much that the child spent more keys following it than the ancestor saved). Perfume A
//     @128 (reduction_limits, tolerance 0.035), shell alone -> 0.6 of the reach: the default
//     skeleton 7400 -> 7153 keys (1.31x -> 1.26x the no-accumulation bound), sample_model
//     7568 -> 7294 (1.18x -> 1.14x), hatsune_miku 7721 -> 7881 (1.06x -> 1.08x); 0.25, 0.5, 0.75
//     and 1 gave 7221/7590/7813, 7217/7174/7872, 7041/7284/8021 and 7275/7342/8171 (convert). A
//     child that inherits (付与) rotation, not translation, from its own parent (sample_model's
//     上半身3 from 上半身2, ratio 0.4) follows too: its world rotation is W_parent key P, P =
//     inherit_power(parent's local, ratio), so its target is E dense P(dense) P(played)^-1, and
//     the E it hands its children is conjugated by P(played); the parent may then follow its
//     own parent although inherited from, when every bone inheriting from it is such a child. When a
//     later round (step 5) changes an ancestor's keys, the child's target follows on those
//     frames and its key values there are fitted again (the keys stay). Perfume A onto
//     sample_model, `odoru convert --bpm 128`: 8552 -> 7593 keys at the same tolerance (with
//     the blame rule of step 5; 7283 since the subtree counts at 0.6 and the spine follows
//     through 上半身3's inheritance); the 5-minute dance onto hatsune_miku, happy: 79490 -> 71571
//     (70961 since)
//     keys, at about 18 % more CPU (reduction_limits and the benchmark table).
//     Not compensated (dense targets): IK links under IK and IK bones (the solve sets them), bones that inherit (付与)
//     a rotation other than their parent's, or a translation, or that others inherit from in
//     other ways, fixed-axis bones, bones with an unkeyed bone
//     between them and their keyed ancestor that rotates (an IK link, an inheritance from a
//     moving bone); and no bone at all for VMD inputs sized or styled (fixed_keys, seed_frames:
//     their keys stay the animator's) and for dense_bones runs (the bound below).
//  3. The bookkeeping error of a frame (cheap, per bone, in units): |translation error| + the
//     largest displacement its rotation error gives the shell points (below) of everything the
//     bone moves — its descendants, through an IK bone the chain it pulls, through inherit (付与)
//     the bones that inherit from it, but of a child that follows it (2b) that child and its
//     subtree at 0.6 of its reach —
//     taken at up to 16 representative points of that set at the dense pose of the frame (the
//     others lie within 0.3 units of one; that margin is added). Budget: 0.8 x tolerance per bone (chains add up); IK links under IK start at 10x
//     (the solve overrides most of their keyed rotation); bones whose key values are fitted
//     (step 4) are judged against twice their budget.
//  4. Key values: the keys strictly between mandatory ones get least-squares values (curves
//     held; rotations by Gauss-Newton on the error rotation vectors, weighed by what they
//     move), so a span on a curved path errs both ways instead of all to one side. IK links
//     keep the dense values (they are where the IK starts from).
//  5. The honest check: the reduced VMD and the dense one are played (VmdPlayer + MmdEvaluator,
//     IK on, show/IK keys honoured) and compared on the shell (measure_shell_error). Where a
//     (bone, frame) exceeds the tolerance, the keyed bone that moves it with the largest
//     bookkeeping error there among those that can still change there (not a held key; ties
//     all) is blamed (from round 6 on, every such bone within half of the largest, so the last
//     rounds converge): on a key, the key goes back to the dense values; between keys, the
//     budget of the span holding the frame is cut (by the factor the error is over, in the
//     first 3 rounds; then also below the bone's own error there, so the span must split) and
//     the span is reduced again. Only the frames whose keys changed are
//     played again. Once every error is within the tolerance, the 99th percentile is held too:
//     while it exceeds 0.03 / 0.035 of the tolerance (0.03 units at the default), the largest
//     errors above that, as many as bring their share under 1 % (and a quarter more), are
//     blamed the same way. At most 16 rounds; the report's figures are the last measurement, which
//     covers every frame of the VMD returned (it may, in a pathological case, still exceed the
//     tolerance: the report says so rather than hiding it).
// Which rules apply to which input:
//  - A capture (BVH): steps 1-5 as above; every keyed bone starts from its first and last frame.
//  - An MMD dance (VMD input) onto its own model, plain (no --source-model, no style, IK on):
//    reduce_keys does not run at all; the output's bone keys are the input's byte for byte
//    (retarget/mmd_source.h, input_keys::keep_input_keys), every bone without --model.
//  - An MMD dance sized onto another model or styled: the bones the retarget does not key
//    (no humanoid role, IK bones of chains without one) are ReductionOptions::fixed_keys, the
//    input's keys passed by name (frames through the timing warp, translations scaled), the same
//    in the reference and the result; so are the IK links of the legs' IKs (their keys seed MMD's
//    solver as the animator set them; the motion comes from the IK bones' keys), and an IK link
//    the input did not key gets no key at all (the solve moves it). The other retargeted bones
//    take the input's key frames (warped) as mandatory keys (seed_frames), no segment boundaries,
//    and step 2 adds keys between them only where the budget needs one, curves refitted. Inside a
//    span where the input switched a bone's physics off (physics_off), every key written
//    carries 63 0F.
// Keys hold their positions and rotations as floats; each key's block holds the curves of the
// span ending at it (the first key: linear). A key whose Z and R curves start with x1 = 99 and 15
// would read as "physics off" (63 0F) in MMD 9; its R x1 becomes 16 instead (outside a
// physics-off span).
// The bones are reduced, and the frames measured, on ReductionOptions::threads threads (default:
// the machine's, at most 8).
//
// Validation: tolerance <= 0 or not finite keeps every frame; a grid with bpm <= 0 or a value
// that is not finite counts as no grid; forced frames past the last frame are ignored.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "formats/vmd.h"
#include "retarget/beat_grid.h"
#include "retarget/mmd_skeleton.h"
#include "retarget/retarget.h"
#include "retarget/shell_error.h"

namespace odoru::retarget {

// BeatGrid: retarget/beat_grid.h (constant, or measured beats from the song).

// 0 beat, 1 half beat, 2 quarter, 3 eighth; -1 when the frame is on none of them (or the grid is
// invalid).
int grid_level(const BeatGrid& grid, std::uint32_t frame);

// 0.035 units = 2.8 mm, the largest distance of any shell point: a 20-unit (1.6 m) model filling
// a 1080-pixel-high frame has 54 px per unit, so 2.8 mm is 1.9 px in that full-body close-up and
// well under 1 px in a usual stage shot (the model at a third of the frame height): below what
// a viewer sees in motion. The errors crowd below the tolerance (the reduction uses what it is
// allowed), so the 99th percentile comes out at 0.67-0.87 of it: Perfume onto sample_model
// 0.028 units, the samples/ dances 0.023-0.029 (within the 0.03 = 2.4 mm the key-reduction
// issue asks for), walk.vmd onto sample_model 0.031. Figures per tolerance:
// tests/bench/reduction_limits.cc.
inline constexpr double kDefaultTolerance = 0.035;

struct ReductionOptions {
  std::optional<BeatGrid> grid;              // no grid: keys wherever the error wants them
  double tolerance = kDefaultTolerance;      // MMD units, max shell distance (see above)
  std::vector<std::uint32_t> forced_frames;  // keys for every keyed bone (segment boundaries)
  std::vector<int> dense_bones;              // model bone indices keyed on every frame (exact)
  // VMD input (issue 16), each indexed by model bone, empty for none. seed_frames: the input's
  // key frames (after the timing warp), mandatory keys the greedy fills between only where the
  // tolerance needs it. physics_off: output frames [first, second) in which the bone's physics
  // is off; every key written inside carries the switch (63 0F).
  std::vector<std::vector<std::uint32_t>> seed_frames;
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> physics_off;
  // Keys of bones no dense track holds (passed through by name), written unchanged into both
  // the reference the error is measured against and the result.
  std::vector<formats::BoneKey> fixed_keys;
  // Threads the bones are reduced and the frames measured on (0: the machine's, at most 8); the
  // result is the same, bit for bit, whatever the count.
  std::size_t threads = 0;
};

struct ReductionReport {
  std::size_t keys_before = 0;  // dense: frames x keyed bones
  std::size_t keys_after = 0;
  double max_error = 0;    // MMD units, measure_shell_error of the VMD returned
  double p99_error = 0;    // MMD units, over every (bone, frame)
  std::string worst_bone;  // UTF-8
  std::uint32_t worst_frame = 0;
  double on_quarter_beat = 0;  // fraction of keys on a 1/4-beat subdivision (0 without grid)
  int passes = 0;              // reduce-then-measure rounds run
};

// The error measure (shell_distance, ShellError, measure_shell_error): shell_error.h.

// The dense track (dense.track, 30 fps) reduced for `model`. The result is to_vmd(dense, model)
// with sparse bone keys.
formats::VmdMotion reduce_keys(const RetargetResult& dense, const MmdSkeleton& model,
                               const ReductionOptions& options, ReductionReport& report);

// The same, keeping everything of `sections` but its bone keys unchanged: header, morph, camera,
// light, self-shadow and show/IK keys (the show/IK keys also play in the measurement).
formats::VmdMotion reduce_keys(const RetargetResult& dense, const MmdSkeleton& model,
                               const ReductionOptions& options, ReductionReport& report,
                               const formats::VmdMotion& sections);

// The same, given the dense VMD itself: `dense_vmd` must be `sections` with the bone keys
// to_vmd(dense, model) followed by options.fixed_keys (what the converter writes with --keys
// dense). It is taken as the reference as it is, not built again (a 5-minute dance's is 25 MB;
// its bone keys are freed once the shell check's player holds them), and dense.track's poses
// (rotation, translation) are freed once read: frames, bones and keyed stay (the 5-minute
// dance's poses are 13 MB, its 26 keyed bones).
formats::VmdMotion reduce_dense_vmd(RetargetResult& dense, const MmdSkeleton& model,
                                    const ReductionOptions& options, ReductionReport& report,
                                    formats::VmdMotion&& dense_vmd);

}  // namespace odoru::retarget
