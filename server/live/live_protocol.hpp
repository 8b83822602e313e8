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

// Audio in (docs/live.md, "Audio in").
inline constexpr double kMaxQueuedAudioSeconds = 10.0;  // heard, not yet recognised: more is dropped
inline constexpr double kMaxAudioGapSeconds = 2.0;      // a longer gap between chunks begins new speech
inline constexpr double kAudioEndSeconds = 1.0;         // speech ends when no chunk has come for this long
inline constexpr int kMinAudioRate = 8000, kMaxAudioRate = 48000;
// Audio time a shows at stream time (arrival of the chunk at a) + this: the recogniser has heard
// that much past a by then (bench/recognition_bench.cpp --live: 68.8% of 40 ms frames right at
// 80 ms, as offline; 66.5% at 40 ms).
inline constexpr double kListenDelaySeconds = 0.1;
// Audio heard: its prosody (for the speaker's face) is found again at most this often.
inline constexpr double kProsodyEverySeconds = 0.25;
// …and while it comes, its face runs this far past what has been heard.
inline constexpr double kGrowingAudioSeconds = 1.0;

struct Command {
  enum class Kind { configure, text, flush, interrupt, end, timing };
  Kind kind = Kind::text;
  std::string text;    // text
  bool flush = false;  // text: speak what has come even without a clause's end
  // configure: each only when given
  std::optional<std::string> voice;
  std::optional<double> rate, pitch, fps;
  std::optional<std::vector<std::string>> outputs;
  std::optional<bool> record;
  std::optional<bool> marks;                   // [marks] and emoji in the text choose expressions (default true)
  std::optional<BehaviourSettings> behaviour;  // the speaker's face over what is said
  // timing: another tool's timings of the audio (a format POST …/speech imports), from `at`
  // seconds of the audio's own clock (none: where the next chunk starts)
  std::string cues;
  std::optional<double> at;
};

// An audio chunk in: "PCM1" (16-bit mono samples at `rate`) or "OPUS" (one Opus packet, mono,
// `rate` the rate it was encoded at), the time of its first sample on the audio's own clock
// (float64), its rate (uint32), then the data; all little-endian.
struct AudioChunk {
  enum class Format { pcm, opus };
  Format format = Format::pcm;
  double t = 0.0;
  uint32_t rate = 0;
  std::vector<int16_t> samples;  // pcm
  std::string packet;            // opus
};
InputIssues parse_audio_chunk(std::string_view message, AudioChunk& chunk);

// Reads one text message; the issues name each field that is wrong and why (none: `command`
// holds it).
InputIssues parse_command(std::string_view message, Command& command);

// The outputs a frame can carry.
inline constexpr std::string_view kFrameOutputs[] = {"parameters", "arkit", "shapes", "vertices"};

// An audio chunk out: "PCM1", the stream time of its first sample (float64), its sample rate
// (uint32), then 16-bit mono samples; all little-endian.
std::string encode_audio_chunk(double t, uint32_t rate, std::span<const int16_t> samples);

// A frame's vertices out: "VTX1", the frame's stream time (float64), the vertex count n (uint32),
// the box the positions are quantised in (origin and step, 3 float32 each), then n positions as
// 3 uint16 (position = origin + q × step) and n normals as 3 int8 (normal = q / 127); all
// little-endian. 40 + 9n bytes.
struct VertexBox {
  float origin[3] = {0, 0, 0};
  float step[3] = {1, 1, 1};
};
inline constexpr size_t kVertexHeaderBytes = 40, kVertexBytes = 9;
// A box around a model's rest bounds, twice their largest extent on every axis: room for the
// head to turn and the jaw to open.
VertexBox vertex_box(const float rest_min[3], const float rest_max[3]);
std::string encode_vertices(double t, const VertexBox& box, std::span<const float> positions,
                            std::span<const float> normals);

}  // namespace mien::live
