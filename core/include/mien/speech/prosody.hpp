// Prosody: what a voice does besides its phonemes — its pitch and loudness, stressed syllables,
// pitch accents, phrase breaks and questions — measured once when a clip is made, and stored with
// it as ProsodyEvents (mien/speech/speech.hpp). The behaviour layer moves the face from them
// (mien/animation/behaviour.hpp; docs/speech.md, "A speaker's face").
//
// Pitch is aubio's YIN tracker (libaubio, opened on first use); loudness the RMS of each hop.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/speech/speech.hpp"

namespace mien {

namespace prosody {
inline constexpr double kHopSeconds = 0.01;                   // one pitch and loudness measure per 10 ms
inline constexpr double kWindowSeconds = 0.04;                // YIN's window: periods down to 50 Hz fit twice
inline constexpr double kVoicedConfidence = 0.5;              // YIN's confidence above which a hop is voiced
inline constexpr double kMinPitch = 60.0, kMaxPitch = 500.0;  // Hz: what a speaking voice reaches
inline constexpr double kMinPauseSeconds = 0.1;               // a shorter gap is no phrase break
// A pitch accent: the peak over a stressed vowel this many semitones above the clip's median,
// risen this many from its lowest point in the kAccentRiseSeconds before it.
// A peak that only falls after it (as an utterance's first accent often does) stands higher.
inline constexpr double kAccentAboveMedian = 0.5, kAccentRise = 0.8, kAccentRiseSeconds = 0.3;
inline constexpr double kFallingAccentAboveMedian = 1.5;
// …and it is the highest pitch this far either side of it (seconds).
inline constexpr double kPeakNeighbourhood = 0.05;
// A question's rise: over its last kQuestionRiseSeconds of voice, at least this many semitones.
inline constexpr double kQuestionRise = 1.5, kQuestionRiseSeconds = 0.6;
}  // namespace prosody

// Pitch and loudness every kHopSeconds: f0 in Hz (0 where unvoiced) and loudness in dB of full
// scale (at least -100).
struct PitchTrack {
  double hop = prosody::kHopSeconds;
  std::vector<float> f0;
  std::vector<float> energy;

  size_t size() const { return f0.size(); }
  double time(size_t i) const { return (double(i) + 0.5) * hop; }
};

// Measures `samples` (mono, at `rate` Hz). An error when libaubio cannot be loaded.
Result<PitchTrack> measure_pitch(std::span<const int16_t> samples, int rate);

// The same, as the sound arrives (live audio): each hop is in track() once the window centred
// on it has been fed; finish() measures the last ones against silence. Not thread-safe: one
// owner.
class PitchTracker {
 public:
  static Result<PitchTracker> open(int rate);
  PitchTracker(PitchTracker&&) noexcept;
  PitchTracker& operator=(PitchTracker&&) noexcept;
  ~PitchTracker();

  void feed(std::span<const int16_t> samples);
  void finish();
  const PitchTrack& track() const { return track_; }

 private:
  PitchTracker() = default;
  struct Aubio;
  std::unique_ptr<Aubio> aubio_;
  PitchTrack track_;
  std::vector<float> f0_;         // the tracker's output, one per hop fed, half a window late
  std::vector<int16_t> partial_;  // the samples of a hop not yet complete
  size_t hop_ = 0, lag_ = 0;
};

// What the events are found in: a clip's phonemes and its sound's pitch, with what else is
// known. `stress` (one per phoneme, may be empty) is espeak-ng's; without it the stressed
// syllables are the prominent ones (long, loud, high). `questions` are the spans (seconds) of
// the text's questions when `text_known` (its words' times known); else a question is a phrase
// whose voice rises at its end.
struct ProsodySource {
  std::span<const TimedPhoneme> phonemes;
  std::span<const Stress> stress;
  const PitchTrack* pitch = nullptr;
  std::vector<std::pair<double, double>> questions;
  bool text_known = false;
  double duration = 0.0;
  bool open_end = false;  // more may follow (live audio): its end, or a pause at it, is no break
};
std::vector<ProsodyEvent> find_prosody(const ProsodySource& source);

// The spans of `text`'s questions, from its words as espeak-ng timed them (each word's text is
// found along the input in order; a question runs from the word after the sentence before it to
// the word that a '?' follows). `end` closes the last one.
std::vector<std::pair<double, double>> question_spans(std::string_view text, std::span<const TimedWord> words,
                                                      std::span<const TimedPhoneme> phonemes, double end);

// The events of a clip made from `synthesis` (its text in `input`), or from a recording whose
// `samples` were at `rate` Hz. Without libaubio (an error) a clip still gets its stress and
// phrase events, from the phonemes alone: the error is for the caller to log or report.
std::vector<ProsodyEvent> synthesis_prosody(const SpeechInput& input, const Synthesis& synthesis,
                                            Status* pitch_status = nullptr);
std::vector<ProsodyEvent> recording_prosody(std::span<const TimedPhoneme> phonemes, std::span<const int16_t> samples,
                                            int rate, double duration, Status* pitch_status = nullptr);

}  // namespace mien
