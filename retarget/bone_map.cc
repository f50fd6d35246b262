#include "retarget/bone_map.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>

namespace odoru::retarget {
namespace {

struct Entry {
  std::string name;
  Role role;
};
struct Convention {
  const char* id;
  std::vector<Entry> entries;  // names compared case-insensitively; kNone = known, no role
};

using R = Role;

// Left/right pairs are generated from a pattern with {S} = side word and {s} = side letter.
std::vector<Entry> sided(std::initializer_list<std::pair<const char*, std::pair<Role, Role>>> list) {
  std::vector<Entry> out;
  for (const auto& [pattern, roles] : list) {
    for (int side = 0; side < 2; ++side) {
      std::string name = pattern;
      auto replace = [&](const std::string& from, const std::string& to) {
        for (std::size_t at; (at = name.find(from)) != std::string::npos;) name.replace(at, from.size(), to);
      };
      replace("{S}", side == 0 ? "Left" : "Right");
      replace("{s}", side == 0 ? "l" : "r");
      replace("{X}", side == 0 ? "L" : "R");
      out.push_back({name, side == 0 ? roles.first : roles.second});
    }
  }
  return out;
}

// The entries, and again each one whose name starts with `from` (or, with from " ", holds a
// space) spelled with `to` there instead: one table for a system's two spellings.
std::vector<Entry> respelled(std::vector<Entry> e, std::string_view from, std::string_view to) {
  const std::size_t n = e.size();
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t at = from == " " ? e[i].name.find(' ') : (e[i].name.starts_with(from) ? 0 : std::string::npos);
    if (at == std::string::npos) continue;
    Entry copy = e[i];
    copy.name.replace(at, from.size(), to);
    e.push_back(std::move(copy));
  }
  return e;
}

std::vector<Entry> join(std::vector<Entry> a, const std::vector<Entry>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

const std::vector<Convention>& conventions() {
  static const std::vector<Convention> all = [] {
    std::vector<Convention> c;
    const std::pair<Role, Role> shoulder{R::kLeftShoulder, R::kRightShoulder},
        upper_arm{R::kLeftUpperArm, R::kRightUpperArm}, lower_arm{R::kLeftLowerArm, R::kRightLowerArm},
        hand{R::kLeftHand, R::kRightHand}, upper_leg{R::kLeftUpperLeg, R::kRightUpperLeg},
        lower_leg{R::kLeftLowerLeg, R::kRightLowerLeg}, foot{R::kLeftFoot, R::kRightFoot},
        toes{R::kLeftToes, R::kRightToes}, none{R::kNone, R::kNone};
    // Perfume (Xsens MVN export): *Shoulder is the upper arm, *Hip the thigh.
    c.push_back({"perfume",
                 join({{"Hips", R::kHips}, {"Chest", R::kSpine}, {"Chest2", R::kChest},
                       {"Chest3", R::kNone}, {"Chest4", R::kUpperChest}, {"Neck", R::kNeck},
                       {"Head", R::kHead}},
                      sided({{"{S}Collar", shoulder}, {"{S}Shoulder", upper_arm},
                             {"{S}Elbow", lower_arm}, {"{S}Wrist", hand}, {"{S}Hip", upper_leg},
                             {"{S}Knee", lower_leg}, {"{S}Ankle", foot}, {"{S}Toe", toes}}))});
    // CMU with Biovision-style renames (stefanG's 94_01 and friends).
    c.push_back({"cmu-biovision",
                 join({{"Hips", R::kHips}, {"lowerback", R::kSpine}, {"Chest", R::kChest},
                       {"Chest2", R::kUpperChest}, {"lowerneck", R::kNeck}, {"Neck", R::kNone},
                       {"Head", R::kHead}},
                      sided({{"{X}HipJoint", none}, {"{S}Hip", upper_leg}, {"{S}Knee", lower_leg},
                             {"{S}Ankle", foot}, {"{S}Toe", toes}, {"{S}Collar", shoulder},
                             {"{S}Shoulder", upper_arm}, {"{S}Elbow", lower_arm},
                             {"{S}Wrist", hand}, {"{s}hand", none}, {"{X}Fingers", none},
                             {"{X}Thumb", none}}))});
    // MotionBuilder naming: cgspeed's MotionBuilder-friendly CMU, Xia, Vicon Blade, Mixamo.
    c.push_back({"motionbuilder",
                 join({{"Hips", R::kHips}, {"LowerBack", R::kNone}, {"Spine", R::kSpine},
                       {"Spine1", R::kChest}, {"Spine2", R::kUpperChest}, {"Spine3", R::kNone},
                       {"Neck", R::kNeck}, {"Neck1", R::kNone}, {"Head", R::kHead}},
                      sided({{"{X}HipJoint", none}, {"{S}UpLeg", upper_leg}, {"{S}Leg", lower_leg},
                             {"{S}Foot", foot}, {"{S}ForeFoot", none}, {"{S}ToeBase", toes},
                             {"{S}Shoulder", shoulder}, {"{S}Arm", upper_arm},
                             {"{S}ForeArm", lower_arm}, {"{S}Hand", hand}, {"{S}HandEnd", none},
                             {"{S}Thumb", none}, {"{X}Thumb", none}, {"{S}FingerBase", none},
                             {"{S}HandIndex1", none}}))});
    // cgspeed's Daz-friendly CMU.
    c.push_back({"daz",
                 join({{"hip", R::kHips}, {"abdomen", R::kSpine}, {"chest", R::kChest},
                       {"neck", R::kNeck}, {"head", R::kHead}},
                      sided({{"{s}Collar", shoulder}, {"{s}Shldr", upper_arm},
                             {"{s}ForeArm", lower_arm}, {"{s}Hand", hand}, {"{s}Buttock", none},
                             {"{s}Thigh", upper_leg}, {"{s}Shin", lower_leg}, {"{s}Foot", foot},
                             {"{s}Toe", toes}}))});
    // Bandai Namco Research motion dataset.
    c.push_back({"bandai-namco",
                 join({{"joint_Root", R::kNone}, {"Hips", R::kHips}, {"Spine", R::kSpine},
                       {"Chest", R::kChest}, {"Neck", R::kNeck}, {"Head", R::kHead}},
                      sided({{"Shoulder_{X}", shoulder}, {"UpperArm_{X}", upper_arm},
                             {"LowerArm_{X}", lower_arm}, {"Hand_{X}", hand},
                             {"UpperLeg_{X}", upper_leg}, {"LowerLeg_{X}", lower_leg},
                             {"Foot_{X}", foot}, {"Toes_{X}", toes}}))});
    // VRoid / VRM exports.
    c.push_back({"vroid",
                 join({{"J_Bip_C_Hips", R::kHips}, {"J_Bip_C_Spine", R::kSpine},
                       {"J_Bip_C_Chest", R::kChest}, {"J_Bip_C_UpperChest", R::kUpperChest},
                       {"J_Bip_C_Neck", R::kNeck}, {"J_Bip_C_Head", R::kHead}},
                      sided({{"J_Bip_{X}_Shoulder", shoulder}, {"J_Bip_{X}_UpperArm", upper_arm},
                             {"J_Bip_{X}_LowerArm", lower_arm}, {"J_Bip_{X}_Hand", hand},
                             {"J_Bip_{X}_UpperLeg", upper_leg}, {"J_Bip_{X}_LowerLeg", lower_leg},
                             {"J_Bip_{X}_Foot", foot}, {"J_Bip_{X}_ToeBase", toes}}))});
    // SMPL / SMPL-X (AIST++ and the other research dance sets, converted to BVH): the joints are
    // named by where they sit, so L_Hip is the thigh, L_Shoulder the upper arm, L_Foot the toes
    // (the ankle is L_Ankle); L_Hand is the palm past the wrist. Both spellings: SMPL's
    // "L_Knee" and SMPL-X's "left_knee".
    c.push_back({"smpl",
                 join({{"Pelvis", R::kHips}, {"Spine1", R::kSpine}, {"Spine2", R::kChest},
                       {"Spine3", R::kUpperChest}, {"Neck", R::kNeck}, {"Head", R::kHead},
                       {"Jaw", R::kNone}, {"Root", R::kNone}},
                      respelled(respelled(sided({{"{X}_Hip", upper_leg}, {"{X}_Knee", lower_leg},
                                                 {"{X}_Ankle", foot}, {"{X}_Foot", toes},
                                                 {"{X}_Collar", shoulder}, {"{X}_Shoulder", upper_arm},
                                                 {"{X}_Elbow", lower_arm}, {"{X}_Wrist", hand},
                                                 {"{X}_Hand", none}}),
                                          "L_", "left_"),
                                "R_", "right_"))});
    // 3ds Max Biped ("Bip01 L Thigh"; the "Bip01 " is set aside by strip_prefix; some exporters
    // write "_" for the spaces). Bip01 itself is the root the Pelvis hangs from.
    c.push_back({"3dsmax-biped",
                 join({{"Bip01", R::kNone}, {"Bip001", R::kNone}, {"Pelvis", R::kHips},
                       {"Spine", R::kSpine}, {"Spine1", R::kChest}, {"Spine2", R::kUpperChest},
                       {"Spine3", R::kNone}, {"Neck", R::kNeck}, {"Neck1", R::kNone}, {"Head", R::kHead}},
                      respelled(sided({{"{X} Clavicle", shoulder}, {"{X} UpperArm", upper_arm},
                                       {"{X} Forearm", lower_arm}, {"{X} Hand", hand}, {"{X} Thigh", upper_leg},
                                       {"{X} Calf", lower_leg}, {"{X} Foot", foot}, {"{X} Toe0", toes}}),
                                " ", "_"))});
    // OptiTrack Motive's own segment names (its BVH export without "MotionBuilder Names"; the
    // skeleton's name before them, "Skeleton_LThigh", is a shared prefix): Ab is the abdomen,
    // LUArm / LFArm the upper arm and forearm.
    c.push_back({"optitrack",
                 join({{"Hip", R::kHips}, {"Ab", R::kSpine}, {"Chest", R::kChest},
                       {"Neck", R::kNeck}, {"Head", R::kHead}},
                      sided({{"{X}Shoulder", shoulder}, {"{X}UArm", upper_arm}, {"{X}FArm", lower_arm},
                             {"{X}Hand", hand}, {"{X}Thigh", upper_leg}, {"{X}Shin", lower_leg},
                             {"{X}Foot", foot}, {"{X}Toe", toes}}))});
    // Unreal Engine's mannequin (UE4: spine_01-03; UE5: spine_01-05, neck_01-02): ball_l is the
    // toes.
    c.push_back({"unreal",
                 join({{"root", R::kNone}, {"pelvis", R::kHips}, {"spine_01", R::kSpine},
                       {"spine_02", R::kChest}, {"spine_03", R::kUpperChest}, {"spine_04", R::kNone},
                       {"spine_05", R::kNone}, {"neck_01", R::kNeck}, {"neck_02", R::kNone},
                       {"head", R::kHead}},
                      sided({{"clavicle_{s}", shoulder}, {"upperarm_{s}", upper_arm},
                             {"lowerarm_{s}", lower_arm}, {"hand_{s}", hand}, {"thigh_{s}", upper_leg},
                             {"calf_{s}", lower_leg}, {"foot_{s}", foot}, {"ball_{s}", toes}}))});
    // Microsoft Kinect's joints, as Kinect-to-BVH tools name them (v2: SpineBase .. SpineShoulder,
    // Neck; v1: HipCenter, Spine, ShoulderCenter under the head): each names the joint a bone
    // starts at, so ShoulderLeft is the upper arm, HipLeft the thigh, FootLeft the toes; HandLeft
    // and beyond are past the wrist.
    c.push_back({"kinect",
                 join({{"SpineBase", R::kHips}, {"SpineMid", R::kSpine}, {"SpineShoulder", R::kUpperChest},
                       {"Neck", R::kNeck}, {"Head", R::kHead}, {"HipCenter", R::kHips}, {"Spine", R::kSpine},
                       {"ShoulderCenter", R::kNeck}},
                      sided({{"Shoulder{S}", upper_arm}, {"Elbow{S}", lower_arm}, {"Wrist{S}", hand},
                             {"Hand{S}", none}, {"HandTip{S}", none}, {"Thumb{S}", none}, {"Hip{S}", upper_leg},
                             {"Knee{S}", lower_leg}, {"Ankle{S}", foot}, {"Foot{S}", toes}}))});
    // The VRM / Unity humanoid names themselves.
    std::vector<Entry> vrm;
    for (std::size_t i = 1; i < kRoleCount; ++i)
      vrm.push_back({std::string(role_name(static_cast<Role>(i))), static_cast<Role>(i)});
    c.push_back({"vrm", vrm});
    // MMD standard bones (VMD sources evaluated on an MMD skeleton).
    std::vector<Entry> mmd;
    for (std::size_t i = 1; i < kRoleCount; ++i)
      mmd.push_back({std::string(mmd_name(static_cast<Role>(i))), static_cast<Role>(i)});
    c.push_back({"mmd", mmd});
    return c;
  }();
  return all;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& ch : out) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return out;
}

// "mixamorig:LeftArm" -> "LeftArm"; "Character1_LeftArm" stays (no known prefix).
std::string_view strip_prefix(std::string_view name) {
  for (std::string_view p : {"mixamorig:", "mixamorig_", "mixamorig1:", "Bip01 ", "Bip001 ", "Bip01_",
                             "Bip001_", "m_avg_", "f_avg_"}) {
    if (name.substr(0, p.size()) == p) return name.substr(p.size());
  }
  const auto colon = name.rfind(':');  // namespaces from Maya/MotionBuilder: "rig:Hips"
  return colon == std::string_view::npos ? name : name.substr(colon + 1);
}

constexpr std::array<std::string_view, kRoleCount> kMmdNames = {
    "",       "下半身", "上半身", "上半身2", "上半身3", "首",     "頭",     "左肩",
    "左腕",   "左ひじ", "左手首", "右肩",    "右腕",    "右ひじ", "右手首", "左足",
    "左ひざ", "左足首", "左つま先", "右足",  "右ひざ",  "右足首", "右つま先"};

// Guess a role from words in the name, for joints no table knows. Conservative: only the
// unambiguous limb words with a clear side.
Role guess(std::string_view raw) {
  const std::string_view bare = strip_prefix(raw);
  const std::string n = lower(bare);
  // The side: a word ("Left", "right"), a letter set apart at either end ("L_Thigh", "thigh.L",
  // "L Thigh", "Thigh-R"), or a capital letter before a capitalised word ("LThigh", "RUArm").
  auto lettered = [&](char c) {
    const auto sep = [](char x) { return x == '_' || x == '.' || x == ' ' || x == '-'; };
    const std::size_t k = n.size();
    if (k >= 2 && n[0] == c && sep(n[1])) return true;
    if (k >= 2 && n[k - 1] == c && sep(n[k - 2])) return true;
    return bare.size() >= 3 && std::tolower(static_cast<unsigned char>(bare[0])) == c &&
           std::isupper(static_cast<unsigned char>(bare[0])) &&
           std::isupper(static_cast<unsigned char>(bare[1]));
  };
  int side = 0;  // 1 left, 2 right
  if (n.find("left") != std::string::npos || lettered('l')) side = 1;
  if (n.find("right") != std::string::npos || lettered('r')) side = 2;
  // Words are looked for with the separators taken out ("upper_arm.L", "Upper Arm": upperarm).
  std::string joined;
  for (char ch : n)
    if (ch != '_' && ch != '-' && ch != '.' && ch != ' ') joined += ch;
  auto has = [&](std::string_view w) { return joined.find(w) != std::string::npos; };
  auto pick = [&](Role l, Role r) { return side == 1 ? l : side == 2 ? r : Role::kNone; };
  if (has("forearm") || has("elbow") || has("lowerarm")) return pick(R::kLeftLowerArm, R::kRightLowerArm);
  if (has("upperarm")) return pick(R::kLeftUpperArm, R::kRightUpperArm);
  if (has("clavicle") || has("collar")) return pick(R::kLeftShoulder, R::kRightShoulder);
  if (has("wrist") || has("hand")) return pick(R::kLeftHand, R::kRightHand);
  if (has("thigh") || has("upleg") || has("upperleg")) return pick(R::kLeftUpperLeg, R::kRightUpperLeg);
  if (has("knee") || has("shin") || has("calf") || has("lowerleg")) return pick(R::kLeftLowerLeg, R::kRightLowerLeg);
  if (has("ankle") || has("foot")) return pick(R::kLeftFoot, R::kRightFoot);
  if (has("toe") || has("ball")) return pick(R::kLeftToes, R::kRightToes);
  if (side == 0 && (n == "pelvis" || n == "hips" || n == "hip")) return R::kHips;
  if (side == 0 && n == "head") return R::kHead;
  // The first of a numbered neck ("neck_01", "Neck1"): the neck.
  if (side == 0 && (n == "neck" || joined == "neck01" || joined == "neck1")) return R::kNeck;
  return R::kNone;
}

// Roles the guesser leaves for the skeleton's shape to decide, on joints no table knows:
//  - a sided "shoulder" is the clavicle where its child is the upper arm (Blender's
//    "shoulder.L" over "upper_arm.L", Mixamo's), the upper arm where its child is the forearm
//    (Perfume's and Biovision's LeftShoulder over LeftElbow);
//  - the joints between the hips and the neck (or head), in order from the hips, are the
//    spine, chest and upper chest while those are free ("spine", "spine.001", "spine.002").
void guess_by_structure(Skeleton& s, const std::vector<bool>& decided) {
  auto role_taken = [&](Role r) { return s.find(r) >= 0; };  // r is never kNone here
  auto child_role = [&](std::size_t i, Role r) {
    for (const Joint& c : s.joints)
      if (c.parent == static_cast<int>(i) && c.role == r) return true;
    return false;
  };
  for (std::size_t i = 0; i < s.joints.size(); ++i) {
    if (decided[i] || s.joints[i].role != Role::kNone) continue;
    const std::string n = lower(s.joints[i].name);
    if (n.find("shoulder") == std::string::npos) continue;
    for (int side = 0; side < 2; ++side) {
      const Role clavicle = side == 0 ? R::kLeftShoulder : R::kRightShoulder;
      const Role upper = side == 0 ? R::kLeftUpperArm : R::kRightUpperArm;
      const Role fore = side == 0 ? R::kLeftLowerArm : R::kRightLowerArm;
      if (child_role(i, upper) && !role_taken(clavicle)) s.joints[i].role = clavicle;
      else if (child_role(i, fore) && !role_taken(upper)) s.joints[i].role = upper;
    }
  }
  const int hips = s.find(Role::kHips);
  int top = s.find(Role::kNeck);
  if (top < 0) top = s.find(Role::kHead);
  if (hips < 0 || top < 0) return;
  std::vector<int> chain;  // from the top down to the hips (excluded)
  int j = s.joints[top].parent;
  for (std::size_t guard = 0; j >= 0 && j != hips && guard < s.joints.size(); ++guard, j = s.joints[j].parent)
    chain.push_back(j);
  if (j != hips) return;  // the neck does not hang from the hips
  std::reverse(chain.begin(), chain.end());
  std::size_t next = 0;
  for (Role r : {R::kSpine, R::kChest, R::kUpperChest}) {
    if (role_taken(r)) continue;
    while (next < chain.size() && (decided[chain[next]] || s.joints[chain[next]].role != Role::kNone)) ++next;
    if (next == chain.size()) break;
    s.joints[chain[next++]].role = r;
  }
}

// The start every joint's name shares, up to and including its last separator ('_', ':', '|',
// ' ', '.', '-'), leaving every name something after it; empty when there is none (or one joint).
std::string shared_prefix(const Skeleton& s) {
  if (s.joints.size() < 2) return {};
  std::string_view common = s.joints[0].name;
  for (const Joint& j : s.joints) {
    std::size_t n = 0;
    while (n < common.size() && n < j.name.size() && common[n] == j.name[n]) ++n;
    common = common.substr(0, n);
  }
  const std::size_t cut = common.find_last_of("_:| .-");
  if (cut == std::string_view::npos) return {};
  common = common.substr(0, cut + 1);
  for (const Joint& j : s.joints)
    if (j.name.size() <= common.size()) return {};
  return std::string(common);
}

std::optional<Role> target_role(std::string_view target) {
  if (lower(target) == "none") return Role::kNone;
  if (auto r = role_from_name(target)) return r;
  const Role m = mmd_role(target);
  if (m != Role::kNone) return m;
  return std::nullopt;
}

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r\"'");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\"'");
  return std::string(s.substr(b, e - b + 1));
}

}  // namespace

Role mmd_role(std::string_view name) {
  for (std::size_t i = 1; i < kRoleCount; ++i)
    if (kMmdNames[i] == name) return static_cast<Role>(i);
  return Role::kNone;
}

std::string_view mmd_name(Role r) { return kMmdNames[static_cast<std::size_t>(r)]; }

formats::Result<std::vector<MapEntry>> parse_bone_map(std::string_view text) {
  std::vector<MapEntry> out;
  std::uint64_t line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    std::string_view line = text.substr(pos, end - pos);
    ++line_no;
    const std::size_t line_start = pos;
    pos = end + 1;
    // A '#' outside quotes starts a comment.
    bool quoted = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
      if (line[i] == '"') quoted = !quoted;
      if (line[i] == '#' && !quoted) {
        line = line.substr(0, i);
        break;
      }
    }
    if (trim(line).empty() || trim(line).front() == '[') continue;  // blank or a TOML table header
    const std::size_t eq = line.find('=');
    if (eq == std::string_view::npos) {
      return formats::Diagnostic{fmt::format("expected \"source = target\", found \"{}\"", trim(line)),
                                 "bone map", line_start, line_no};
    }
    MapEntry e{trim(line.substr(0, eq)), trim(line.substr(eq + 1))};
    if (e.source.empty() || e.target.empty()) {
      return formats::Diagnostic{"a name is missing on one side of '='", "bone map", line_start,
                                 line_no};
    }
    if (!target_role(e.target)) {
      return formats::Diagnostic{
          fmt::format("unknown target \"{}\": use a humanoid role (hips, spine, chest, "
                      "upperChest, neck, head, leftShoulder, leftUpperArm, leftLowerArm, "
                      "leftHand, leftUpperLeg, leftLowerLeg, leftFoot, leftToes, right...), an "
                      "MMD standard bone name (左腕) or none",
                      e.target),
          "bone map", line_start, line_no};
    }
    out.push_back(std::move(e));
    if (end == text.size()) break;
  }
  return out;
}

MapReport assign_roles(Skeleton& s, const std::vector<MapEntry>& user) {
  MapReport report;
  for (Joint& j : s.joints) j.role = Role::kNone;
  std::vector<bool> decided(s.joints.size(), false);

  for (const MapEntry& e : user) {
    const int j = s.find(e.source);
    if (j < 0) {
      report.problems.push_back(fmt::format("map: no joint named \"{}\"", e.source));
      continue;
    }
    s.joints[j].role = *target_role(e.target);
    decided[j] = true;
  }

  // The names compared: each joint's without a known prefix (strip_prefix), and, when every
  // joint's name starts with the same word ending in a separator ("Character1_Hips",
  // "Character1_LeftUpLeg": MotionBuilder's HumanIK characters; "Armature|Hips"), also without
  // that: whichever a convention knows more of.
  const std::string shared = shared_prefix(s);
  std::vector<std::string> names(s.joints.size()), unprefixed(s.joints.size());
  for (std::size_t i = 0; i < s.joints.size(); ++i) {
    names[i] = lower(strip_prefix(s.joints[i].name));
    unprefixed[i] = lower(strip_prefix(std::string_view(s.joints[i].name).substr(shared.size())));
  }
  // The convention that knows the most joint names wins.
  const Convention* best = nullptr;
  std::size_t best_hits = 0;
  for (const auto* list : {&names, &unprefixed}) {
    if (list == &unprefixed && shared.empty()) break;
    for (const Convention& c : conventions()) {
      std::size_t hits = 0;
      for (const std::string& n : *list)
        for (const Entry& e : c.entries) hits += lower(e.name) == n;
      if (hits > best_hits) {
        best_hits = hits;
        best = &c;
        report.prefix = list == &unprefixed ? shared : std::string();
      }
    }
  }
  if (!report.prefix.empty()) names = unprefixed;
  auto role_taken = [&](Role r) {
    return r != Role::kNone &&
           std::any_of(s.joints.begin(), s.joints.end(), [&](const Joint& j) { return j.role == r; });
  };
  if (best != nullptr && best_hits >= 3) {
    report.convention = best->id;
    for (std::size_t i = 0; i < s.joints.size(); ++i) {
      if (decided[i]) continue;
      const std::string& n = names[i];
      for (const Entry& e : best->entries) {
        if (lower(e.name) == n) {
          if (!role_taken(e.role)) s.joints[i].role = e.role;
          decided[i] = true;
          break;
        }
      }
    }
  } else {
    report.convention = "guessed";
  }
  for (std::size_t i = 0; i < s.joints.size(); ++i) {
    if (decided[i]) continue;
    const Role r = guess(std::string_view(s.joints[i].name).substr(report.prefix.size()));
    if (!role_taken(r)) s.joints[i].role = r;
  }
  guess_by_structure(s, decided);
  // Hips fallback: the first joint with children on both legs' side, else the first root.
  if (s.find(Role::kHips) < 0) {
    for (std::size_t i = 0; i < s.joints.size(); ++i) {
      if (s.joints[i].parent < 0) {
        s.joints[i].role = Role::kHips;
        report.problems.push_back(fmt::format("no hips joint known; using the root \"{}\"",
                                              s.joints[i].name));
        break;
      }
    }
  }
  for (const Joint& j : s.joints) {
    if (j.role != Role::kNone) {
      report.mapped.emplace_back(j.name, j.role);
    } else {
      report.ignored.push_back(j.name);
    }
  }
  return report;
}

}  // namespace odoru::retarget
