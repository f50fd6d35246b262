// The song a dance is made to (issue 12): an audio file read by libsndfile (WAV, AIFF and the
// other PCM containers, FLAC, Ogg Vorbis and Opus; MP3 where the library was built with it:
// Debian's is, the Windows build's is not), mixed down to one channel.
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

// The compressed encodings write_song makes.
enum class SongEncoding { kFlac16, kOggVorbis, kOggOpus, kMp3 };

// Encodes mono samples (-1..1) into the bytes of a file, through libsndfile (the tests' synthetic
// songs in a user's formats). Errors: this build's libsndfile has no such encoder, or refuses the
// sample rate (Opus takes 8, 12, 16, 24 or 48 kHz only).
Result<std::vector<std::uint8_t>> write_song(std::span<const float> samples, int sample_rate, SongEncoding encoding);

// The audio containers this build reads, e.g. "wav, aiff, flac, ogg, mp3" (for messages).
std::string song_formats();

// Whether the bytes begin as an MP3 file does (an ID3v2 tag, or an MPEG audio Layer III frame
// header), and whether this build reads MP3: an MP3 the build cannot read gets its own message.
bool looks_like_mp3(std::span<const std::uint8_t> bytes);
bool reads_mp3();

}  // namespace odoru::formats
