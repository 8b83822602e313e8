// The live channel's messages (docs/live.md, docs/live.asyncapi.yaml): what a client sends,
// read into commands with every problem named, and the binary form of the audio sent back.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/speech/speech.hpp"

namespace mien::live {

inline constexpr const char* kSubprotocol = "mien.live.v1";

// Bounds (docs/live.md, "Limits").
inline constexpr size_t kMaxMessageBytes = 1 << 20;                 // one message in; more closes with 1009
inline constexpr size_t kMaxQueuedTextBytes = kMaxSpeechTextBytes;  // text not yet in a clause
inline constexpr size_t kMaxQueuedClauses = 32;                     // clauses waiting for synthesis
inline constexpr size_t kMaxQueuedFrames = 4;        // frames a slow reader has not taken: more are dropped
inline constexpr size_t kMaxQueuedBytes = 8u << 20;  // all a reader has not taken: more closes with 1008
inline constexpr double kMinLiveFps = 1.0, kMaxLiveFps = 60.0, kDefaultFps = 30.0;

// Timing (docs/live.md, "One clock").
inline constexpr double kAudioChunkSeconds = 0.1;      // audio goes out in chunks this long
inline constexpr double kAudioLeadSeconds = 0.3;       // and this far ahead of the clock
inline constexpr double kStartLeadSeconds = 0.02;      // an utterance starts this long after its audio is ready
inline constexpr double kInterruptFadeSeconds = 0.05;  // the mouth returns to rest over this after an interrupt

struct Command {
  enum class Kind { configure, text, flush, interrupt, end };
  Kind kind = Kind::text;
  std::string text;    // text
  bool flush = false;  // text: speak what has come even without a clause's end
  // configure: each only when given
  std::optional<std::string> voice;
  std::optional<double> rate, pitch, fps;
  std::optional<std::vector<std::string>> outputs;
  std::optional<bool> record;
};

// Reads one text message; the issues name each field that is wrong and why (none: `command`
// holds it).
InputIssues parse_command(std::string_view message, Command& command);

// The outputs a frame can carry.
inline constexpr std::string_view kFrameOutputs[] = {"parameters", "arkit"};

// An audio chunk out: "PCM1", the stream time of its first sample (float64), its sample rate
// (uint32), then 16-bit mono samples; all little-endian.
std::string encode_audio_chunk(double t, uint32_t rate, std::span<const int16_t> samples);

}  // namespace mien::live
