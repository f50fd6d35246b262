// The shell error measure. See shell_error.h.
#include "retarget/shell_error.h"

#include <cmath>
#include <cstring>

namespace odoru::retarget {
namespace detail {

struct ShellMeter::Scratch {
  explicit Scratch(const MmdSkeleton& model) : eval(model) {}
  MmdEvaluator eval;
  std::vector<BonePose> local;
  std::vector<std::uint8_t> ik;
  WorldPose pose;
  WorldPose ref;  // the reference's pose at the frame measured
  std::vector<std::uint8_t> broke;
};

namespace {

// q v q* for a unit quaternion, written as MmdEvaluator's (mmd_eval.cc) so a rigid bone's
// position comes out the same, bit for bit.
inline Vec3 rotate(const Quat& q, const Vec3& v) {
  const Vec3 u = q.vec();
  const Vec3 t = 2.0 * u.cross(v);
  return v + q.w() * t + u.cross(t);
}

// A rigid bone's pose from its parent's, as MmdEvaluator::update_world computes it with an
// identity rotation and no translation.
inline void rigid_pose(const Quat& parent_rot, const Vec3& parent_pos, const Vec3& offset,
                       Quat& rot, Vec3& pos) {
  rot = parent_rot * Quat::Identity();
  pos = parent_pos + rotate(parent_rot, offset + Vec3::Zero());
}

bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(a.data(), b.data(), sizeof(double) * 3) == 0; }
bool same_bits(const Quat& a, const Quat& b) {
  return std::memcmp(a.coeffs().data(), b.coeffs().data(), sizeof(double) * 4) == 0;
}

}  // namespace

template <class Fn>
void ShellMeter::for_frames(const std::vector<std::uint8_t>* which, Fn&& fn) const {
  std::vector<std::size_t> todo;
  for (std::size_t f = 0; f < frames_; ++f)
    if (!which || (*which)[f]) todo.push_back(f);
  const std::size_t workers = scratch_.size();
  const std::size_t block = std::max<std::size_t>(16, (todo.size() + workers - 1) / workers);
  parallel_for((todo.size() + block - 1) / block, workers, [&](std::size_t i, std::size_t w) {
    for (std::size_t k = i * block; k < std::min(todo.size(), (i + 1) * block); ++k)
      fn(todo[k], *scratch_[w]);
  });
}

ShellMeter::ShellMeter(const MmdSkeleton& model, const formats::VmdMotion& reference,
                       std::size_t frames, std::size_t workers)
    : ShellMeter(model, VmdPlayer(reference, model), frames, workers) {}

ShellMeter::ShellMeter(const MmdSkeleton& model, const VmdPlayer& player, std::size_t frames,
                       std::size_t workers)
    : model_(model), frames_(frames), bones_(model.bones.size()) {
  dist_.resize(bones_);
  parent_.resize(bones_);
  for (std::size_t b = 0; b < bones_; ++b) {
    dist_[b] = shell_distance(model, static_cast<int>(b));
    parent_[b] = model.bones[b].parent;
  }
  for (std::size_t w = 0; w < std::max<std::size_t>(1, workers); ++w)
    scratch_.push_back(std::make_unique<Scratch>(model));
  // The candidates for rigid: what the evaluator leaves at identity and rest offset.
  const int n = static_cast<int>(bones_);
  std::vector<std::uint8_t> in_ik(bones_, 0);
  for (const MmdBone& bone : model.bones) {
    if (!bone.ik) continue;
    if (bone.ik->target >= 0 && bone.ik->target < n) in_ik[bone.ik->target] = 1;
    for (const IkLink& l : bone.ik->links)
      if (l.bone >= 0 && l.bone < n) in_ik[l.bone] = 1;
  }
  std::vector<int> depth(bones_, 0);
  for (int b = 0; b < n; ++b)
    for (int p = model.bones[b].parent; p >= 0 && p < n && depth[b] <= n; p = model.bones[p].parent)
      ++depth[b];
  offset_.assign(bones_, Vec3::Zero());
  std::vector<std::uint8_t> broke(bones_, 0);
  for (;;) {
    rigid_.clear();
    for (int b = 0; b < n; ++b) {
      const MmdBone& bone = model.bones[b];
      const int p = bone.parent;
      if (p < 0 || p >= n || depth[b] > n || broke[b] || player.has_keys(b) || bone.ik ||
          in_ik[b] || bone.fixed_axis || bone.inherit_rotation || bone.inherit_translation)
        continue;
      rigid_.push_back(b);
      offset_[b] = Vec3(bone.position - model.bones[p].position);
    }
    std::stable_sort(rigid_.begin(), rigid_.end(), [&](int a, int b) { return depth[a] < depth[b]; });
    if (play_reference(player, broke)) break;  // else again, storing the bones that broke it
  }
}

bool ShellMeter::play_reference(const VmdPlayer& player, std::vector<std::uint8_t>& broke) {
  column_.assign(bones_, -1);
  std::vector<std::uint8_t> is_rigid(bones_, 0);
  for (int b : rigid_) is_rigid[b] = 1;
  stored_ = 0;
  for (std::size_t b = 0; b < bones_; ++b)
    if (!is_rigid[b]) column_[b] = static_cast<int>(stored_++);
  ref_pos_.assign(frames_ * stored_, Vec3::Zero());
  ref_rot_.assign(frames_ * stored_, Quat::Identity());
  for (auto& s : scratch_) s->broke.assign(bones_, 0);
  for_frames(nullptr, [&](std::size_t f, Scratch& s) {
    player.sample(static_cast<double>(f), s.local, s.ik);
    s.eval.evaluate(s.local, s.ik, s.pose);
    for (std::size_t b = 0; b < bones_; ++b) {
      if (column_[b] < 0) continue;
      ref_pos_[f * stored_ + column_[b]] = s.pose.position[b];
      ref_rot_[f * stored_ + column_[b]] = s.pose.rotation[b];
    }
    for (int b : rigid_) {
      const int p = parent_[b];
      Quat rot;
      Vec3 pos;
      rigid_pose(s.pose.rotation[p], s.pose.position[p], offset_[b], rot, pos);
      if (!same_bits(rot, s.pose.rotation[b]) || !same_bits(pos, s.pose.position[b])) s.broke[b] = 1;
    }
  });
  bool ok = true;
  for (const auto& s : scratch_)
    for (std::size_t b = 0; b < bones_; ++b)
      if (s->broke[b]) {
        broke[b] = 1;
        ok = false;
      }
  return ok;
}

void ShellMeter::reference_pose(std::size_t frame, WorldPose& out) const {
  out.position.resize(bones_);
  out.rotation.resize(bones_);
  const Vec3* pos = ref_pos_.data() + frame * stored_;
  const Quat* rot = ref_rot_.data() + frame * stored_;
  for (std::size_t b = 0; b < bones_; ++b) {
    if (column_[b] < 0) continue;
    out.position[b] = pos[column_[b]];
    out.rotation[b] = rot[column_[b]];
  }
  for (int b : rigid_) {
    const int p = parent_[b];
    rigid_pose(out.rotation[p], out.position[p], offset_[b], out.rotation[b], out.position[b]);
  }
}

std::vector<int> ShellMeter::pose_plan(const std::vector<int>& wanted) const {
  std::vector<std::uint8_t> need(bones_, 0);
  for (int b : wanted) {
    if (b < 0 || b >= static_cast<int>(bones_)) continue;
    need[b] = 1;
    // A rigid bone is rebuilt from its parent (a rigid bone's parent is a bone of the model).
    for (int j = b; column_[j] < 0; j = parent_[j]) need[parent_[j]] = 1;
  }
  std::vector<int> plan;
  for (std::size_t b = 0; b < bones_; ++b)
    if (need[b] && column_[b] >= 0) plan.push_back(static_cast<int>(b));
  for (int b : rigid_)
    if (need[b]) plan.push_back(b);
  return plan;
}

void ShellMeter::reference_bones(std::size_t frame, const std::vector<int>& plan,
                                 WorldPose& out) const {
  if (out.position.size() < bones_) out.position.resize(bones_);
  if (out.rotation.size() < bones_) out.rotation.resize(bones_);
  const Vec3* pos = ref_pos_.data() + frame * stored_;
  const Quat* rot = ref_rot_.data() + frame * stored_;
  for (int b : plan) {
    if (const int c = column_[b]; c >= 0) {
      out.position[b] = pos[c];
      out.rotation[b] = rot[c];
    } else {
      const int p = parent_[b];
      rigid_pose(out.rotation[p], out.position[p], offset_[b], out.rotation[b], out.position[b]);
    }
  }
}

ShellMeter::~ShellMeter() = default;

void ShellMeter::measure(const formats::VmdMotion& candidate,
                         const std::vector<std::uint8_t>* which,
                         std::vector<float>& errors) const {
  measure(VmdPlayer(candidate, model_), which, errors);
}

void ShellMeter::measure(const VmdPlayer& player, const std::vector<std::uint8_t>* which,
                         std::vector<float>& errors) const {
  errors.resize(frames_ * bones_, 0.0f);
  for_frames(which, [&](std::size_t f, Scratch& s) {
    player.sample(static_cast<double>(f), s.local, s.ik);
    s.eval.evaluate(s.local, s.ik, s.pose);
    reference_pose(f, s.ref);
    for (std::size_t b = 0; b < bones_; ++b) {
      const std::size_t i = f * bones_ + b;
      const Vec3 dp = s.ref.position[b] - s.pose.position[b];
      double worst = 0;
      for (int k = 0; k < 3; ++k) {
        // The points at +d and -d along axis k: |dp + c| and |dp - c|.
        const Vec3 c =
            dist_[b] * (axis_column(s.ref.rotation[b], k) - axis_column(s.pose.rotation[b], k));
        worst = std::max(worst, dp.squaredNorm() + c.squaredNorm() + 2 * std::abs(dp.dot(c)));
      }
      errors[i] = static_cast<float>(std::sqrt(worst));
    }
  });
}

// The value at rank k (0-based, ascending) of `values`, as nth_element on a copy gives it, without
// the copy (4 MB for the 5-minute dance): the errors are non-negative floats, whose bit patterns
// sort as their values do, so two counting passes over the high and the low 16 bits find it.
// Anything else (a negative or NaN value) takes the copy.
float ShellMeter::kth_smallest(const std::vector<float>& values, std::size_t k) const {
  std::vector<std::uint32_t>& count = counts_;
  count.assign(std::size_t{1} << 16, 0);
  bool plain = true;
  for (float v : values) {
    std::uint32_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    plain = plain && (bits >> 31) == 0 && !std::isnan(v);
    ++count[bits >> 16];
  }
  if (!plain) {
    std::vector<float> all(values.begin(), values.end());
    std::nth_element(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end());
    return all[k];
  }
  std::uint32_t high = 0;
  std::size_t below = 0;
  while (below + count[high] <= k) below += count[high++];
  std::fill(count.begin(), count.end(), 0);
  for (float v : values) {
    std::uint32_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    if ((bits >> 16) == high) ++count[bits & 0xFFFF];
  }
  std::uint32_t low = 0;
  while (below + count[low] <= k) below += count[low++];
  const std::uint32_t bits = (high << 16) | low;
  float v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

ShellError ShellMeter::summarize(const std::vector<float>& errors) const {
  ShellError out;
  out.samples = errors.size();
  for (std::size_t i = 0; i < errors.size(); ++i) {
    if (errors[i] > out.max_error) {
      out.max_error = errors[i];
      out.worst_bone = static_cast<int>(i % bones_);
      out.worst_frame = static_cast<std::uint32_t>(i / bones_);
    }
  }
  if (!errors.empty()) {
    const std::size_t k =
        static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(errors.size() - 1)));
    out.p99_error = kth_smallest(errors, k);
  }
  if (out.worst_bone >= 0) out.worst_bone_name = model_.bones[out.worst_bone].name;
  return out;
}

}  // namespace detail

double shell_distance(const MmdSkeleton& model, int bone) {
  if (bone < 0 || bone >= static_cast<int>(model.bones.size())) return 1.0;
  const double length = (model.tail_position(bone) - model.bones[bone].position).norm();
  return std::isfinite(length) ? std::max(1.0, length) : 1.0;
}

ShellError measure_shell_error(const MmdSkeleton& model, const formats::VmdMotion& reference,
                               const formats::VmdMotion& candidate, std::size_t frames) {
  const detail::ShellMeter meter(model, reference, frames, detail::worker_count());
  std::vector<float> errors;
  meter.measure(candidate, nullptr, errors);
  return meter.summarize(errors);
}

}  // namespace odoru::retarget
