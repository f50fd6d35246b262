#include "expressive/tempo.h"

#include "retarget/parallel.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <complex>
#include <span>
#include <vector>

namespace odoru::expressive {
namespace {

using retarget::Quat;
using retarget::Role;
using retarget::Vec3;

constexpr double kPi = std::numbers::pi;
constexpr int kMaxTeeth = 4;  // comb teeth: lags up to 4 beats (fewer on a short take)
// Harmonics of the beat frequency in the refinement and the confidence: the two-beat period's
// (h = 1/2, 3/2, 5/2: arms and sways over two beats) and the beat's own (1, 2, 3).
constexpr std::array<double, 6> kHarmonics = {0.5, 1.0, 1.5, 2.0, 2.5, 3.0};
// Harmonics of the folded beat profile the beat offset is read from.
constexpr std::array<double, 3> kProfileHarmonics = {1.0, 2.0, 3.0};
constexpr int kSteps = 360;  // the beat's phase resolution: 1 degree

// Weight of a joint by its role: legs and hips mark the beat (the paper weights only the right
// leg for a stepping dance), the trunk and arms carry most choreographies, the extremities are
// mostly follow-through.
double role_weight(Role r) {
  switch (r) {
    case Role::kHips:
    case Role::kLeftUpperLeg: case Role::kLeftLowerLeg: case Role::kLeftFoot:
    case Role::kRightUpperLeg: case Role::kRightLowerLeg: case Role::kRightFoot:
      return 1.0;
    case Role::kSpine: case Role::kChest: case Role::kUpperChest:
    case Role::kLeftUpperArm: case Role::kLeftLowerArm:
    case Role::kRightUpperArm: case Role::kRightLowerArm:
      return 0.5;
    case Role::kNeck: case Role::kHead:
    case Role::kLeftShoulder: case Role::kRightShoulder:
    case Role::kLeftHand: case Role::kRightHand:
    case Role::kLeftToes: case Role::kRightToes:
      return 0.25;
    case Role::kNone:
    case Role::kCount:
      break;
  }
  return 0.0;
}

bool is_leg_or_hips(Role r) {
  switch (r) {
    case Role::kHips:
    case Role::kLeftUpperLeg: case Role::kLeftLowerLeg: case Role::kLeftFoot:
    case Role::kRightUpperLeg: case Role::kRightLowerLeg: case Role::kRightFoot:
      return true;
    default:
      return false;
  }
}

// The right-side role of a left-side one (kNone for roles without a side or right ones).
Role right_of(Role r) {
  const auto i = static_cast<int>(r);
  if (i >= static_cast<int>(Role::kLeftShoulder) && i <= static_cast<int>(Role::kLeftHand))
    return static_cast<Role>(i + 4);
  if (i >= static_cast<int>(Role::kLeftUpperLeg) && i <= static_cast<int>(Role::kLeftToes))
    return static_cast<Role>(i + 4);
  return Role::kNone;
}

// Three passes of a running box mean (edges replicated): a Gaussian of standard deviation sigma
// frames to within a few percent, in O(n) whatever sigma is.
void smooth(std::vector<double>& x, double sigma, std::vector<double>& tmp) {
  const auto n = static_cast<long>(x.size());
  const long h = std::lround((std::sqrt(4 * sigma * sigma + 1) - 1) / 2);
  if (n < 2 || h < 1) return;
  tmp.resize(x.size());
  const double inv = 1.0 / static_cast<double>(2 * h + 1);
  auto at = [&](long i) { return x[static_cast<std::size_t>(std::clamp(i, 0L, n - 1))]; };
  for (int pass = 0; pass < 3; ++pass) {
    double sum = 0;
    for (long k = -h; k <= h; ++k) sum += at(k);
    for (long i = 0; i < n; ++i) {
      tmp[static_cast<std::size_t>(i)] = sum * inv;
      sum += at(i + h + 1) - at(i - h);
    }
    x.swap(tmp);
  }
}

// x minus its running mean (sigma frames).
void high_pass(std::vector<double>& x, double sigma, std::vector<double>& tmp) {
  std::vector<double> mean = x;
  smooth(mean, sigma, tmp);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] -= mean[i];
}

// Rotation angle of a unit quaternion, radians in [0, pi]; accurate near 0 (unlike acos).

// Rotation vector (axis * angle, radians) of a unit quaternion, shortest way round.
Vec3 log_of(const Quat& q) {
  const double s = q.vec().norm();
  if (s < 1e-12) return 2 * q.vec();
  const double a = 2 * std::atan2(s, std::abs(q.w()));
  return (q.w() < 0 ? -a : a) / s * q.vec();
}

// Frames whose magnitude exceeds twice the 98th percentile are scaled down to it: a calibration
// T-pose at frame 0 or a marker swap is one huge jump that would otherwise hold most of the
// energy and wash out the rhythm.
void cap_outliers(Eigen::MatrixXd& x) {
  const long n = x.rows();
  if (n < 10) return;
  const Eigen::VectorXd norm = x.rowwise().norm();
  std::vector<double> sorted(norm.data(), norm.data() + n);
  const auto k = static_cast<std::size_t>(0.98 * static_cast<double>(n - 1));
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(k), sorted.end());
  const double cap = 2 * sorted[k];
  if (cap <= 0) return;
  for (long f = 0; f < n; ++f)
    if (norm[f] > cap) x.row(f) *= cap / norm[f];
}

// A signal group: frames x channels, column-major so each channel is contiguous.
struct Group {
  Eigen::MatrixXd x = {};
  std::vector<double> rho = {};  // autocorrelation normalised to rho[0] = 1, lags 0..max
  double energy = 0;             // sum of squares
  Eigen::MatrixXd product = {};  // scratch: channels x Fourier basis
};

// Unbiased autocorrelation summed over the channels, normalised to 1 at lag 0.
void autocorrelate(Group& g, long max_lag) {
  const long n = g.x.rows();
  g.rho.assign(static_cast<std::size_t>(max_lag + 1), 0.0);
  g.energy = g.x.squaredNorm();
  if (g.energy <= 0) return;
  for (long lag = 0; lag <= max_lag; ++lag) {
    const long m = n - lag;
    const double r = (g.x.topRows(m).array() * g.x.bottomRows(m).array()).sum();
    g.rho[static_cast<std::size_t>(lag)] = r / static_cast<double>(m);
  }
  const double r0 = g.rho[0];
  for (double& v : g.rho) v /= r0;
}

// rho at a fractional lag: Catmull-Rom cubic through the integer lags (rho is even in the lag).
double rho_at(const std::vector<double>& rho, double lag) {
  const auto last = static_cast<long>(rho.size()) - 1;
  auto r = [&](long i) { return rho[static_cast<std::size_t>(std::min(std::abs(i), last))]; };
  const auto i = static_cast<long>(std::floor(lag));
  const double t = lag - static_cast<double>(i);
  const double p0 = r(i - 1), p1 = r(i), p2 = r(i + 1), p3 = r(i + 2);
  return p1 + 0.5 * t * (p2 - p0 + t * (2 * p0 - 5 * p1 + 4 * p2 - p3 + t * (3 * (p1 - p2) + p3 - p0)));
}

// Autocorrelation comb: the mean of rho at the first multiples of the period.
double comb(const std::vector<double>& rho, double period, double max_lag) {
  const int teeth = std::min(kMaxTeeth, static_cast<int>(std::floor(max_lag / period)));
  if (teeth < 1) return 0;
  double s = 0;
  for (int k = 1; k <= teeth; ++k) s += rho_at(rho, k * period);
  return s / teeth;
}

// Power density at `omega` (radians per frame) from rho with a Hann lag window (Blackman-Tukey),
// scaled so a pure sinusoid of that frequency gives about 1 and white noise about 2 / lags.
// `window` holds the lag window for lags 1..max; `window_sum` = 1 + 2 * its sum.
double density(const std::vector<double>& rho, const std::vector<double>& window,
               double window_sum, double omega) {
  double sum = rho[0];
  // cos(omega L) by the Chebyshev recurrence.
  const double c1 = std::cos(omega);
  double c_prev = 1, c = c1;
  for (std::size_t lag = 1; lag < rho.size(); ++lag) {
    sum += 2 * window[lag] * rho[lag] * c;
    const double next = 2 * c1 * c - c_prev;
    c_prev = c;
    c = next;
  }
  return std::clamp(2 * sum / window_sum, 0.0, 1.0);
}

// Prior over the counted pulse: flat over 90-150 BPM (where dance music and its counted beat
// mostly lie), a Gaussian in log2(BPM) with sigma = 3/4 octave outside: 0.74 at 60 BPM, 0.96 at
// 175, 0.86 at 200. It decides near ties only (a pure knee bounce's speed pulses at twice its
// pose's rate, and both votes can be about equal).
double prior(double bpm) {
  double octaves = 0;
  if (bpm < 90) octaves = std::log2(90 / bpm);
  if (bpm > 150) octaves = std::log2(bpm / 150);
  return std::exp(-0.5 * (octaves / 0.75) * (octaves / 0.75));
}

// Fourier basis over n frames: for each harmonic h of 1/period, the columns cos and sin of
// 2 pi h f / period (by rotation, not one trigonometric call per sample).
void fourier_basis(long n, double period, std::span<const double> harmonics, Eigen::MatrixXd& b) {
  b.resize(n, static_cast<long>(2 * harmonics.size()));
  for (std::size_t k = 0; k < harmonics.size(); ++k) {
    const std::complex<double> step = std::polar(1.0, 2 * kPi * harmonics[k] / period);
    std::complex<double> z = 1;
    for (long f = 0; f < n; ++f) {
      b(f, static_cast<long>(2 * k)) = z.real();
      b(f, static_cast<long>(2 * k + 1)) = z.imag();
      z *= step;
      if ((f & 255) == 255) z /= std::abs(z);  // keep |z| = 1 over long takes
    }
  }
}

// Share of a group's energy on the basis' frequencies: a sinusoid holds 2 |X|^2 / n of it.
double share_on(Group& g, const Eigen::MatrixXd& basis) {
  if (g.energy <= 0) return 0;
  g.product.resize(g.x.cols(), basis.cols());  // allocates on the first call only
  g.product.noalias() = g.x.transpose() * basis;
  return 2 * g.product.squaredNorm() / (static_cast<double>(g.x.rows()) * g.energy);
}

// The per-frame signals, before the high-pass and the outlier cap.
struct Signals {
  long frames = 0;
  double fps = 0;
  std::vector<double> effort_all;   // Weight Effort, all weighted joints (rad/s)
  std::vector<double> effort_legs;  // Weight Effort of the legs and hips only
  std::vector<double> height;       // hips height, leg lengths
  Eigen::MatrixXd pose;             // frames x channels: rotations about their running mean
};

Signals make_signals(const retarget::Skeleton& skeleton, const retarget::Motion& motion,
                     std::size_t joints, double sigma) {
  Signals s;
  const auto n = static_cast<long>(motion.frames);
  const double fps = motion.fps;
  s.frames = n;
  s.fps = fps;
  std::vector<double> weight(joints, 0.0);
  bool any_role = false;
  for (std::size_t j = 0; j < joints; ++j) {
    weight[j] = role_weight(skeleton.joints[j].role);
    any_role = any_role || weight[j] > 0;
  }
  if (!any_role) std::fill(weight.begin(), weight.end(), 1.0);
  // Mirror partner of each left joint (-1: none); right joints with a partner are folded in.
  std::vector<int> partner(joints, -1);
  std::vector<char> folded(joints, 0);
  if (any_role) {
    for (std::size_t j = 0; j < joints; ++j) {
      const Role rr = right_of(skeleton.joints[j].role);
      if (rr == Role::kNone) continue;
      const int k = skeleton.find(rr);
      if (k >= 0 && static_cast<std::size_t>(k) < joints) {
        partner[j] = k;
        folded[static_cast<std::size_t>(k)] = 1;
      }
    }
  }

  // Hips (else the first root) and a leg length to measure its height in.
  int hips = skeleton.find(Role::kHips);
  if (hips < 0 || static_cast<std::size_t>(hips) >= joints) hips = 0;
  double leg = 0;
  for (Role r : {Role::kLeftLowerLeg, Role::kLeftFoot}) {
    const int j = skeleton.find(r);
    if (j >= 0) leg += skeleton.joints[static_cast<std::size_t>(j)].offset.norm();
  }
  if (leg < 0.05) leg = 0.8;  // metres: an adult's, when the legs are not mapped
  std::vector<int> chain;     // root ... hips
  for (int j = hips; j >= 0; j = skeleton.joints[static_cast<std::size_t>(j)].parent)
    chain.insert(chain.begin(), j);
  s.height.resize(static_cast<std::size_t>(n));
  for (long f = 0; f < n; ++f) {
    const auto fr = static_cast<std::size_t>(f);
    Vec3 p = Vec3::Zero();
    Quat q = Quat::Identity();
    for (int j : chain) {
      const auto& joint = skeleton.joints[static_cast<std::size_t>(j)];
      const auto ju = static_cast<std::size_t>(j);
      if (joint.parent < 0) {
        p = motion.root_position(fr, ju);
      } else {
        p += q * (joint.animated_offset ? motion.root_position(fr, ju) : joint.offset);
      }
      q = q * motion.rotation(fr, ju);
    }
    s.height[fr] = p.y() / leg;
  }

  std::vector<double> tmp;
  // Speeds over +-1/30 s (+-1 frame at 30 fps, +-4 at 120): a capture's per-frame jitter would
  // otherwise grow with the rate and swamp the rhythm.
  const long span = std::max(1L, std::lround(fps / 30));
  s.effort_all.assign(static_cast<std::size_t>(n), 0.0);
  s.effort_legs.assign(static_cast<std::size_t>(n), 0.0);
  // Per weighted joint: its rotation relative to its running mean (rotation vector, radians).
  std::vector<std::vector<Vec3>> rel(joints);
  for (std::size_t j = 0; j < joints; ++j) {
    if (weight[j] <= 0) continue;
    const double g = weight[j];
    const bool leg_joint = !any_role || is_leg_or_hips(skeleton.joints[j].role);
    std::array<std::vector<double>, 4> comp;
    for (auto& v : comp) v.resize(static_cast<std::size_t>(n));
    std::vector<Quat> q(static_cast<std::size_t>(n));
    Quat prev = motion.rotation(0, j);
    for (long f = 0; f < n; ++f) {
      const auto fr = static_cast<std::size_t>(f);
      Quat r = motion.rotation(fr, j);
      if (r.dot(prev) < 0) r.coeffs() = -r.coeffs();
      prev = r;
      q[fr] = r;
      for (int c = 0; c < 4; ++c) comp[static_cast<std::size_t>(c)][fr] = r.coeffs()[c];
    }
    // Running mean rotation: sign-continuous components smoothed and renormalised.
    for (auto& v : comp) smooth(v, sigma, tmp);
    rel[j].resize(static_cast<std::size_t>(n));
    for (long f = 0; f < n; ++f) {
      const auto fr = static_cast<std::size_t>(f);
      Quat mean(comp[3][fr], comp[0][fr], comp[1][fr], comp[2][fr]);
      if (mean.norm() < 1e-9) mean = q[fr];
      mean.normalize();
      rel[j][fr] = log_of(mean.conjugate() * q[fr]) * g;
      // Weight Effort, centred difference so W(f) belongs to frame f.
      const auto f0 = static_cast<std::size_t>(std::max(0L, f - span));
      const auto f1 = static_cast<std::size_t>(std::min(n - 1, f + span));
      if (f1 > f0) {
        const double v = g * retarget::rotation_angle(q[f0].conjugate() * q[f1]) * fps / static_cast<double>(f1 - f0);
        s.effort_all[fr] += v;
        if (leg_joint) s.effort_legs[fr] += v;
      }
    }
  }
  for (long f = 0; f < n; ++f) {
    // The hips' vertical speed (leg lengths per second) belongs to both Weight Efforts.
    const auto fr = static_cast<std::size_t>(f);
    const auto f0 = static_cast<std::size_t>(std::max(0L, f - span));
    const auto f1 = static_cast<std::size_t>(std::min(n - 1, f + span));
    if (f1 == f0) continue;
    const double v = std::abs(s.height[f1] - s.height[f0]) * fps / static_cast<double>(f1 - f0);
    s.effort_all[fr] += v;
    s.effort_legs[fr] += v;
  }

  // Pose channels, mirrored pairs folded: left + mirror(right), where mirroring across the
  // sagittal plane maps a rotation vector (x, y, z) to (x, -y, -z). Movements both sides make
  // together add up; movements in opposition (arms swinging, legs stepping in turn) cancel, so
  // a step on each beat reads as a beat and not as a two-beat cycle of the left leg.
  std::vector<std::size_t> cols;
  for (std::size_t j = 0; j < joints; ++j)
    if (weight[j] > 0 && !folded[j]) cols.push_back(j);
  s.pose.resize(n, static_cast<long>(3 * cols.size()));
  for (std::size_t k = 0; k < cols.size(); ++k) {
    const std::size_t j = cols[k];
    const int p = partner[j];
    for (long f = 0; f < n; ++f) {
      const auto fr = static_cast<std::size_t>(f);
      Vec3 v = rel[j][fr];
      if (p >= 0) {
        const Vec3& r = rel[static_cast<std::size_t>(p)][fr];
        v += Vec3(r.x(), -r.y(), -r.z());
      }
      s.pose.row(f).segment<3>(static_cast<long>(3 * k)) = v.transpose();
    }
  }
  return s;
}

// Means of `k` consecutive frames: above 60 fps the rhythm is all below 10 Hz, and the cost of
// the autocorrelation grows with the square of the rate.
void decimate(Signals& s, long k) {
  if (k <= 1) return;
  const long m = s.frames / k;
  auto shrink = [&](std::vector<double>& v) {
    for (long i = 0; i < m; ++i) {
      double sum = 0;
      for (long d = 0; d < k; ++d) sum += v[static_cast<std::size_t>(i * k + d)];
      v[static_cast<std::size_t>(i)] = sum / static_cast<double>(k);
    }
    v.resize(static_cast<std::size_t>(m));
  };
  shrink(s.effort_all);
  shrink(s.effort_legs);
  shrink(s.height);
  Eigen::MatrixXd pose(m, s.pose.cols());
  for (long i = 0; i < m; ++i) pose.row(i) = s.pose.middleRows(i * k, k).colwise().mean();
  s.pose = std::move(pose);
  s.frames = m;
  s.fps /= static_cast<double>(k);
}

// The refinement: a harmonic periodogram of the three signals, each weighted by its `say` in the
// pick, scanned over +-kRefine around `bpm0` (11 points) and then searched by golden section
// around the best. Returns the refined tempo; `share` is the periodogram's share of the signals'
// energy at it (0..1), the confidence's first factor.
double refine_bpm(Group& effort, Group& pose, Group& bob, const std::array<double, 3>& say, long n, double fps,
                  double bpm0, double& share) {
  // Within +-0.75 %: the comb's pick is good to about 0.2 % on a steady dance; the whole take's
  // periodogram is sharper but, on a take whose rhythm wanders, noisy: the window keeps it near.
  constexpr double kRefine = 0.0075;
  Eigen::MatrixXd basis;
  auto energy_at = [&](double bpm) {
    fourier_basis(n, 60 * fps / bpm, kHarmonics, basis);
    return say[0] * share_on(effort, basis) + say[1] * share_on(pose, basis) +
           say[2] * share_on(bob, basis);
  };
  {
    // Coarse scan (11 points) then golden section around the best.
    double lo = bpm0 * (1 - kRefine), hi = bpm0 * (1 + kRefine);
    double best_b = bpm0, best_e = -1;
    for (int i = 0; i <= 10; ++i) {
      const double bb = lo + (hi - lo) * i / 10.0;
      const double e = energy_at(bb);
      if (e > best_e) {
        best_e = e;
        best_b = bb;
      }
    }
    const double cell = (hi - lo) / 10.0;
    lo = best_b - cell;
    hi = best_b + cell;
    const double gr = (std::sqrt(5.0) - 1) / 2;
    double x1 = hi - gr * (hi - lo), x2 = lo + gr * (hi - lo);
    double e1 = energy_at(x1), e2 = energy_at(x2);
    for (int it = 0; it < 20; ++it) {
      if (e1 > e2) {
        hi = x2; x2 = x1; e2 = e1; x1 = hi - gr * (hi - lo); e1 = energy_at(x1);
      } else {
        lo = x1; x1 = x2; e1 = e2; x2 = lo + gr * (hi - lo); e2 = energy_at(x2);
      }
    }
    bpm0 = 0.5 * (lo + hi);
  }
  share = std::clamp(energy_at(bpm0), 0.0, 1.0);
  return bpm0;
}

// The beat's phase, in 1/kSteps of a period from frame 0: the signals folded over the beat
// (their first three harmonics over one period), the deepest Weight Effort minimum (the legs', the
// paper's choice, unless they hardly keep the beat), and among minima nearly as deep the one
// where the hips are lowest.
int beat_phase(const Signals& sig, long n, double period) {
  Eigen::MatrixXd basis;
  // Signals folded over the beat: their first three harmonics, evaluated over one period.
  fourier_basis(n, period, kProfileHarmonics, basis);
  auto fold = [&](const std::vector<double>& signal) {
    const Eigen::Map<const Eigen::VectorXd> v(signal.data(), n);
    const Eigen::VectorXd amp = basis.transpose() * v * (2.0 / static_cast<double>(n));
    return [amp, period](double frame) {
      double s = 0;
      for (std::size_t h = 0; h < kProfileHarmonics.size(); ++h) {
        const double a = 2 * kPi * kProfileHarmonics[h] * frame / period;
        s += amp[static_cast<long>(2 * h)] * std::cos(a) + amp[static_cast<long>(2 * h + 1)] * std::sin(a);
      }
      return s;
    };
  };
  auto sample = [&](const auto& profile) {
    std::vector<double> v(kSteps);
    for (int i = 0; i < kSteps; ++i) v[static_cast<std::size_t>(i)] = profile(period * i / kSteps);
    return v;
  };
  auto range_of = [](const std::vector<double>& v) {
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    return *hi - *lo;
  };
  const std::vector<double> w_legs = sample(fold(sig.effort_legs));
  const std::vector<double> w_all = sample(fold(sig.effort_all));
  const std::vector<double> h_prof = sample(fold(sig.height));
  // The legs' Weight Effort (the paper's choice), unless the legs hardly keep the beat.
  const std::vector<double>& w_prof = range_of(w_legs) >= 0.25 * range_of(w_all) ? w_legs : w_all;
  const double w_lo = *std::min_element(w_prof.begin(), w_prof.end());
  const double w_range = range_of(w_prof);
  // Minima nearly as deep as the lowest (a bounce stops at its bottom and at its top): the one
  // where the hips are lowest, when the hips move on the beat at all (> 0.2 % of a leg).
  const bool hips_move = range_of(h_prof) > 0.002;
  int pick = -1;
  for (int i = 0; i < kSteps; ++i) {
    const double v = w_prof[static_cast<std::size_t>(i)];
    const double before = w_prof[static_cast<std::size_t>((i + kSteps - 1) % kSteps)];
    const double after = w_prof[static_cast<std::size_t>((i + 1) % kSteps)];
    if (!(v <= before && v < after) || v - w_lo > 0.25 * w_range) continue;
    if (pick < 0) {
      pick = i;
      continue;
    }
    const double better = hips_move ? h_prof[static_cast<std::size_t>(pick)] - h_prof[static_cast<std::size_t>(i)]
                                    : w_prof[static_cast<std::size_t>(pick)] - v;
    if (better > 0) pick = i;
  }
  if (pick < 0) pick = static_cast<int>(std::min_element(w_prof.begin(), w_prof.end()) - w_prof.begin());

  return pick;
}

}  // namespace

TempoEstimate estimate_tempo(const retarget::Skeleton& skeleton, const retarget::Motion& motion,
                             double min_bpm, double max_bpm) {
  TempoEstimate out;
  if (!(min_bpm > 0 && max_bpm > min_bpm && motion.fps > 0)) return out;
  const std::size_t joints = std::min(skeleton.joints.size(), motion.joints);
  if (joints == 0 || 60 * motion.fps / max_bpm < 2) return out;
  if (static_cast<double>(motion.frames) < 2 * (60 * motion.fps / min_bpm) + 1) return out;

  // ---- signals ----------------------------------------------------------------------------
  // High-pass: subtract a running mean of sigma = half the slowest beat (0.5 s at 60 BPM), which
  // keeps 99 % of the slowest beat's frequency and removes turns and drifts.
  Signals sig = make_signals(skeleton, motion, joints, 0.5 * 60 * motion.fps / min_bpm);
  const long k = motion.fps > 60 ? static_cast<long>(std::ceil(motion.fps / 60)) : 1;
  decimate(sig, k);
  const long n = sig.frames;
  const double fps = sig.fps;
  const double longest = 60 * fps / min_bpm;  // frames per beat at min_bpm
  const double sigma = 0.5 * longest;
  std::vector<double> tmp;
  Group effort, pose, bob;
  // Cap before the high-pass so a spike does not leak into the running mean either.
  for (std::vector<double>* e : {&sig.effort_all, &sig.effort_legs}) {
    Eigen::Map<Eigen::MatrixXd> m(e->data(), n, 1);
    Eigen::MatrixXd capped = m;
    cap_outliers(capped);
    m = capped;
    high_pass(*e, sigma, tmp);
  }
  effort.x = Eigen::Map<const Eigen::MatrixXd>(sig.effort_all.data(), n, 1);
  pose.x = std::move(sig.pose);
  cap_outliers(pose.x);
  std::vector<double>& height = sig.height;
  high_pass(height, sigma, tmp);
  bob.x = Eigen::Map<const Eigen::MatrixXd>(height.data(), n, 1);
  cap_outliers(bob.x);

  // ---- autocorrelation, spectrum and comb -------------------------------------------------
  const long max_lag = std::min<long>(n / 2, static_cast<long>(std::ceil(kMaxTeeth * longest)) + 3);
  std::array<Group*, 3> groups = {&effort, &pose, &bob};
  for (Group* g : groups) autocorrelate(*g, max_lag);
  if (effort.energy <= 0 && pose.energy <= 0 && bob.energy <= 0) return out;
  std::vector<double> window(static_cast<std::size_t>(max_lag + 1), 0.0);
  double window_sum = 1;
  for (long lag = 1; lag <= max_lag; ++lag) {
    window[static_cast<std::size_t>(lag)] =
        0.5 + 0.5 * std::cos(kPi * static_cast<double>(lag) / static_cast<double>(max_lag + 1));
    window_sum += 2 * window[static_cast<std::size_t>(lag)];
  }
  const double usable = static_cast<double>(max_lag - 2);
  auto salience = [&](const Group& g, double bpm) {
    if (g.energy <= 0) return 0.0;
    const double period = 60 * fps / bpm;
    return density(g.rho, window, window_sum, 2 * kPi / period) *
           std::max(0.0, comb(g.rho, period, usable));
  };
  // The pose votes with half the weight: choreography repeats its poses over bars and phrases
  // (sways over two beats), so a pose period is weaker evidence of the pulse than the Weight
  // Effort's accents or the hips' bounce.
  constexpr double kPoseVote = 0.5;
  auto score = [&](double bpm) {
    return (salience(effort, bpm) + kPoseVote * salience(pose, bpm) + salience(bob, bpm)) / (2 + kPoseVote);
  };
  // Candidates every 0.1 BPM; the best by score x prior.
  const double step = 0.1;
  const auto count = static_cast<long>(std::floor((max_bpm - min_bpm) / step)) + 1;
  std::vector<double> raw(static_cast<std::size_t>(count));
  long best = 0;
  double best_value = -1e300;
  for (long i = 0; i < count; ++i) {
    const double bpm = min_bpm + step * static_cast<double>(i);
    raw[static_cast<std::size_t>(i)] = score(bpm);
    const double v = raw[static_cast<std::size_t>(i)] * prior(bpm);
    if (v > best_value) {
      best_value = v;
      best = i;
    }
  }
  double bpm0 = min_bpm + step * static_cast<double>(best);
  // Octave margin: the best raw score near the double and the half, against the winner's.
  auto near_max = [&](double bpm) {
    double m = -1e300;
    for (long i = 0; i < count; ++i) {
      const double cand = min_bpm + step * static_cast<double>(i);
      if (std::abs(cand - bpm) <= 0.015 * bpm) m = std::max(m, raw[static_cast<std::size_t>(i)]);
    }
    return m;
  };
  const double winner = raw[static_cast<std::size_t>(best)];
  double rival = 0;
  for (double other : {2 * bpm0, 0.5 * bpm0})
    if (other >= min_bpm && other <= max_bpm)
      rival = std::max(rival, near_max(other) * prior(other) / prior(bpm0));
  const double margin = winner > 0 ? std::clamp(1 - rival / winner, 0.0, 1.0) : 0.0;

  // ---- refinement (refine_bpm) and beat offset (beat_phase) --------------------------------
  // Each signal counts as much as it voted for the pick: one that does not keep this beat (the
  // hips of a dancer who does not bounce) neither steers the refinement nor lowers the confidence.
  std::array<double, 3> say = {salience(effort, bpm0), kPoseVote * salience(pose, bpm0),
                               salience(bob, bpm0)};
  const double said = say[0] + say[1] + say[2];
  for (double& v : say) v = said > 0 ? v / said : 1.0 / 3;
  double share = 0;
  bpm0 = refine_bpm(effort, pose, bob, say, n, fps, bpm0, share);
  const double period = 60 * fps / bpm0;
  const int pick = beat_phase(sig, n, period);

  out.bpm = bpm0;
  out.confidence = std::clamp(share * margin, 0.0, 1.0);
  // Back to the input's frames (a decimated frame is the mean of k frames: its centre).
  out.beat_offset = std::fmod(
      (period * pick / kSteps) * static_cast<double>(k) + 0.5 * static_cast<double>(k - 1),
      period * static_cast<double>(k));
  return out;
}

}  // namespace odoru::expressive

namespace odoru::expressive {

TempoTrust check_tempo(const retarget::Skeleton& skeleton, const retarget::Motion& motion, double min_bpm,
                       double max_bpm, std::size_t threads) {
  TempoTrust t;
  const std::size_t half = motion.frames / 2;
  auto part = [&](std::size_t first, std::size_t count) {
    retarget::Motion m;
    m.fps = motion.fps;
    m.resize(count, motion.joints);
    for (std::size_t f = 0; f < count; ++f)
      for (std::size_t j = 0; j < motion.joints; ++j) {
        m.rotation(f, j) = motion.rotation(first + f, j);
        m.root_position(f, j) = motion.root_position(first + f, j);
      }
    return estimate_tempo(skeleton, m, min_bpm, max_bpm);
  };
  // Three independent estimates: the whole on one thread, the halves (half as long) on another.
  retarget::detail::parallel_for(2, retarget::detail::worker_count(threads), [&](std::size_t i, std::size_t) {
    if (i == 0) {
      t.whole = estimate_tempo(skeleton, motion, min_bpm, max_bpm);
    } else {
      t.first_half = part(0, half);
      t.second_half = part(half, motion.frames - half);
    }
  });
  // A half too short to give any estimate (bpm 0) cannot contradict the whole; one that gives
  // another tempo does. At least one half must confirm it.
  auto agrees = [&](const TempoEstimate& e) { return t.whole.bpm > 0 && std::abs(e.bpm / t.whole.bpm - 1) <= 0.02; };
  auto silent = [](const TempoEstimate& e) { return !(e.bpm > 0); };
  t.halves_agree = (agrees(t.first_half) || silent(t.first_half)) && (agrees(t.second_half) || silent(t.second_half)) &&
                   !(silent(t.first_half) && silent(t.second_half));
  t.trusted = t.halves_agree && t.whole.confidence >= kTrustedConfidence;
  return t;
}

retarget::BeatGrid motion_grid(const TempoEstimate& t, double fps) {
  retarget::BeatGrid g{t.bpm, t.beat_offset * 30.0 / fps};
  g.confidence = t.confidence;
  g.source = retarget::BeatSource::kMotion;
  return g;
}

}  // namespace odoru::expressive
