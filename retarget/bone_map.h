// Which source joint plays which humanoid role. Built-in tables for the conventions real files
// use (Perfume/Xsens, CMU in its cgspeed Daz, MotionBuilder and Biovision-rename variants,
// Bandai Namco, Vicon, Mixamo, VRM/VRoid, SMPL/SMPL-X, 3ds Max Biped, OptiTrack Motive, Unreal's
// mannequin, Kinect, MMD's standard names), a guesser for other names, and
// a user map that overrides both. Unmapped joints are reported, never dropped silently.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "formats/diagnostics.h"
#include "retarget/canonical.h"

namespace odoru::retarget {

// One line of a user map: source joint name -> role ("leftUpperArm", an MMD standard bone name
// such as "左腕", or "none" to ignore the joint).
struct MapEntry {
  std::string source;
  std::string target;
};

// Parses a map file: one "source = target" per line; quotes optional (so a TOML table of strings
// works); '#' starts a comment; blank lines ignored. Errors give the line.
formats::Result<std::vector<MapEntry>> parse_bone_map(std::string_view text);

struct MapReport {
  std::string convention;  // "perfume", "cmu-biovision", "motionbuilder", ... or "guessed"
  std::string prefix;      // what every joint's name starts with, set aside to match ("Character1_")
  std::vector<std::pair<std::string, Role>> mapped;  // joint name -> role
  std::vector<std::string> ignored;                  // joints with no role
  std::vector<std::string> problems;                 // user-map names that match nothing, ...
};

// Sets Joint::role on every joint of `s`. User entries win; then the best-matching built-in
// table (names compared case-insensitively without a known prefix such as "mixamorig:", or
// without the start every joint's name shares, "Character1_", where a table knows more of them
// so); then the guesser for roles still free (limb words with a side, read across separators:
// "upper_arm.L"; a sided shoulder by its child, the clavicle over an upper arm, the upper arm
// over a forearm; the joints from the hips up to the neck as spine, chest, upper chest).
MapReport assign_roles(Skeleton& s, const std::vector<MapEntry>& user = {});

// The role an MMD standard bone name has ("左腕" -> leftUpperArm), or kNone.
Role mmd_role(std::string_view utf8_name);
// The MMD standard bone name for a role ("leftUpperArm" -> "左腕").
std::string_view mmd_name(Role r);

}  // namespace odoru::retarget
