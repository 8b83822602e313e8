// The audio a live stream hears (docs/live.md, "Audio in"), recognised on a thread of its own,
// off the stream's: each chunk is decoded (Opus) or resampled to 16 kHz, and fed to a
// StreamingRecognizer; or, when the client sends another tool's timings for it, the timings are
// the phones. The voice's pitch is measured as it comes too, for the speaker's face. After each
// run of chunks the phones so far go to `heard` (which the stream posts back to its io_context). Chunks carry the
// stream's interrupt count, as synthesis jobs do.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "live/live_protocol.hpp"
#include "mien/base/error.hpp"
#include "mien/speech/speech.hpp"

namespace mien::live {

struct ListenTask {
  enum class Kind { audio, timing, finish };
  Kind kind = Kind::audio;
  uint64_t generation = 0;
  size_t utterance = 0;       // which of the stream's audio utterances
  AudioChunk chunk;           // audio
  double at = 0.0;            // audio, timing: seconds on the utterance's clock
  std::string cues;           // timing
  std::string voice;          // timing: words' phonemes are espeak-ng's in this voice
  bool keep_samples = false;  // for recording into the session
};

struct Heard {
  uint64_t generation = 0;
  size_t utterance = 0;
  std::vector<TimedPhoneme> phonemes;  // from the utterance's 0
  double heard = 0.0;                  // seconds the phones reach
  bool final = false;
  std::string method;            // "recognised", or the timing file's format
  std::vector<int16_t> samples;  // final and kept: the audio at kRecognitionSampleRate
  InputIssues issues;            // a chunk or timing that could not be used, named
  // The voice's pitch (Hz, 0 unvoiced) and loudness (dB) per 10 ms hop measured since the last
  // Heard, from hop `pitch_from` of the utterance on (mien/speech/prosody.hpp).
  size_t pitch_from = 0;
  std::vector<float> f0, energy;
};

// Seconds of audio in a chunk (an Opus packet's from its own header; 0 when it is no packet).
double chunk_seconds(const AudioChunk& chunk);

class AudioListener {
 public:
  using Done = std::function<void(Heard)>;
  explicit AudioListener(Done done);
  ~AudioListener();

  void push(ListenTask task);
  // Drops every chunk not yet heard (an interrupt); a finish already queued stays.
  void drop_audio();
  double queued_seconds() const;

 private:
  struct Utterance;
  void run();
  void handle(ListenTask& task, Utterance& u, bool more);  // more: chunks of it wait

  Done done_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<ListenTask> queue_;
  double queued_seconds_ = 0.0;
  bool stopping_ = false;
  std::thread thread_;  // last: it starts once the rest exists
};

}  // namespace mien::live
