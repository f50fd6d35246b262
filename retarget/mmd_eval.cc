// MMD pose evaluation (FK, inherit, CCD IK) and VMD sampling. See mmd_eval.h for the rules.
#include "retarget/mmd_eval.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string_view>
#include <unordered_map>
#include <unordered_set>

#include "formats/text.h"

namespace odoru::retarget {
namespace {

constexpr double kPi = std::numbers::pi;
// The IK stops once the target is this close to the IK bone (MMD units; 1e-5 units = 0.8 um).
constexpr double kIkTolerance = 1e-5;
// An iteration that moves the target less than this (units) ends the solve.
constexpr double kIkStall = 1e-9;
// Ranges this small (radians) count as zero when classifying a limited link as a hinge.
constexpr double kZeroRange = 1e-6;

// q v q* for a unit quaternion: v + 2w (u x v) + 2 u x (u x v). Written out because Eigen's
// operator* is not always inlined, and this runs for every bone and every IK step.
inline Vec3 rotate(const Quat& q, const Vec3& v) {
  const Vec3 u = q.vec();
  const Vec3 t = 2.0 * u.cross(v);
  return v + q.w() * t + u.cross(t);
}


Quat sanitized(const Quat& q) {
  const double n = q.norm();
  if (!std::isfinite(n) || n < 1e-12) return Quat::Identity();
  return Quat(q.coeffs() / n);
}

// The angle of q's twist about unit axis e_k (k = 0, 1, 2), in (-pi, pi].
double twist_angle(const Quat& q, int k) {
  double w = q.w(), v = q.vec()[k];
  if (w < 0) {
    w = -w;
    v = -v;
  }
  return 2.0 * std::atan2(v, w);
}

Quat axis_rotation(int k, double angle) {
  Quat q(std::cos(0.5 * angle), 0, 0, 0);
  q.vec()[k] = std::sin(0.5 * angle);
  return q;
}

// Keeps an angle in [lo, hi]. With `mirror`, an angle past a bound is reflected about it when the
// reflection lands inside: a knee asked to bend forwards by a degrees bends backwards by about
// a instead, which leaves the hip-ankle distance the same and lets CCD leave a straight knee
// (MMDAgent forces the knee's first step to its allowed side; babylon-mmd mirrors during the
// first half of the iterations). Without, or when the reflection is outside too: clamped.
double limit_angle(double a, double lo, double hi, bool mirror) {
  if (a < lo) {
    const double r = 2 * lo - a;
    return mirror && r <= hi ? r : lo;
  }
  if (a > hi) {
    const double r = 2 * hi - a;
    return mirror && r >= lo ? r : hi;
  }
  return a;
}

// Clamp the Euler angles of a local rotation. order 0: R = Ry Rx Rz (X in the middle);
// 1: R = Rz Ry Rx (Y in the middle); 2: R = Rx Rz Ry (Z in the middle). Angles as x, y, z.
Quat clamp_euler(const Quat& q, int order, const Vec3& lo, const Vec3& hi, bool mirror) {
  const Eigen::Matrix3d r = q.toRotationMatrix();
  auto asin_c = [](double v) { return std::asin(std::clamp(v, -1.0, 1.0)); };
  Vec3 e;
  switch (order) {
    case 0:
      e.x() = asin_c(-r(1, 2));
      e.y() = std::atan2(r(0, 2), r(2, 2));
      e.z() = std::atan2(r(1, 0), r(1, 1));
      break;
    case 1:
      e.y() = asin_c(-r(2, 0));
      e.x() = std::atan2(r(2, 1), r(2, 2));
      e.z() = std::atan2(r(1, 0), r(0, 0));
      break;
    default:
      e.z() = asin_c(-r(0, 1));
      e.x() = std::atan2(r(2, 1), r(1, 1));
      e.y() = std::atan2(r(0, 2), r(0, 0));
      break;
  }
  for (int i = 0; i < 3; ++i) e[i] = limit_angle(e[i], lo[i], hi[i], mirror);
  const Quat rx = axis_rotation(0, e.x()), ry = axis_rotation(1, e.y()),
             rz = axis_rotation(2, e.z());
  switch (order) {
    case 0:
      return ry * rx * rz;
    case 1:
      return rz * ry * rx;
    default:
      return rx * rz * ry;
  }
}

}  // namespace

// ---- MmdEvaluator ----------------------------------------------------------------------------

MmdEvaluator::MmdEvaluator(const MmdSkeleton& skeleton) : skeleton_(skeleton) {
  const auto& bones = skeleton_.bones;
  const int n = static_cast<int>(bones.size());
  order_ = skeleton_.evaluation_order();
  std::vector<int> position_in_order(n);
  for (int i = 0; i < n; ++i) position_in_order[order_[i]] = i;

  offset_.resize(n);
  parent_.resize(n);
  for (int i = 0; i < n; ++i) {
    const int p = bones[i].parent;
    parent_[i] = p >= 0 && p < n ? p : -1;
    offset_[i] = parent_[i] >= 0 ? Vec3(bones[i].position - bones[p].position) : bones[i].position;
  }

  auto parent_of = [&](int b) {
    const int p = bones[b].parent;
    return p >= 0 && p < n ? p : -1;
  };

  chain_of_.assign(n, -1);
  is_link_.assign(n, 0);
  for (int b = 0; b < n; ++b) {
    if (!bones[b].ik) continue;
    const IkChain& src = *bones[b].ik;
    if (src.target < 0 || src.target >= n || src.links.empty()) continue;
    Chain c;
    c.ik_bone = b;
    c.target = src.target;
    c.loops = src.loops;
    c.limit_angle = src.limit_angle;
    std::vector<std::uint8_t> link_here(n, 0);
    for (const IkLink& l : src.links) {
      if (l.bone < 0 || l.bone >= n) continue;
      Link k;
      k.bone = l.bone;
      k.parent = parent_of(l.bone);
      if (l.limited) {
        k.min = l.min;
        k.max = l.max;
        const bool zx = std::abs(l.min.x()) < kZeroRange && std::abs(l.max.x()) < kZeroRange;
        const bool zy = std::abs(l.min.y()) < kZeroRange && std::abs(l.max.y()) < kZeroRange;
        const bool zz = std::abs(l.min.z()) < kZeroRange && std::abs(l.max.z()) < kZeroRange;
        if (zx && zy && zz) {
          k.kind = LinkKind::kFixed;
        } else if (zy && zz) {
          k.kind = LinkKind::kHinge;
          k.axis = 0;
        } else if (zx && zz) {
          k.kind = LinkKind::kHinge;
          k.axis = 1;
        } else if (zx && zy) {
          k.kind = LinkKind::kHinge;
          k.axis = 2;
        } else {
          k.kind = LinkKind::kEuler;
          const double h = 0.5 * kPi;
          if (-h < l.min.x() && l.max.x() < h)
            k.euler_order = 0;
          else if (-h < l.min.y() && l.max.y() < h)
            k.euler_order = 1;
          else
            k.euler_order = 2;
        }
      }
      c.links.push_back(k);
      link_here[l.bone] = 1;
      is_link_[l.bone] = 1;
    }
    if (c.links.empty()) continue;

    // The path the target hangs from: its ancestors up to the outermost link among them.
    std::vector<int> up{c.target};
    std::size_t top = 0;
    for (int a = parent_of(c.target), guard = 0; a >= 0 && guard < n; a = parent_of(a), ++guard) {
      up.push_back(a);
      if (link_here[a]) top = up.size() - 1;
    }
    c.path.assign(up.rbegin() + static_cast<std::ptrdiff_t>(up.size() - 1 - top), up.rend());
    for (Link& k : c.links) {
      const auto it = std::find(c.path.begin(), c.path.end(), k.bone);
      k.path_from = it == c.path.end() ? -1 : static_cast<int>(it - c.path.begin());
    }

    // Bones whose world transform the solve changes and that were evaluated before the IK bone:
    // the links and everything under them (later bones are evaluated at their turn anyway).
    const int ik_pos = position_in_order[b];
    for (int x = 0; x < n; ++x) {
      bool under = link_here[x] != 0;
      for (int a = parent_of(x), guard = 0; !under && a >= 0 && guard < n;
           a = parent_of(a), ++guard)
        under = link_here[a] != 0;
      if (under && (link_here[x] || position_in_order[x] < ik_pos)) c.refresh.push_back(x);
    }
    std::sort(c.refresh.begin(), c.refresh.end(),
              [&](int x, int y) { return position_in_order[x] < position_in_order[y]; });

    chain_of_[b] = static_cast<int>(chains_.size());
    chains_.push_back(std::move(c));
  }

  local_rot_.assign(n, Quat::Identity());
  local_trans_.assign(n, Vec3::Zero());
  base_rot_.assign(n, Quat::Identity());
  ik_delta_.assign(n, Quat::Identity());
  has_delta_.assign(n, 0);
  hinge_angle_.assign(n, 0.0);
}

inline void MmdEvaluator::update_world(int bone, WorldPose& out) const {
  const int p = parent_[bone];
  if (p >= 0) {
    const Quat& pr = out.rotation[p];
    out.rotation[bone] = pr * local_rot_[bone];  // unit x unit: no renormalising needed
    out.position[bone] = out.position[p] + rotate(pr, offset_[bone] + local_trans_[bone]);
  } else {
    out.rotation[bone] = local_rot_[bone];
    out.position[bone] = offset_[bone] + local_trans_[bone];
  }
}

void MmdEvaluator::evaluate(const std::vector<BonePose>& local,
                            const std::vector<std::uint8_t>& ik_enabled, WorldPose& out,
                            const EvalOptions& options) const {
  const auto& bones = skeleton_.bones;
  const std::size_t n = bones.size();
  out.position.resize(n);
  out.rotation.resize(n);

  // The keyed values, normalised; a fixed-axis bone keeps only its twist about the axis
  // (the axis is in model space = the bone's local axes, as MMD bones have no rest
  // orientation). Until its turn a bone counts with these values and its rest transform.
  for (std::size_t i = 0; i < n; ++i) {
    Quat q = Quat::Identity();
    Vec3 t = Vec3::Zero();
    if (i < local.size()) {
      q = sanitized(local[i].rotation);
      t = local[i].translation.allFinite() ? local[i].translation : Vec3::Zero();
    }
    if (bones[i].fixed_axis) {
      const Vec3& a = *bones[i].fixed_axis;
      const Quat twist(q.w(), a.x() * q.vec().dot(a), a.y() * q.vec().dot(a),
                       a.z() * q.vec().dot(a));
      q = sanitized(twist);  // a zero axis or a rotation perpendicular to it: no rotation
    }
    base_rot_[i] = q;
    local_rot_[i] = q;
    local_trans_[i] = t;
    has_delta_[i] = 0;
    out.position[i] = bones[i].position;
    out.rotation[i] = Quat::Identity();
  }

  for (const int b : order_) {
    const MmdBone& bone = bones[b];
    Quat q = base_rot_[b];
    Vec3 t = local_trans_[b];
    if (bone.inherit_parent >= 0 && static_cast<std::size_t>(bone.inherit_parent) < n) {
      const int ip = bone.inherit_parent;
      // The inherit parent's effective local values: its keyed value with its own inherit and
      // IK result when it has been evaluated (or solved) already.
      if (bone.inherit_rotation)
        q = (q * inherit_power(local_rot_[ip], bone.inherit_ratio)).normalized();
      if (bone.inherit_translation) t += bone.inherit_ratio * local_trans_[ip];
    }
    base_rot_[b] = q;
    local_rot_[b] = has_delta_[b] ? Quat((ik_delta_[b] * q).normalized()) : q;
    local_trans_[b] = t;
    update_world(b, out);
    const int c = chain_of_[b];
    // Flags missing at the end of a short vector count as on (MMD's default).
    if (c >= 0 && (static_cast<std::size_t>(b) >= ik_enabled.size() || ik_enabled[b]))
      solve(chains_[c], out, options);
  }
}

void MmdEvaluator::solve(const Chain& chain, WorldPose& out, const EvalOptions& options) const {
  const Vec3 goal = out.position[chain.ik_bone];
  const double tol2 = kIkTolerance * kIkTolerance;
  if ((out.position[chain.target] - goal).squaredNorm() < tol2) return;  // solved: stay put
  if (chain.loops <= 0) return;
  const double scaled = std::round(chain.loops * options.ik_loop_scale);
  const int iterations = scaled < 1 ? 1 : scaled > 1e6 ? 1000000 : static_cast<int>(scaled);
  // A limit of zero or less (damaged files) would freeze the chain: treat it as no limit.
  const double limit = chain.limit_angle > 0 ? chain.limit_angle : kPi;

  auto update_from = [&](const Link& k) {
    if (k.path_from < 0) {
      update_world(k.bone, out);
      return;
    }
    for (std::size_t i = static_cast<std::size_t>(k.path_from); i < chain.path.size(); ++i)
      update_world(chain.path[i], out);
  };

  // Hinges start inside their range, as pure turns about their axis; their angle is kept in
  // hinge_angle_ from here on.
  for (const Link& k : chain.links) {
    if (k.kind != LinkKind::kHinge) continue;
    const double a =
        std::clamp(twist_angle(local_rot_[k.bone], k.axis), k.min[k.axis], k.max[k.axis]);
    hinge_angle_[k.bone] = a;
    local_rot_[k.bone] = axis_rotation(k.axis, a);
  }
  for (int b : chain.path) update_world(b, out);
  for (const Link& k : chain.links)
    if (k.path_from < 0) update_world(k.bone, out);

  const double cos_limit = std::cos(limit);
  Vec3 effector = out.position[chain.target];
  bool done = (effector - goal).squaredNorm() < tol2;
  bool mirror_phase = true;
  for (int it = 0; it < iterations && !done; ++it) {
    const bool mirror = mirror_phase && it < iterations / 2;
    const Vec3 effector_before = effector;
    bool moved = false;
    for (const Link& k : chain.links) {
      if (k.kind == LinkKind::kFixed) continue;
      const Vec3 p = out.position[k.bone];
      const Vec3 ve = effector - p, vg = goal - p;  // unnormalised: only directions matter
      const Quat parent_rot = k.parent >= 0 ? out.rotation[k.parent] : Quat::Identity();
      Quat& q = local_rot_[k.bone];
      if (k.kind == LinkKind::kHinge) {
        // The best turn about the hinge: the angle between the two directions projected onto
        // the plane normal to the hinge axis (world axis = parent rotation x local axis).
        const Vec3 a = axis_column(parent_rot, k.axis);
        const Vec3 pe = ve - ve.dot(a) * a, pg = vg - vg.dot(a) * a;
        if (pe.squaredNorm() < 1e-24 || pg.squaredNorm() < 1e-24) continue;
        const double theta = std::clamp(std::atan2(a.dot(pe.cross(pg)), pe.dot(pg)), -limit, limit);
        const double current = hinge_angle_[k.bone];
        const double next = limit_angle(current + theta, k.min[k.axis], k.max[k.axis], mirror);
        if (std::abs(next - current) < 1e-14) continue;
        hinge_angle_[k.bone] = next;
        q = axis_rotation(k.axis, next);
      } else {
        // The shortest turn taking the effector direction onto the goal direction, at most
        // `limit`: within it, the quaternion (|e||g| + e.g, e x g) normalised (no trigonometry).
        const Vec3 axis = ve.cross(vg);
        const double c = ve.dot(vg);
        const double nn = std::sqrt(ve.squaredNorm() * vg.squaredNorm());
        if (!(nn > 1e-18) || axis.squaredNorm() < 1e-24 * nn * nn) continue;  // aligned / opposite
        Quat step;
        if (c >= cos_limit * nn) {
          step = Quat(nn + c, axis.x(), axis.y(), axis.z());
        } else {
          step = Quat(Eigen::AngleAxisd(limit, axis.normalized()));
        }
        // A world-space turn applied on the left of the local rotation, in the parent's axes.
        step.vec() = rotate(parent_rot.conjugate(), step.vec());
        Quat r = (step.normalized() * q).normalized();
        if (k.kind == LinkKind::kEuler) r = clamp_euler(r, k.euler_order, k.min, k.max, mirror);
        q = r;
      }
      moved = true;
      update_from(k);
      effector = out.position[chain.target];
      if ((effector - goal).squaredNorm() < tol2) {
        done = true;
        break;
      }
    }
    // Nothing turned, or a fixed point (an out-of-reach goal with the leg straight): further
    // iterations would change nothing, so stop. While mirroring, a fixed point can be the knee
    // bouncing off its limit; then carry on clamping instead.
    if (!moved || (effector - effector_before).squaredNorm() < kIkStall * kIkStall) {
      if (mirror)
        mirror_phase = false;
      else
        done = true;
    }
  }

  for (const Link& k : chain.links) {
    ik_delta_[k.bone] = local_rot_[k.bone] * base_rot_[k.bone].conjugate();
    has_delta_[k.bone] = 1;
  }
  for (int b : chain.refresh) update_world(b, out);
}

// ---- Bézier ----------------------------------------------------------------------------------

double bezier_weight(const formats::Bezier& curve, double s) {
  if (!(s > 0)) return 0;  // also NaN
  if (s >= 1) return 1;
  if (curve.x1 == curve.y1 && curve.x2 == curve.y2) return s;  // a straight line
  const double x1 = curve.x1 / 127.0, y1 = curve.y1 / 127.0;
  const double x2 = curve.x2 / 127.0, y2 = curve.y2 / 127.0;
  // B(u) = 3(1-u)^2 u P1 + 3(1-u) u^2 P2 + u^3 (P0 = 0, P3 = 1).
  auto bez = [](double u, double a, double b) {
    const double v = 1 - u;
    return 3 * v * v * u * a + 3 * v * u * u * b + u * u * u;
  };
  auto dbez = [](double u, double a, double b) {
    const double v = 1 - u;
    return 3 * v * v * a + 6 * v * u * (b - a) + 3 * u * u * (1 - b);
  };
  double lo = 0, hi = 1, u = s;
  for (int i = 0; i < 40; ++i) {
    const double f = bez(u, x1, x2) - s;
    if (std::abs(f) < 1e-7) break;
    // x(u) is non-decreasing (control x in [0, 1]): keep a bracket around the root.
    if (f < 0)
      lo = u;
    else
      hi = u;
    const double d = dbez(u, x1, x2);
    const double newton = d > 1e-12 ? u - f / d : -1;
    u = newton > lo && newton < hi ? newton : 0.5 * (lo + hi);
  }
  return bez(u, y1, y2);
}

// ---- VmdPlayer -------------------------------------------------------------------------------

namespace {

std::string raw_name(formats::text::Bytes field) {
  const auto bytes = formats::text::until_nul(field);
  return std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

template <class K>
void sort_unique_keep_last(std::vector<K>& keys) {
  // Stable: of keys on one frame the last in file order ends up last in its run.
  std::stable_sort(keys.begin(), keys.end(),
                   [](const K& a, const K& b) { return a.frame < b.frame; });
  std::size_t out = 0;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (out > 0 && keys[out - 1].frame == keys[i].frame)
      keys[out - 1] = keys[i];
    else
      keys[out++] = keys[i];
  }
  keys.resize(out);
}

}  // namespace

VmdPlayer::VmdPlayer(const formats::VmdMotion& motion, const MmdSkeleton& skeleton)
    : VmdPlayer(skeleton) {
  add_keys(motion.bones);
  finish(motion.show_ik);
}

VmdPlayer::VmdPlayer(const MmdSkeleton& skeleton) {
  const auto& bones = skeleton.bones;
  bones_ = bones.size();
  tracks_.resize(bones_);
  ik_keys_.resize(bones_);
  // Bones by their CP932 name cut to 15 bytes (VMD bone keys) and 20 bytes (show/IK keys).
  for (std::size_t i = 0; i < bones_; ++i) {
    const std::string& cp = bones[i].name_cp932;
    by15_[std::string(formats::text::truncate_raw(cp, 15))].push_back(static_cast<int>(i));
    if (bones[i].ik)
      by20_[std::string(formats::text::truncate_raw(cp, 20))].push_back(static_cast<int>(i));
  }
}

void VmdPlayer::add_keys(std::span<const formats::BoneKey> keys) {
  // Each key's bone first (-1: none), so every track grows once by what it gets: a 5-minute
  // dance's dense VMD holds 228,000 keys of 80 bytes here, and growing by doubling left up to
  // as much again unused.
  std::vector<int> bone_of(keys.size(), -1);
  std::vector<std::size_t> count(bones_, 0);
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const formats::BoneKey& key = keys[i];
    last_frame_ = std::max(last_frame_, key.frame);
    const std::string name = raw_name(key.name);
    const auto it = by15_.find(name);
    if (it == by15_.end()) {
      if (seen_unmatched_.insert(name).second)
        unmatched_.push_back(formats::text::cp932_to_utf8(
            formats::text::Bytes(reinterpret_cast<const std::uint8_t*>(name.data()), name.size())));
      continue;
    }
    if (it->second.size() > 1 && seen_ambiguous_.insert(name).second)
      ambiguous_.push_back(formats::text::cp932_to_utf8(
          formats::text::Bytes(reinterpret_cast<const std::uint8_t*>(name.data()), name.size())));
    bone_of[i] = it->second.front();
    ++count[bone_of[i]];
  }
  for (std::size_t b = 0; b < bones_; ++b)
    if (count[b] > 0) tracks_[b].reserve(tracks_[b].size() + count[b]);
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (bone_of[i] < 0) continue;
    const formats::BoneKey& key = keys[i];
    Key k;
    k.frame = key.frame;
    k.translation = Vec3(key.position[0], key.position[1], key.position[2]);
    if (!k.translation.allFinite()) k.translation = Vec3::Zero();
    k.rotation =
        sanitized(Quat(key.rotation[3], key.rotation[0], key.rotation[1], key.rotation[2]));
    for (int c = 0; c < 4; ++c)
      k.curve[c] = key.interpolation.curve(static_cast<formats::BoneChannel>(c));
    tracks_[bone_of[i]].push_back(k);
  }
}

void VmdPlayer::finish(const std::vector<formats::ShowIkKey>& show_ik) {
  for (auto& t : tracks_) sort_unique_keep_last(t);
  for (const formats::ShowIkKey& key : show_ik) {
    last_frame_ = std::max(last_frame_, key.frame);
    for (const formats::IkState& state : key.ik) {
      const auto it = by20_.find(raw_name(state.name));
      if (it == by20_.end()) continue;
      for (int b : it->second) ik_keys_[b].push_back(IkKey{key.frame, state.enabled});
    }
  }
  for (auto& k : ik_keys_) sort_unique_keep_last(k);
  by15_.clear();
  by20_.clear();
  seen_unmatched_.clear();
  seen_ambiguous_.clear();
}

std::size_t VmdPlayer::keyed_bone_count() const {
  return static_cast<std::size_t>(
      std::count_if(tracks_.begin(), tracks_.end(), [](const auto& t) { return !t.empty(); }));
}

void VmdPlayer::sample(double frame, std::vector<BonePose>& local,
                       std::vector<std::uint8_t>& ik_enabled) const {
  if (!std::isfinite(frame)) frame = 0;
  local.resize(bones_);
  ik_enabled.assign(bones_, 1);
  for (std::size_t b = 0; b < bones_; ++b) {
    const std::vector<Key>& keys = tracks_[b];
    BonePose& pose = local[b];
    if (keys.empty()) {
      pose = BonePose{};
      continue;
    }
    if (frame <= keys.front().frame) {
      pose.translation = keys.front().translation;
      pose.rotation = keys.front().rotation;
      continue;
    }
    if (frame >= keys.back().frame) {
      pose.translation = keys.back().translation;
      pose.rotation = keys.back().rotation;
      continue;
    }
    const auto next = std::upper_bound(keys.begin(), keys.end(), frame,
                                       [](double f, const Key& k) { return f < k.frame; });
    const Key& k1 = *next;
    const Key& k0 = *(next - 1);
    const double s = (frame - k0.frame) / (k1.frame - k0.frame);
    for (int c = 0; c < 3; ++c) {
      const double w = bezier_weight(k1.curve[c], s);
      pose.translation[c] = k0.translation[c] + w * (k1.translation[c] - k0.translation[c]);
    }
    pose.rotation = k0.rotation.slerp(bezier_weight(k1.curve[3], s), k1.rotation);
  }
  for (std::size_t b = 0; b < bones_; ++b) {
    const std::vector<IkKey>& keys = ik_keys_[b];
    if (keys.empty() || frame < keys.front().frame) continue;
    const auto next = std::upper_bound(keys.begin(), keys.end(), frame,
                                       [](double f, const IkKey& k) { return f < k.frame; });
    ik_enabled[b] = (next - 1)->enabled;
  }
}

}  // namespace odoru::retarget
