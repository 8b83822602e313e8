// Sound tracks: 16-bit mono PCM, and WAV files of them (through libsndfile).
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "mien/base/error.hpp"

namespace mien {

struct SoundTrack {
  int sample_rate = 22050;
  std::vector<int16_t> samples;

  double seconds() const { return sample_rate > 0 ? double(samples.size()) / sample_rate : 0.0; }
};

// Adds `samples` into `track` from `at_seconds` on (growing it as needed), saturating.
void mix_into(SoundTrack& track, std::span<const int16_t> samples, double at_seconds);

// The track at another sample rate, through libsamplerate (sinc, medium quality).
Result<SoundTrack> resample(const SoundTrack& track, int sample_rate);

// The track from `seconds` on (empty past its end).
SoundTrack sound_from(const SoundTrack& track, double seconds);

// A RIFF/WAVE file of the track (PCM, 16-bit).
Result<std::vector<uint8_t>> encode_wav(const SoundTrack& track);
// A sound file that cannot be used: invalid_input, "audio: <why>", at the pointer /audio (the
// form part or field that carries a recording).
Error audio_error(const std::string& why);

// What decode_audio reads: libsndfile's formats (WAV, FLAC, Ogg Vorbis and Opus, MP3, AIFF…)
// with these channel counts (mixed down) and sample rates.
inline constexpr int kMinAudioChannels = 1, kMaxAudioChannels = 16;
inline constexpr int kMinAudioSampleRate = 8000, kMaxAudioSampleRate = 192000;

// Reads any format libsndfile knows, mixed down to mono 16-bit. A file that is not sound, is
// cut short of the length its header declares, holds no samples or lasts longer than
// `max_seconds` is invalid_input, with libsndfile's reason where it gives one (audio_error).
Result<SoundTrack> decode_audio(std::span<const uint8_t> bytes,
                                double max_seconds = std::numeric_limits<double>::infinity());

}  // namespace mien
