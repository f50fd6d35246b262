// MMD's pose evaluator and a VMD sampler: local bone values (what VMD keys hold) -> model-space
// bone transforms after inherit (付与) and CCD IK, the way MikuMikuDance deforms a model.
//
// Space and units: MMD's own (see mmd_skeleton.h): left-handed, Y up, the model faces -Z,
// 1 unit = 8 cm, radians; frames are 30 per second. Quaternions act on positions as stored.
//
// Per bone, in MmdSkeleton::evaluation_order() (after-physics last, then layer, then index):
//  1. keyed rotation q (normalised; a fixed-axis bone (腕捩) keeps only its twist about the
//     axis) and keyed translation t (offset from rest, in the parent's axes);
//  2. inherit: q = q * slerp(1, p, ratio) where p is the inherit parent's effective local
//     rotation (its keyed rotation with its own inherit and, if it is an IK link already
//     solved, the IK result: 足D follows 足 after IK); ratio < 0 turns the other way
//     (腰キャンセル: -1 cancels 腰). This is three.js's GrantSolver order (bone.quaternion
//     * grant), MMDAgent's FOLLOW_ROTATE order and babylon-mmd's. t += ratio * (the inherit
//     parent's effective translation). "Local inherit" (PMX flag 0x80) is treated as plain
//     inherit (three.js skips such bones entirely; MMD's meaning is undocumented);
//  3. an IK delta left by an IK solved earlier in this evaluation (a link later in the order
//     than its IK bone keeps the IK result) is applied on the left;
//  4. world: rot = parent_rot * q; pos = parent_pos + parent_rot * (rest - parent_rest + t),
//     using the parent's CURRENT world transform. A parent later in the order has not been
//     evaluated yet and counts at its rest transform (MMD would use a stale value);
//  5. an enabled IK bone solves its chain (CCD) right away, then refreshes the world
//     transforms of its links and of every bone under them evaluated so far.
//
// CCD IK (per chain: loops x EvalOptions::ik_loop_scale iterations, each visiting the links
// from the target's parent upwards): each link turns so the target (effector) points at the IK
// bone, at most limit_angle per step (a limit <= 0 from a damaged file counts as pi). It starts
// from the link's keyed rotation and stops as soon as the target is within 1e-5 units of the IK
// bone (a solved pose does not move), or when an iteration moves the target less than 1e-9
// units (a fixed point, e.g. a goal out of reach with the leg straight).
//  - A limited link whose Y and Z ranges are both zero is a hinge about X (MMD's knee): the step
//    is the exact best angle about the hinge axis (world axis = parent rotation x X), and the
//    angle stays in [min.x, max.x]. Hinges about Y or Z are handled the same way. Before the
//    first step a hinge's angle is clamped into its range and its other components dropped, so
//    a straight knee at rest (0 > -0.5 deg) starts slightly bent.
//  - Other limited links: the free CCD step, then the local rotation's Euler angles are limited
//    (order chosen so the middle angle's range stays inside +-90 deg: YXZ, else ZYX, else XZY).
//  - During the first half of the iterations a step that would leave a range is mirrored back
//    into it about the bound it crosses (a knee asked to bend forwards bends backwards by as
//    much, which keeps the hip-ankle distance; MMDAgent forces the knee's first step to its
//    allowed side, babylon-mmd mirrors in the first half). Without this CCD creeps for dozens of
//    iterations off a straight knee. When mirroring reaches a fixed point (a knee bouncing off
//    its limit) plain clamping takes over.
//  - A link whose every range is zero never turns.
// Near full stretch CCD converges slowly (as three.js's does): with a model's own 40 loops a
// foot can stay ~0.1 units off a goal it could reach; raise ik_loop_scale for a converged pose.
//
// What three.js r171 (the reference runtime) does differently, so a difference reads right:
// by default it runs FK for all bones, then every IK chain in bone order, then every grant
// (parents first): no deform layers, a grant parent's value includes its IK result; only
// non-local rotation grants (no translation or local inherit); no fixed axis; its CCD applies
// the turn in the link's own frame (the same rotation), has no distance stop (it stops when every
// angle < 1e-5 rad, hence its 0.01-0.1 residuals), limits links by clamping XYZ Euler angles
// in its z-flipped space and hinges only PMD knees; it ignores show/IK keys and reads all
// Bézier curves from row 0.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "formats/vmd.h"
#include "retarget/mmd_skeleton.h"

namespace odoru::retarget {

// A VMD key's values: translation = offset from the rest position in the parent's axes (MMD
// units); rotation local (in the parent's axes; MMD bones have no rest orientation).
struct BonePose {
  Vec3 translation = Vec3::Zero();
  Quat rotation = Quat::Identity();
};

// Per bone, model space, after inherit and IK.
struct WorldPose {
  std::vector<Vec3> position;
  std::vector<Quat> rotation;
};

struct EvalOptions {
  // Multiplies each chain's loop count (rounded, at least 1 for a chain that has loops); tests
  // raise it to compare with a converged solve.
  double ik_loop_scale = 1.0;
};

class MmdEvaluator {
 public:
  // Precomputes the order, the rest offsets and the IK chains. Keeps a reference: the skeleton
  // must outlive the evaluator.
  explicit MmdEvaluator(const MmdSkeleton& skeleton);

  // local: one BonePose per bone (index = bone index; missing entries count as rest).
  // ik_enabled: one flag per bone (only IK bones matter; empty = all on; a bone past its end
  // counts as on).
  // Allocates only when `out` or the scratch buffers are smaller than the skeleton (the first
  // call); not thread-safe on one evaluator (scratch buffers are members).
  void evaluate(const std::vector<BonePose>& local, const std::vector<std::uint8_t>& ik_enabled,
                WorldPose& out, const EvalOptions& options = {}) const;

  // The effective local rotations / translations of the last evaluate() (after inherit, fixed
  // axis and IK): what a VMD key would need to hold to reproduce the pose with IK off.
  const std::vector<Quat>& last_local_rotations() const { return local_rot_; }
  const std::vector<Vec3>& last_local_translations() const { return local_trans_; }

  const MmdSkeleton& skeleton() const { return skeleton_; }

 private:
  enum class LinkKind : std::uint8_t { kFree, kEuler, kHinge, kFixed };
  struct Link {
    int bone = -1;
    int parent = -1;
    LinkKind kind = LinkKind::kFree;
    int axis = 0;         // hinge axis 0 = X, 1 = Y, 2 = Z
    int euler_order = 0;  // 0 YXZ, 1 ZYX, 2 XZY (kEuler)
    Vec3 min = Vec3::Zero(), max = Vec3::Zero();
    int path_from = -1;  // index in Chain::path of this link (update from here), -1: not on it
  };
  struct Chain {
    int ik_bone = -1;
    int target = -1;
    int loops = 0;
    double limit_angle = 0;  // radians per step
    std::vector<Link> links;
    std::vector<int> path;     // top link .. target along parent pointers, parents first
    std::vector<int> refresh;  // links and bones under them evaluated before the IK bone
  };

  void update_world(int bone, WorldPose& out) const;
  void solve(const Chain& chain, WorldPose& out, const EvalOptions& options) const;

  const MmdSkeleton& skeleton_;
  std::vector<int> order_;
  std::vector<int> parent_;    // parent index, -1 for roots (and broken parents)
  std::vector<Vec3> offset_;   // rest - parent rest (rest position for roots)
  std::vector<int> chain_of_;  // per bone: index into chains_ or -1
  std::vector<Chain> chains_;
  std::vector<std::uint8_t> is_link_;

  // Scratch, reused by every evaluate().
  mutable std::vector<Quat> local_rot_;    // effective local rotation
  mutable std::vector<Vec3> local_trans_;  // effective translation
  mutable std::vector<Quat> base_rot_;     // before IK
  mutable std::vector<Quat> ik_delta_;     // local = ik_delta * base for solved links
  mutable std::vector<std::uint8_t> has_delta_;
  mutable std::vector<double> hinge_angle_;  // radians, hinge links during a solve
};

// The VMD Bézier's weight at s in [0, 1]: solves x(u) = s on the cubic with P0 = (0, 0),
// P1 = (x1, y1) / 127, P2 = (x2, y2) / 127, P3 = (1, 1) (Newton with a bisection fallback,
// at most 40 steps, |x(u) - s| < 1e-7) and returns y(u). Linear curves (x1 = y1, x2 = y2)
// return s exactly.
double bezier_weight(const formats::Bezier& curve, double s);

// Samples a VMD's bone keys and show/IK keys for one skeleton.
//  - Keys are matched to bones on raw bytes: the bone's CP932 name cut to 15 bytes against the
//    key's bytes up to the NUL (MMD's rule; a cut can split a double-byte character). When two
//    bones share the cut name the key drives the first and the name is listed in
//    ambiguous_bone_names().
//  - Keys need not be sorted; of duplicate (name, frame) keys the last in file order wins.
//  - Between keys k-1 and k the curves stored on key k apply, each channel from its own row:
//    X, Y, Z translation each by its curve, rotation by slerp (shortest arc) with the R curve.
//    Before the first key: the first key's value; after the last: the last key's value.
//  - Show/IK keys: for each IK bone named in them (20-byte names, raw bytes), the latest key at
//    or before the frame decides; on by default.
class VmdPlayer {
 public:
  VmdPlayer(const formats::VmdMotion& motion, const MmdSkeleton& skeleton);
  // The same player built in parts, without the whole VmdMotion: add_keys for each run of bone
  // keys in the order the motion would hold them, then finish with its show/IK keys once (the
  // player samples only after it). The key reduction streams its candidate this way, a bone
  // at a time, so its keys are not held twice (8 MB for the 5-minute dance).
  explicit VmdPlayer(const MmdSkeleton& skeleton);
  void add_keys(std::span<const formats::BoneKey> keys);
  void finish(const std::vector<formats::ShowIkKey>& show_ik);

  // frame may be fractional (30 fps frames). Bones without keys keep the rest pose (identity).
  // `local` and `ik_enabled` are resized to the bone count (no allocation once they are).
  void sample(double frame, std::vector<BonePose>& local,
              std::vector<std::uint8_t>& ik_enabled) const;

  // The largest frame of any bone key or show/IK key (0 when there are none).
  std::uint32_t last_frame() const { return last_frame_; }
  // Key names (UTF-8, first-seen order, each once) that no bone of the skeleton has.
  const std::vector<std::string>& unmatched_bone_names() const { return unmatched_; }
  // Key names (UTF-8) that more than one bone matches after the 15-byte cut.
  const std::vector<std::string>& ambiguous_bone_names() const { return ambiguous_; }
  // Number of bones with at least one key.
  std::size_t keyed_bone_count() const;
  // Whether the bone has at least one key.
  bool has_keys(std::size_t bone) const { return bone < tracks_.size() && !tracks_[bone].empty(); }

 private:
  struct Key {
    double frame = 0;
    Vec3 translation = Vec3::Zero();
    Quat rotation = Quat::Identity();
    std::array<formats::Bezier, 4> curve{};  // X, Y, Z, R: the span ending at this key
  };
  struct IkKey {
    std::uint32_t frame = 0;
    std::uint8_t enabled = 1;
  };

  std::size_t bones_ = 0;
  std::vector<std::vector<Key>> tracks_;     // per bone, sorted by frame, unique frames
  std::vector<std::vector<IkKey>> ik_keys_;  // per bone, sorted, unique frames
  std::uint32_t last_frame_ = 0;
  std::vector<std::string> unmatched_;
  std::vector<std::string> ambiguous_;
  // While keys are added: bones by their names cut to 15 and 20 bytes, the names said already.
  std::unordered_map<std::string, std::vector<int>> by15_, by20_;
  std::unordered_set<std::string> seen_unmatched_, seen_ambiguous_;
};

}  // namespace odoru::retarget
