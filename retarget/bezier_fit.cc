// VMD Bézier fitting. See bezier_fit.h for the method.
#include "retarget/bezier_fit.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>

namespace odoru::retarget {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// The coarse lattice of x1 and x2 (VMD units 0..127).
constexpr std::array<int, 9> kCoarse = {0, 16, 32, 48, 64, 80, 96, 112, 127};
constexpr std::size_t kPairs = kCoarse.size() * kCoarse.size();
// Spans longer than this (frames) are fitted without a cached lattice.
constexpr std::size_t kMaxCachedSpan = 256;

// x(u) = ((a u + b) u + c) u for the cubic with control x1 = p1, x2 = p2 (0..1).
struct Cubic {
  double a, b, c;
  Cubic(double p1, double p2) : a(1 + 3 * p1 - 3 * p2), b(3 * p2 - 6 * p1), c(3 * p1) {}
  double value(double u) const { return ((a * u + b) * u + c) * u; }
  double slope(double u) const { return (3 * a * u + 2 * b) * u + c; }
};

// Solves x(u) = s on [0, 1] (x is non-decreasing there for controls in [0, 1]): Newton kept
// inside a bracket, bisection when a step would leave it.
double solve_u(const Cubic& x, double s, double guess) {
  if (s <= 0) return 0;
  if (s >= 1) return 1;
  double lo = 0, hi = 1;
  double u = std::clamp(guess, 0.0, 1.0);
  for (int i = 0; i < 80; ++i) {
    const double f = x.value(u) - s;
    if (std::abs(f) < 1e-13) break;
    if (f < 0)
      lo = u;
    else
      hi = u;
    if (hi - lo < 1e-15) break;
    const double d = x.slope(u);
    const double n = d > 1e-14 ? u - f / d : -1;
    u = n > lo && n < hi ? n : 0.5 * (lo + hi);
  }
  return u;
}

// A start for solve_u at s from the answer u at the previous sample s_prev (one Newton step,
// which is close when samples are dense and ascending).
inline double next_guess(const Cubic& x, double u, double s_prev, double s) {
  const double d = x.slope(u);
  return d > 1e-3 ? std::clamp(u + (s - s_prev) / d, 0.0, 1.0) : s;
}

struct Basis {
  double b1, b2, b3;  // 3(1-u)^2 u, 3(1-u) u^2, u^3
};
inline Basis basis(double u) {
  const double v = 1 - u;
  return {3 * v * v * u, 3 * v * u * u, u * u * u};
}

// SSE(y) = A11 y1^2 + 2 A12 y1 y2 + A22 y2^2 + 2 g1 y1 + 2 g2 y2 + C.
struct Quadratic {
  double a11 = 0, a12 = 0, a22 = 0, g1 = 0, g2 = 0, c = 0;
  // One sample: the curve's value b1 y1 + b2 y2 + b3 against the wanted progress p.
  void add(const Basis& b, double p) {
    const double r = b.b3 - p;
    a11 += b.b1 * b.b1;
    a12 += b.b1 * b.b2;
    a22 += b.b2 * b.b2;
    g1 += b.b1 * r;
    g2 += b.b2 * r;
    c += r * r;
  }
  double at(double y1, double y2) const {
    return a11 * y1 * y1 + 2 * a12 * y1 * y2 + a22 * y2 * y2 + 2 * g1 * y1 + 2 * g2 * y2 + c;
  }
};

// The minimum of the quadratic on [0, 1]^2 (it is convex: a Gram matrix plus constants).
void box_minimum(const Quadratic& q, double& y1, double& y2) {
  const double det = q.a11 * q.a22 - q.a12 * q.a12;
  if (det > 1e-14 * std::max(1.0, q.a11 * q.a22)) {
    y1 = (-q.g1 * q.a22 + q.g2 * q.a12) / det;
    y2 = (-q.g2 * q.a11 + q.g1 * q.a12) / det;
    if (y1 >= 0 && y1 <= 1 && y2 >= 0 && y2 <= 1) return;
  }
  // The minimum lies on an edge: each edge's own 1-D minimum, the best of the four.
  double best = kInf;
  auto consider = [&](double a, double b) {
    const double f = q.at(a, b);
    if (f < best) {
      best = f;
      y1 = a;
      y2 = b;
    }
  };
  for (double e : {0.0, 1.0}) {
    const double t2 = q.a22 > 1e-300 ? std::clamp(-(q.g2 + q.a12 * e) / q.a22, 0.0, 1.0) : 0.5;
    consider(e, t2);
    const double t1 = q.a11 > 1e-300 ? std::clamp(-(q.g1 + q.a12 * e) / q.a11, 0.0, 1.0) : 0.5;
    consider(t1, e);
  }
}

struct Scored {
  int x1 = 0, x2 = 0, y1 = 0, y2 = 0;
  double sse = kInf;
};

// The quadratic's least value on [0, 1]^2.
double minimum_value(const Quadratic& q) {
  double y1 = 0, y2 = 0;
  box_minimum(q, y1, y2);
  return q.at(y1, y2);
}

// The best integer (y1, y2) for a quadratic: the continuous optimum's 3 x 3 integer
// neighbourhood (the optimum rounded, +-1 each way, inside 0..127).
void best_integer_y(const Quadratic& q, Scored& out) {
  double c1 = 0, c2 = 0;
  box_minimum(q, c1, c2);
  const int r1 = static_cast<int>(std::lround(c1 * 127)),
            r2 = static_cast<int>(std::lround(c2 * 127));
  out.sse = kInf;
  for (int d1 = -1; d1 <= 1; ++d1) {
    const int y1 = r1 + d1;
    if (y1 < 0 || y1 > 127) continue;
    for (int d2 = -1; d2 <= 1; ++d2) {
      const int y2 = r2 + d2;
      if (y2 < 0 || y2 > 127) continue;
      const double f = q.at(y1 / 127.0, y2 / 127.0);
      if (f < out.sse) {
        out.sse = f;
        out.y1 = y1;
        out.y2 = y2;
      }
    }
  }
}

// The fitting problem: samples (s_i, p_i) and scratch space for u values.
struct Problem {
  std::span<const double> s, p;
};

// Scores integer (x1, x2): solves u_i (warm-started from `u`, which it overwrites), builds the
// quadratic in y and takes its best integer point.
Scored score_pair(const Problem& pr, int x1, int x2, std::vector<double>& u) {
  const Cubic x(x1 / 127.0, x2 / 127.0);
  Quadratic q;
  for (std::size_t i = 0; i < pr.s.size(); ++i) {
    u[i] = solve_u(x, pr.s[i], u[i]);
    q.add(basis(u[i]), pr.p[i]);
  }
  Scored out;
  out.x1 = x1;
  out.x2 = x2;
  best_integer_y(q, out);
  return out;
}

// Integer pattern search around `start` in (x1, x2), steps 8, 4, 2, 1, 8-neighbourhood.
Scored pattern_search(const Problem& pr, Scored start, std::vector<double>& u_center,
                      std::vector<double>& u_try, std::vector<double>& u_best,
                      std::initializer_list<int> steps) {
  Scored center = start;
  // u at the start point (the caller's u_center may belong to another point).
  center = score_pair(pr, center.x1, center.x2, u_center);
  int moves = 0;
  for (int step : steps) {
    for (;;) {
      Scored best = center;
      for (int d1 = -1; d1 <= 1; ++d1) {
        for (int d2 = -1; d2 <= 1; ++d2) {
          if (d1 == 0 && d2 == 0) continue;
          const int x1 = std::clamp(center.x1 + d1 * step, 0, 127);
          const int x2 = std::clamp(center.x2 + d2 * step, 0, 127);
          if (x1 == center.x1 && x2 == center.x2) continue;
          u_try = u_center;
          const Scored s = score_pair(pr, x1, x2, u_try);
          if (s.sse < best.sse - 1e-18) {
            best = s;
            u_best = u_try;
          }
        }
      }
      if (best.sse < center.sse - 1e-18 && ++moves < 200) {
        center = best;
        u_center = u_best;
      } else {
        break;
      }
    }
  }
  return center;
}

// Continuous control points (0..1) and the residuals' Jacobian for Levenberg-Marquardt.
struct Point4 {
  double x1, y1, x2, y2;
};

// SSE of a continuous curve; fills r (residuals) and J (n x 4, columns x1 y1 x2 y2) when given.
double residuals(const Problem& pr, const Point4& c, std::vector<double>& u, std::vector<double>* r,
                 std::vector<std::array<double, 4>>* jac) {
  const Cubic x(c.x1, c.x2);
  double sse = 0;
  for (std::size_t i = 0; i < pr.s.size(); ++i) {
    u[i] = solve_u(x, pr.s[i], u[i]);
    const double t = u[i], v = 1 - t;
    const Basis b = basis(t);
    const double w = b.b1 * c.y1 + b.b2 * c.y2 + b.b3;
    const double e = w - pr.p[i];
    sse += e * e;
    if (r) (*r)[i] = e;
    if (jac) {
      // dw/dx_k = y'(u) du/dx_k with du/dx_k = -B_k / x'(u) (x(u) = s held).
      const double dx =
          std::max(3 * v * v * c.x1 + 6 * v * t * (c.x2 - c.x1) + 3 * t * t * (1 - c.x2), 1e-9);
      const double dy = 3 * v * v * c.y1 + 6 * v * t * (c.y2 - c.y1) + 3 * t * t * (1 - c.y2);
      (*jac)[i] = {-dy * b.b1 / dx, b.b1, -dy * b.b2 / dx, b.b2};
    }
  }
  return sse;
}

// Levenberg-Marquardt on the four continuous control points inside [0, 1]^4. A point held at a
// bound by the gradient is left out of the step (active set), so the search can slide along
// the box's faces (P2 = P3, flat starts) instead of stalling there.
Point4 levenberg_marquardt(const Problem& pr, Point4 c, std::vector<double>& u, int iterations,
                           double stall) {
  const std::size_t n = pr.s.size();
  std::vector<double> r(n);
  std::vector<std::array<double, 4>> jac(n);
  std::vector<double> u_try = u;
  double sse = residuals(pr, c, u, &r, &jac);
  double lambda = 1e-3;
  for (int it = 0; it < iterations && sse > 1e-26; ++it) {
    Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
    Eigen::Vector4d g = Eigen::Vector4d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector4d j(jac[i][0], jac[i][1], jac[i][2], jac[i][3]);
      a.noalias() += j * j.transpose();
      g.noalias() += j * r[i];
    }
    const std::array<double, 4> at = {c.x1, c.y1, c.x2, c.y2};
    std::array<bool, 4> held{};
    for (int k = 0; k < 4; ++k) held[k] = (at[k] <= 0 && g[k] > 0) || (at[k] >= 1 && g[k] < 0);
    bool moved = false;
    while (lambda < 1e12) {
      Eigen::Matrix4d m = a;
      Eigen::Vector4d rhs = -g;
      for (int k = 0; k < 4; ++k) {
        m(k, k) += lambda * (a(k, k) + 1e-12);
        if (held[k]) {
          m.row(k).setZero();
          m.col(k).setZero();
          m(k, k) = 1;
          rhs[k] = 0;
        }
      }
      const Eigen::Vector4d d = m.ldlt().solve(rhs);
      const Point4 t{std::clamp(c.x1 + d[0], 0.0, 1.0), std::clamp(c.y1 + d[1], 0.0, 1.0),
                     std::clamp(c.x2 + d[2], 0.0, 1.0), std::clamp(c.y2 + d[3], 0.0, 1.0)};
      u_try = u;
      const double st = residuals(pr, t, u_try, nullptr, nullptr);
      if (st < sse) {
        const bool tiny = sse - st < stall * sse;
        c = t;
        u = u_try;
        sse = residuals(pr, c, u, &r, &jac);
        lambda = std::max(lambda / 3, 1e-12);
        moved = !tiny;
        break;
      }
      lambda *= 4;
    }
    if (!moved) break;
  }
  return c;
}

// The continuous best y for integer (x1, x2), with u solved into `u`.
Point4 with_best_y(const Problem& pr, int x1, int x2, std::vector<double>& u) {
  const Cubic x(x1 / 127.0, x2 / 127.0);
  Quadratic q;
  for (std::size_t i = 0; i < pr.s.size(); ++i) {
    u[i] = solve_u(x, pr.s[i], u[i]);
    q.add(basis(u[i]), pr.p[i]);
  }
  double y1 = 0, y2 = 0;
  box_minimum(q, y1, y2);
  return {x1 / 127.0, y1, x2 / 127.0, y2};
}

// Refinement from a lattice pair: continuous LM, then the integer points around its answer
// (each with its best integer y) and an integer pattern search with steps 2 and 1.
Scored refine_from(const Problem& pr, int x1, int x2, bool thorough, std::vector<double>& u,
                   std::vector<double>& u_try, std::vector<double>& u_best) {
  const Point4 c = levenberg_marquardt(pr, with_best_y(pr, x1, x2, u), u, thorough ? 100 : 12,
                                       thorough ? 1e-14 : 1e-4);
  // The integer points around the continuous answer: its floor and ceiling each way (and
  // one step further out when thorough).
  const double f1 = std::floor(c.x1 * 127), f2 = std::floor(c.x2 * 127);
  const int lo = thorough ? -1 : 0, hi = thorough ? 2 : 1;
  Scored best;
  for (int d1 = lo; d1 <= hi; ++d1) {
    for (int d2 = lo; d2 <= hi; ++d2) {
      const int a = std::clamp(static_cast<int>(f1) + d1, 0, 127);
      const int b = std::clamp(static_cast<int>(f2) + d2, 0, 127);
      u_try = u;
      const Scored s = score_pair(pr, a, b, u_try);
      if (s.sse < best.sse) {
        best = s;
        u_best = u_try;
      }
    }
  }
  u = u_best;
  if (!thorough) return best;
  return pattern_search(pr, best, u, u_try, u_best, {2, 1});
}

}  // namespace

// Per span length L: u and the basis at s_i = i / L for every lattice pair, and the data-free sums.
struct BezierLattice {
  std::size_t samples = 0;
  std::vector<Basis> basis;                 // kPairs x samples
  std::vector<std::array<double, 6>> sums;  // per pair: A11 A12 A22 S13 S23 S33
  std::vector<double> u;                    // kPairs x samples (warm starts for the refinement)
};

namespace {

// The table of spans of L = span_frames frames.
std::unique_ptr<BezierLattice> build_lattice(std::size_t span_frames) {
  auto out = std::make_unique<BezierLattice>();
  BezierLattice& l = *out;
  l.samples = span_frames - 1;
  l.basis.resize(kPairs * l.samples);
  l.u.resize(kPairs * l.samples);
  l.sums.resize(kPairs);
  for (std::size_t a = 0; a < kCoarse.size(); ++a) {
    for (std::size_t b = 0; b < kCoarse.size(); ++b) {
      const std::size_t pair = a * kCoarse.size() + b;
      const Cubic x(kCoarse[a] / 127.0, kCoarse[b] / 127.0);
      std::array<double, 6> sum{};
      for (std::size_t i = 0; i < l.samples; ++i) {
        const double s = static_cast<double>(i + 1) / static_cast<double>(span_frames);
        const double u = solve_u(x, s, s);
        const Basis bs = basis(u);
        l.u[pair * l.samples + i] = u;
        l.basis[pair * l.samples + i] = bs;
        sum[0] += bs.b1 * bs.b1;
        sum[1] += bs.b1 * bs.b2;
        sum[2] += bs.b2 * bs.b2;
        sum[3] += bs.b1 * bs.b3;
        sum[4] += bs.b2 * bs.b3;
        sum[5] += bs.b3 * bs.b3;
      }
      l.sums[pair] = sum;
    }
  }
  return out;
}

}  // namespace

BezierLattices::BezierLattices()
    : slots_(std::make_unique<std::atomic<const BezierLattice*>[]>(kMaxCachedSpan + 1)) {
  for (std::size_t i = 0; i <= kMaxCachedSpan; ++i) slots_[i].store(nullptr, std::memory_order_relaxed);
}
BezierLattices::~BezierLattices() = default;

const BezierLattice& BezierLattices::get(std::size_t span_frames) {
  std::atomic<const BezierLattice*>& slot = slots_[span_frames];
  if (const BezierLattice* l = slot.load(std::memory_order_acquire)) return *l;
  const std::lock_guard<std::mutex> lock(building_);
  if (const BezierLattice* l = slot.load(std::memory_order_relaxed)) return *l;
  owned_.push_back(build_lattice(span_frames));
  slot.store(owned_.back().get(), std::memory_order_release);
  return *owned_.back();
}

BezierFitter::BezierFitter()
    : own_(std::make_unique<BezierLattices>()), lattices_(own_.get()) {}
BezierFitter::BezierFitter(BezierLattices& shared) : lattices_(&shared) {}
BezierFitter::~BezierFitter() = default;

namespace {

// The shared driver: coarse scores per lattice pair (given as continuous-y SSE), then refine.
BezierFit finish(const Problem& pr, const std::array<double, kPairs>& coarse, FitEffort effort,
                 std::vector<double>* weights, const std::vector<double>* lattice_u, FitScratch& scratch) {
  // The best lattice pairs, best first.
  const bool refine = effort != FitEffort::kCoarse;
  const std::size_t starts = effort == FitEffort::kThorough ? 8 : 1;
  std::array<std::size_t, kPairs> order{};
  for (std::size_t k = 0; k < kPairs; ++k) order[k] = k;
  std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(starts), order.end(),
                    [&](std::size_t a, std::size_t b) { return coarse[a] < coarse[b]; });
  const std::size_t n = pr.s.size();
  std::vector<double>&u = scratch.u, &u_try = scratch.u_try, &u_best = scratch.u_best, &u_keep = scratch.u_keep;
  u.resize(n);
  u_try.resize(n);
  u_best.resize(n);
  Scored best;
  for (std::size_t k = 0; k < starts; ++k) {
    const std::size_t pair = order[k];
    for (std::size_t i = 0; i < n; ++i) u[i] = lattice_u ? (*lattice_u)[pair * n + i] : pr.s[i];
    const int x1 = kCoarse[pair / kCoarse.size()], x2 = kCoarse[pair % kCoarse.size()];
    const Scored got =
        refine ? refine_from(pr, x1, x2, effort == FitEffort::kThorough, u, u_try, u_best)
               : score_pair(pr, x1, x2, u);
    if (got.sse < best.sse) {
      best = got;
      u_keep = u;  // u of the answer's (x1, x2)
    }
  }
  BezierFit out;
  const formats::Bezier c{static_cast<std::uint8_t>(best.x1), static_cast<std::uint8_t>(best.y1),
                          static_cast<std::uint8_t>(best.x2), static_cast<std::uint8_t>(best.y2)};
  // Scores of the answer (from its u) and of the straight line; the better one wins.
  double sse = 0, mx = 0, line_sse = 0, line_max = 0;
  const double y1 = c.y1 / 127.0, y2 = c.y2 / 127.0;
  const bool line = c.x1 == c.y1 && c.x2 == c.y2;
  for (std::size_t i = 0; i < n; ++i) {
    const Basis b = basis(u_keep[i]);
    const double w = line ? pr.s[i] : b.b1 * y1 + b.b2 * y2 + b.b3;
    const double e = w - pr.p[i], l = pr.s[i] - pr.p[i];
    sse += e * e;
    mx = std::max(mx, std::abs(e));
    line_sse += l * l;
    line_max = std::max(line_max, std::abs(l));
  }
  const bool use_line = line_sse <= sse;
  out.curve = use_line ? formats::kLinearBezier : c;
  out.sse = use_line ? line_sse : sse;
  out.max_error = use_line ? line_max : mx;
  if (weights) {
    weights->resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Basis b = basis(u_keep[i]);
      (*weights)[i] = use_line || line ? pr.s[i] : b.b1 * y1 + b.b2 * y2 + b.b3;
    }
  }
  return out;
}

}  // namespace

// The progress a fit sees, on a grid of 2^-30 (9.3e-10, far below what a curve's 1/127 steps can
// follow). The fit itself is arithmetic only, so on the same inputs every platform makes the same
// choices; the inputs come from acos/atan2, whose last bit differs between glibc and the Windows
// build's C runtime, and a fit rounds its control points to whole bytes, where such a bit can
// tip 0x40 to 0x21. On the grid both builds hand the fit the same numbers (unless a value lies
// within that last bit of a grid line, about one in 10^6).
static std::span<const double> on_fit_grid(std::span<const double> progress, std::vector<double>& out) {
  out.resize(progress.size());
  for (std::size_t i = 0; i < progress.size(); ++i) out[i] = std::nearbyint(progress[i] * 0x1p30) * 0x1p-30;
  return out;
}

BezierFit BezierFitter::fit_span(std::span<const double> raw_progress, FitEffort effort,
                                 std::vector<double>* weights) {
  const std::span<const double> progress = on_fit_grid(raw_progress, scratch_.progress);
  const std::size_t n = progress.size();
  if (n == 0) {
    if (weights) weights->clear();
    return {};
  }
  const std::size_t frames = n + 1;
  std::vector<double>& s = scratch_.s;
  s.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    s[i] = static_cast<double>(i + 1) / static_cast<double>(frames);
  Problem pr{s, progress};
  if (frames > kMaxCachedSpan) {
    // Rare (a long span that still needs a curve): no table.
    BezierFit f = fit(s, progress, effort);
    if (weights) {
      weights->resize(n);
      curve_weights(f.curve, s, *weights);
    }
    return f;
  }
  const BezierLattice& l = lattices_->get(frames);
  double sp1 = 0;
  for (double p : progress) sp1 += p * p;
  std::array<double, kPairs> coarse;
  coarse.fill(kInf);
  auto score = [&](std::size_t pair) {
    if (coarse[pair] < kInf) return;
    const Basis* b = &l.basis[pair * n];
    double d1 = 0, d2 = 0, d3 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      d1 += b[i].b1 * progress[i];
      d2 += b[i].b2 * progress[i];
      d3 += b[i].b3 * progress[i];
    }
    const auto& m = l.sums[pair];
    Quadratic q;
    q.a11 = m[0];
    q.a12 = m[1];
    q.a22 = m[2];
    q.g1 = m[3] - d1;
    q.g2 = m[4] - d2;
    q.c = m[5] - 2 * d3 + sp1;
    coarse[pair] = minimum_value(q);
  };
  constexpr std::size_t side = kCoarse.size();
  if (effort == FitEffort::kThorough) {
    for (std::size_t pair = 0; pair < kPairs; ++pair) score(pair);
  } else {
    // Every other lattice point (x1, x2 in {0, 32, 64, 96, 127}), then the neighbours of the
    // best of them.
    std::size_t best = 0;
    for (std::size_t a = 0; a < side; a += 2) {
      for (std::size_t b = 0; b < side; b += 2) {
        score(a * side + b);
        if (coarse[a * side + b] < coarse[best]) best = a * side + b;
      }
    }
    const std::size_t ba = best / side, bb = best % side;
    for (std::size_t a = ba > 0 ? ba - 1 : 0; a <= std::min(side - 1, ba + 1); ++a)
      for (std::size_t b = bb > 0 ? bb - 1 : 0; b <= std::min(side - 1, bb + 1); ++b)
        score(a * side + b);
  }
  return finish(pr, coarse, effort, weights, &l.u, scratch_);
}

BezierFit BezierFitter::fit(std::span<const double> s, std::span<const double> raw_progress,
                            FitEffort effort) {
  // (fit_span passes progress already on the grid: rounding again changes nothing.)
  const std::span<const double> progress = on_fit_grid(raw_progress, scratch_.progress_fit);
  const std::size_t n = std::min(s.size(), progress.size());
  if (n == 0) return {};
  Problem pr{s.first(n), progress.first(n)};
  std::array<double, kPairs> coarse{};
  for (std::size_t pair = 0; pair < kPairs; ++pair) {
    const Cubic x(kCoarse[pair / kCoarse.size()] / 127.0, kCoarse[pair % kCoarse.size()] / 127.0);
    Quadratic q;
    for (std::size_t i = 0; i < n; ++i) {
      q.add(basis(solve_u(x, s[i], s[i])), progress[i]);
    }
    coarse[pair] = minimum_value(q);
  }
  return finish(pr, coarse, effort, nullptr, nullptr, scratch_);
}

BezierFit fit_bezier(std::span<const double> s, std::span<const double> progress) {
  BezierFitter f;
  return f.fit(s, progress, FitEffort::kThorough);
}

void curve_weights(const formats::Bezier& c, std::span<const double> s, std::span<double> w) {
  const bool line = c.x1 == c.y1 && c.x2 == c.y2;
  const Cubic x(c.x1 / 127.0, c.x2 / 127.0);
  double u = 0, s_prev = 0;
  for (std::size_t i = 0; i < s.size() && i < w.size(); ++i) {
    if (line) {
      w[i] = std::clamp(s[i], 0.0, 1.0);
      continue;
    }
    u = solve_u(x, s[i], next_guess(x, u, s_prev, s[i]));
    s_prev = s[i];
    const Basis b = basis(u);
    w[i] = b.b1 * (c.y1 / 127.0) + b.b2 * (c.y2 / 127.0) + b.b3;
  }
}

// ---- rotation spans ----------------------------------------------------------------------------

void slerp_span(const Quat& q0, const Quat& q1, std::span<const Quat> samples, SlerpSpan& out) {
  out.progress.resize(samples.size());
  out.off_arc.resize(samples.size());
  const Quat inv0 = q0.conjugate();
  Quat rel = inv0 * q1;
  if (rel.w() < 0) rel.coeffs() = -rel.coeffs();  // the short way, as the player's slerp
  const double vn = rel.vec().norm();
  out.arc = 2 * std::atan2(vn, rel.w());
  const bool still = out.arc < 1e-9;
  const Vec3 axis = still ? Vec3::UnitX() : Vec3(rel.vec() / vn);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    Quat r = inv0 * samples[i];
    if (r.w() < 0) r.coeffs() = -r.coeffs();
    if (still) {
      out.progress[i] = 0;
      out.off_arc[i] = 2 * std::atan2(r.vec().norm(), r.w());
      continue;
    }
    const double along = r.vec().dot(axis);
    const double across = (r.vec() - along * axis).norm();
    const double on = std::hypot(r.w(), along);
    out.progress[i] = 2 * std::atan2(along, r.w()) / out.arc;
    out.off_arc[i] = 2 * std::atan2(across, on);
  }
}

double slerp_chord_error(double arc, double progress, double off_arc, double weight) {
  const double sd = std::sin(0.5 * off_arc), cd = std::cos(0.5 * off_arc);
  const double sa = std::sin(0.5 * arc * (weight - progress));
  return 2 * std::sqrt(sd * sd + cd * cd * sa * sa);
}

}  // namespace odoru::retarget
