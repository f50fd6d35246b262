// Key reduction on the beat grid. See key_reduction.h for the rules; the error measure is in
// shell_error.cc.
#include "retarget/key_reduction.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>

#include "formats/text.h"
#include "retarget/bezier_fit.h"
#include "retarget/mmd_eval.h"
#include "retarget/shell_error.h"

namespace odoru::retarget {
namespace {

using detail::parallel_for;
using detail::ShellMeter;
using detail::worker_count;

constexpr double kInf = std::numeric_limits<double>::infinity();
// Each bone's first budget, as a fraction of the tolerance: a hand's error is the sum of about
// eight bones' (センター .. 手首), which seldom peak together; the measure corrects the rest.
constexpr double kFirstBudget = 0.8;
// Budget multiplier of IK links at the start (see reduce_keys).
constexpr double kLinkRelax = 10.0;
// Rounds whose budget cuts are by the factor alone; later ones cut below the bone's own error
// there, so its span must split (the rounds then end quickly).
constexpr int kSoftPasses = 3;
// The 99th percentile of the errors is held within this share of the tolerance: 0.03 units at
// the default 0.035, what the key-reduction issue asks (a few errors may reach the tolerance,
// most must stay clearly under it).
constexpr double kP99Share = 0.03 / 0.035;
// Reduce-then-measure rounds at most (the later ones play only the frames that changed).
constexpr int kMaxPasses = 16;
// A coarse fit this many times over budget is not refined (it would not get under).
constexpr double kRefineRatio = 1.15;
// A channel whose straight line errs by less than this (units, 0.08 mm) keeps it in the final
// curves: nothing to gain.
constexpr double kRefineAbove = 1e-3;
// Key values fitted by least squares (optimize) rather than taken from the dense frame.
constexpr bool kOptimizeKeys = true;
// Spans of bones whose key values are fitted are judged against this multiple of the budget:
// the fit roughly halves the error of a span on a curved path, and the measurement catches
// what it does not.
constexpr double kDecideSlack = 2.0;
// A channel whose straight line errs by less than this share of the budget is not fitted
// when the span is judged (its final curve is).
constexpr double kMinorShare = 0.1;
// Spans with more interior frames than this are fitted on a resampling to this many.
constexpr std::size_t kMaxFitSamples = 48;
// A bone that moves a bone over tolerance has its budget cut only when its own bookkeeping
// error there is at least this fraction of the largest such contribution among the bones that
// can still change there (not a held key): 1 blames the largest alone (ties all). Blaming every
// bone within half of it (0.5, before compensation) cut budgets that were not the cause: on
// Perfume A onto sample_model at 128 BPM, `odoru convert --bpm 128`: 8081 keys against 7593.
constexpr double kBlameShare = 1.0;
// After this many rounds the blame widens to every bone within kLateBlameShare of the largest,
// so the last rounds converge: blaming one bone at a time through round 7 left Perfume A onto
// sample_model over the tolerance after 12 rounds at 0.03 (max 0.0306) and at 0.15 (0.2517,
// odoru_reduction_limits); widening after round 5 meets every tolerance of the sweep.
constexpr int kTopBlamePasses = 5;
constexpr double kLateBlameShare = 0.5;
// Channels whose change over a span is below this (units, or radians for the arc) count as still.
constexpr double kStill = 1e-9;

bool valid_grid(const std::optional<BeatGrid>& g) { return g && g->valid(); }

// ---- influence: which bones a bone moves -------------------------------------------------------

// For every bone b, the bones whose pose depends on b's keys: b's descendants; for an IK bone
// among them, its chain's links and target and their descendants; for a bone among them that
// others inherit (付与) from, those bones and what they move.
std::vector<std::vector<int>> influence(const MmdSkeleton& s) {
  const std::size_t n = s.bones.size();
  std::vector<std::vector<int>> next(n);  // direct "moves" edges
  for (std::size_t j = 0; j < n; ++j) {
    const MmdBone& b = s.bones[j];
    if (b.parent >= 0 && b.parent < static_cast<int>(n))
      next[b.parent].push_back(static_cast<int>(j));
    if ((b.inherit_rotation || b.inherit_translation) && b.inherit_parent >= 0 &&
        b.inherit_parent < static_cast<int>(n) && b.inherit_parent != static_cast<int>(j))
      next[b.inherit_parent].push_back(static_cast<int>(j));
    if (b.ik) {
      if (b.ik->target >= 0 && b.ik->target < static_cast<int>(n)) next[j].push_back(b.ik->target);
      for (const IkLink& l : b.ik->links)
        if (l.bone >= 0 && l.bone < static_cast<int>(n)) next[j].push_back(l.bone);
    }
  }
  std::vector<std::vector<int>> out(n);
  std::vector<std::uint8_t> seen(n);
  std::vector<int> stack;
  for (std::size_t b = 0; b < n; ++b) {
    std::fill(seen.begin(), seen.end(), 0);
    stack.assign(1, static_cast<int>(b));
    seen[b] = 1;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      out[b].push_back(v);
      for (int w : next[v]) {
        if (!seen[w]) {
          seen[w] = 1;
          stack.push_back(w);
        }
      }
    }
  }
  return out;
}

// ---- one bone's reduction ----------------------------------------------------------------------

struct Track {
  int bone = -1;
  std::size_t frames = 0;
  // X, Y, Z per frame: the dense VMD's floats, read as doubles (every use is in double; 12 bytes
  // a frame less than doubles, 2.7 MB of the 5-minute dance)
  std::array<std::vector<float>, 3> pos;
  std::vector<Quat> rot;                   // per frame, signs continuous
  // Key values (valid on key frames): the dense values at first, then moved by optimize().
  std::array<std::vector<double>, 3> kpos;
  std::vector<Quat> krot;
  // What the bone moves, as points in its parent's axes relative to the bone at each frame's
  // dense pose (PointCache places them): `points` of them, and every other shell point it
  // moves lies within `cover` units of one of them (at rest).
  int points = 0;
  double cover = 0;
  std::vector<std::pair<int, int>> chosen;  // (bone, shell point 0..5) of each representative
  std::vector<int> chosen_pivot;            // and its pivot (displaced()), -1 none
  std::vector<int> plan;                    // the bones they are placed from (ShellMeter::pose_plan)
  double shell = 1;                         // its own shell distance (lower bounds)
  double relax = 1;                         // budget multiplier (IK links, see reduce_keys)
  std::array<bool, 4> moves{};              // X, Y, Z, R vary at all
  std::vector<double> scale;                // per frame: budget multiplier (empty: all 1, uncut)
  std::vector<std::uint8_t> mandatory;      // per frame
  std::vector<std::uint8_t> pinned;         // per frame: a key that keeps the dense values
  bool optimize = true;                     // key values fitted (not for IK links under IK)
  std::vector<std::pair<std::uint32_t, std::uint32_t>> physics_off;  // frames [first, second)
  // Result.
  std::vector<std::uint8_t> is_key;                   // per frame
  std::vector<std::array<formats::Bezier, 4>> curve;  // per frame: curves of the span ending here
  std::vector<float> error;                           // per frame: bookkeeping error, units
};

// kFollowWeight: how far from a following child's origin its subtree's points are taken.
constexpr double kFollowWeight = 0.6;
// A point of a following child's subtree as the parent counts it: kFollowWeight of the way from
// the child's origin `o` to the point `p`.
inline Vec3 toward_child(const Vec3& p, const Vec3& o) { return o + kFollowWeight * (p - o); }

// The tracks' representative points at the frames a reducer works on, from the dense motion as
// played (ShellMeter::reference_bones, only the bones a track's points need): placed per track
// and frame range when a step of the reduction reads them, rather than held for every track at
// every frame (26 tracks x 8775 frames x up to 16 points, 43 MB of the 5-minute dance). One per
// reducer (worker); each frame keeps the points of the track placed last there, so the steps on
// one track reuse them. The points are the same, bit for bit, as placed from the whole pose.
class PointCache {
 public:
  PointCache(const MmdSkeleton& model, const ShellMeter& meter, std::size_t frames, int stride)
      : model_(model), meter_(meter), stride_(static_cast<std::size_t>(stride)),
        owner_(frames, -1), reps_(frames * stride_) {}

  // Track t's points at frames [from, to] (those not holding them already).
  void load(const Track& t, int from, int to) {
    if (t.points == 0) return;
    const int parent = model_.bones[t.bone].parent;
    for (int f = std::max(from, 0); f <= to; ++f) {
      if (owner_[f] == t.bone) continue;
      owner_[f] = t.bone;
      meter_.reference_bones(static_cast<std::size_t>(f), t.plan, pose_);
      const Vec3& origin = pose_.position[t.bone];
      const Quat to_parent = parent >= 0 ? pose_.rotation[parent].conjugate() : Quat::Identity();
      Eigen::Vector3f* u = reps_.data() + static_cast<std::size_t>(f) * stride_;
      for (int j = 0; j < t.points; ++j) {
        const auto [point_bone, pt] = t.chosen[j];
        Vec3 p = meter_.shell_point(pose_, point_bone, pt);
        if (const int pv = t.chosen_pivot[j]; pv >= 0) p = toward_child(p, pose_.position[pv]);  // displaced()
        u[j] = (to_parent * (p - origin)).cast<float>();
      }
    }
  }
  // Track t's points at frame f (placed by load).
  const Eigen::Vector3f* at([[maybe_unused]] const Track& t, int f) const {
    assert(t.points == 0 || owner_[f] == t.bone);
    return reps_.data() + static_cast<std::size_t>(f) * stride_;
  }

 private:
  const MmdSkeleton& model_;
  const ShellMeter& meter_;
  std::size_t stride_;            // points per frame: the most any track has
  std::vector<int> owner_;        // per frame: the bone whose points are there, -1 none
  std::vector<Eigen::Vector3f> reps_;  // frames x stride_
  WorldPose pose_;                // the plan's bones at the frame being placed
};

// The short arc from q0 to q1, as MMD's slerp plays a span: its unit axis (in q0's axes; x for
// no turn) and its angle (radians, 0..pi).
struct ShortArc {
  Vec3 axis = Vec3::UnitX();
  double angle = 0;
};
ShortArc short_arc(const Quat& q0, const Quat& q1) {
  Quat rel = q0.conjugate() * q1;
  if (rel.w() < 0) rel.coeffs() = -rel.coeffs();
  const double vn = rel.vec().norm();
  return {vn > 0 ? Vec3(rel.vec() / vn) : Vec3::UnitX(), 2 * std::atan2(vn, rel.w())};
}
// q0 turned by the share w of the arc (the rotation a span plays at weight w).
Quat along_arc(const Quat& q0, const Vec3& axis, double angle, double w) {
  const double h = 0.5 * w * angle;
  return q0 *
         Quat(std::cos(h), std::sin(h) * axis.x(), std::sin(h) * axis.y(), std::sin(h) * axis.z());
}

// Whether a track's rotations (signs continuous) turn at all.
bool rotates(const std::vector<Quat>& rot) {
  for (std::size_t f = 1; f < rot.size(); ++f)
    if (std::abs(std::abs(rot[f].dot(rot[0])) - 1) > 1e-15) return true;
  return false;
}

enum class Effort { kDecide, kFinal };

struct SpanCheck {
  bool ok = false;
  double ratio = 0;  // worst error / budget over the interior
  std::array<formats::Bezier, 4> curves{formats::kLinearBezier, formats::kLinearBezier,
                                        formats::kLinearBezier, formats::kLinearBezier};
};

class Reducer {
 public:
  // `lattices`: the fitter's tables, shared between the workers' reducers (outlives this).
  Reducer(std::vector<int> levels, double tolerance, PointCache points, BezierLattices& lattices)
      : levels_(std::move(levels)), tolerance_(tolerance), points_(std::move(points)),
        fitter_(lattices) {
    for (int f = 0; f < static_cast<int>(levels_.size()); ++f) {
      if (levels_[f] >= 0 && levels_[f] <= 2) quarter_.push_back(f);
      if (levels_[f] >= 0 && levels_[f] <= 3) eighth_.push_back(f);
    }
  }

  // The whole track: keys on the mandatory frames, then each stretch between them.
  void reduce(Track& t) {
    const int n = static_cast<int>(t.frames);
    t.is_key.assign(t.frames, 0);
    t.curve.assign(t.frames, {formats::kLinearBezier, formats::kLinearBezier,
                              formats::kLinearBezier, formats::kLinearBezier});
    t.error.assign(t.frames, 0.0f);
    if (n == 0) return;
    points_.load(t, 0, n - 1);
    for (int c = 0; c < 3; ++c) t.kpos[c].assign(t.pos[c].begin(), t.pos[c].end());
    t.krot = t.rot;
    t.pinned.assign(t.frames, 0);
    int last = -1;
    for (int f = 0; f < n; ++f) {
      if (!t.mandatory[f]) continue;
      t.is_key[f] = 1;
      if (last >= 0) fill(t, last, f, /*errors=*/false);  // optimize below stores them
      last = f;
    }
    if (last >= 0) optimize(t, 0, last);
  }

  // A key that errs too much where the model is measured keeps the dense values from now on.
  void pin_key(Track& t, int k) {
    t.pinned[k] = 1;
    for (int c = 0; c < 3; ++c) t.kpos[c][k] = t.pos[c][k];
    t.krot[k] = t.rot[k];
    int a = k, b = k;
    while (a > 0 && (a == k || !t.is_key[a])) --a;
    while (b + 1 < static_cast<int>(t.frames) && (b == k || !t.is_key[b])) ++b;
    points_.load(t, a, b);
    optimize(t, a, b);
  }

  // The targets changed on frames [r0, r1] (compensation: the parent's keys changed there): the
  // held keys there (mandatory, pinned) take the new target values, and the key values from the
  // key before r0 to the key after r1 are fitted again. The keys stay where they are: laying
  // them again costs 5 times as much (Perfume x9 onto hatsune_miku: 1.6 s against 0.27 s of
  // CPU) for 2.4 % fewer keys, and the measurement finds a span the change put over budget.
  // Returns that stretch, [a, b].
  std::pair<int, int> refit_range(Track& t, int r0, int r1) {
    const int n = static_cast<int>(t.frames);
    int a = r0 > 0 ? r0 - 1 : 0;
    while (a > 0 && !t.is_key[a]) --a;
    int b = r1 + 1 < n ? r1 + 1 : n - 1;
    while (b < n - 1 && !t.is_key[b]) ++b;
    for (int f = r0; f <= r1; ++f)
      if (t.is_key[f] && (t.mandatory[f] || t.pinned[f])) t.krot[f] = t.rot[f];
    points_.load(t, a, b);
    optimize(t, a, b);
    return {a, b};
  }

  // Re-reduces the span ending at key b (its budget changed): keys stay where they are outside;
  // the new keys inside get optimised values. True when the span's keys or curves changed.
  bool rereduce_span(Track& t, int b) {
    int a = b - 1;
    while (a > 0 && !t.is_key[a]) --a;
    points_.load(t, a, b);
    const std::array<formats::Bezier, 4> before = t.curve[b];
    fill(t, a, b, /*errors=*/false);  // optimize stores them, or the line below
    bool split = false;
    for (int f = a + 1; f < b; ++f) split = split || t.is_key[f];
    if (!split && t.curve[b] == before) {
      store_errors(t, a, b, /*prepared=*/true);  // one span: its final check prepared it last
      return false;
    }
    optimize(t, a, b);
    return true;
  }

 private:
  // Keys between keys a and end (exclusive), greedily: from each key the farthest next key whose
  // span meets the budget, looked for among the 1/4-beat grid frames first, then the 1/8-beat
  // ones, then any frame (a frame's neighbour always works: a span of one frame is exact).
  // Between a reach found on the grid and 70 % of it, a frame of a coarser level is taken
  // instead when its span works too (keys on the beat where it costs nothing). Each accepted
  // span gets its final (refined) curves, and its bookkeeping errors unless `errors` is false
  // (the caller stores them: optimize() over the stretch stores every span's again).
  void fill(Track& t, int a, int end, bool errors = true) {
    last_span_ = kFirstGuess;  // per stretch, so the answer does not depend on what ran before
    while (a < end) {
      lined_a_ = -1;  // (a checked span of an earlier stretch or round is not this one's)
      const int b = reach(t, a, end);
      t.is_key[b] = 1;
      t.error[b] = 0;  // a key plays its own values
      finish_span(t, a, b, errors);
      a = b;
    }
  }

  int reach(Track& t, int a, int end) {
    // The spans checked already from a, with their answers: each tier's candidates include the
    // coarser tiers' and `end`, which the finer tiers' searches check again (a fifth of the
    // checks of the 5-minute dance, which has no grid: every tier starts with (a, end)). A
    // check depends only on the track and the span, which do not change here.
    decided_.clear();
    auto decide = [&](int b) {
      for (const auto& [f, ok] : decided_)
        if (f == b) return ok;
      const bool ok = check(t, a, b, Effort::kDecide).ok;
      decided_.emplace_back(b, ok);
      return ok;
    };
    for (int tier = 0; tier < 3; ++tier) {
      // Candidates of this tier and coarser, ascending, inside (a, end], `end` last: a slice of
      // the tier's frame list (every frame for the last tier), then `end`.
      const std::vector<int>* list = tier == 0 ? &quarter_ : tier == 1 ? &eighth_ : nullptr;
      std::size_t first = 0, count = 0;
      if (list) {
        first = static_cast<std::size_t>(std::upper_bound(list->begin(), list->end(), a) -
                                         list->begin());
        const std::size_t last = static_cast<std::size_t>(
            std::lower_bound(list->begin(), list->end(), end) - list->begin());
        count = last - first;
      } else {
        count = static_cast<std::size_t>(end - a - 1);
      }
      auto at = [&](int i) {
        if (i == static_cast<int>(count)) return end;
        return list ? (*list)[first + static_cast<std::size_t>(i)] : a + 1 + i;
      };
      const int size = static_cast<int>(count) + 1;
      auto ok = [&](int i) { return decide(at(i)); };
      // Search from the candidate nearest the last span's length (spans of a bone are alike):
      // outwards exponentially, then by halves, for the last candidate that works.
      int guess = 0;
      while (guess + 1 < size && at(guess + 1) - a <= last_span_) ++guess;
      int good = -1, bad = size;
      if (ok(guess)) {
        good = guess;
        for (int i = guess + 1, step = 1; i < size; i += step, step *= 2) {
          if (ok(i)) {
            good = i;
          } else {
            bad = i;
            break;
          }
        }
      } else {
        bad = guess;
        for (int i = guess - 1, step = 1; i >= 0; i -= step, step *= 2) {
          if (ok(i)) {
            good = i;
            break;
          }
          bad = i;
        }
      }
      while (bad - good > 1) {
        const int mid = (good + bad) / 2;
        if (ok(mid))
          good = mid;
        else
          bad = mid;
      }
      if (good < 0) continue;
      const int far = at(good);
      last_span_ = far - a;
      if (tier == 0 && far != end) {
        // A coarser level near the reach.
        int pick = -1;
        const int from = a + static_cast<int>(std::ceil(0.7 * (far - a)));
        for (int f = far - 1; f >= from && f > a; --f) {
          const int l = levels_[f];
          if (l >= 0 && l < levels_[far] && (pick < 0 || l < levels_[pick])) pick = f;
        }
        if (pick >= 0 && decide(pick)) return pick;
      }
      return far;
    }
    last_span_ = 1;
    return a + 1;
  }

  // The final curves of the span (a, b) (refined, kept only while within budget: the fit
  // minimises the squared error, the budget is on the largest) and, with `errors`, its
  // bookkeeping errors.
  void finish_span(Track& t, int a, int b, bool errors) {
    // The span checked last in reach (73 % of them on perfume_x9): its channel data and its
    // straight line's errors stand.
    const SpanCheck c = check(t, a, b, Effort::kFinal, lined_a_ == a && lined_b_ == b);
    t.curve[b] = c.curves;
    // No vertical start (x1 = 0 with y1 > 0, a step such as a capture's T-pose frame 0 gets):
    // players that solve x(u) = s only to a tolerance (three.js: |x error| < 1e-5, run even at
    // the key) read a key's own frame several per cent of the span's change off with it; x1 = 1
    // bounds the start slope at 127 and that error at about 1e-3 of the change.
    for (formats::Bezier& curve : t.curve[b])
      if (curve.x1 == 0 && curve.y1 > 0) curve.x1 = 1;
    if (errors) store_errors(t, a, b, /*prepared=*/true);  // check prepared (a, b) last
  }

 public:
  // The bookkeeping budget (units) of a frame of the track.
  double budget(const Track& t, int f) const {
    const double scale = t.scale.empty() ? 1.0 : t.scale[f];
    return kFirstBudget * tolerance_ * t.relax * scale * (t.optimize ? kDecideSlack : 1.0);
  }

 private:
  // The channel data of the span (a, b): per channel its change and each interior frame's
  // progress (translation), the rotation's arc, progress and off-arc angles.
  void prepare(const Track& t, int a, int b) {
    a_ = a;
    const int n = b - a - 1;
    for (int c = 0; c < 3; ++c) {
      delta_[c] = t.kpos[c][b] - t.kpos[c][a];
      progress_[c].resize(n);
      const bool still = std::abs(delta_[c]) < kStill;
      for (int i = 0; i < n; ++i) {
        const double v = t.pos[c][a + 1 + i] - t.kpos[c][a];
        progress_[c][i] = still ? v : v / delta_[c];  // still: the raw offset (curve irrelevant)
      }
      still_[c] = still;
    }
    slerp_span(t.krot[a], t.krot[b], std::span<const Quat>(t.rot.data() + a + 1, n), rot_);
    still_[3] = rot_.arc < kStill;
    q0_ = t.krot[a];
    axis_ = short_arc(t.krot[a], t.krot[b]).axis;
  }

  // Translation error (units) of channel c at interior sample i with the weights w_[c][i].
  double channel_error(int c, int i) const {
    return still_[c] ? progress_[c][i] : delta_[c] * (w_[c][i] - progress_[c][i]);
  }

  // Rotation error (units) at interior sample i with the weights w_[3][i]: the farthest
  // displacement of what the bone moves. Played rotation q' = q0 exp(w arc axis / 2); the error
  // E = q' q^-1 acts in the parent's axes about the bone: a point u moves by 2 |E.vec x u|.
  double rotation_error(const Track& t, int i) const {
    const int f = a_ + 1 + i;
    const Quat played = still_[3] ? q0_ : along_arc(q0_, axis_, rot_.arc, w_[3][i]);
    const Vec3 e = (played * t.rot[f].conjugate()).vec();
    const Eigen::Vector3f* u = points_.at(t, f);
    double far = 0;
    for (int j = 0; j < t.points; ++j)
      far = std::max(far, e.cross(u[j].cast<double>()).squaredNorm());
    return 2 * (std::sqrt(far) + e.norm() * t.cover);
  }

  // Combined error (units) at interior sample i: translation plus rotation (the latter also
  // into *rotation when given; taken from `known` when given, the rotation_error of the same
  // weights).
  double combined(const Track& t, int i, double* rotation = nullptr,
                  const double* known = nullptr) const {
    double sq = 0;
    for (int c = 0; c < 3; ++c) sq += channel_error(c, i) * channel_error(c, i);
    const double r = known ? *known : rotation_error(t, i);
    if (rotation) *rotation = r;
    return std::sqrt(sq) + r;
  }

  // Lower bound (units) on the worst error any curves could reach on the span: monotone curves
  // cannot follow a channel that turns back, and no curve leaves the rotation's arc; rotations
  // are counted only at the bone's own shell (at least sqrt(2/3) of its shell distance for any
  // axis of the error).
  double lower_bound(const Track& t, int n) const {
    double lb = 0;
    auto monotone_gap = [](const std::vector<double>& p, int count) {
      double gap = 0, high = -kInf;
      for (int i = 0; i < count; ++i) {
        gap = std::max({gap, p[i] - 1, -p[i]});
        high = std::max(high, p[i]);
        gap = std::max(gap, 0.5 * (high - p[i]));
      }
      return gap;
    };
    for (int c = 0; c < 3; ++c) {
      if (still_[c]) {
        for (int i = 0; i < n; ++i) lb = std::max(lb, std::abs(progress_[c][i]));
      } else {
        lb = std::max(lb, std::abs(delta_[c]) * monotone_gap(progress_[c], n));
      }
    }
    const double radius = 0.8 * t.shell;
    double off = 0;
    for (int i = 0; i < n; ++i) off = std::max(off, rot_.off_arc[i]);
    lb = std::max(lb, radius * 2 * std::sin(0.5 * off));
    if (!still_[3]) {
      const double along = std::min(kPi, rot_.arc * monotone_gap(rot_.progress, n));
      lb = std::max(lb, radius * 2 * std::cos(0.5 * off) * std::sin(0.5 * along));
    }
    return lb;
  }

  // The worst ratio of error to budget over the span with the current weights; with
  // `rotation`, each sample's rotation error goes there (resized to n); with `known`, they are
  // taken from there (the rotation's weights those they were computed with).
  double worst_ratio(const Track& t, int a, int n, std::vector<double>* rotation = nullptr,
                     const std::vector<double>* known = nullptr) const {
    if (rotation) rotation->resize(static_cast<std::size_t>(n));
    double r = 0;
    for (int i = 0; i < n; ++i)
      r = std::max(r, combined(t, i, rotation ? &(*rotation)[i] : nullptr,
                               known ? &(*known)[i] : nullptr) /
                          budget(t, a + 1 + i));
    return r;
  }

  void linear_weights(int a, int b) {
    const int n = b - a - 1;
    for (int c = 0; c < 4; ++c) {
      w_[c].resize(n);
      for (int i = 0; i < n; ++i) w_[c][i] = static_cast<double>(i + 1) / (b - a);
    }
  }

  // One channel's fit: the curve, and its weights at every interior sample in w_[c]. Spans of
  // more than kMaxFitSamples samples are fitted on their progress resampled at that many even
  // times (the cached lattice applies), then weighed at every sample.
  formats::Bezier fit_channel(int c, std::span<const double> progress, FitEffort effort) {
    const std::size_t n = progress.size();
    if (n <= kMaxFitSamples) return fitter_.fit_span(progress, effort, &w_[c]).curve;
    // The progress resampled (linearly) at j / (kMaxFitSamples + 1): the cached lattice applies.
    sub_p_.resize(kMaxFitSamples);
    const double frames = static_cast<double>(n + 1);
    for (std::size_t j = 0; j < kMaxFitSamples; ++j) {
      const double x =
          static_cast<double>(j + 1) / static_cast<double>(kMaxFitSamples + 1) * frames;
      const std::size_t i = std::min(static_cast<std::size_t>(x), n);  // frame index below x
      const double fr = x - static_cast<double>(i);
      const double lo = i == 0 ? 0.0 : progress[i - 1];
      const double hi = i >= n ? 1.0 : progress[i];
      sub_p_[j] = lo + fr * (hi - lo);
    }
    const formats::Bezier curve = fitter_.fit_span(sub_p_, effort).curve;
    all_s_.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      all_s_[i] = static_cast<double>(i + 1) / static_cast<double>(n + 1);
    w_[c].resize(n);
    curve_weights(curve, all_s_, w_[c]);
    return curve;
  }

  // Whether the span (a, b) meets the budget: the straight line first (enough to decide, but
  // the final curves are always fitted), the lower bound, the coarse fit, then the refined fit
  // when the coarse one misses by little (or always, for the final curves).
  // `lined`: the span is the one checked last (lined_a_, lined_b_), nothing changed since: its
  // channel data, its lower bound's pass and its straight line's errors are taken as they are.
  SpanCheck check(const Track& t, int a, int b, Effort effort, bool lined = false) {
    SpanCheck out;
    const int n = b - a - 1;
    if (n <= 0) {
      out.ok = true;
      return out;
    }
    double linear = lined_ratio_;
    if (lined) {
      linear_weights(a, b);
    } else {
      lined_a_ = -1;
      prepare(t, a, b);
      double max_budget = 0;
      for (int i = 0; i < n; ++i) max_budget = std::max(max_budget, budget(t, a + 1 + i));
      if (lower_bound(t, n) > max_budget) {
        out.ratio = kInf;
        return out;
      }
      linear_weights(a, b);
      // The rotation's errors on the straight line, kept: which channels to fit reads them again.
      linear = worst_ratio(t, a, n, &linear_rotation_);
      lined_a_ = a;
      lined_b_ = b;
      lined_ratio_ = linear;
    }
    out.ratio = linear;
    if (effort == Effort::kDecide && linear <= 1) {
      out.ok = true;
      return out;
    }
    const std::array<std::span<const double>, 4> prog = {progress_[0], progress_[1], progress_[2],
                                                         rot_.progress};
    // Channels whose straight line errs by less than kMinorShare of the budget keep it while the
    // span is judged; for the final curves, those erring by less than kRefineAbove.
    double min_budget = kInf;
    for (int i = 0; i < n; ++i) min_budget = std::min(min_budget, budget(t, a + 1 + i));
    for (int c = 0; c < 4; ++c) {
      fit_[c] = !still_[c] && t.moves[c];
      if (!fit_[c]) continue;
      double most = 0;
      for (int i = 0; i < n; ++i)
        most = std::max(most, c < 3 ? std::abs(channel_error(c, i)) : linear_rotation_[i]);
      fit_[c] = most > (effort == Effort::kFinal ? kRefineAbove : kMinorShare * min_budget);
    }
    std::array<formats::Bezier, 4> coarse = out.curves;
    for (int c = 0; c < 4; ++c)
      if (fit_[c]) coarse[c] = fit_channel(c, prog[c], FitEffort::kCoarse);
    // A rotation not fitted keeps the straight line's weights, and so its errors.
    const std::vector<double>* rotation_kept = fit_[3] ? nullptr : &linear_rotation_;
    double ratio = worst_ratio(t, a, n, nullptr, rotation_kept);
    if (ratio > linear) {
      // The line was better on the largest error (the fit minimises the squared one): its
      // weights again, and its ratio (worst_ratio of those weights).
      linear_weights(a, b);
      ratio = linear;
      coarse = out.curves;
    }
    out.curves = coarse;
    out.ratio = ratio;
    const bool refine = effort == Effort::kFinal || (ratio > 1 && ratio < kRefineRatio);
    if (refine) {
      const std::array<std::vector<double>, 4> keep = w_;
      std::array<formats::Bezier, 4> fine = coarse;
      for (int c = 0; c < 4; ++c)
        if (fit_[c]) fine[c] = fit_channel(c, prog[c], FitEffort::kRefined);
      const double fine_ratio = worst_ratio(t, a, n, nullptr, rotation_kept);
      // Keep the refined curves unless they break a budget the coarse ones kept.
      if (fine_ratio <= 1 || fine_ratio <= ratio) {
        out.curves = fine;
        out.ratio = fine_ratio;
      } else {
        w_ = keep;
      }
    }
    out.ok = out.ratio <= 1;
    return out;
  }

  // Bookkeeping errors of the final curves on (a, b) into t.error. `prepared`: the span's channel
  // data are prepare's for (a, b) already, from the same key values.
  void store_errors(Track& t, int a, int b, bool prepared = false) {
    const int n = b - a - 1;
    if (n <= 0) return;
    if (!prepared) prepare(t, a, b);
    std::vector<double>& s = all_s_;
    s.resize(n);
    for (int i = 0; i < n; ++i) s[i] = static_cast<double>(i + 1) / (b - a);
    for (int c = 0; c < 4; ++c) {
      w_[c].resize(n);
      curve_weights(t.curve[b][c], s, w_[c]);
    }
    for (int i = 0; i < n; ++i) t.error[a + 1 + i] = static_cast<float>(combined(t, i));
  }

  // The error (units) at a key frame: the key's values against the dense ones there.
  float key_error(const Track& t, int k) const {
    double sq = 0;
    for (int c = 0; c < 3; ++c) sq += (t.kpos[c][k] - t.pos[c][k]) * (t.kpos[c][k] - t.pos[c][k]);
    const Vec3 e = (t.krot[k] * t.rot[k].conjugate()).vec();
    const Eigen::Vector3f* u = points_.at(t, k);
    double far = 0;
    for (int j = 0; j < t.points; ++j)
      far = std::max(far, e.cross(u[j].cast<double>()).squaredNorm());
    return static_cast<float>(std::sqrt(sq) + 2 * (std::sqrt(far) + e.norm() * t.cover));
  }

  // Least-squares key values for the keys strictly between the keys `from` and `to` that are not
  // mandatory (those, and the two ends, keep theirs), the curves held: a key on a curved path
  // moves off it so the spans on both sides err both ways instead of all to one side (about
  // half the largest error, and much less in the mean). Translations: per channel, a
  // tridiagonal system. Rotations: two Gauss-Newton steps on the error rotation vectors in the
  // parent's axes, weighed by what the error moves (the representative points), with the
  // played rotation taken to first order as exp((1 - w) d0 + w d1) slerp(q0, q1, w) under key
  // changes exp(d0) q0, exp(d1) q1. Then the bookkeeping errors of every span in between.
  void optimize(Track& t, int from, int to) {
    keys_.clear();
    for (int f = from; f <= to; ++f)
      if (t.is_key[f]) keys_.push_back(f);
    const std::size_t m = keys_.size();
    bool any_free = false;
    free_.assign(m, 0);
    for (std::size_t j = 1; j + 1 < m; ++j) {
      free_[j] = t.optimize && !t.mandatory[keys_[j]] && !t.pinned[keys_[j]];
      any_free = any_free || free_[j];
    }
    if (kOptimizeKeys && any_free) {
      // Weights of every interior frame of every span (curves of the span's end key).
      weights_.resize(4);
      for (auto& w : weights_) w.resize(static_cast<std::size_t>(to - from + 1));
      for (std::size_t j = 1; j < m; ++j) {
        const int a = keys_[j - 1], b = keys_[j];
        const int n = b - a - 1;
        if (n <= 0) continue;
        span_s_.resize(n);
        for (int i = 0; i < n; ++i) span_s_[i] = static_cast<double>(i + 1) / (b - a);
        for (int c = 0; c < 4; ++c)
          curve_weights(t.curve[b][c], span_s_,
                        std::span<double>(weights_[c].data() + (a + 1 - from), n));
      }
      for (int c = 0; c < 3; ++c)
        if (t.moves[c]) optimize_channel(t, c, from);
      if (t.moves[3]) {
        metrics_.resize(static_cast<std::size_t>(to - from + 1));
        for (int f = from; f <= to; ++f) metrics_[f - from] = metric(t, f);
        for (int step = 0; step < 2; ++step) optimize_rotation(t, from);
      }
    }
    for (std::size_t j = 0; j < m; ++j) {
      if (j > 0) store_errors(t, keys_[j - 1], keys_[j]);
      t.error[keys_[j]] = key_error(t, keys_[j]);
    }
  }

  void optimize_channel(Track& t, int c, int from) {
    const std::size_t m = keys_.size();
    diag_.assign(m, 0.0);
    off_.assign(m, 0.0);  // off_[j]: between j and j + 1
    rhs_.assign(m, 0.0);
    for (std::size_t j = 0; j < m; ++j) {
      const int k = keys_[j];
      diag_[j] += 1;
      rhs_[j] += t.pos[c][k];
      if (j == 0) continue;
      for (int f = keys_[j - 1] + 1; f < k; ++f) {
        const double w = weights_[c][f - from], v = 1 - w;
        diag_[j - 1] += v * v;
        diag_[j] += w * w;
        off_[j - 1] += v * w;
        rhs_[j - 1] += v * t.pos[c][f];
        rhs_[j] += w * t.pos[c][f];
      }
    }
    // Held keys: their rows say V = value, and they leave their neighbours' rows.
    for (std::size_t j = 0; j < m; ++j) {
      if (free_[j]) continue;
      const double v = t.kpos[c][keys_[j]];
      if (j > 0) {
        rhs_[j - 1] -= off_[j - 1] * v;
        off_[j - 1] = 0;
      }
      if (j + 1 < m) {
        rhs_[j + 1] -= off_[j] * v;
        off_[j] = 0;
      }
      diag_[j] = 1;
      rhs_[j] = v;
    }
    // Thomas algorithm (symmetric tridiagonal, diagonally dominant).
    for (std::size_t j = 1; j < m; ++j) {
      const double r = off_[j - 1] / diag_[j - 1];
      diag_[j] -= r * off_[j - 1];
      rhs_[j] -= r * rhs_[j - 1];
    }
    std::vector<double>& x = rhs_;
    x[m - 1] /= diag_[m - 1];
    for (std::size_t j = m - 1; j-- > 0;) x[j] = (x[j] - off_[j] * x[j + 1]) / diag_[j];
    for (std::size_t j = 0; j < m; ++j)
      if (free_[j]) t.kpos[c][keys_[j]] = x[j];
  }

  // The rotation error vector (radians, parent's axes) of played against dense, and its metric.
  static Vec3 error_vector(const Quat& played, const Quat& dense) {
    Quat e = played * dense.conjugate();
    if (e.w() < 0) e.coeffs() = -e.coeffs();
    const double s = e.vec().norm();
    return s < 1e-12 ? Vec3(2 * e.vec()) : Vec3(e.vec() * (2 * std::atan2(s, e.w()) / s));
  }
  Eigen::Matrix3d metric(const Track& t, int f) const {
    Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
    const Eigen::Vector3f* u = points_.at(t, f);
    for (int j = 0; j < t.points; ++j) {
      const Vec3 v = u[j].cast<double>();
      m += v.squaredNorm() * Eigen::Matrix3d::Identity() - v * v.transpose();
    }
    m /= std::max(1, t.points);
    m += (t.cover * t.cover + 1e-6) * Eigen::Matrix3d::Identity();
    return m;
  }

  void optimize_rotation(Track& t, int from) {
    const std::size_t m = keys_.size();
    bdiag_.assign(m, Eigen::Matrix3d::Zero());
    boff_.assign(m, Eigen::Matrix3d::Zero());
    brhs_.assign(m, Vec3::Zero());
    for (std::size_t j = 0; j < m; ++j) {
      const int k = keys_[j];
      const Eigen::Matrix3d& mk = metrics_[k - from];
      bdiag_[j] += mk;
      brhs_[j] -= mk * error_vector(t.krot[k], t.rot[k]);
      if (j == 0) continue;
      const int a = keys_[j - 1];
      Quat rel = t.krot[a].conjugate() * t.krot[k];
      if (rel.w() < 0) rel.coeffs() = -rel.coeffs();
      const double vn = rel.vec().norm();
      const double arc = 2 * std::atan2(vn, rel.w());
      const Vec3 axis = vn > 0 ? Vec3(rel.vec() / vn) : Vec3::UnitX();
      for (int f = a + 1; f < k; ++f) {
        const double w = weights_[3][f - from], v = 1 - w;
        const double h = 0.5 * w * arc;
        const Quat played = t.krot[a] * Quat(std::cos(h), std::sin(h) * axis.x(),
                                             std::sin(h) * axis.y(), std::sin(h) * axis.z());
        const Eigen::Matrix3d& mf = metrics_[f - from];
        const Vec3 e = mf * error_vector(played, t.rot[f]);
        bdiag_[j - 1] += v * v * mf;
        bdiag_[j] += w * w * mf;
        boff_[j - 1] += v * w * mf;
        brhs_[j - 1] -= v * e;
        brhs_[j] -= w * e;
      }
    }
    for (std::size_t j = 0; j < m; ++j) {
      if (free_[j]) continue;
      if (j > 0) boff_[j - 1].setZero();
      boff_[j].setZero();
      bdiag_[j].setIdentity();
      brhs_[j].setZero();
    }
    // Block Thomas algorithm.
    for (std::size_t j = 1; j < m; ++j) {
      const Eigen::Matrix3d r = boff_[j - 1].transpose() * bdiag_[j - 1].inverse();
      bdiag_[j] -= r * boff_[j - 1];
      brhs_[j] -= r * brhs_[j - 1];
    }
    std::vector<Vec3>& x = brhs_;
    x[m - 1] = bdiag_[m - 1].inverse() * x[m - 1];
    for (std::size_t j = m - 1; j-- > 0;) x[j] = bdiag_[j].inverse() * (x[j] - boff_[j] * x[j + 1]);
    for (std::size_t j = 0; j < m; ++j) {
      if (!free_[j]) continue;
      const Vec3& d = x[j];
      const double angle = d.norm();
      if (angle < 1e-15) continue;
      const Quat turn(Eigen::AngleAxisd(angle, d / angle));
      Quat& q = t.krot[keys_[j]];
      q = (turn * q).normalized();
    }
  }

  static constexpr double kPi = std::numbers::pi;
  std::vector<int> levels_;
  std::vector<int> quarter_, eighth_;    // frames of levels 0..2 and 0..3, ascending
  static constexpr int kFirstGuess = 4;  // frames: where a stretch's first search starts
  int last_span_ = kFirstGuess;          // frames: the span found last (where the search starts)
  std::vector<std::pair<int, bool>> decided_;  // reach: (span end, within budget) checked from a
  std::vector<double> linear_rotation_;  // check: rotation errors (units) on the straight line
  int lined_a_ = -1, lined_b_ = -1;      // check: the span they are of (-1: none)
  double lined_ratio_ = 0;               // and its straight line's worst ratio
  std::vector<double> sub_p_, all_s_;
  std::array<bool, 4> fit_{};
  // optimize() scratch.
  std::vector<int> keys_;
  std::vector<std::uint8_t> free_;
  std::vector<std::vector<double>> weights_;
  std::vector<double> span_s_, diag_, off_, rhs_;
  std::vector<Eigen::Matrix3d> bdiag_, boff_, metrics_;
  std::vector<Vec3> brhs_;
  double tolerance_;
  PointCache points_;
  BezierFitter fitter_;
  std::array<double, 3> delta_{};
  std::array<bool, 4> still_{};
  std::array<std::vector<double>, 3> progress_;
  SlerpSpan rot_;
  Quat q0_ = Quat::Identity();
  Vec3 axis_ = Vec3::UnitX();
  std::array<std::vector<double>, 4> w_;
  int a_ = 0;  // first frame of the span being checked
};

// What a track's rotation error displaces (displaced() below): bones, each with its pivot.
struct Displaced {
  std::vector<int> bones, pivot;
};

// The representative points of what a bone moves: farthest-point sampling of the shell points
// (at rest) of every bone it moves, from the farthest, until every shell point is within
// kCover units of a chosen one or kMaxPoints are chosen.
constexpr double kCover = 0.3;
constexpr int kMaxPoints = 16;
void choose_points(const MmdSkeleton& model, const Displaced& moved, int bone,
                   const std::vector<double>& dist, Track& t) {
  struct Candidate {
    Vec3 p;
    int bone, k, pivot;
    double gap;  // distance to the nearest chosen point
  };
  std::vector<Candidate> c;
  for (std::size_t i = 0; i < moved.bones.size(); ++i) {
    const int j = moved.bones[i], pv = moved.pivot[i];
    for (int k = 0; k < 6; ++k) {
      Vec3 p = model.bones[j].position;
      p[k / 2] += (k % 2 ? 1.0 : -1.0) * dist[j];
      if (pv >= 0) p = toward_child(p, model.bones[pv].position);
      c.push_back({p, j, k, pv, kInf});
    }
  }
  const Vec3 origin = model.bones[bone].position;
  t.chosen.clear();
  t.chosen_pivot.clear();
  t.cover = 0;
  if (c.empty()) return;
  std::size_t pick = 0;
  for (std::size_t i = 1; i < c.size(); ++i)
    if ((c[i].p - origin).squaredNorm() > (c[pick].p - origin).squaredNorm()) pick = i;
  for (;;) {
    t.chosen.emplace_back(c[pick].bone, c[pick].k);
    t.chosen_pivot.push_back(c[pick].pivot);
    const Vec3 chosen = c[pick].p;
    std::size_t far = 0;
    for (std::size_t i = 0; i < c.size(); ++i) {
      c[i].gap = std::min(c[i].gap, (c[i].p - chosen).norm());
      if (c[i].gap > c[far].gap) far = i;
    }
    t.cover = c[far].gap;
    if (t.cover <= kCover || static_cast<int>(t.chosen.size()) >= kMaxPoints) break;
    pick = far;
  }
  t.points = static_cast<int>(t.chosen.size());
}

// ---- compensation: a child follows its parent as played -----------------------------------------
//
// See key_reduction.h (step 2b) for what and why. Per track: the track its target follows
// (-1: the dense rotations), the tracks by depth (parents before children), and while reducing,
// each parent's error rotation E = played^-1 target per frame and each child's dense rotations.
// A child may also inherit (付与, rotation only) from its own parent, as sample_model's 上半身3
// does from 上半身2 (ratio 0.4): its world rotation is W_parent key P(parent's local), P =
// inherit_power, so its target carries P(dense) P(played)^-1 of the parent too, and the error it
// hands its own children is E conjugated by P(played).
struct Compensation {
  std::vector<int> parent;                       // per track
  std::vector<double> inherit;                   // per track: the ratio it inherits from its parent, 0 none
  std::vector<std::vector<std::size_t>> depths;  // track indices per depth
  std::vector<std::vector<Quat>> error;          // per parent track, per frame
  // Per parent track, per frame: its keys as played; held only for a parent a child inherits
  // from (keeps_played), the others' go once their errors are taken (2.5 MB of the 5-minute dance).
  std::vector<std::vector<Quat>> played;
  std::vector<std::uint8_t> keeps_played;        // per track
  std::vector<std::vector<Quat>> dense;          // per child track, per frame
};

// Which keyed bone follows which. `keyed`: the tracks' bones; `solved`: per bone, an IK link
// the solve sets (IK on). `enabled` false: no bone follows (one depth).
Compensation plan_compensation(const MmdSkeleton& model, const std::vector<int>& keyed,
                               const std::vector<std::uint8_t>& solved, bool enabled) {
  const std::size_t n = model.bones.size();
  std::vector<int> track(n, -1);
  for (std::size_t k = 0; k < keyed.size(); ++k) track[keyed[k]] = static_cast<int>(k);
  std::vector<std::uint8_t> inherited(n, 0);  // another bone inherits (付与) from it
  for (const MmdBone& bone : model.bones)
    if (bone.inherit_parent >= 0 && bone.inherit_parent < static_cast<int>(n))
      inherited[bone.inherit_parent] = 1;
  const auto inherits = [&](int b) {
    const MmdBone& m = model.bones[b];
    return m.inherit_rotation && m.inherit_parent >= 0 && m.inherit_parent < static_cast<int>(n);
  };
  // An unkeyed bone that plays the identity: not solved, inheriting nothing that moves.
  const auto still = [&](int j) {
    if (solved[j]) return false;
    if (!inherits(j)) return true;
    const int from = model.bones[j].inherit_parent;
    return track[from] < 0 && !solved[from] && !inherits(from);
  };
  // A keyed bone whose world rotation is its parent's times its own keys.
  const auto plain = [&](int b) { return !solved[b] && !model.bones[b].ik && !inherits(b); };
  // A keyed bone inheriting rotation (not translation) from its keyed parent (see Compensation).
  const auto inherits_parent = [&](int b) {
    const MmdBone& m = model.bones[b];
    return !solved[b] && !m.ik && inherits(b) && !m.inherit_translation && m.inherit_parent == m.parent &&
           track[m.parent] >= 0 && !solved[m.parent];
  };
  const auto follows_rotation = [&](int b) { return plain(b) || inherits_parent(b); };
  // A bone others inherit from may follow its parent only when each of those inherits from it
  // as its own keyed child (and so follows it, undoing what its new keys do to them).
  std::vector<std::uint8_t> heirs_follow(n, 1);
  for (std::size_t j = 0; j < n; ++j) {
    const MmdBone& m = model.bones[j];
    if (m.inherit_parent < 0 || m.inherit_parent >= static_cast<int>(n)) continue;
    const int j_int = static_cast<int>(j);
    if (!(track[j_int] >= 0 && inherits_parent(j_int) && !inherited[j] && !m.fixed_axis))
      heirs_follow[m.inherit_parent] = 0;
  }
  Compensation c;
  c.parent.assign(keyed.size(), -1);
  c.inherit.assign(keyed.size(), 0.0);
  for (std::size_t k = 0; enabled && k < keyed.size(); ++k) {
    const int b = keyed[k];
    if (!follows_rotation(b) || (inherited[b] && !heirs_follow[b]) || model.bones[b].fixed_axis) continue;
    int p = model.bones[b].parent;
    bool ok = true;
    while (ok && p >= 0 && p < static_cast<int>(n) && track[p] < 0) {
      ok = still(p);
      p = model.bones[p].parent;
    }
    if (ok && p >= 0 && p < static_cast<int>(n) && follows_rotation(p)) {
      c.parent[k] = track[p];
      if (inherits_parent(b)) c.inherit[k] = model.bones[b].inherit_ratio;
    }
  }
  for (std::size_t k = 0; k < keyed.size(); ++k) {
    std::size_t d = 0;
    for (int q = c.parent[k]; q >= 0 && d <= keyed.size(); q = c.parent[q]) ++d;
    if (c.depths.size() <= d) c.depths.resize(d + 1);
    c.depths[d].push_back(k);
  }
  c.keeps_played.assign(keyed.size(), 0);
  for (std::size_t k = 0; k < keyed.size(); ++k)
    if (c.inherit[k] != 0) c.keeps_played[c.parent[k]] = 1;
  c.error.resize(keyed.size());
  c.played.resize(keyed.size());
  c.dense.resize(keyed.size());
  return c;
}

// What track k's rotation error displaces: what its bone moves (`moved`), each bone with its
// pivot: of a following child's subtree (the child's keys undo most of it) the points are taken
// kFollowWeight of the way from the child's origin (pivot: the child), so the parent's error
// stays small enough for the child to follow cheaply (key_reduction.h 2b); -1 elsewhere.
Displaced displaced(const Compensation& c, const std::vector<int>& keyed, std::size_t k,
                    const std::vector<std::vector<int>>& moved, std::size_t bones) {
  std::vector<int> pivot(bones, -1);
  for (std::size_t j = 0; j < keyed.size(); ++j)
    if (c.parent[j] == static_cast<int>(k))
      for (int m : moved[keyed[j]])
        if (m != keyed[j]) pivot[m] = keyed[j];
  Displaced out;
  for (int m : moved[keyed[k]]) {
    out.bones.push_back(m);
    out.pivot.push_back(pivot[m]);
  }
  return out;
}

// The track's rotation as its keys play (the span's R curve along the short arc), per frame.
std::vector<Quat> played_rotation(const Track& t) {
  std::vector<Quat> out(t.frames, Quat::Identity());
  std::vector<double> s, w;
  int a = -1;
  for (int f = 0; f < static_cast<int>(t.frames); ++f) {
    if (!t.is_key[f]) continue;
    out[f] = t.krot[f];
    if (a >= 0 && f - a > 1) {
      const int n = f - a - 1;
      s.resize(n);
      w.resize(n);
      for (int i = 0; i < n; ++i) s[i] = static_cast<double>(i + 1) / (f - a);
      curve_weights(t.curve[f][3], s, w);
      const ShortArc arc = short_arc(t.krot[a], t.krot[f]);
      for (int i = 0; i < n; ++i) out[a + 1 + i] = along_arc(t.krot[a], arc.axis, arc.angle, w[i]);
    }
    a = f;
  }
  return out;
}

// Track k's error rotations and played rotations, once its keys are laid (only tracks others
// follow): E = played^-1 target, for a track inheriting from its parent P^-1 E P with P =
// inherit_power(parent as played, ratio) (its world rotation is W_parent played P).
void store_error(Compensation& c, const std::vector<Track>& tracks, std::size_t k) {
  if (std::find(c.parent.begin(), c.parent.end(), static_cast<int>(k)) == c.parent.end()) return;
  std::vector<Quat> played = played_rotation(tracks[k]);
  std::vector<Quat> e(played.size());
  for (std::size_t f = 0; f < e.size(); ++f) e[f] = played[f].conjugate() * tracks[k].rot[f];
  if (c.inherit[k] != 0)
    for (std::size_t f = 0; f < e.size(); ++f) {
      const Quat p = inherit_power(c.played[c.parent[k]][f], c.inherit[k]);
      e[f] = (p.conjugate() * e[f] * p).normalized();
    }
  c.error[k] = std::move(e);
  if (c.keeps_played[k]) c.played[k] = std::move(played);
}

// Track k's target on the frames where `frame_changed` (all when null): E_parent * dense, for a
// track inheriting from its parent E_parent dense P(parent's dense) P(parent as played)^-1; the
// signs made continuous again.
void follow(Compensation& c, Track& t, std::size_t k, const Track& parent,
            const std::vector<std::uint8_t>* frame_changed) {
  const std::size_t pk = static_cast<std::size_t>(c.parent[k]);
  const std::vector<Quat>& e = c.error[pk];
  if (c.dense[k].empty()) c.dense[k] = t.rot;
  const std::vector<Quat>& parent_dense = c.dense[pk].empty() ? parent.rot : c.dense[pk];
  const double ratio = c.inherit[k];
  for (std::size_t f = 0; f < t.frames; ++f) {
    if (frame_changed && !(*frame_changed)[f]) continue;
    Quat q = e[f] * c.dense[k][f];
    if (ratio != 0)
      q = q * inherit_power(parent_dense[f], ratio) * inherit_power(c.played[pk][f], ratio).conjugate();
    t.rot[f] = q.normalized();
  }
  for (std::size_t f = 1; f < t.frames; ++f)
    if (t.rot[f].dot(t.rot[f - 1]) < 0) t.rot[f].coeffs() = -t.rot[f].coeffs();
  t.moves[3] = rotates(t.rot);
}

// What building a track reads (reduce()).
struct TrackInputs {
  const MmdTrack& dense;
  const MmdSkeleton& model;
  const std::vector<double>& dist;  // each bone's shell distance, units
  const ReductionOptions& options;
  bool reduce = true;  // the tolerance asks for a reduction at all
};

// The track of `bone`: its dense values as the VMD stores them (floats, signs continuous), the
// representative points of what its rotation error displaces (`displaced`; their positions per
// frame come from PointCache), its budget (an IK link under IK: `link`) and its mandatory keys.
void build_track(Track& t, int bone, const Displaced& displaced, bool link,
                 const TrackInputs& in) {
  const std::size_t b = static_cast<std::size_t>(bone);
  const std::size_t frames = in.dense.frames;
  t.bone = static_cast<int>(b);
  t.frames = frames;
  for (auto& p : t.pos) p.resize(frames);
  t.rot.resize(frames);
  for (std::size_t f = 0; f < frames; ++f) {
    // The values as the dense VMD stores them (floats), so key values match it (a rotation
    // renormalised in double may come back one float ulp apart: key_reduction_test).
    const Vec3& p = in.dense.pos(f, b);
    for (int c = 0; c < 3; ++c) t.pos[c][f] = static_cast<float>(p[c]);
    const Quat& q = in.dense.rot(f, b);
    Quat qf(static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()),
            static_cast<float>(q.z()));
    const double n = qf.norm();
    qf = n > 1e-12 ? Quat(qf.coeffs() / n) : Quat::Identity();
    if (f > 0 && qf.dot(t.rot[f - 1]) < 0) qf.coeffs() = -qf.coeffs();
    t.rot[f] = qf;
  }
  for (int c = 0; c < 3; ++c) {
    const auto [lo, hi] = std::minmax_element(t.pos[c].begin(), t.pos[c].end());
    t.moves[c] = frames > 0 && static_cast<double>(*hi) - static_cast<double>(*lo) > kStill;
  }
  t.moves[3] = rotates(t.rot);
  t.shell = in.dist[b];
  choose_points(in.model, displaced, bone, in.dist, t);  // their positions: PointCache
  if (link) {
    t.relax = kLinkRelax;
    t.optimize = false;  // its keys are where the IK starts from, not a pose to fit
  }
  t.scale.clear();  // all 1 until a span's budget is cut (apply_blame)
  const bool dense_bone = std::find(in.options.dense_bones.begin(), in.options.dense_bones.end(),
                                    static_cast<int>(b)) != in.options.dense_bones.end();
  t.mandatory.assign(frames, in.reduce && !dense_bone ? 0 : 1);
  if (frames > 0) {
    t.mandatory.front() = 1;
    t.mandatory.back() = 1;
  }
  for (std::uint32_t f : in.options.forced_frames)
    if (f < frames) t.mandatory[f] = 1;
  // VMD input: the input's key frames (key_reduction.h).
  if (b < in.options.seed_frames.size())
    for (std::uint32_t f : in.options.seed_frames[b])
      if (f < frames) t.mandatory[f] = 1;
  if (b < in.options.physics_off.size()) t.physics_off = in.options.physics_off[b];
}

// The bones each track's representative points are placed from (PointCache): the bone, its
// parent, the points' bones and pivots. Returns the most points any track has.
int plan_points(std::vector<Track>& tracks, const MmdSkeleton& model, const ShellMeter& meter) {
  int most = 0;
  for (Track& t : tracks) {
    std::vector<int> wanted = {t.bone, model.bones[t.bone].parent};
    for (int j = 0; j < t.points; ++j) {
      wanted.push_back(t.chosen[j].first);
      wanted.push_back(t.chosen_pivot[j]);
    }
    t.plan = meter.pose_plan(wanted);
    most = std::max(most, t.points);
  }
  return most;
}

// ---- the rounds: blame, cut, follow ------------------------------------------------------------

// The parents before the children that follow them (step 2b); the tracks of a depth in parallel.
void reduce_by_depth(Compensation& comp, std::vector<Track>& tracks,
                     std::vector<std::unique_ptr<Reducer>>& reducers, std::size_t workers) {
  for (const std::vector<std::size_t>& depth : comp.depths) {
    parallel_for(depth.size(), workers, [&](std::size_t i, std::size_t w) {
      const std::size_t k = depth[i];
      if (comp.parent[k] >= 0) follow(comp, tracks[k], k, tracks[comp.parent[k]], nullptr);
      reducers[w]->reduce(tracks[k]);
      store_error(comp, tracks, k);
    });
  }
}

// While p99 is over `limit` (units): the error above which (bone, frame)s are blamed so that as
// many as bring their share above `limit` under 1 % (and a quarter more, since not every cut
// gets its error under) are, the largest of them.
double p99_blame_limit(const std::vector<float>& errors, double limit) {
  std::vector<float> above;
  for (float e : errors)
    if (e > limit) above.push_back(e);
  const std::size_t allowed = errors.size() / 100;
  const std::size_t excess = above.size() > allowed ? above.size() - allowed : 0;
  const std::size_t fix = std::min(above.size(), excess * 5 / 4 + 1);
  if (fix == 0) return limit;
  std::nth_element(above.begin(), above.begin() + static_cast<std::ptrdiff_t>(fix - 1), above.end(),
                   std::greater<float>());
  return std::nextafter(static_cast<double>(above[fix - 1]), 0.0);
}

// What a round blames: per track, the factor each frame's budget is cut by (empty: none) and the
// keys to pin to the dense values.
struct Blame {
  std::vector<std::vector<double>> cut;
  std::vector<std::vector<int>> pins;
  bool any() const {
    for (std::size_t k = 0; k < cut.size(); ++k)
      if (!cut[k].empty() || !pins[k].empty()) return true;
    return false;
  }
};
struct Limits {
  double tolerance = 0;   // units
  bool p99_over = false;  // p99 is over its limit (and the max within the tolerance)
  double p99_limit = 0;   // units: the errors above it are blamed while p99_over
  int pass = 1;
};

// The bones to blame for a (bone, frame) over tolerance: those that move it and whose own
// bookkeeping error there is at least kBlameShare of the largest such. On a frame between
// keys the span's budget is cut (by the factor the error is over, in the first rounds; then
// also below the bone's own error there, so the span must split); on a key, the key goes
// back to the dense values.
Blame blame(const std::vector<float>& errors, const std::vector<Track>& tracks,
            const std::vector<std::vector<int>>& movers, const Reducer& reducer,
            const Limits& limits) {
  Blame out;
  out.cut.resize(tracks.size());
  out.pins.resize(tracks.size());
  const std::size_t frames = tracks.empty() ? 0 : tracks[0].frames;
  const std::size_t bones = movers.size();
  const double tolerance = limits.tolerance;
  const int pass = limits.pass;
  for (std::size_t f = 0; f < frames; ++f) {
    for (std::size_t j = 0; j < bones; ++j) {
      const double e = errors[f * bones + j];
      const double limit = e > tolerance ? tolerance : limits.p99_limit;
      if (e <= tolerance && !(limits.p99_over && e > limits.p99_limit)) continue;
      // The largest contribution among the bones that can still change there (a held key
      // cannot).
      double top = 0;
      for (int k : movers[j]) {
        const Track& t = tracks[k];
        if (t.is_key[f] && (t.pinned[f] || t.mandatory[f])) continue;
        top = std::max(top, static_cast<double>(t.error[f]));
      }
      if (top <= 0) continue;
      const double factor = std::clamp(0.9 * limit / e, 0.3, 0.8);
      for (int k : movers[j]) {
        const Track& t = tracks[k];
        const double own = t.error[f];
        if (own < (pass <= kTopBlamePasses ? kBlameShare : kLateBlameShare) * top) continue;
        if (t.is_key[f]) {
          if (!t.pinned[f] && !t.mandatory[f]) out.pins[k].push_back(static_cast<int>(f));
          continue;
        }
        const double m =
            pass < kSoftPasses
                ? factor
                : std::min(factor, 0.95 * own / reducer.budget(t, static_cast<int>(f)));
        if (out.cut[k].empty()) out.cut[k].assign(frames, 1.0);
        out.cut[k][f] = std::min(out.cut[k][f], m);
      }
    }
  }
  return out;
}

// Applies a round's blame, per track in parallel: pinned keys take the dense values, the spans
// holding a cut frame are reduced again with the cut budget. Returns, per track, the frames
// whose keys changed (empty: none).
std::vector<std::vector<std::uint8_t>> apply_blame(const Blame& b, std::vector<Track>& tracks,
                                                   std::vector<std::unique_ptr<Reducer>>& reducers,
                                                   std::size_t workers) {
  const std::size_t frames = tracks.empty() ? 0 : tracks[0].frames;
  std::vector<std::vector<std::uint8_t>> changed(tracks.size());
  parallel_for(tracks.size(), workers, [&](std::size_t k, std::size_t w) {
    Track& t = tracks[k];
    if (b.pins[k].empty() && b.cut[k].empty()) return;
    changed[k].assign(frames, 0);
    auto mark = [&](int from, int to) {
      for (int i = from; i <= to; ++i) changed[k][i] = 1;
    };
    for (int f : b.pins[k]) {
      if (t.pinned[f]) continue;
      reducers[w]->pin_key(t, f);
      int a = f, e = f;
      while (a > 0 && (a == f || !t.is_key[a])) --a;
      while (e + 1 < static_cast<int>(frames) && (e == f || !t.is_key[e])) ++e;
      mark(a, e);
    }
    if (b.cut[k].empty()) return;
    // The factor applies to the whole span (between the bone's keys) holding the frame; the
    // spans cut are reduced again, the others keep their keys.
    std::vector<int> spans;
    int a = 0;
    for (int f = 1; f < static_cast<int>(frames); ++f) {
      if (!t.is_key[f]) continue;
      double m = 1.0;
      for (int i = a + 1; i < f; ++i) m = std::min(m, b.cut[k][i]);
      if (m < 1.0) {
        if (t.scale.empty()) t.scale.assign(frames, 1.0);
        for (int i = a + 1; i < f; ++i) t.scale[i] *= m;
        spans.push_back(f);
      }
      a = f;
    }
    for (int end : spans) {
      int from = end - 1;
      while (from > 0 && !t.is_key[from]) --from;
      if (reducers[w]->rereduce_span(t, end)) mark(from, end);
    }
  });
  return changed;
}

// The children follow their parents' new keys (step 2b), depth by depth.
// Their targets follow on the frames the parent's keys changed, their key values there are
// fitted again, and those frames are marked changed for them too.
void follow_parents(Compensation& comp, std::vector<Track>& tracks,
                    std::vector<std::vector<std::uint8_t>>& changed,
                    std::vector<std::unique_ptr<Reducer>>& reducers, std::size_t workers) {
  const std::size_t frames = tracks.empty() ? 0 : tracks[0].frames;
  for (std::size_t d = 0; d < comp.depths.size(); ++d) {
    const std::vector<std::size_t>& depth = comp.depths[d];
    parallel_for(depth.size(), workers, [&](std::size_t i, std::size_t w) {
      const std::size_t k = depth[i];
      const int p = comp.parent[k];
      if (p < 0 || changed[p].empty()) return;
      Track& t = tracks[k];
      follow(comp, t, k, tracks[p], &changed[p]);
      if (changed[k].empty()) changed[k].assign(frames, 0);
      for (std::size_t f = 0; f < frames;) {
        if (!changed[p][f]) {
          ++f;
          continue;
        }
        std::size_t g = f;
        while (g + 1 < frames && changed[p][g + 1]) ++g;
        const auto [a, b] = reducers[w]->refit_range(t, static_cast<int>(f), static_cast<int>(g));
        for (int j = a; j <= b; ++j) changed[k][j] = 1;
        f = g + 1;
      }
    });
    for (std::size_t k : depth)
      if (!changed[k].empty()) store_error(comp, tracks, k);
  }
}

// ---- writing ------------------------------------------------------------------------------------

void write_track(const Track& t, const MmdSkeleton& model, std::vector<formats::BoneKey>& out) {
  namespace text = formats::text;
  const auto name = text::to_field<15>(model.bones[t.bone].name_cp932);
  bool first = true;
  Quat last = Quat::Identity();
  for (std::size_t f = 0; f < t.frames; ++f) {
    if (!t.is_key[f]) continue;
    formats::BoneKey k;
    k.name = name;
    k.frame = static_cast<std::uint32_t>(f);
    k.position = {static_cast<float>(t.kpos[0][f]), static_cast<float>(t.kpos[1][f]),
                  static_cast<float>(t.kpos[2][f])};
    Quat q = t.krot[f];
    if (!first && q.dot(last) < 0) q.coeffs() = -q.coeffs();  // signs continuous key to key
    last = q;
    k.rotation = {static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()),
                  static_cast<float>(q.w())};
    std::array<formats::Bezier, 4> c = t.curve[f];
    if (first)
      c = {formats::kLinearBezier, formats::kLinearBezier, formats::kLinearBezier,
           formats::kLinearBezier};
    // Row 0 bytes 2-3 hold Z x1, R x1; 63 0F there means "physics off" to MMD 9: set only on
    // the keys inside a span the input switched physics off in (Z and R still read their own rows).
    bool physics_off = false;
    for (const auto& [from, to] : t.physics_off) physics_off = physics_off || (f >= from && f < to);
    if (!physics_off && c[2].x1 == 0x63 && c[3].x1 == 0x0F) c[3].x1 = 0x10;
    k.interpolation = formats::BoneInterpolation::make(c, physics_off);
    out.push_back(k);
    first = false;
  }
}

}  // namespace

// ---- public
// ---------------------------------------------------------------------------------------

int grid_level(const BeatGrid& grid, std::uint32_t frame) {
  if (!grid.valid()) return -1;
  const double f = static_cast<double>(frame);
  const double p = grid.position(f);  // fractional beat index (tempo changes followed)
  for (int level = 0; level <= 3; ++level) {
    const double step = 1.0 / static_cast<double>(1 << level);
    const double k0 = std::round(p / step);
    for (double k = k0 - 1; k <= k0 + 1; k += 1) {
      if (std::round(grid.frame_at(k * step)) == f) return level;
    }
  }
  return -1;
}

namespace {

formats::VmdMotion reduce(const RetargetResult& dense, const MmdSkeleton& model,
                          const ReductionOptions& options, ReductionReport& report,
                          formats::VmdMotion&& dense_vmd, MmdTrack* release);

// A VMD's every section but its bone keys.
formats::VmdMotion without_bones(const formats::VmdMotion& vmd) {
  formats::VmdMotion out;
  out.version = vmd.version;
  out.signature = vmd.signature;
  out.sections = vmd.sections;
  out.model_name = vmd.model_name;
  out.morphs = vmd.morphs;
  out.cameras = vmd.cameras;
  out.lights = vmd.lights;
  out.shadows = vmd.shadows;
  out.show_ik = vmd.show_ik;
  return out;
}

}  // namespace

formats::VmdMotion reduce_keys(const RetargetResult& dense, const MmdSkeleton& model,
                               const ReductionOptions& options, ReductionReport& report) {
  return reduce_keys(dense, model, options, report, to_vmd(dense, model));
}

formats::VmdMotion reduce_keys(const RetargetResult& dense, const MmdSkeleton& model,
                               const ReductionOptions& options, ReductionReport& report,
                               const formats::VmdMotion& sections) {
  formats::VmdMotion reference = without_bones(sections);
  reference.bones = to_vmd(dense, model).bones;
  reference.bones.insert(reference.bones.end(), options.fixed_keys.begin(),
                         options.fixed_keys.end());
  return reduce(dense, model, options, report, std::move(reference), nullptr);
}

formats::VmdMotion reduce_dense_vmd(RetargetResult& dense, const MmdSkeleton& model,
                                    const ReductionOptions& options, ReductionReport& report,
                                    formats::VmdMotion&& dense_vmd) {
  return reduce(dense, model, options, report, std::move(dense_vmd), &dense.track);
}

namespace {

// The model's IK links: with IK on, the chain's solve overrides most of a link's keyed rotation.
std::vector<std::uint8_t> ik_links(const MmdSkeleton& model) {
  std::vector<std::uint8_t> is_link(model.bones.size(), 0);
  for (const MmdBone& bone : model.bones) {
    if (!bone.ik) continue;
    for (const IkLink& l : bone.ik->links)
      if (l.bone >= 0 && l.bone < static_cast<int>(model.bones.size())) is_link[l.bone] = 1;
  }
  return is_link;
}

// A round's measurement (step 5): the candidate streamed into its player a bone at a time (its
// keys are not held whole while measured; the VMD's are written once, after the last round),
// played at the frames `which` flags (all when null), errors per (frame, bone).
void measure_candidate(const std::vector<Track>& tracks, const MmdSkeleton& model,
                       const std::vector<formats::BoneKey>& fixed_keys,
                       const std::vector<formats::ShowIkKey>& show_ik, const ShellMeter& meter,
                       const std::vector<std::uint8_t>* which, std::vector<float>& errors) {
  VmdPlayer candidate(model);
  std::vector<formats::BoneKey> keys;
  for (const Track& t : tracks) {
    keys.clear();
    write_track(t, model, keys);
    candidate.add_keys(keys);
  }
  candidate.add_keys(fixed_keys);
  candidate.finish(show_ik);
  meter.measure(candidate, which, errors);
}

// The VMD of the last round into `out` and the report's figures from its measurement.
void write_result(const std::vector<Track>& tracks, const MmdSkeleton& model, const ReductionOptions& options,
                  const std::vector<int>& levels, const ShellError& measured, formats::VmdMotion& out,
                  ReductionReport& report) {
  const std::size_t frames = levels.size();
  const bool grid = valid_grid(options.grid);
  // The VMD of the last round, sized to its keys (71,571 for the 5-minute dance, 8 MB).
  std::size_t keys = options.fixed_keys.size();
  for (const Track& t : tracks)
    keys += static_cast<std::size_t>(
        std::count_if(t.is_key.begin(), t.is_key.end(), [](std::uint8_t k) { return k != 0; }));
  out.bones.reserve(keys);
  for (const Track& t : tracks) write_track(t, model, out.bones);
  out.bones.insert(out.bones.end(), options.fixed_keys.begin(), options.fixed_keys.end());
  report.keys_after = out.bones.size();
  report.max_error = measured.max_error;
  report.p99_error = measured.p99_error;
  report.worst_bone = measured.worst_bone_name;
  report.worst_frame = measured.worst_frame;
  if (grid && !out.bones.empty()) {
    std::size_t on = 0;
    for (const formats::BoneKey& k : out.bones) {
      const int l = k.frame < frames ? levels[k.frame] : grid_level(*options.grid, k.frame);
      if (l >= 0 && l <= 2) ++on;
    }
    report.on_quarter_beat = static_cast<double>(on) / static_cast<double>(out.bones.size());
  }
}

// reduce_keys with the dense VMD given; `release`: the dense track, whose poses are freed once
// the bones' tracks hold them (a 5-minute dance's are 13 MB: the 26 bones it keys).
formats::VmdMotion reduce(const RetargetResult& dense, const MmdSkeleton& model,
                          const ReductionOptions& options, ReductionReport& report,
                          formats::VmdMotion&& dense_vmd, MmdTrack* release) {
  report = ReductionReport{};
  const MmdTrack& dt = dense.track;
  const std::size_t frames = dt.frames;
  const std::size_t nb = std::min(dt.bones, model.bones.size());
  const std::size_t workers = worker_count(options.threads);

  formats::VmdMotion reference = std::move(dense_vmd);
  formats::VmdMotion out = without_bones(reference);
  report.keys_before = reference.bones.size();

  const bool grid = valid_grid(options.grid);
  std::vector<int> levels(frames, -1);
  if (grid)
    for (std::size_t f = 0; f < frames; ++f)
      levels[f] = grid_level(*options.grid, static_cast<std::uint32_t>(f));

  const bool reduce = std::isfinite(options.tolerance) && options.tolerance > 0;
  const double tolerance = reduce ? options.tolerance : 0.0;

  // IK links: with IK on, the chain's solve overrides most of a link's keyed rotation (a knee's
  // hinge angle follows from the hip-ankle distance; a thigh keeps only its swivel about the
  // hip-ankle line, an ankle its twist): their budgets start wider and the measurement narrows
  // them where the solved leg strays.
  const std::vector<std::uint8_t> is_link = ik_links(model);
  // Tracks of the keyed bones.
  const auto moved = influence(model);
  std::vector<double> dist(model.bones.size());
  for (std::size_t b = 0; b < model.bones.size(); ++b)
    dist[b] = shell_distance(model, static_cast<int>(b));
  std::vector<int> keyed;
  for (std::size_t b = 0; b < nb; ++b)
    if (b < dt.keyed.size() && dt.keyed[b]) keyed.push_back(static_cast<int>(b));
  // Compensation (step 2b): not for VMD inputs passed through (fixed keys, seeds: their bones'
  // keys stay as the animator set them) nor for the bound's single-bone runs.
  std::vector<std::uint8_t> solved(model.bones.size(), 0);
  for (std::size_t b = 0; b < model.bones.size(); ++b) solved[b] = dense.ik && is_link[b];
  Compensation comp =
      plan_compensation(model, keyed, solved,
                        reduce && options.fixed_keys.empty() && options.seed_frames.empty() &&
                            options.dense_bones.empty());
  std::vector<Track> tracks(keyed.size());
  const TrackInputs inputs{dt, model, dist, options, reduce};
  parallel_for(keyed.size(), workers, [&](std::size_t k, std::size_t) {
    build_track(tracks[k], keyed[k], displaced(comp, keyed, k, moved, model.bones.size()),
                dense.ik && is_link[keyed[k]], inputs);
  });
  // The tracks hold the dense values: the poses go before the reference is played.
  if (release) {
    std::vector<Quat>().swap(release->rotation);
    std::vector<Vec3>().swap(release->translation);
  }
  // The dense motion as played: the reference of every measurement, and where the bones are.
  // (Held by pointer: it goes, with the reducers, before the VMD's keys are written.) Its keys
  // go once its player holds them, before the poses are played (the 5-minute dance's: 25 MB).
  std::unique_ptr<const ShellMeter> owned_meter;
  {
    const VmdPlayer played(reference, model);
    std::vector<formats::BoneKey>().swap(reference.bones);
    owned_meter = std::make_unique<const ShellMeter>(model, played, frames, workers);
  }
  const ShellMeter& meter = *owned_meter;
  const int most_points = plan_points(tracks, model, meter);
  // Which keyed bones move each bone.
  std::vector<std::vector<int>> movers(model.bones.size());
  for (std::size_t k = 0; k < tracks.size(); ++k)
    for (int j : moved[tracks[k].bone]) movers[j].push_back(static_cast<int>(k));

  auto lattices = std::make_unique<BezierLattices>();  // one set for every worker's fitter
  std::vector<std::unique_ptr<Reducer>> reducers;
  for (std::size_t w = 0; w < workers; ++w)
    reducers.push_back(std::make_unique<Reducer>(levels, reduce ? tolerance : 1.0,
                                                 PointCache(model, meter, frames, most_points),
                                                 *lattices));
  reduce_by_depth(comp, tracks, reducers, workers);

  std::vector<float> errors;
  ShellError measured;
  // Frames to measure in a pass: all at first, then those whose keys changed (a frame's pose
  // depends only on the keys around it, so the others keep their errors): the last pass's
  // figures are those of the VMD returned, every frame of it.
  std::vector<std::uint8_t> remeasure(frames, 1);
  for (int pass = 1;; ++pass) {
    measure_candidate(tracks, model, options.fixed_keys, out.show_ik, meter, pass == 1 ? nullptr : &remeasure,
                      errors);
    measured = meter.summarize(errors);
    report.passes = pass;
    // Two limits: every error within the tolerance, and 99 % of them within kP99Share of it;
    // once the first holds and while the second does not, the errors above it are blamed.
    const bool p99_over =
        measured.max_error <= tolerance && measured.p99_error > kP99Share * tolerance;
    const double p99_limit =
        p99_over ? p99_blame_limit(errors, kP99Share * tolerance) : kP99Share * tolerance;
    if (!reduce || (measured.max_error <= tolerance && !p99_over) || pass >= kMaxPasses) break;
    const Blame b =
        blame(errors, tracks, movers, *reducers[0], {tolerance, p99_over, p99_limit, pass});
    std::vector<std::vector<std::uint8_t>> changed = apply_blame(b, tracks, reducers, workers);
    // Nothing to blame: the measurement stands. Budgets cut but no key moved yet (the bone's own
    // error is still under the cut budget): the next round cuts again without playing anything.
    const bool blamed = b.any();
    follow_parents(comp, tracks, changed, reducers, workers);
    if (!blamed) break;
    std::fill(remeasure.begin(), remeasure.end(), 0);
    for (const auto& c : changed)
      for (std::size_t f = 0; f < c.size(); ++f)
        if (c[f]) remeasure[f] = 1;
  }

  // Measured: the reference's poses (23 MB for the 5-minute dance), the errors (4 MB), the
  // reducers' points and lattices go before the VMD is written.
  reducers.clear();
  lattices.reset();
  owned_meter.reset();
  std::vector<float>().swap(errors);
  write_result(tracks, model, options, levels, measured, out, report);
  return out;
}

}  // namespace
}  // namespace odoru::retarget
