#include "formats/song.h"

#include <fmt/format.h>
#include <sndfile.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <utility>

namespace odoru::formats {
namespace {

Diagnostic audio_error(std::string what, Problem problem = Problem::kOther) {
  return {std::move(what), "audio", 0, 0, problem};
}

// libsndfile reads and writes through these, on bytes in memory (no temporary file, no path
// encoding). Reading: `bytes` is the file. Writing (write_song): the file grows in `written`;
// libsndfile seeks back to finish a header, so a write lands at `at` and grows the bytes only past
// their end.
struct MemoryFile {
  std::span<const std::uint8_t> bytes;
  std::vector<std::uint8_t>* written = nullptr;  // null: read only
  sf_count_t at = 0;
  std::span<const std::uint8_t> view() const { return written ? std::span<const std::uint8_t>(*written) : bytes; }
};

sf_count_t mem_length(void* user) { return static_cast<sf_count_t>(static_cast<MemoryFile*>(user)->view().size()); }

sf_count_t mem_seek(sf_count_t offset, int whence, void* user) {
  auto* m = static_cast<MemoryFile*>(user);
  const auto size = static_cast<sf_count_t>(m->view().size());
  sf_count_t to = offset;
  if (whence == SEEK_CUR) to = m->at + offset;
  if (whence == SEEK_END) to = size + offset;
  m->at = std::clamp<sf_count_t>(to, 0, size);
  return m->at;
}

sf_count_t mem_read(void* out, sf_count_t count, void* user) {
  auto* m = static_cast<MemoryFile*>(user);
  const std::span<const std::uint8_t> v = m->view();
  const sf_count_t n = std::clamp<sf_count_t>(count, 0, static_cast<sf_count_t>(v.size()) - m->at);
  if (n > 0) std::memcpy(out, v.data() + m->at, static_cast<std::size_t>(n));
  m->at += n;
  return n;
}

sf_count_t mem_write(const void* data, sf_count_t count, void* user) {
  auto* m = static_cast<MemoryFile*>(user);
  if (!m->written || count <= 0) return 0;
  const auto end = static_cast<std::size_t>(m->at + count);
  if (end > m->written->size()) m->written->resize(end);
  std::memcpy(m->written->data() + m->at, data, static_cast<std::size_t>(count));
  m->at += count;
  return count;
}

sf_count_t mem_tell(void* user) { return static_cast<MemoryFile*>(user)->at; }

void put16(std::vector<std::uint8_t>& v, unsigned x) {
  v.push_back(static_cast<std::uint8_t>(x & 0xff));
  v.push_back(static_cast<std::uint8_t>((x >> 8) & 0xff));
}
void put32(std::vector<std::uint8_t>& v, std::uint32_t x) {
  put16(v, x & 0xffff);
  put16(v, x >> 16);
}

}  // namespace

Result<Song> read_song(std::span<const std::uint8_t> bytes) {
  if (bytes.empty()) return audio_error("the file is empty", Problem::kNotThisFormat);
  MemoryFile file{bytes};
  SF_VIRTUAL_IO io{mem_length, mem_seek, mem_read, mem_write, mem_tell};
  SF_INFO info{};
  SNDFILE* sf = sf_open_virtual(&io, SFM_READ, &info, &file);
  if (!sf && looks_like_mp3(bytes) && !reads_mp3())
    return audio_error(fmt::format("an MP3 file, which this build does not read (it reads {})", song_formats()),
                       Problem::kNotThisFormat);
  if (!sf)
    return audio_error(fmt::format("not a song this build reads ({}): {}", song_formats(), sf_strerror(nullptr)),
                       Problem::kNotThisFormat);
  struct Closer {
    SNDFILE* f;
    ~Closer() { sf_close(f); }
  } closer{sf};
  if (info.channels < 1 || info.channels > 64)
    return audio_error(fmt::format("{} channels; expected 1 to 64", info.channels));
  if (info.samplerate < 1000 || info.samplerate > 384000)
    return audio_error(fmt::format("sample rate {} Hz; expected 1000 to 384000", info.samplerate));
  if (info.frames <= 0) return audio_error("the song has no samples");
  const double seconds = static_cast<double>(info.frames) / info.samplerate;
  if (seconds > kMaxSongSeconds)
    return audio_error(fmt::format("the song lasts {:.0f} s; at most {:.0f} s is read", seconds, kMaxSongSeconds),
                       Problem::kTooLarge);

  Song song;
  song.sample_rate = info.samplerate;
  song.channels = info.channels;
  SF_FORMAT_INFO fi{};
  fi.format = info.format & SF_FORMAT_TYPEMASK;
  if (sf_command(sf, SFC_GET_FORMAT_INFO, &fi, sizeof fi) == 0 && fi.name) song.format = fi.name;
  song.samples.reserve(static_cast<std::size_t>(info.frames));
  // Blocks of 4096 frames, each mixed down as it comes (the interleaved file never sits in memory).
  constexpr sf_count_t kBlock = 4096;
  std::vector<float> block(static_cast<std::size_t>(kBlock * info.channels));
  const float inv = 1.0f / static_cast<float>(info.channels);
  for (;;) {
    const sf_count_t got = sf_readf_float(sf, block.data(), kBlock);
    if (got <= 0) break;
    for (sf_count_t i = 0; i < got; ++i) {
      float sum = 0;
      for (int c = 0; c < info.channels; ++c) sum += block[static_cast<std::size_t>(i * info.channels + c)];
      const float v = sum * inv;
      song.samples.push_back(std::isfinite(v) ? std::clamp(v, -1.0f, 1.0f) : 0.0f);
    }
    if (song.samples.size() >= static_cast<std::size_t>(info.frames)) break;
  }
  if (sf_error(sf) != SF_ERR_NO_ERROR && song.samples.empty())
    return audio_error(fmt::format("the audio data cannot be read: {}", sf_strerror(sf)));
  if (song.samples.empty()) return audio_error("the song has no samples", Problem::kCut);
  return song;
}

std::vector<std::uint8_t> write_wav16(std::span<const float> samples, int sample_rate) {
  std::vector<std::uint8_t> v;
  const auto data = static_cast<std::uint32_t>(2 * samples.size());
  v.insert(v.end(), {'R', 'I', 'F', 'F'});
  put32(v, 36 + data);
  v.insert(v.end(), {'W', 'A', 'V', 'E', 'f', 'm', 't', ' '});
  put32(v, 16);
  put16(v, 1);  // PCM
  put16(v, 1);  // mono
  put32(v, static_cast<std::uint32_t>(sample_rate));
  put32(v, static_cast<std::uint32_t>(2 * sample_rate));
  put16(v, 2);
  put16(v, 16);
  v.insert(v.end(), {'d', 'a', 't', 'a'});
  put32(v, data);
  for (float s : samples) {
    const long q = std::lround(std::clamp(s, -1.0f, 1.0f) * 32767.0f);
    put16(v, static_cast<unsigned>(static_cast<std::int16_t>(q)) & 0xffffu);
  }
  return v;
}

Result<std::vector<std::uint8_t>> write_song(std::span<const float> samples, int sample_rate, SongEncoding encoding) {
  SF_INFO info{};
  info.samplerate = sample_rate;
  info.channels = 1;
  switch (encoding) {
    case SongEncoding::kFlac16: info.format = SF_FORMAT_FLAC | SF_FORMAT_PCM_16; break;
    case SongEncoding::kOggVorbis: info.format = SF_FORMAT_OGG | SF_FORMAT_VORBIS; break;
    case SongEncoding::kOggOpus: info.format = SF_FORMAT_OGG | SF_FORMAT_OPUS; break;
    case SongEncoding::kMp3: info.format = SF_FORMAT_MPEG | SF_FORMAT_MPEG_LAYER_III; break;
  }
  std::vector<std::uint8_t> written;
  MemoryFile file{{}, &written};
  SF_VIRTUAL_IO io{mem_length, mem_seek, mem_read, mem_write, mem_tell};
  SNDFILE* sf = sf_open_virtual(&io, SFM_WRITE, &info, &file);
  if (!sf) return audio_error(fmt::format("this build cannot write it: {}", sf_strerror(nullptr)));
  // Blocks of 4096 frames: libsndfile hands each write to libvorbis whole, whose pre-extrapolation
  // takes a copy of its buffer on the stack (alloca), 4 bytes a sample: a 24 s song at 24 kHz in
  // one write is 2.3 MB, past the 1 MB stack of a Windows thread.
  constexpr std::size_t kBlock = 4096;
  std::string error;
  std::vector<float> block;
  for (std::size_t at = 0; at < samples.size() && error.empty(); at += kBlock) {
    block.assign(samples.begin() + static_cast<std::ptrdiff_t>(at),
                 samples.begin() + static_cast<std::ptrdiff_t>(std::min(samples.size(), at + kBlock)));
    for (float& v : block) v = std::clamp(v, -1.0f, 1.0f);
    const auto n = static_cast<sf_count_t>(block.size());
    if (sf_writef_float(sf, block.data(), n) != n) error = sf_strerror(sf);
  }
  if (sf_close(sf) != 0 && error.empty()) return audio_error("the encoder did not finish the file");
  if (!error.empty()) return audio_error(fmt::format("the encoder refused the samples: {}", error));
  return written;
}

bool looks_like_mp3(std::span<const std::uint8_t> b) {
  if (b.size() >= 3 && b[0] == 'I' && b[1] == 'D' && b[2] == '3') return true;
  // A frame header: 11 sync bits, a version other than the reserved 01, layer bits 01 (Layer III).
  return b.size() >= 2 && b[0] == 0xff && (b[1] & 0xe0) == 0xe0 && (b[1] & 0x18) != 0x08 && (b[1] & 0x06) == 0x02;
}

bool reads_mp3() { return song_formats().find("mp3") != std::string::npos; }

std::string song_formats() {
  // libsndfile's list of the containers it was built with (sorted by name; a codec left out of
  // the build drops its container: FLAC, OGG, MPEG), named as songs' files are named.
  int count = 0;
  sf_command(nullptr, SFC_GET_FORMAT_MAJOR_COUNT, &count, sizeof count);
  std::vector<int> majors;
  for (int i = 0; i < count; ++i) {
    SF_FORMAT_INFO fi{};
    fi.format = i;
    if (sf_command(nullptr, SFC_GET_FORMAT_MAJOR, &fi, sizeof fi) == 0) majors.push_back(fi.format & SF_FORMAT_TYPEMASK);
  }
  const std::pair<int, const char*> named[] = {
      {SF_FORMAT_WAV, "wav"}, {SF_FORMAT_AIFF, "aiff"}, {SF_FORMAT_FLAC, "flac"}, {SF_FORMAT_OGG, "ogg"}, {SF_FORMAT_MPEG, "mp3"}};
  std::string out;
  for (const auto& [format, name] : named)
    if (std::find(majors.begin(), majors.end(), format) != majors.end()) out += (out.empty() ? "" : ", ") + std::string(name);
  return out.empty() ? std::string("wav") : out;
}

}  // namespace odoru::formats
