#include "expressive/dtw.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace odoru::expressive {

namespace {

// The b frames row i of a may pair with: all, or those within `band` of the corners' line.
std::pair<Eigen::Index, Eigen::Index> band_of(Eigen::Index i, Eigen::Index m, double slope, double band) {
  if (band < 0) return {0, m - 1};
  const double centre = static_cast<double>(i) * slope;
  return {std::max<Eigen::Index>(0, static_cast<Eigen::Index>(std::ceil(centre - band))),
          std::min<Eigen::Index>(m - 1, static_cast<Eigen::Index>(std::floor(centre + band)))};
}

// The band's storage: row i holds its columns lo[i]..hi[i] at i * width (the widest row's
// width); a cell outside reads as infinite (unreachable), as one did when every row was stored.
struct BandRows {
  std::vector<Eigen::Index> lo, hi;
  Eigen::Index width = 1;
  BandRows(Eigen::Index n, Eigen::Index m, double slope, double band)
      : lo(static_cast<std::size_t>(n)), hi(static_cast<std::size_t>(n)) {
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto [j0, j1] = band_of(i, m, slope, band);
      lo[static_cast<std::size_t>(i)] = j0, hi[static_cast<std::size_t>(i)] = j1;
      width = std::max(width, j1 - j0 + 1);
    }
  }
  Eigen::Index first(Eigen::Index i) const { return lo[static_cast<std::size_t>(i)]; }
  Eigen::Index last(Eigen::Index i) const { return hi[static_cast<std::size_t>(i)]; }
  bool inside(Eigen::Index i, Eigen::Index j) const { return j >= first(i) && j <= last(i); }
  std::size_t index(Eigen::Index i, Eigen::Index j) const {
    return static_cast<std::size_t>(i * width + (j - first(i)));
  }
  std::size_t cells() const { return static_cast<std::size_t>(static_cast<Eigen::Index>(lo.size()) * width); }
};

// The Euclidean distance between two rows of d features, summed in feature order (as Eigen's
// row norm sums them: the same costs, bit for bit).
double row_distance(const double* x, const double* y, Eigen::Index d) {
  double sum = 0;
  for (Eigen::Index k = 0; k < d; ++k) sum += (x[k] - y[k]) * (x[k] - y[k]);
  return std::sqrt(sum);
}

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// DtwOptions::slope_limited. Local costs are kept for the band's cells (a step passes through a
// neighbour's), and each cell remembers the step that reached it, so the path is read back
// without comparing sums. Only the band is stored (row i: its columns lo[i]..hi[i]); a cell
// outside it reads as infinite, as an unreachable one does.
DtwResult dtw_slope_limited(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double slope, double band) {
  DtwResult out;
  const Eigen::Index n = a.rows(), m = b.rows();
  const double inf = std::numeric_limits<double>::infinity();
  const BandRows band_rows(n, m, slope, band);
  auto inside = [&](Eigen::Index i, Eigen::Index j) { return band_rows.inside(i, j); };
  auto idx = [&](Eigen::Index i, Eigen::Index j) { return band_rows.index(i, j); };
  const std::size_t cells = band_rows.cells();
  std::vector<double> local(cells, inf), acc(cells, inf);
  std::vector<std::uint8_t> step(cells, 0);  // 0 diagonal, 1 through (i, j-1), 2 through (i-1, j)
  auto cost_at = [&](Eigen::Index i, Eigen::Index j) { return inside(i, j) ? local[idx(i, j)] : inf; };
  auto acc_at = [&](Eigen::Index i, Eigen::Index j) { return inside(i, j) ? acc[idx(i, j)] : inf; };
  // Rows made contiguous once (Eigen's default is column-major): the distances are a plain loop
  // over two rows, which learn's step 5b runs 30 times per pair (far faster under the
  // sanitizers than the strided row expressions).
  const Eigen::Index d = a.cols();
  const RowMajor ra = a, rb = b;
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = band_rows.first(i); j <= band_rows.last(i); ++j)
      local[idx(i, j)] = row_distance(ra.data() + i * d, rb.data() + j * d, d);
  if (!inside(0, 0) || !inside(n - 1, m - 1)) return out;
  acc[idx(0, 0)] = 2 * local[idx(0, 0)];
  for (Eigen::Index i = 1; i < n; ++i) {
    for (Eigen::Index j = std::max<Eigen::Index>(band_rows.first(i), 1); j <= band_rows.last(i); ++j) {
      const double c = local[idx(i, j)];
      double best = acc_at(i - 1, j - 1) + 2 * c;
      std::uint8_t how = 0;
      if (j >= 2) {
        const double via = acc_at(i - 1, j - 2) + 2 * cost_at(i, j - 1) + c;
        if (via < best) best = via, how = 1;
      }
      if (i >= 2) {
        const double via = acc_at(i - 2, j - 1) + 2 * cost_at(i - 1, j) + c;
        if (via < best) best = via, how = 2;
      }
      acc[idx(i, j)] = best;
      step[idx(i, j)] = how;
    }
  }
  if (!std::isfinite(acc[idx(n - 1, m - 1)])) return out;
  out.cost = acc[idx(n - 1, m - 1)];
  Eigen::Index i = n - 1, j = m - 1;
  out.path.emplace_back(static_cast<int>(i), static_cast<int>(j));
  while (i > 0 || j > 0) {
    const std::uint8_t how = step[idx(i, j)];
    if (how == 1) out.path.emplace_back(static_cast<int>(i), static_cast<int>(j - 1));
    if (how == 2) out.path.emplace_back(static_cast<int>(i - 1), static_cast<int>(j));
    i -= how == 2 ? 2 : 1;
    j -= how == 1 ? 2 : 1;
    out.path.emplace_back(static_cast<int>(i), static_cast<int>(j));
  }
  std::reverse(out.path.begin(), out.path.end());
  return out;
}

}  // namespace

DtwResult dtw(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const DtwOptions& options) {
  DtwResult out;
  const Eigen::Index n = a.rows(), m = b.rows();
  if (n == 0 || m == 0 || a.cols() != b.cols()) return out;
  const double slope = n > 1 ? static_cast<double>(m - 1) / static_cast<double>(n - 1) : 0.0;
  double band = options.band;
  // The diagonal moves `slope` b-frames per a-frame; a path step moves at most one, so the band
  // must cover the part of that beyond 1 (and one frame for rounding) to connect the corners.
  if (band >= 0) band = std::max(band, 1.0 + std::max(0.0, slope - 1.0));
  // (A single frame against several has no path with slope 1/2..2: its far corner stays
  // unreached there.)
  if (options.slope_limited) return dtw_slope_limited(a, b, slope, band);
  // Only the band is stored (BandRows), rows read contiguously, distances as Eigen's row norm.
  const double inf = std::numeric_limits<double>::infinity();
  const BandRows band_rows(n, m, slope, band);
  std::vector<double> acc(band_rows.cells(), inf);  // accumulated cost
  auto at = [&](Eigen::Index i, Eigen::Index j) -> double {
    return band_rows.inside(i, j) ? acc[band_rows.index(i, j)] : inf;
  };
  const Eigen::Index d = a.cols();
  const RowMajor ra = a, rb = b;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index j0 = band_rows.first(i), j1 = band_rows.last(i);
    double* row = acc.data() + band_rows.index(i, j0);  // row[j - j0] is cell (i, j)
    for (Eigen::Index j = j0; j <= j1; ++j) {
      double best = (i == 0 && j == 0) ? 0.0 : inf;
      if (i > 0) best = std::min(best, at(i - 1, j));
      if (j > 0) best = std::min(best, j - 1 >= j0 ? row[j - 1 - j0] : inf);
      if (i > 0 && j > 0) best = std::min(best, at(i - 1, j - 1));
      row[j - j0] = best + row_distance(ra.data() + i * d, rb.data() + j * d, d);
    }
  }
  if (!std::isfinite(at(n - 1, m - 1))) return out;
  out.cost = at(n - 1, m - 1);
  // Back from the end; on ties the diagonal first, so equal-cost paths stay near the diagonal.
  Eigen::Index i = n - 1, j = m - 1;
  out.path.emplace_back(static_cast<int>(i), static_cast<int>(j));
  while (i > 0 || j > 0) {
    if (i == 0) {
      --j;
    } else if (j == 0) {
      --i;
    } else {
      const double diag = at(i - 1, j - 1), up = at(i - 1, j), left = at(i, j - 1);
      if (diag <= up && diag <= left) {
        --i;
        --j;
      } else if (up <= left) {
        --i;
      } else {
        --j;
      }
    }
    out.path.emplace_back(static_cast<int>(i), static_cast<int>(j));
  }
  std::reverse(out.path.begin(), out.path.end());
  return out;
}

std::vector<double> measured_warp(std::span<const std::pair<int, int>> path, int a_frames) {
  const auto n = static_cast<std::size_t>(std::max(a_frames, 0));
  std::vector<double> sum(n, 0.0), count(n, 0.0);
  for (const auto& [i, j] : path) {
    if (i < 0 || static_cast<std::size_t>(i) >= n) continue;
    sum[static_cast<std::size_t>(i)] += j;
    count[static_cast<std::size_t>(i)] += 1;
  }
  std::vector<double> out(n, 0.0);
  double last = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (count[i] > 0) last = std::max(last, sum[i] / count[i]);
    out[i] = last;
  }
  return out;
}

Eigen::MatrixXd pose_features(const retarget::Motion& motion, std::span<const double> weights) {
  std::vector<std::size_t> used;
  for (std::size_t j = 0; j < motion.joints && j < weights.size(); ++j)
    if (weights[j] > 0) used.push_back(j);
  Eigen::MatrixXd out(static_cast<Eigen::Index>(motion.frames), static_cast<Eigen::Index>(9 * used.size()));
  for (std::size_t f = 0; f < motion.frames; ++f) {
    for (std::size_t u = 0; u < used.size(); ++u) {
      const Eigen::Matrix3d r = motion.rotation(f, used[u]).normalized().toRotationMatrix();
      const double s = std::sqrt(weights[used[u]]);
      for (int e = 0; e < 9; ++e)
        out(static_cast<Eigen::Index>(f), static_cast<Eigen::Index>(9 * u) + e) = s * r(e / 3, e % 3);
    }
  }
  return out;
}

Eigen::MatrixXd upsample_cubic(const Eigen::MatrixXd& samples, int factor) {
  const Eigen::Index n = samples.rows();
  if (factor < 1 || n < 2) return samples;
  const Eigen::Index rows = (n - 1) * factor + 1;
  Eigen::MatrixXd out(rows, samples.cols());
  const auto un = static_cast<std::size_t>(n);
  for (Eigen::Index c = 0; c < samples.cols(); ++c) {
    // Second derivatives M_i of the natural spline (M_0 = M_{n-1} = 0), unit spacing:
    // M_{i-1} + 4 M_i + M_{i+1} = 6 (y_{i+1} - 2 y_i + y_{i-1}); Thomas algorithm.
    std::vector<double> y(un), m2(un, 0.0), cp(un, 0.0), dp(un, 0.0);
    for (std::size_t i = 0; i < un; ++i) y[i] = samples(static_cast<Eigen::Index>(i), c);
    for (std::size_t i = 1; i + 1 < un; ++i) {
      const double rhs = 6.0 * (y[i + 1] - 2.0 * y[i] + y[i - 1]);
      const double denom = 4.0 - (i > 1 ? cp[i - 1] : 0.0);
      cp[i] = 1.0 / denom;
      dp[i] = (rhs - (i > 1 ? dp[i - 1] : 0.0)) / denom;
    }
    for (std::size_t i = un - 2; i >= 1; --i) {
      m2[i] = dp[i] - cp[i] * m2[i + 1];
      if (i == 1) break;
    }
    for (Eigen::Index r = 0; r < rows; ++r) {
      const Eigen::Index i = std::min<Eigen::Index>(r / factor, n - 2);
      const double x = static_cast<double>(r - i * factor) / factor;  // 0..1 within [i, i+1]
      const auto ui = static_cast<std::size_t>(i);
      if (x == 0.0) {
        out(r, c) = y[ui];
        continue;
      }
      const double a = 1.0 - x;
      out(r, c) = a * y[ui] + x * y[ui + 1] +
                  ((a * a * a - a) * m2[ui] + (x * x * x - x) * m2[ui + 1]) / 6.0;
    }
  }
  return out;
}

}  // namespace odoru::expressive
