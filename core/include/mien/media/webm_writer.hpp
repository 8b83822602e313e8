// WebM video with sound, written frame by frame into memory: VP9 through libvpx, Opus through
// libopus, resampled to 48 kHz by libsamplerate, in a Matroska/WebM container through
// libmatroska (Matroska's reference library).
//
// Frames are encoded as they arrive (realtime mode, no look-ahead), and the sound is encoded
// up to the end of each frame alongside it, so memory stays one frame and one Opus packet
// whatever the length; only the compressed file grows.
//
// Why not libwebm's muxer: Debian 12's libwebm-dev ships only the parser's headers
// (webm/webm_parser.h), not mkvmuxer's, so it cannot be compiled against. Why not libavformat:
// it would bring FFmpeg's whole codec tree into the server for a container of two tracks.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/media/audio.hpp"
#include "mien/media/image.hpp"

namespace mien {

// The defaults were chosen on this project's frames (docs/performance.md, "Video"): CRF 32 at
// speed 8 keeps a talking face at 512×512, 25 fps, near 40 dB PSNR in its worst frame for about
// 200 kbit/s of video (plus 64 of sound), and encodes at several times the render's rate.
inline constexpr int kMinCrf = 4, kMaxCrf = 63, kDefaultCrf = 32;
inline constexpr int kMinVideoSpeed = 5, kMaxVideoSpeed = 9, kDefaultVideoSpeed = 8;  // VP9 realtime cpu-used
inline constexpr int kMinVideoBitrate = 50, kMaxVideoBitrate = 50000;                 // kbit/s
inline constexpr int kOpusBitrate = 64000;                                            // bit/s, mono
inline constexpr int kOpusSampleRate = 48000;

struct VideoOptions {
  int width = 256, height = 256;  // any size from 1 up; odd sizes are kept (VP9 rounds its chroma planes up)
  double fps = 25.0;              // 1..120
  int crf = kDefaultCrf;          // constant quality, used when bitrate_kbps is 0
  int bitrate_kbps = 0;           // a target bitrate instead of constant quality
  int speed = kDefaultVideoSpeed;
};

// What is wrong with the options, one message per field ("crf", "speed", …); empty when fine.
std::vector<std::pair<std::string, std::string>> video_option_issues(const VideoOptions& options);

class WebmWriter {
 public:
  // `sound` starts with the first frame; without one the file has no audio track. The sound
  // is cut or padded with silence to the video's length.
  WebmWriter(const VideoOptions& options, std::optional<SoundTrack> sound);
  ~WebmWriter();
  WebmWriter(WebmWriter&&) noexcept;
  WebmWriter& operator=(WebmWriter&&) noexcept;

  // Appends one frame (opaque: alpha is ignored); it must have the writer's size. An error is
  // sticky: later calls fail too.
  Status add(const Image& frame);
  // Ends the file and hands over its bytes; the writer is spent afterwards.
  Result<std::vector<uint8_t>> finish();

  long frames() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace mien
