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
#include <mutex>
#include <optional>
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

std::filesystem::path pocketsphinx_model_dir();

}  // namespace mien
