// The shell error: an independent measure, like ACL's, of how far one motion strays from another
// on a model. Key reduction (key_reduction.h) reports it and repairs its keys with it.
//
// Units: MMD's (1 unit = 8 cm), frames at 30 fps.
//
// Both motions are played for frames 0 .. frames - 1 on the model (VmdPlayer, MmdEvaluator with
// IK on and the model's loop counts, show/IK keys honoured); for every bone of the model
// (physics-driven ones too, as the evaluator poses them) the six points at +-shell_distance along
// its model-space axes are compared; a (bone, frame)'s error is the largest distance of its six
// points. p99: the value at rank ceil(0.99 (n - 1)) of the n = bones x frames errors, ascending.
// Frames are played on the machine's threads (at most 8).
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "formats/vmd.h"
#include "retarget/mmd_eval.h"
#include "retarget/mmd_skeleton.h"
#include "retarget/parallel.h"

namespace odoru::retarget {

// The shell distance of a bone (MMD units): the length to its tail (tail bone or tail offset),
// at least 1 unit (8 cm) so short and tail-less bones are still measured at a useful radius.
double shell_distance(const MmdSkeleton& model, int bone);

struct ShellError {
  double max_error = 0;  // MMD units
  double p99_error = 0;  // MMD units: 99th percentile of the per-(bone, frame) errors
  int worst_bone = -1;
  std::string worst_bone_name;  // UTF-8
  std::uint32_t worst_frame = 0;
  std::size_t samples = 0;  // bones x frames
};

// The measure above, of `candidate` against `reference`.
ShellError measure_shell_error(const MmdSkeleton& model, const formats::VmdMotion& reference,
                               const formats::VmdMotion& candidate, std::size_t frames);

namespace detail {

// The measure with the reference played once: candidates measured against it, all frames or
// some (the key reduction re-plays only the frames whose keys changed).
class ShellMeter {
 public:
  ShellMeter(const MmdSkeleton& model, const formats::VmdMotion& reference, std::size_t frames,
             std::size_t workers);
  // The same with the reference's player given (its keys need not be held: the key reduction
  // frees the dense VMD's, 25 MB of the 5-minute dance, before its poses are played).
  ShellMeter(const MmdSkeleton& model, const VmdPlayer& reference, std::size_t frames,
             std::size_t workers);
  ~ShellMeter();
  ShellMeter(const ShellMeter&) = delete;
  ShellMeter& operator=(const ShellMeter&) = delete;

  // Plays the candidate at every frame whose flag is set in `which` (all frames when null) and
  // writes each (bone, frame)'s error into errors[frame * bones + bone] (sized on first use).
  void measure(const formats::VmdMotion& candidate, const std::vector<std::uint8_t>* which,
               std::vector<float>& errors) const;
  // The same with the candidate's player given (built for the model).
  void measure(const VmdPlayer& candidate, const std::vector<std::uint8_t>* which,
               std::vector<float>& errors) const;

  // Max, worst bone and frame, p99 of per-(bone, frame) errors.
  ShellError summarize(const std::vector<float>& errors) const;

  // The reference's model-space pose of every bone at a frame, as MmdEvaluator gave it (bit for
  // bit). `out` is resized to the bone count (no allocation once it is).
  void reference_pose(std::size_t frame, WorldPose& out) const;
  // The bones reference_bones places so that those of `wanted` hold their reference poses: the
  // wanted ones and, for a rigid one, its rigid ancestors up to a stored bone; the stored ones
  // first, then the rigid ones parents first.
  std::vector<int> pose_plan(const std::vector<int>& wanted) const;
  // reference_pose for the bones of a plan (pose_plan) only, bit for bit the same; the other bones
  // of `out` are left as they are (it is resized to the bone count when smaller). The key
  // reduction places a track's representative points from the few bones they need.
  void reference_bones(std::size_t frame, const std::vector<int>& plan, WorldPose& out) const;
  // How many bones are rebuilt from their parents rather than stored (see rigid_ below).
  std::size_t rigid_bones() const { return rigid_.size(); }
  // Shell point k (0..5: -x, +x, -y, +y, -z, +z at the shell distance) of a bone in a pose.
  Vec3 shell_point(const WorldPose& pose, std::size_t bone, int k) const {
    return pose.position[bone] +
           ((k % 2 ? 1.0 : -1.0) * dist_[bone]) * axis_column(pose.rotation[bone], k / 2);
  }

 private:
  struct Scratch;

  // fn(frame, scratch) for the chosen frames, in contiguous blocks per worker.
  template <class Fn>
  void for_frames(const std::vector<std::uint8_t>* which, Fn&& fn) const;
  // Plays the reference into ref_pos_ / ref_rot_ for the bones not in `rigid`; false (and the
  // bones that broke the rule marked in `broke`) when a rigid bone was not rigid at some frame.
  bool play_reference(const VmdPlayer& player, std::vector<std::uint8_t>& broke);

  const MmdSkeleton& model_;
  std::size_t frames_, bones_;
  std::vector<double> dist_;
  // Rigid bones, parents first: unkeyed, no inherit, no IK, fixed axis or IK chain, and at every
  // frame of the reference their parent's rotation and their parent's position plus the rest
  // offset turned by it, bit for bit as the evaluator gave it (checked while the reference is
  // played; a bone that breaks it is stored). They are rebuilt from their parent rather than
  // stored: on hatsune_miku 76 of its 122 bones, 37 MB of the 5-minute dance's 60 MB reference
  // (perfume_x9.bvh, 8775 frames x 56 bytes a bone).
  std::vector<int> rigid_;
  std::vector<int> parent_;     // per bone: its parent (the model's, held compact for the rigid loops)
  std::vector<Vec3> offset_;    // per bone: rest - parent rest, units
  std::vector<int> column_;     // per bone: its column in ref_pos_ / ref_rot_, -1 for rigid
  std::size_t stored_ = 0;      // bones stored per frame
  std::vector<Vec3> ref_pos_;   // frames x stored
  std::vector<Quat> ref_rot_;   // frames x stored
  std::vector<std::unique_ptr<Scratch>> scratch_;  // one per worker (measure is logically const)
  // The rank-k value of non-negative errors by counting (summarize's p99).
  float kth_smallest(const std::vector<float>& values, std::size_t k) const;
  mutable std::vector<std::uint32_t> counts_;  // kth_smallest's bins (256 KB), kept between calls
};

}  // namespace detail
}  // namespace odoru::retarget
