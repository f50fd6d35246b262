// Canonical motion -> an MMD skeleton: dense per-frame bone poses that play the source's motion
// on the model, and the VMD that carries them.
//
// How (DESIGN.md "Retargeting"):
//  - Facing and the reference pose (the decision is made in retarget.cc, source_world()): the
//    dance keeps the source's WORLD facing at every frame, BVH +Z front -> MMD's front, whatever
//    the file's rest pose (no turn of the whole take). Bones are aligned on a reference pose:
//    the zero-rotation pose (every joint at its OFFSET) when it is a real standing pose (legs
//    down, spine up, arms not raised, the thighs' left-right line level: T-, A- and arms-down
//    poses); otherwise (Bandai Namco's bones along local X with Maya joint orient, Vicon's arms
//    straight up, a figure lying down) the motion's frame closest to standing, or the frame
//    --rest-frame names. The reference is turned about the vertical to face the front before
//    aligning, so where the dancer faces at that frame does not turn the take.
//  - Rest poses are aligned by bone DIRECTIONS: for every mapped bone the world direction
//    bone -> child on the model equals the source's at every frame; twist about the bone comes
//    from the source's rotation. A T-pose source on an A-pose model gets horizontal arms.
//  - Spines of different lengths: each model spine bone follows the chord of the source spine
//    polyline between the same fractions of rest length.
//  - Legs: thigh and shin directions are matched exactly with the knee as a pure hinge about its
//    X axis (what MMD's knee IK allows), so the 足ＩＫ solve reproduces the FK leg.
//  - Hips: rotation on 下半身; root translation on センター (height on グルーブ when the model
//    has one), scaled by the hip-height ratio model/source; the lowest toe over the take lands
//    on the model's rest toe height.
//  - IK on (default): every IK bone gets a translation key placing it on its chain's target's
//    FK position (足ＩＫ on 足首, つま先ＩＫ on つま先), so the motion plays with IK on. IK off:
//    FK legs and a show/IK key at frame 0 switching every IK off.
//  - The stages, in retarget.cc in this order, each under a "---- Stage N" comment:
//    1 source_world (the source's world poses and facing), 2 plan_segments, plan_legs,
//    plan_hips, plan_spine (the plan: which model bone follows which source joints),
//    3 measure_ground (scale, floors, root bones), 4 plan_knee_twist (each knee's hinge plane
//    over the take) and FrameSolver (the per-frame solve),
//    5 plan_planting with plan_body_offset (planting.h: plant mode's body offset and ankle goals),
//    6 finish_keys (key signs, the floor, IK keys). retarget() calls them in that order.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "formats/vmd.h"
#include "retarget/canonical.h"
#include "retarget/mmd_skeleton.h"

namespace odoru::retarget {


struct RetargetOptions {
  bool ik = true;
  // Frame of the source whose pose counts as its rest pose (the reference the bones are aligned
  // on); when unset, the zero pose if it is a standing pose, else the frame closest to standing.
  std::optional<std::size_t> rest_frame;
  // While a source foot is on the floor, keep the model's foot moving as the source's does
  // (mostly by moving the body, the rest by bending the leg), so legs of other proportions than
  // the dancer's add no foot sliding; off: every leg bone follows the source's direction.
  bool plant_feet = true;
  // The source is an MMD dance (mmd_to_canonical): it already stands on MMD's ground, so its
  // heights are measured from its model's rest toes (つま先; heel and toe-tip helper bones sit
  // lower) and the take is not put back on the floor. Off: a capture, whose floor is its lowest
  // toe over the take.
  bool source_on_mmd_ground = false;
  // Threads the frames are posed on (0: the machine's, at most 8); the result is the same, bit
  // for bit, whatever the count.
  std::size_t threads = 0;
};

// A mapped bone: the model's bone and the point its direction is measured to, against the
// source's joint and point. Points are bone/joint indices, or -1 with the tail / End Site.
struct BonePair {
  int target = -1;
  int target_end = -1;       // model bone, or -1: the target's tail
  int source = -1;
  int source_end = -1;       // source joint, or -1: the source joint's End Site
  std::string label;         // "左腕 <- LeftShoulder"
};

struct MmdTrack {
  std::size_t frames = 0;
  std::size_t bones = 0;
  std::vector<Quat> rotation;    // frames x columns, local (MMD axes)
  std::vector<Vec3> translation; // frames x columns, offset from rest in the parent's axes
  std::vector<std::uint8_t> keyed;  // per bone: written to the VMD (always a stored bone)
  // Per bone its column in rotation / translation, -1 for a bone not stored: it holds the
  // identity and no translation at every frame and must not be written (rot() and pos() on it
  // read, through a const track, the identity and zero). Empty: every bone, column = bone.
  // retarget() stores the bones it can key only (the 5-minute dance onto hatsune_miku: 26 of
  // 122, 13 MB of the 60 MB every bone took).
  std::vector<int> column;
  std::size_t columns = 0;
  // `frames` x `bones` of identity rotations and zero translations, no bone keyed, every bone
  // stored; the second form stores the bones whose flag is set.
  void resize(std::size_t frames, std::size_t bones);
  void resize(std::size_t frames, std::size_t bones, const std::vector<std::uint8_t>& stored);
  // Every bone stored from now on (the values kept).
  void store_every_bone();
  bool stored(std::size_t b) const { return column.empty() || column[b] >= 0; }
  Quat& rot(std::size_t f, std::size_t b) { return rotation[f * columns + col(b)]; }
  Vec3& pos(std::size_t f, std::size_t b) { return translation[f * columns + col(b)]; }
  const Quat& rot(std::size_t f, std::size_t b) const {
    return stored(b) ? rotation[f * columns + col(b)] : kIdentity;
  }
  const Vec3& pos(std::size_t f, std::size_t b) const {
    return stored(b) ? translation[f * columns + col(b)] : kZero;
  }

 private:
  std::size_t col(std::size_t b) const {
    return column.empty() ? b : static_cast<std::size_t>(column[b]);
  }
  static inline const Quat kIdentity = Quat::Identity();
  static inline const Vec3 kZero = Vec3::Zero();
};

// What the retarget could not map, and why, as a code and its arguments, so the CLI says it in
// the user's language (cli/messages.h, render_note); english() gives the English text (logs,
// tests). The arguments are the names and numbers the message shows, in order.
enum class NoteCode {
  kText,            // {text}: already in the user's language (the CLI's own notes)
  kKeysKeptOut,     // {bone name}: a VMD's keys for a bone the model lacks
  kReferenceFrame,  // {why: leg|spine|arm|hips, 30 fps frame}: the zero pose is no standing pose
  kRoleNotMapped,   // {role, side: model|source}: the side that has no such bone
  kLegNotMapped,    // {role of the thigh}
  kHipsNotMapped,   // {}
  kSpineNotMapped,  // {}
  kNoLegsToScale,   // {}: scale 1:1 in metres
  kNoCenter,        // {}: the root translation goes on 下半身
};
struct Note {
  NoteCode code = NoteCode::kText;
  std::vector<std::string> args;
  Note() = default;
  Note(NoteCode c, std::vector<std::string> a = {}) : code(c), args(std::move(a)) {}
  Note(std::string text) : args{std::move(text)} {}  // NOLINT: a ready text is a note as it is
};
std::string english(const Note& note);

struct RetargetResult {
  MmdTrack track;             // 30 fps
  std::vector<BonePair> pairs;
  double scale = 0;           // MMD units per source metre (hip-height ratio)
  double floor_shift = 0;     // MMD units added to the height so the lowest toe is on the floor
  bool ik = true;
  std::vector<Note> notes;    // what could not be mapped, and why
  // The 30 fps frame the bones were aligned on; unset: the source's zero-rotation pose.
  std::optional<std::size_t> reference_frame;
};

// `motion` must be at 30 fps (resample() first). Joint roles must be assigned (assign_roles).
RetargetResult retarget(const Skeleton& source, const Motion& motion, const MmdSkeleton& target,
                        const RetargetOptions& options = {});

// A VMD as `model` plays it (inherit, IK, show/IK keys) baked into dense keys for the same model:
// each bone's rotation as played with the inherited part taken out (IK links carry the IK's
// result, so FK alone reproduces the legs), translations as keyed, and with IK on every IK bone
// keyed on its target's played position, so the output plays the same with IK on or off.
RetargetResult bake_vmd(const formats::VmdMotion& vmd, const MmdSkeleton& model,
                        const RetargetOptions& options = {});

// Dense keys (one per frame for every keyed bone) with linear curves; IK off adds the show/IK
// key. Names are CP932 cut to 15 bytes as MMD writes them.
formats::VmdMotion to_vmd(const RetargetResult& result, const MmdSkeleton& target);

}  // namespace odoru::retarget
