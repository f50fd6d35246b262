// The song a dance is made to (issue 12): an audio file read by libsndfile (WAV, AIFF, FLAC,
// Ogg/Vorbis where the library was built with them), mixed down to one channel.
//
// Like the motion readers it reads from bytes already in memory, so it survives any bytes:
// the header is checked by libsndfile, the sample count against kMaxSongSeconds before anything
// is allocated, and every failure is a Diagnostic (section "audio"), never an exception.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "formats/diagnostics.h"

namespace odoru::formats {

// 20 minutes: a long medley. Longer files are refused before their samples are allocated
// (20 min of 48 kHz mono floats is 230 MB).
inline constexpr double kMaxSongSeconds = 20 * 60;

struct Song {
  double sample_rate = 0;      // samples per second (Hz)
  std::vector<float> samples;  // mono, the mean of the channels, -1..1 (full scale)
  int channels = 0;            // in the file
  std::string format;          // libsndfile's name of the container, e.g. "WAV (Microsoft)"
  double seconds() const { return sample_rate > 0 ? static_cast<double>(samples.size()) / sample_rate : 0; }
};

// Reads a song from the bytes of a file. Errors: not audio libsndfile knows, no samples, a
// sample rate outside 1 kHz..384 kHz, longer than kMaxSongSeconds, a cut or damaged stream.
Result<Song> read_song(std::span<const std::uint8_t> bytes);

// Writes 16-bit PCM mono WAV bytes (the tests' synthetic songs; samples clipped to -1..1).
std::vector<std::uint8_t> write_wav16(std::span<const float> samples, int sample_rate);

// The audio containers this build reads, e.g. "wav, aiff, flac, ogg" (for messages).
std::string song_formats();

}  // namespace odoru::formats
