#include <algorithm>
#include <cmath>
#include <cstring>

#include <samplerate.h>
#include <sndfile.h>

#include "mien/audio.hpp"

namespace mien {
namespace {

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
  MemoryFile file;
  SF_VIRTUAL_IO io = memory_io();
  SF_INFO info{};
  info.samplerate = track.sample_rate;
  info.channels = 1;
  info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  SNDFILE* out = sf_open_virtual(&io, SFM_WRITE, &info, &file);
  if (out == nullptr) return Error{std::string("WAV: ") + sf_strerror(nullptr)};
  const sf_count_t written = sf_write_short(out, track.samples.data(), sf_count_t(track.samples.size()));
  sf_close(out);
  if (written != sf_count_t(track.samples.size())) return Error{"WAV: could not write every sample"};
  return std::move(file.bytes);
}

Result<SoundTrack> decode_audio(std::span<const uint8_t> bytes) {
  MemoryFile file;
  file.reading = true;
  file.input = bytes;
  SF_VIRTUAL_IO io = memory_io();
  SF_INFO info{};
  SNDFILE* in = sf_open_virtual(&io, SFM_READ, &info, &file);
  if (in == nullptr) return Error{std::string("audio: ") + sf_strerror(nullptr), ErrorCode::invalid_input};
  if (info.channels < 1 || info.channels > 16 || info.samplerate < 1000 || info.samplerate > 384000) {
    sf_close(in);
    return Error{"audio: unsupported channel count or sample rate", ErrorCode::invalid_input};
  }
  std::vector<int16_t> interleaved(size_t(info.frames) * size_t(info.channels));
  const sf_count_t got = sf_readf_short(in, interleaved.data(), info.frames);
  sf_close(in);
  SoundTrack track;
  track.sample_rate = info.samplerate;
  track.samples.resize(size_t(std::max<sf_count_t>(0, got)));
  for (size_t i = 0; i < track.samples.size(); ++i) {
    int sum = 0;
    for (int c = 0; c < info.channels; ++c) sum += interleaved[i * size_t(info.channels) + size_t(c)];
    track.samples[i] = int16_t(sum / info.channels);
  }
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
