#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>
#include <string>

#include <samplerate.h>
#include <sndfile.h>

#include "base/shared_library.hpp"
#include "mien/base/numbers.hpp"
#include "mien/media/audio.hpp"

namespace mien {

Error audio_error(const std::string& why) {
  return Error{"audio: " + why, ErrorCode::invalid_input, {{"/audio", why}}};
}
namespace {

// libsndfile is opened the first time a sound is read or written: linked, it and its codecs
// (FLAC, Vorbis, MPEG, LAME) were loaded by every start of `mien`.
#define MIEN_SNDFILE_FUNCTIONS(X) \
  X(sf_open_virtual)              \
  X(sf_close)                     \
  X(sf_command)                   \
  X(sf_error)                     \
  X(sf_readf_short)               \
  X(sf_strerror)                  \
  X(sf_write_short)
MIEN_LIBRARY_TABLE(SndfileApi, MIEN_SNDFILE_FUNCTIONS);

const Result<const SndfileApi*>& sndfile_library() {
  return base::load_library<SndfileApi>("libsndfile.so.1", "reading and writing sound");
}
// Only after sndfile_library() has loaded it.
const SndfileApi& sndfile() {
  return **sndfile_library();
}

// libsndfile's virtual I/O over a byte vector (writing) or a span (reading).
struct MemoryFile {
  std::vector<uint8_t> bytes;
  std::span<const uint8_t> input;
  sf_count_t position = 0;
  bool reading = false;

  sf_count_t size() const { return sf_count_t(reading ? input.size() : bytes.size()); }
};

sf_count_t file_length(void* user) {
  return static_cast<MemoryFile*>(user)->size();
}
sf_count_t file_seek(sf_count_t offset, int whence, void* user) {
  auto* f = static_cast<MemoryFile*>(user);
  const sf_count_t base = whence == SEEK_SET ? 0 : whence == SEEK_CUR ? f->position : f->size();
  f->position = std::max<sf_count_t>(0, base + offset);
  return f->position;
}
sf_count_t file_read(void* out, sf_count_t count, void* user) {
  auto* f = static_cast<MemoryFile*>(user);
  const sf_count_t available = std::max<sf_count_t>(0, f->size() - f->position);
  const sf_count_t n = std::min(count, available);
  if (n > 0) std::memcpy(out, (f->reading ? f->input.data() : f->bytes.data()) + f->position, size_t(n));
  f->position += n;
  return n;
}
sf_count_t file_write(const void* data, sf_count_t count, void* user) {
  auto* f = static_cast<MemoryFile*>(user);
  if (f->reading) return 0;
  const size_t end = size_t(f->position + count);
  if (end > f->bytes.size()) f->bytes.resize(end);
  std::memcpy(f->bytes.data() + f->position, data, size_t(count));
  f->position += count;
  return count;
}
sf_count_t file_tell(void* user) {
  return static_cast<MemoryFile*>(user)->position;
}

SF_VIRTUAL_IO memory_io() {
  return SF_VIRTUAL_IO{file_length, file_seek, file_read, file_write, file_tell};
}

// Whether the data chunk's size (WAV "data", AIFF "SSND") is more than the file holds: libsndfile
// reads such a file to where it ends and says so only in its log ("data : 116764 (should be
// 70040)"). A size of 0 or 0xFFFFFFFF is a stream's writer that never went back to fill it in.
std::optional<std::string> truncated_chunk(SNDFILE* in) {
  char log[8192] = {};
  sndfile().sf_command(in, SFC_GET_LOG_INFO, log, sizeof log);
  for (const char* chunk : {"\ndata : ", " SSND : "}) {  // (AIFF's chunks are indented under FORM)
    const char* at = std::strstr(log, chunk);
    if (!at) continue;
    unsigned long long declared = 0, holds = 0;
    if (std::sscanf(at + std::strlen(chunk), "%llu (should be %llu)", &declared, &holds) != 2) continue;
    if (declared > holds && declared != 0 && declared < 0xFFFFFFF0ull)
      return "the file is truncated: its " + std::string(chunk + 1, 4) + " chunk declares " + std::to_string(declared) +
             " bytes and " + std::to_string(holds) + " are there";
  }
  return std::nullopt;
}

// Whether an Ogg stream is cut short: its last page must be whole and carry the end-of-stream
// flag (RFC 3533 §6); libsndfile decodes up to the last whole page without a word.
bool ogg_truncated(std::span<const uint8_t> bytes) {
  const uint8_t capture[] = {'O', 'g', 'g', 'S'};
  for (size_t at = bytes.size() >= 27 ? bytes.size() - 27 : 0;; --at) {
    if (bytes.size() >= at + 27 && std::memcmp(bytes.data() + at, capture, 4) == 0) {
      const size_t segments = bytes[at + 26];
      if (bytes.size() < at + 27 + segments) return true;
      size_t body = 0;
      for (size_t i = 0; i < segments; ++i) body += bytes[at + 27 + i];
      const bool whole = bytes.size() >= at + 27 + segments + body;
      return !whole || (bytes[at + 5] & 0x04) == 0;
    }
    if (at == 0) return true;
  }
}

}  // namespace

void mix_into(SoundTrack& track, std::span<const int16_t> samples, double at_seconds) {
  const size_t first = size_t(std::max(0.0, std::round(at_seconds * track.sample_rate)));
  if (track.samples.size() < first + samples.size()) track.samples.resize(first + samples.size(), 0);
  for (size_t i = 0; i < samples.size(); ++i) {
    const int sum = int(track.samples[first + i]) + int(samples[i]);
    track.samples[first + i] = int16_t(std::clamp(sum, -32768, 32767));
  }
}

Result<std::vector<uint8_t>> encode_wav(const SoundTrack& track) {
  if (const auto& library = sndfile_library(); !library.ok()) return library.error();
  MemoryFile file;
  SF_VIRTUAL_IO io = memory_io();
  SF_INFO info{};
  info.samplerate = track.sample_rate;
  info.channels = 1;
  info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  SNDFILE* out = sndfile().sf_open_virtual(&io, SFM_WRITE, &info, &file);
  if (out == nullptr) return Error{std::string("WAV: ") + sndfile().sf_strerror(nullptr)};
  const sf_count_t written = sndfile().sf_write_short(out, track.samples.data(), sf_count_t(track.samples.size()));
  sndfile().sf_close(out);
  if (written != sf_count_t(track.samples.size())) return Error{"WAV: could not write every sample"};
  return std::move(file.bytes);
}

Result<SoundTrack> decode_audio(std::span<const uint8_t> bytes, double max_seconds) {
  if (const auto& library = sndfile_library(); !library.ok()) return library.error();
  MemoryFile file;
  file.reading = true;
  file.input = bytes;
  SF_VIRTUAL_IO io = memory_io();
  SF_INFO info{};
  SNDFILE* in = sndfile().sf_open_virtual(&io, SFM_READ, &info, &file);
  if (in == nullptr)
    return audio_error(std::string("not a sound file that can be read: ") + sndfile().sf_strerror(nullptr));
  const auto fail = [in](std::string message) -> Result<SoundTrack> {
    sndfile().sf_close(in);
    return audio_error(std::move(message));
  };
  if (info.channels < kMinAudioChannels || info.channels > kMaxAudioChannels)
    return fail(std::to_string(info.channels) + " channels; from " + std::to_string(kMinAudioChannels) + " to " +
                std::to_string(kMaxAudioChannels) + " are read");
  if (info.samplerate < kMinAudioSampleRate || info.samplerate > kMaxAudioSampleRate)
    return fail(std::to_string(info.samplerate) + " Hz; from " + std::to_string(kMinAudioSampleRate) + " to " +
                std::to_string(kMaxAudioSampleRate) + " Hz are read");
  // Read in blocks, not by the header's frame count: a stream (Ogg, a cut MP3) may not know its
  // length, and a header may lie about it.
  const double max_frames = max_seconds * info.samplerate;
  SoundTrack track;
  track.sample_rate = info.samplerate;
  std::vector<int16_t> block(size_t(4096) * size_t(info.channels));
  for (;;) {
    const sf_count_t got = sndfile().sf_readf_short(in, block.data(), 4096);
    if (got <= 0) break;
    if (double(track.samples.size() + size_t(got)) > max_frames)
      return fail("it lasts more than the " + format_number(max_seconds) + " s allowed");
    for (sf_count_t i = 0; i < got; ++i) {
      int sum = 0;
      for (int c = 0; c < info.channels; ++c) sum += block[size_t(i) * size_t(info.channels) + size_t(c)];
      track.samples.push_back(int16_t(sum / info.channels));
    }
  }
  // A file cut short reads to where it ends without complaint; the header knew its length.
  if (sndfile().sf_error(in) != SF_ERR_NO_ERROR) return fail(sndfile().sf_strerror(in));
  const bool length_known = info.frames > 0 && info.frames != SF_COUNT_MAX;
  // An MP3 without a Xing/Info header has its length estimated from its bitrate (within 1% for
  // constant bitrates): only a larger shortfall means the file is cut.
  const bool estimated = (info.format & SF_FORMAT_TYPEMASK) == SF_FORMAT_MPEG;
  const double missing = length_known ? double(info.frames) - double(track.samples.size()) : 0.0;
  if (missing > (estimated ? 0.03 * double(info.frames) : 0.0))
    return fail("the file is truncated: it ends after " + std::to_string(track.samples.size()) + " of the " +
                std::to_string(info.frames) + " frames its header declares");
  if (const auto cut = truncated_chunk(in)) return fail(*cut);
  if ((info.format & SF_FORMAT_TYPEMASK) == SF_FORMAT_OGG && ogg_truncated(bytes))
    return fail("the file is truncated: its Ogg stream ends without its end-of-stream page");
  sndfile().sf_close(in);
  if (track.samples.empty()) return audio_error("the file holds no sound");
  return track;
}

Result<SoundTrack> resample(const SoundTrack& track, int sample_rate) {
  if (track.sample_rate < 1 || sample_rate < 1) return Error{"resampling: no sample rate"};
  if (track.sample_rate == sample_rate || track.samples.empty()) {
    SoundTrack same = track;
    same.sample_rate = sample_rate;
    return same;
  }
  std::vector<float> in(track.samples.size());
  src_short_to_float_array(track.samples.data(), in.data(), int(in.size()));
  const double ratio = double(sample_rate) / track.sample_rate;
  std::vector<float> out(size_t(std::ceil(double(in.size()) * ratio)) + 16);
  SRC_DATA data{};
  data.data_in = in.data();
  data.input_frames = long(in.size());
  data.data_out = out.data();
  data.output_frames = long(out.size());
  data.src_ratio = ratio;
  if (const int e = src_simple(&data, SRC_SINC_MEDIUM_QUALITY, 1); e != 0)
    return Error{std::string("resampling: ") + src_strerror(e)};
  SoundTrack result;
  result.sample_rate = sample_rate;
  result.samples.resize(size_t(data.output_frames_gen));
  src_float_to_short_array(out.data(), result.samples.data(), int(result.samples.size()));
  return result;
}

SoundTrack sound_from(const SoundTrack& track, double seconds) {
  SoundTrack out;
  out.sample_rate = track.sample_rate;
  const double first = std::round(std::max(0.0, seconds) * track.sample_rate);
  if (first < double(track.samples.size()))
    out.samples.assign(track.samples.begin() + std::ptrdiff_t(first), track.samples.end());
  return out;
}

}  // namespace mien
