// Reading exported videos with decoders that are not ours: ffprobe and ffmpeg (Debian's ffmpeg,
// installed by script/bootstrap for the tests only), run as processes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "mien/media/image.hpp"

namespace mien::test {

struct ProbedStream {
  std::string type, codec;  // "video" / "audio"; "vp9", "opus"
  int width = 0, height = 0;
  long frames = 0;  // counted by decoding (video frames, audio packets)
  int sample_rate = 0, channels = 0;
  double start_time = 0;  // seconds
};

struct Probe {
  std::vector<ProbedStream> streams;
  double duration = 0;  // the container's, seconds
  std::string format;   // "matroska,webm"
  const ProbedStream* stream(const std::string& type) const;
};

// Fails the calling test (ADD_FAILURE) and returns an empty probe when ffprobe cannot read it.
Probe probe_media(const std::filesystem::path& file);
// Every video frame, decoded by ffmpeg to RGBA at the stream's size.
std::vector<Image> decode_video(const std::filesystem::path& file, int width, int height);
// Each video frame's presentation time in seconds, as the demuxer reads it.
std::vector<double> video_frame_times(const std::filesystem::path& file);
// The sound, decoded by ffmpeg to 48 kHz mono 16-bit.
std::vector<int16_t> decode_sound(const std::filesystem::path& file);
// PSNR over R, G and B in dB (infinity for equal images).
double psnr(const Image& a, const Image& b);

}  // namespace mien::test
