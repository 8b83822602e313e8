// Phones and their times from recorded speech, through PocketSphinx 5prealpha (the generation
// Rhubarb Lip Sync builds on) and its US English acoustic model (docs/speech.md, "Audio in").
//
// Without a transcript the phones come from free recognition with the model's phone language
// model; with one, the transcript's phonemes (espeak-ng's, in any of its languages) are aligned
// to the audio: a finite-state grammar that is the chain of their nearest English phones, with
// silence allowed between any two, so the search can only place them, not choose them.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/media/audio.hpp"
#include "mien/speech/speech.hpp"

struct ps_decoder_s;

namespace mien {

inline constexpr int kRecognitionSampleRate = 16000;  // what the en-us model was trained on

struct RecognizedSpeech {
  std::vector<TimedPhoneme> phonemes;  // IPA, pauses as ""; seconds from the start of the audio
  std::string method;                  // "aligned" (to the transcript) or "recognised"
  std::string note;                    // why an alignment fell back to recognition, if it did
  double seconds = 0.0;                // the audio's length
};

// Called with the fraction done, from the thread that recognises.
using RecognitionProgress = std::function<void(double)>;

// A recognition is a function of its input alone: each recording is decoded as a stream of its
// own, so what a recogniser did before (other recordings, languages, failures) never changes
// what it finds in the next one.
class PhoneRecognizer {
 public:
  // One decoder for the process, loaded on first use; calls take turns (PocketSphinx decoders
  // are not thread-safe, and one recognition already keeps a core busy).
  static PhoneRecognizer& instance();
  // A recogniser of its own (tests and benchmarks compare it with the shared one); it loads its
  // model on first use, as the shared one does.
  PhoneRecognizer() = default;
  PhoneRecognizer(const PhoneRecognizer&) = delete;
  PhoneRecognizer& operator=(const PhoneRecognizer&) = delete;
  ~PhoneRecognizer();

  // Ok when PocketSphinx's model is installed ($MIEN_POCKETSPHINX_MODEL, else Debian's
  // pocketsphinx-en-us); the error says what is missing. Once it has loaded, this does not wait
  // for a recognition in progress.
  Status available();
  Result<RecognizedSpeech> recognize(const SoundTrack& audio, const RecognitionProgress& progress = {});
  // `phonemes` are IPA symbols in order, "" where a pause may fall (espeak-ng's pauses of the
  // transcript; the start and the end always may). When the audio cannot be made to fit them
  // (another text, or too little of it), this recognises freely and says so in `note`.
  Result<RecognizedSpeech> align(const SoundTrack& audio, const std::vector<std::string>& phonemes,
                                 const RecognitionProgress& progress = {});

 private:
  Status open();  // with mutex_ held
  Result<std::vector<int16_t>> prepare(const SoundTrack& audio) const;
  Status decode(const std::vector<int16_t>& samples, const RecognitionProgress& progress);
  Result<std::optional<RecognizedSpeech>> align_pass(const std::vector<int16_t>& samples, double seconds,
                                                     const std::vector<std::pair<std::string, size_t>>& chain,
                                                     const std::vector<int>& pauses,
                                                     const std::vector<std::string>& phonemes, bool skips,
                                                     const RecognitionProgress& progress);

  std::mutex mutex_;
  ps_decoder_s* decoder_ = nullptr;
  std::string open_error_;
  bool opened_ = false;
  std::atomic<bool> ready_ = false;  // the decoder loaded
};

// Phones of speech as it arrives (the live channel's audio in, docs/live.md): PocketSphinx's phone
// loop fed a piece at a time. A stream has no whole whose mean its features could be normalised
// by, as a recording's are: each frame is normalised by the mean of the frames before it (from
// the model's own starting mean). The phones found are the search's best path to the last frame
// heard: the last few may change as more is heard, the rest stay.
class StreamingRecognizer {
 public:
  // A recogniser with a decoder of its own, from a pool the streams share (a decoder takes a
  // fifth of a second and some megabytes to load, and a stream may last a few seconds), or why
  // there is none (the model missing).
  static Result<std::unique_ptr<StreamingRecognizer>> open();
  StreamingRecognizer(const StreamingRecognizer&) = delete;
  StreamingRecognizer& operator=(const StreamingRecognizer&) = delete;
  ~StreamingRecognizer();  // the decoder back to the pool, clean

  // kRecognitionSampleRate mono samples, after those fed before.
  Status feed(std::span<const int16_t> samples);
  // The phones from the first sample fed to the last frame heard (IPA, pauses as "", seconds).
  Result<std::vector<TimedPhoneme>> phonemes();
  // Seconds of audio heard (framed and searched).
  double heard() const { return double(frames_) * 0.01; }
  // Ends the speech: phones() is final, and the next feed starts again from time 0.
  Status finish();

  // How many decoders the pool holds, free (tests of reuse).
  static size_t pooled();

 private:
  explicit StreamingRecognizer(ps_decoder_s* decoder);
  Status start();
  Status search(int first, int count);  // frames [first, first + count) of cepstra_
  Status settle();                      // ends PocketSphinx's utterance and starts the next one

  ps_decoder_s* decoder_;
  bool started_ = false;
  int saved_cmn_ = 0;                  // the feature module's own CMN, off while this normalises
  std::vector<float> mean_, sum_;      // the running cepstral mean
  double counted_ = 0.0;               // frames in sum_ (decayed)
  std::vector<float> cepstra_;         // the frames of the utterance not yet searched
  std::vector<int16_t> unframed_;      // samples from the next frame's start: refed after settle()
  int64_t frames_ = 0;                 // frames heard since start
  int64_t utterance_first_ = 0;        // where PocketSphinx's current utterance began, in frames_
  std::vector<TimedPhoneme> settled_;  // the phones of the utterances before the current one
  // Per 10 ms of audio fed, whether its loudest sample is below -60 dBFS: what the search makes
  // of silence (a stream has no whole to skip, as a silent recording is) is a pause.
  std::vector<bool> quiet_;
  int loudest_ = 0;
  size_t block_fill_ = 0;
};

std::filesystem::path pocketsphinx_model_dir();

}  // namespace mien
