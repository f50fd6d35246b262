#include "expressive/song_beats.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <numeric>
#include <optional>

namespace odoru::expressive {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kOnsetRate = 200;  // Hz: 5 ms hops

// In-place radix-2 FFT (size a power of two).
void fft(std::vector<std::complex<double>>& a) {
  const std::size_t n = a.size();
  for (std::size_t i = 1, j = 0; i < n; ++i) {
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (std::size_t len = 2; len <= n; len <<= 1) {
    const std::complex<double> w = std::polar(1.0, -2 * kPi / static_cast<double>(len));
    for (std::size_t i = 0; i < n; i += len) {
      std::complex<double> z = 1;
      for (std::size_t k = 0; k < len / 2; ++k) {
        const std::complex<double> u = a[i + k], v = a[i + k + len / 2] * z;
        a[i + k] = u + v;
        a[i + k + len / 2] = u - v;
        z *= w;
      }
    }
  }
}

// The song at 16-24 kHz: means of k consecutive samples (the beat lives far below 8 kHz).
std::vector<double> downmix(const formats::Song& song, double& rate) {
  const int k = std::max(1, static_cast<int>(std::floor(song.sample_rate / 16000.0)));
  rate = song.sample_rate / k;
  std::vector<double> out(song.samples.size() / static_cast<std::size_t>(k));
  for (std::size_t i = 0; i < out.size(); ++i) {
    double s = 0;
    for (int d = 0; d < k; ++d) s += song.samples[i * static_cast<std::size_t>(k) + static_cast<std::size_t>(d)];
    out[i] = s / k;
  }
  return out;
}

// Step 1: spectral flux per 5 ms hop, the hop's time being its window's centre.
std::vector<double> onset_strength(const std::vector<double>& x, double rate) {
  std::size_t n = 1;
  while (static_cast<double>(n) < 0.023 * rate) n <<= 1;
  const double hop = rate / kOnsetRate;
  const auto hops = static_cast<std::size_t>(static_cast<double>(x.size()) / hop) + 1;
  std::vector<double> window(n);
  for (std::size_t i = 0; i < n; ++i) window[i] = 0.5 - 0.5 * std::cos(2 * kPi * static_cast<double>(i) / static_cast<double>(n));
  std::vector<std::complex<double>> buf(n);
  std::vector<double> prev(n / 2 + 1, 0.0), cur(n / 2 + 1);
  std::vector<double> flux(hops, 0.0);
  for (std::size_t h = 0; h < hops; ++h) {
    const long centre = std::lround(static_cast<double>(h) * hop);
    for (std::size_t i = 0; i < n; ++i) {
      const long at = centre - static_cast<long>(n / 2) + static_cast<long>(i);
      buf[i] = at >= 0 && at < static_cast<long>(x.size()) ? x[static_cast<std::size_t>(at)] * window[i] : 0.0;
    }
    fft(buf);
    double f = 0;
    for (std::size_t b = 0; b <= n / 2; ++b) {
      cur[b] = std::log1p(1000 * std::abs(buf[b]));  // log compression: loud and soft hits both count
      f += std::max(0.0, cur[b] - prev[b]);
    }
    flux[h] = h == 0 ? 0.0 : f;
    prev.swap(cur);
  }
  // Minus the running median over 0.5 s (a steady loudness is no onset), half-wave, normalised.
  const long half = 50;
  std::vector<double> out(hops, 0.0), win;
  for (std::size_t h = 0; h < hops; ++h) {
    const auto a = static_cast<std::size_t>(std::max(0L, static_cast<long>(h) - half));
    const std::size_t b = std::min(hops, h + static_cast<std::size_t>(half) + 1);
    win.assign(flux.begin() + static_cast<long>(a), flux.begin() + static_cast<long>(b));
    std::nth_element(win.begin(), win.begin() + static_cast<long>(win.size() / 2), win.end());
    out[h] = std::max(0.0, flux[h] - win[win.size() / 2]);
  }
  double sq = 0;
  for (double v : out) sq += v * v;
  const double sd = std::sqrt(sq / static_cast<double>(std::max<std::size_t>(1, out.size())));
  if (sd > 0)
    for (double& v : out) v /= sd;
  return out;
}

// See local_tempo: the comb 1.5 times faster than the best counts as fitting as well from this
// share of the best's (170 BPM drums: 0.98).
constexpr double kTernarySlack = 0.95;
// A beat track whose onsets are as strong halfway between its beats as on them (confidence under
// this) is tracked again at twice the tempo, and kept when that is the surer track: a click at
// 185 BPM (the prior, centred on 120, halves every tempo above 170 that the comb cannot tell from
// its half: a click track never can) had confidence 0.00 at 92.5.
constexpr double kHalvedBelow = 0.1;

double tempo_prior(double bpm) {
  const double o = std::log2(bpm / 120.0);
  return std::exp(-0.5 * o * o);
}

// Step 2: the best BPM of the onset curve around hop `centre` (8 s window).
double local_tempo(const std::vector<double>& o, long centre, const SongOptions& opt) {
  const long half = static_cast<long>(4 * kOnsetRate);
  const long a = std::max(0L, centre - half), b = std::min(static_cast<long>(o.size()), centre + half);
  const long n = b - a;
  const long max_lag = std::min(n / 2, static_cast<long>(std::ceil(4 * 60 * kOnsetRate / opt.min_bpm)) + 2);
  if (n < 4 || max_lag < 4) return 0;
  double mean = 0;
  for (long i = a; i < b; ++i) mean += o[static_cast<std::size_t>(i)];
  mean /= static_cast<double>(n);
  std::vector<double> rho(static_cast<std::size_t>(max_lag + 1), 0.0);
  for (long lag = 0; lag <= max_lag; ++lag) {
    double s = 0;
    for (long i = a; i + lag < b; ++i) s += (o[static_cast<std::size_t>(i)] - mean) * (o[static_cast<std::size_t>(i + lag)] - mean);
    rho[static_cast<std::size_t>(lag)] = s / static_cast<double>(n - lag);
  }
  if (rho[0] <= 0) return 0;
  auto at = [&](double lag) {
    const auto i = static_cast<long>(std::floor(lag));
    if (i + 1 > max_lag) return 0.0;
    const double t = lag - static_cast<double>(i);
    return ((1 - t) * rho[static_cast<std::size_t>(i)] + t * rho[static_cast<std::size_t>(i + 1)]) / rho[0];
  };
  // The comb: the mean correlation at the first (up to) four multiples of the beat period; none
  // when no tooth fits the window.
  auto comb = [&](double bpm) -> std::optional<double> {
    const double period = 60 * kOnsetRate / bpm;
    const int teeth = std::min(4, static_cast<int>(std::floor(static_cast<double>(max_lag - 1) / period)));
    if (teeth < 1) return std::nullopt;
    double c = 0;
    for (int k = 1; k <= teeth; ++k) c += at(k * period);
    return c / teeth;
  };
  double best = 0, best_score = -1e300;
  for (double bpm = opt.min_bpm; bpm <= opt.max_bpm + 1e-9; bpm += 0.25) {
    const std::optional<double> c = comb(bpm);
    if (!c) continue;
    const double score = *c * tempo_prior(bpm);
    if (score > best_score) {
      best_score = score;
      best = bpm;
    }
  }
  // A reading at 2/3 of the pulse (drums with hats on the eighths at 170 BPM read as 113: its
  // comb's teeth fall on every third eighth, all onsets, and the prior favours the slower): when
  // the comb 1.5 times faster fits as well (within kTernarySlack, no prior), that is the pulse.
  if (best > 0 && best * 1.5 <= opt.max_bpm + 1e-9) {
    const std::optional<double> faster = comb(best * 1.5), found = comb(best);
    if (faster && found && *faster >= kTernarySlack * *found) best *= 1.5;
  }
  return best;
}

// Step 3: dynamic programming over hops with the local period per hop.
std::vector<double> track_beats(const std::vector<double>& o, const std::vector<double>& period) {
  const std::size_t n = o.size();
  std::vector<double> score(n, 0.0);
  std::vector<long> back(n, -1);
  // Charge of a beat interval 2x (or half) the period: 100 x (ln 2)^2 = 48, far above any onset
  // (normalised to unit deviation); 4 % off the period costs 0.16.
  constexpr double kTightness = 100;
  for (std::size_t t = 0; t < n; ++t) {
    const double p = period[t];
    double best = 0;
    long from = -1;
    const long lo = static_cast<long>(t) - static_cast<long>(std::ceil(2 * p));
    const long hi = static_cast<long>(t) - static_cast<long>(std::floor(0.5 * p));
    for (long u = std::max(0L, lo); u <= hi; ++u) {
      const double r = std::log((static_cast<double>(t) - static_cast<double>(u)) / p);
      const double v = score[static_cast<std::size_t>(u)] - kTightness * r * r;
      if (v > best) {
        best = v;
        from = u;
      }
    }
    score[t] = o[t] + best;
    back[t] = from;
  }
  // The best end within the last period.
  if (n == 0) return {};
  const long last_p = static_cast<long>(std::ceil(period[n - 1]));
  long end = static_cast<long>(n) - 1;
  for (long t = std::max(0L, static_cast<long>(n) - last_p); t < static_cast<long>(n); ++t)
    if (score[static_cast<std::size_t>(t)] > score[static_cast<std::size_t>(end)]) end = t;
  std::vector<double> beats;
  for (long t = end; t >= 0; t = back[static_cast<std::size_t>(t)]) beats.push_back(static_cast<double>(t));
  std::reverse(beats.begin(), beats.end());
  // Each beat to the onset peak within an eighth of a beat, parabolic between hops.
  for (double& b : beats) {
    const auto t = static_cast<long>(b);
    const long w = std::max(1L, std::lround(period[static_cast<std::size_t>(t)] / 8));
    long peak = t;
    for (long u = std::max(1L, t - w); u <= std::min(static_cast<long>(n) - 2, t + w); ++u)
      if (o[static_cast<std::size_t>(u)] > o[static_cast<std::size_t>(peak)]) peak = u;
    double frac = 0;
    if (peak > 0 && peak + 1 < static_cast<long>(n)) {
      const double y0 = o[static_cast<std::size_t>(peak - 1)], y1 = o[static_cast<std::size_t>(peak)],
                   y2 = o[static_cast<std::size_t>(peak + 1)];
      const double d = y0 - 2 * y1 + y2;
      if (d < 0) frac = std::clamp(0.5 * (y0 - y2) / d, -0.5, 0.5);
    }
    b = static_cast<double>(peak) + frac;
  }
  // A first beat before the music starts (the path's start on silence) is dropped.
  while (beats.size() > 2 && o[static_cast<std::size_t>(std::lround(beats.front()))] < 0.1) beats.erase(beats.begin());
  return beats;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Step 4.
std::vector<TempoSection> tempo_sections(const std::vector<double>& beats) {
  std::vector<TempoSection> out;
  std::size_t first = 0;
  auto close = [&](std::size_t last) {  // beats first..last
    if (last <= first) return;
    const double m = static_cast<double>(last - first + 1);
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (std::size_t i = first; i <= last; ++i) {
      const double x = static_cast<double>(i - first), y = beats[i];
      sx += x; sy += y; sxx += x * x; sxy += x * y;
    }
    const double slope = (m * sxy - sx * sy) / (m * sxx - sx * sx);  // seconds per beat
    out.push_back({beats[first], beats[last], slope > 0 ? 60 / slope : 0, last - first + 1});
  };
  for (std::size_t i = 1; i < beats.size(); ++i) {
    std::vector<double> iv;
    for (std::size_t k = first + 1; k <= i; ++k) iv.push_back(beats[k] - beats[k - 1]);
    const double med = median(iv);
    const double d = beats[i] - beats[i - 1];
    // Two intervals in a row off the run's median by more than 4 %: a new section at i - 1.
    if (i >= first + 3 && std::abs(d - med) > 0.04 * med && i + 1 < beats.size() &&
        std::abs(beats[i + 1] - beats[i] - med) > 0.04 * med) {
      close(i - 1);
      first = i - 1;
    }
  }
  close(beats.size() - 1);
  return out;
}

}  // namespace

SongAnalysis analyze_song(const formats::Song& song, const SongOptions& options) {
  SongAnalysis a;
  a.seconds = song.seconds();
  if (song.samples.empty() || !(song.sample_rate > 0)) return a;
  // Step 5: energy and peaks per 10 ms.
  const double hop = song.sample_rate / a.envelope_rate;
  const auto hops = static_cast<std::size_t>(static_cast<double>(song.samples.size()) / hop);
  for (std::size_t h = 0; h < hops; ++h) {
    const auto i0 = static_cast<std::size_t>(static_cast<double>(h) * hop);
    const std::size_t i1 = std::min(song.samples.size(), static_cast<std::size_t>(static_cast<double>(h + 1) * hop));
    double sq = 0;
    float pk = 0;
    for (std::size_t i = i0; i < i1; ++i) {
      sq += static_cast<double>(song.samples[i]) * song.samples[i];
      pk = std::max(pk, std::abs(song.samples[i]));
    }
    const double rms = std::sqrt(sq / static_cast<double>(std::max<std::size_t>(1, i1 - i0)));
    a.energy_db.push_back(rms > 1e-6 ? 20 * std::log10(rms) : -120.0);
    a.peak.push_back(pk);
  }
  double rate = 0;
  const std::vector<double> x = downmix(song, rate);
  a.onset = onset_strength(x, rate);
  const std::vector<double>& o = a.onset;
  // Step 2: one tempo a second, median over 5, spread over the hops.
  const auto step = static_cast<std::size_t>(kOnsetRate);
  std::vector<double> tempos;
  for (std::size_t c = 0; c < o.size(); c += step) tempos.push_back(local_tempo(o, static_cast<long>(c), options));
  // One metrical level for the whole song: a second whose tempo is twice or half the song's
  // median (within 4 %) is folded onto it (185 BPM drums read 92.5 in some seconds and 185 in
  // others, which tracked as a false tempo change 92.5 -> 188).
  {
    std::vector<double> positive;
    for (double t : tempos)
      if (t > 0) positive.push_back(t);
    const double m = median(positive);
    for (double& t : tempos) {
      if (!(t > 0 && m > 0)) continue;
      if (std::abs(t / m - 2) < 0.08) t /= 2;
      else if (std::abs(t / m - 0.5) < 0.02) t *= 2;
    }
  }
  std::vector<double> smooth(tempos.size());
  for (std::size_t i = 0; i < tempos.size(); ++i) {
    std::vector<double> w;
    for (std::size_t k = i >= 2 ? i - 2 : 0; k <= std::min(tempos.size() - 1, i + 2); ++k)
      if (tempos[k] > 0) w.push_back(tempos[k]);
    smooth[i] = w.empty() ? 120.0 : median(w);
  }
  // Steps 3 and 6: the beats at `factor` times the local tempos, and the track's confidence (the
  // onset strength on the beats against halfway between them).
  auto track = [&](double factor, double& confidence) {
    std::vector<double> period(o.size());
    for (std::size_t t = 0; t < o.size(); ++t)
      period[t] = 60 * kOnsetRate / (factor * smooth[std::min(t / step, smooth.size() - 1)]);
    std::vector<double> beats = track_beats(o, period);
    double on = 0, mid = 0;
    auto read = [&](double hopf) {
      const auto i = static_cast<std::size_t>(std::clamp(std::lround(hopf), 0L, static_cast<long>(o.size()) - 1));
      return o[i];
    };
    for (std::size_t i = 0; i + 1 < beats.size(); ++i) {
      on += read(beats[i]);
      mid += read(0.5 * (beats[i] + beats[i + 1]));
    }
    confidence = on > 0 ? std::clamp(1 - mid / on, 0.0, 1.0) : 0.0;
    return beats;
  };
  double confidence = 0;
  std::vector<double> beats = track(1, confidence);
  if (beats.size() < 2) return a;
  if (confidence < kHalvedBelow && 2 * *std::max_element(smooth.begin(), smooth.end()) <= options.max_bpm + 1e-9) {
    double doubled_confidence = 0;
    std::vector<double> doubled = track(2, doubled_confidence);
    if (doubled.size() >= 2 && doubled_confidence > confidence) {
      beats = std::move(doubled);
      confidence = doubled_confidence;
    }
  }
  for (double b : beats) a.beats.push_back(b / kOnsetRate);
  std::vector<double> tempo;
  for (std::size_t i = 1; i < a.beats.size(); ++i) tempo.push_back(60 / (a.beats[i] - a.beats[i - 1]));
  a.bpm = median(tempo);
  a.sections = tempo_sections(a.beats);
  a.confidence = confidence;
  return a;
}

Alignment align_to_beats(std::span<const double> w_in, double fps, std::span<const double> beats, double max_shift) {
  std::span<const double> w = w_in;
  Alignment out;
  const auto n = static_cast<long>(w.size());
  if (n < 3 || beats.size() < 2 || !(fps > 0)) return out;
  // Accents: a beat's running mean minus W, zero-mean, lightly smoothed (Gaussian of 1 frame).
  std::vector<double> iv;
  for (std::size_t i = 1; i < beats.size(); ++i) iv.push_back(beats[i] - beats[i - 1]);
  const long half = std::max(1L, std::lround(0.5 * median(iv) * fps));
  std::vector<double> acc(static_cast<std::size_t>(n));
  std::vector<double> w_own(w.begin(), w.end());
  w_own[0] = w_own[1];  // W(0) = 0 by definition, not a pause
  w = w_own;
  for (long f = 0; f < n; ++f) {
    double s = 0;
    long c = 0;
    for (long g = std::max(0L, f - half); g <= std::min(n - 1, f + half); ++g, ++c) s += w[static_cast<std::size_t>(g)];
    acc[static_cast<std::size_t>(f)] = s / static_cast<double>(c) - w[static_cast<std::size_t>(f)];
  }
  const double mean = std::accumulate(acc.begin(), acc.end(), 0.0) / static_cast<double>(n);
  double sq = 0;
  for (double& v : acc) {
    v -= mean;
    sq += v * v;
  }
  const double sd = std::sqrt(sq / static_cast<double>(n));
  if (!(sd > 1e-12)) return out;
  for (double& v : acc) v /= sd;
  std::vector<double> sm(acc.size());
  for (long f = 0; f < n; ++f) {
    double s = 0, ws = 0;
    for (long d = -2; d <= 2; ++d) {
      const long g = std::clamp(f + d, 0L, n - 1);
      const double k = std::exp(-0.5 * static_cast<double>(d * d));
      s += k * acc[static_cast<std::size_t>(g)];
      ws += k;
    }
    sm[static_cast<std::size_t>(f)] = s / ws;
  }
  auto accent = [&](double frame) {  // linear between frames, 0 outside the motion
    if (frame < 0 || frame > static_cast<double>(n - 1)) return 0.0;
    const auto i = static_cast<long>(std::floor(frame));
    const double t = frame - static_cast<double>(i);
    const double a = sm[static_cast<std::size_t>(i)];
    const double b = sm[static_cast<std::size_t>(std::min(i + 1, n - 1))];
    return (1 - t) * a + t * b;
  };
  auto score = [&](double offset, int* count) {
    double s = 0;
    int c = 0;
    for (double b : beats) {
      const double frame = (b - offset) * fps;
      if (frame < 0 || frame > static_cast<double>(n - 1)) continue;
      s += accent(frame + 0.5);  // W(f) is the speed over frames f-1..f: it belongs to f - 1/2
      ++c;
    }
    if (count) *count = c;
    return s;
  };
  const double step = 0.001;
  const auto steps = static_cast<long>(std::ceil(max_shift / step));
  std::vector<double> sc(static_cast<std::size_t>(2 * steps + 1));
  double best = -1e300;
  for (long i = -steps; i <= steps; ++i) {
    sc[static_cast<std::size_t>(i + steps)] = score(static_cast<double>(i) * step, nullptr);
    best = std::max(best, sc[static_cast<std::size_t>(i + steps)]);
  }
  // Local maxima within 2 % of the best: the one nearest 0.
  long pick = 0;
  double pick_abs = 1e300;
  for (long i = -steps; i <= steps; ++i) {
    const double v = sc[static_cast<std::size_t>(i + steps)];
    const bool local = (i == -steps || v >= sc[static_cast<std::size_t>(i + steps - 1)]) &&
                       (i == steps || v >= sc[static_cast<std::size_t>(i + steps + 1)]);
    if (!local || v < best - 0.02 * std::abs(best)) continue;
    if (std::abs(static_cast<double>(i)) < pick_abs) {
      pick_abs = std::abs(static_cast<double>(i));
      pick = i;
    }
  }
  double frac = 0;
  if (pick > -steps && pick < steps) {
    const double y0 = sc[static_cast<std::size_t>(pick + steps - 1)], y1 = sc[static_cast<std::size_t>(pick + steps)],
                 y2 = sc[static_cast<std::size_t>(pick + steps + 1)];
    const double d = y0 - 2 * y1 + y2;
    if (d < 0) frac = std::clamp(0.5 * (y0 - y2) / d, -0.5, 0.5);
  }
  out.offset = (static_cast<double>(pick) + frac) * step;
  int count = 0;
  const double s = score(out.offset, &count);
  out.score = count > 0 ? s / count : 0.0;
  return out;
}

retarget::BeatGrid song_grid(const SongAnalysis& song, double offset) {
  std::vector<double> t;
  for (double b : song.beats) t.push_back(b - offset);
  return retarget::grid_from_beat_times(t, song.confidence, retarget::BeatSource::kSong);
}

std::vector<double> strength_from_energy(const SongAnalysis& song, const retarget::BeatGrid& grid, double offset,
                                         std::size_t frames, double fps, double base) {
  std::vector<double> out(frames, base);
  if (!grid.valid() || song.energy_db.empty() || frames == 0) return out;
  const int bar = std::max(1, grid.beats_per_bar);
  // Bar index of each frame (bar 0 starts at beat 0 of the grid), and each bar's mean energy.
  auto bar_of = [&](std::size_t f) {
    return static_cast<long>(std::floor(grid.position(static_cast<double>(f) * 30.0 / fps) / bar));
  };
  const long first = bar_of(0), last = bar_of(frames - 1);
  std::vector<double> level(static_cast<std::size_t>(last - first + 1), -120.0);
  for (long b = first; b <= last; ++b) {
    const double t0 = grid.frame_at(static_cast<double>(b * bar)) / 30.0 + offset;  // song seconds
    const double t1 = grid.frame_at(static_cast<double>((b + 1) * bar)) / 30.0 + offset;
    double sum = 0;
    long c = 0;
    for (long h = std::lround(t0 * song.envelope_rate); h < std::lround(t1 * song.envelope_rate); ++h) {
      if (h < 0 || h >= static_cast<long>(song.energy_db.size())) continue;
      sum += std::pow(10.0, song.energy_db[static_cast<std::size_t>(h)] / 10);  // mean power
      ++c;
    }
    if (c > 0 && sum > 0) level[static_cast<std::size_t>(b - first)] = 10 * std::log10(sum / static_cast<double>(c));
  }
  std::vector<double> heard;
  for (double l : level)
    if (l > -119) heard.push_back(l);
  // The song's middle loudness: halfway between its quieter and louder quartile bars. Not the
  // median: a song of as many quiet bars as loud ones has its median on the loud group's edge,
  // and one bar more or less (a last-digit difference on a bar line) put it on the other group's.
  std::sort(heard.begin(), heard.end());
  const double mid = heard.empty() ? 0 : (heard[(heard.size() - 1) / 4] + heard[3 * (heard.size() - 1) / 4]) / 2;
  for (std::size_t f = 0; f < frames; ++f) {
    const double l = level[static_cast<std::size_t>(bar_of(f) - first)];
    const double x = l > -119 ? std::clamp((l - mid) / 6.0, -1.0, 1.0) : 0.0;
    out[f] = base * (1 + 0.5 * x);
  }
  return out;
}

}  // namespace odoru::expressive
