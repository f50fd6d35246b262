// The shell error measure. See shell_error.h.
#include "retarget/shell_error.h"

#include <cmath>

namespace odoru::retarget {
namespace detail {

struct ShellMeter::Scratch {
  explicit Scratch(const MmdSkeleton& model) : eval(model) {}
  MmdEvaluator eval;
  std::vector<BonePose> local;
  std::vector<std::uint8_t> ik;
  WorldPose pose;
};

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
    : model_(model), frames_(frames), bones_(model.bones.size()) {
  dist_.resize(bones_);
  for (std::size_t b = 0; b < bones_; ++b) dist_[b] = shell_distance(model, static_cast<int>(b));
  for (std::size_t w = 0; w < std::max<std::size_t>(1, workers); ++w)
    scratch_.push_back(std::make_unique<Scratch>(model));
  ref_pos_.resize(frames_ * bones_);
  ref_rot_.resize(frames_ * bones_);
  const VmdPlayer player(reference, model);
  for_frames(nullptr, [&](std::size_t f, Scratch& s) {
    player.sample(static_cast<double>(f), s.local, s.ik);
    s.eval.evaluate(s.local, s.ik, s.pose);
    std::copy(s.pose.position.begin(), s.pose.position.end(), ref_pos_.begin() + f * bones_);
    std::copy(s.pose.rotation.begin(), s.pose.rotation.end(), ref_rot_.begin() + f * bones_);
  });
}

ShellMeter::~ShellMeter() = default;

void ShellMeter::measure(const formats::VmdMotion& candidate,
                         const std::vector<std::uint8_t>* which,
                         std::vector<float>& errors) const {
  errors.resize(frames_ * bones_, 0.0f);
  const VmdPlayer player(candidate, model_);
  for_frames(which, [&](std::size_t f, Scratch& s) {
    player.sample(static_cast<double>(f), s.local, s.ik);
    s.eval.evaluate(s.local, s.ik, s.pose);
    for (std::size_t b = 0; b < bones_; ++b) {
      const std::size_t i = f * bones_ + b;
      const Vec3 dp = ref_pos_[i] - s.pose.position[b];
      double worst = 0;
      for (int k = 0; k < 3; ++k) {
        // The points at +d and -d along axis k: |dp + c| and |dp - c|.
        const Vec3 c =
            dist_[b] * (axis_column(ref_rot_[i], k) - axis_column(s.pose.rotation[b], k));
        worst = std::max(worst, dp.squaredNorm() + c.squaredNorm() + 2 * std::abs(dp.dot(c)));
      }
      errors[i] = static_cast<float>(std::sqrt(worst));
    }
  });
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
    std::vector<float>& all = sorted_;  // kept between calls: no fresh pages each pass
    all.assign(errors.begin(), errors.end());
    const std::size_t k =
        static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(all.size() - 1)));
    std::nth_element(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end());
    out.p99_error = all[k];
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
