// Fitting VMD Bézier curves to sampled motion: one channel of one span between two keys.
//
// What is fitted (FORMATS.md "Bone interpolation block", mmd_eval.h bezier_weight): a span from
// key k-1 at frame t0 to key k at frame t1 plays value(t) = v0 + w(s) (v1 - v0), s = (t - t0) /
// (t1 - t0), w the curve stored on key k with integer control points P1 = (x1, y1), P2 = (x2, y2)
// in 0..127 (P0 = (0, 0), P3 = (127, 127)). A rotation plays slerp(q0, q1, w(s)) along the
// shortest arc. The fit sees a channel as its progress p(s) = (value(t) - v0) / (v1 - v0): 0 at
// the span's first key, 1 at its last, sampled at the span's interior integer frames.
//
// How (all in progress units; "SSE" = sum of squared (w(s_i) - p_i)):
//  - For fixed x1, x2 the curve's parameter u_i at each s_i is fixed (x(u_i) = s_i), and
//    w(s_i) = B1(u_i) y1 + B2(u_i) y2 + u_i^3 is linear in (y1, y2): the best y is a 2x2 least
//    squares on the box [0, 1]^2, in closed form. So the search is over (x1, x2) only.
//  - Coarse: (x1, x2) on a 9 x 9 lattice {0, 16, ..., 112, 127}^2, each with its best
//    continuous y (the lattice's u values are cached per span length): every other lattice
//    point, then the 3 x 3 around the best of them (all 81 for FitEffort::kThorough).
//  - Refine: from the best lattice point (the 8 best, thorough), Levenberg-Marquardt on the four
//    continuous control points in [0, 1]^4 (analytic Jacobian: dw/dx_k = y'(u) (-B_k(u) / x'(u))
//    with x(u) = s held; a control point the gradient pushes against a bound of the box is held
//    there), 12 iterations (100 thorough); then the integer points around the answer — floor and
//    ceiling of x1 and x2 (and one further out when thorough) — each with its best integer y
//    (the continuous optimum's rounding and its 3 x 3 integer neighbourhood: exact, the SSE is
//    quadratic in y); thorough ends with an integer pattern search, steps 2 and 1.
//  - The answer's SSE is never worse than the straight line's (20, 20, 107, 107).
// Curves are scored with a tighter solve (|x(u) - s| < 1e-13) than bezier_weight's 1e-7; the
// difference in w is about |dw/ds| x 1e-7, negligible unless the curve is nearly vertical there.
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include "formats/vmd.h"
#include "retarget/mmd_skeleton.h"

namespace odoru::retarget {

struct BezierFit {
  formats::Bezier curve = formats::kLinearBezier;
  double sse = 0;        // sum over the samples of (w(s_i) - p_i)^2, progress units squared
  double max_error = 0;  // max |w(s_i) - p_i|, progress units
};

// How hard to search (see above): the coarse lattice only; refined from its best point; or from
// its 8 best with longer searches (ill-conditioned curves, where control points far apart give
// curves within 1e-3 of each other, need the wider start to find the exact answer).
enum class FitEffort { kCoarse, kRefined, kThorough };

// The coarse lattice's tables per span length (they depend on it alone), built on first use.
// Several fitters may share one, on several threads: a table is built once under a lock and
// read without one. The key reduction shares one between its workers' fitters (3.2 MB each for
// the 5-minute dance, spans up to 49 frames).
struct BezierLattice;
class BezierLattices {
 public:
  BezierLattices();
  ~BezierLattices();
  BezierLattices(const BezierLattices&) = delete;
  BezierLattices& operator=(const BezierLattices&) = delete;
  // The table of spans of `span_frames` frames (at most kMaxCachedSpan, bezier_fit.cc).
  const BezierLattice& get(std::size_t span_frames);

 private:
  std::unique_ptr<std::atomic<const BezierLattice*>[]> slots_;  // by span length
  std::mutex building_;
  std::vector<std::unique_ptr<BezierLattice>> owned_;
};

// Reusable fitter: keeps the coarse lattice's tables per span length (its own, or shared).
// Not thread-safe (but fitters sharing their tables may run on different threads).
// The fitter's work space, kept between fits so that a fit allocates nothing. Held by the
// fitter, not thread_local: MinGW-w64 runs thread_local destructors after it has freed the
// thread's storage, which crashed the Windows build at the end of every worker thread.
struct FitScratch {
  std::vector<double> u, u_try, u_best, u_keep, s, progress, progress_fit;
};

class BezierFitter {
 public:
  BezierFitter();
  explicit BezierFitter(BezierLattices& shared);  // `shared` outlives the fitter
  ~BezierFitter();
  BezierFitter(const BezierFitter&) = delete;
  BezierFitter& operator=(const BezierFitter&) = delete;

  // One span of integer frames: progress[i - 1] is p at s = i / L, i = 1 .. L - 1, so
  // L = progress.size() + 1. `weights`, when given, receives w(i / L) of the answer.
  BezierFit fit_span(std::span<const double> progress, FitEffort effort = FitEffort::kThorough,
                     std::vector<double>* weights = nullptr);

  // Any sample times s in (0, 1) (ascending not required), progress p at each.
  BezierFit fit(std::span<const double> s, std::span<const double> progress,
                FitEffort effort = FitEffort::kThorough);

 private:
  std::unique_ptr<BezierLattices> own_;  // without shared tables
  BezierLattices* lattices_;
  FitScratch scratch_;
};

// Convenience: a fresh fitter, full refinement.
BezierFit fit_bezier(std::span<const double> s, std::span<const double> progress);

// w(s) of a curve as the fitter scores it (see the header comment), for many s.
void curve_weights(const formats::Bezier& curve, std::span<const double> s,
                   std::span<double> weights);

// A rotation span as the fitter sees it. The played rotation is q0 * exp(w * arc * axis / 2)
// with the arc of q0^-1 q1 taken the short way (arc in [0, pi], radians). Each sample q_i is
// split into its progress along that arc (the arc parameter of the nearest point on it, divided
// by `arc`) and its angle off the arc, which no curve can remove. Exactly:
//   sin^2(E/2) = sin^2(D/2) + cos^2(D/2) sin^2(arc (w - p) / 2)
// for the angle E between the played and the sampled rotation, D the off-arc angle.
struct SlerpSpan {
  double arc = 0;                // radians
  std::vector<double> progress;  // per sample (meaningless when arc is ~0)
  std::vector<double> off_arc;   // per sample, radians
};
void slerp_span(const Quat& q0, const Quat& q1, std::span<const Quat> samples, SlerpSpan& out);

// 2 sin(E/2) for the rotation error above: the distance a point at radius 1 moves.
double slerp_chord_error(double arc, double progress, double off_arc, double weight);

}  // namespace odoru::retarget
