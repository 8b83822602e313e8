// Speech: text → timed phonemes and audio, through libespeak-ng (docs/speech.md).
//
// A SpeechClip is what an animation stores for one utterance: its inputs (so the audio can be
// rebuilt) and the phonemes espeak-ng timed (so loading gives the same mouth without
// re-synthesising). The mouth itself comes from mien/animation/lipsync.hpp.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/base/json_reader.hpp"
#include "mien/media/audio.hpp"
#include "mien/speech/text_marks.hpp"

namespace mien {

// Bounds on what a caller may ask for; each error names the field and its range.
inline constexpr size_t kMaxSpeechTextBytes = 5000;                     // about five minutes of speech
inline constexpr double kMinSpeechRate = 80.0, kMaxSpeechRate = 450.0;  // words per minute (espeak-ng's range)
inline constexpr double kDefaultSpeechRate = 175.0;
inline constexpr double kMinSpeechPitch = 0.0, kMaxSpeechPitch = 100.0;  // espeak-ng's pitch scale
inline constexpr double kDefaultSpeechPitch = 50.0;
inline constexpr size_t kMaxVoiceNameLength = 64;
inline constexpr size_t kMaxSpeechClips = 100;     // per animation
inline constexpr double kMaxClipSeconds = 3600.0;  // a speech clip lasts at most an hour
inline constexpr const char* kDefaultVoice = "en-us";
inline constexpr int kSpeechSampleRate = 22050;  // espeak-ng's output: 16-bit mono
// A recording a clip is made from (lip sync from audio): its file, and how long it may last.
// libsndfile's own bounds hold too: 1 to 16 channels (mixed down), 1 000 to 384 000 Hz.
inline constexpr size_t kMaxRecordingBytes = 64u << 20;
inline constexpr double kMaxRecordingSeconds = 600.0;

struct SpeechInput {
  std::string text;
  std::string voice = kDefaultVoice;
  double rate = kDefaultSpeechRate;
  double pitch = kDefaultSpeechPitch;
  bool ssml = false;
  // Whether marks in the text choose expressions and are taken out of what is spoken
  // (mien/speech/text_marks.hpp); off, the text is spoken as written (and files before
  // version 6 load with it off: their clips were spoken that way).
  bool marks = true;

  bool operator==(const SpeechInput&) const = default;
};

// One phoneme as espeak-ng (or a recogniser, or a timing file) gave it: its IPA name (empty
// for a pause) and when it sounds, in seconds from the start of the utterance. Sources that
// give mouth shapes rather than sounds (Rhubarb, viseme timelines) set `viseme` to the Oculus
// viseme shown, and `symbol` to their own name for it.
struct TimedPhoneme {
  std::string symbol;
  double start = 0.0;
  double end = 0.0;
  std::string viseme;

  bool operator==(const TimedPhoneme&) const = default;
};

// What a clip's voice does besides its phonemes, found once when the clip is made
// (mien/speech/prosody.hpp) and stored with it, so loading gives the same motion:
//   stress    a stressed syllable's vowel (espeak-ng's marks; for recordings, the prominent ones)
//   accent    a pitch accent: the voice's rise to a peak on a stressed syllable
//   phrase    a phrase break: a pause in the speech (start..end)
//   question  a question's rise (start..end: the rise)
// `strength` is 0..1: the syllable's loudness, the accent's or rise's size, the pause's length.
enum class ProsodyKind { stress, accent, phrase, question };
std::string_view prosody_kind_name(ProsodyKind kind);
struct ProsodyEvent {
  ProsodyKind kind = ProsodyKind::stress;
  double start = 0.0, end = 0.0;  // seconds from the clip's start
  double strength = 0.0;

  bool operator==(const ProsodyEvent&) const = default;
};
inline constexpr size_t kMaxProsodyEvents = 20000;  // per clip

// The speaker's face that goes with a clip's speech (mien/animation/behaviour.hpp): brows, head,
// gaze and blinks from its prosody. Seeded; `amount` scales the motions (0 still, 1 the published
// sizes, 2 twice them).
struct BehaviourSettings {
  bool enabled = true;
  double amount = 1.0;
  uint32_t seed = 0;

  bool operator==(const BehaviourSettings&) const = default;
};
inline constexpr double kMaxBehaviourAmount = 2.0;

// An expression a clip's text chose (mien/speech/text_marks.hpp), blended over the face from
// `start` to `end` (seconds from the clip's start) under the speech: `parameters` are the
// expression's values where they differ from the neutral face, resolved when the clip was made
// (so the clip keeps its feeling if the session's expression changes later).
struct ClipExpression {
  std::string name;
  double intensity = 1.0;
  double start = 0.0, end = 0.0;
  std::vector<std::pair<std::string, double>> parameters;  // as NamedValues (model layer)

  bool operator==(const ClipExpression&) const = default;
};
inline constexpr size_t kMaxClipExpressions = 1000;
// Seconds an expression takes to come and to go, centred on its start and its end.
inline constexpr double kExpressionRampSeconds = 0.3;

// Where a clip's timing came from: espeak-ng speaking its text, recorded audio recognised or
// aligned to a transcript, or another tool's timing file (docs/speech.md).
enum class ClipSource { text, audio, timings };
std::string_view clip_source_name(ClipSource source);

struct SpeechClip {
  std::string id;
  ClipSource source = ClipSource::text;
  SpeechInput input;   // text: what was said; audio, timings: the transcript (may be empty) and its voice
  std::string audio;   // audio, timings: the sound's SHA-256 in hex ("" for a timing file without sound)
  std::string method;  // audio: "aligned" or "recognised"; timings: the file's format
  // Where the command line found the sound, relative to the animation file (the server keeps
  // sounds by their hash and ignores this).
  std::string audio_file;
  double start_frame = 0.0;  // where the utterance's time 0 sits in the animation
  double duration = 0.0;     // seconds: the end of the audio
  std::vector<TimedPhoneme> phonemes;
  std::vector<ProsodyEvent> prosody;  // in start order
  BehaviourSettings behaviour;
  std::vector<ClipExpression> expressions;  // in start order, never overlapping

  bool operator==(const SpeechClip&) const = default;
  double end_frame(double fps) const { return start_frame + duration * fps; }
};

// A word as espeak-ng spoke it: its text (the bytes of the input it came from) and when it
// starts, in seconds from the start of the utterance.
struct TimedWord {
  std::string text;
  double start = 0.0;
  size_t position = 0;  // its first byte in the input's text

  bool operator==(const TimedWord&) const = default;
};

// A syllable's stress as espeak-ng marks it (ˈ primary, ˌ secondary), on its vowel's phoneme.
enum class Stress : uint8_t { none = 0, secondary = 1, primary = 2 };

struct Synthesis {
  std::vector<TimedPhoneme> phonemes;
  // One per phoneme: the stress espeak-ng's own phonemisation (espeak_TextToPhonemes) gives the
  // vowel it sounds; `none` elsewhere. Empty when the two could not be matched.
  std::vector<Stress> stress;
  std::vector<TimedWord> words;
  std::vector<int16_t> samples;  // kSpeechSampleRate Hz, mono
  double duration = 0.0;         // seconds
  // The text's marks (when the input's `marks` is on): the expressions they choose, timed by
  // the words around them, and the marks that choose nothing. Names are not yet checked
  // against any expression library: expression_clip_marks() does that.
  std::vector<TimedExpression> expressions;
  std::vector<NamedMark> named_marks;  // every mark naming an expression, to check each name
  std::vector<UnknownMark> unknown_marks;
};

struct Voice {
  std::string name;        // "English_(America)"
  std::string identifier;  // "gmw/en-US"
  std::string language;    // "en-us": what `voice` takes
  std::string gender;      // "male", "female" or "unknown"
};

// The process's one espeak-ng engine (the library keeps global state and is not thread-safe):
// every call is serialised behind one lock.
class SpeechEngine {
 public:
  static SpeechEngine& instance();

  // Ok when espeak-ng and its data load; the error says why not.
  Status available();
  std::vector<Voice> voices();
  // Synthesises `input`. Unknown voices and out-of-range rate or pitch are invalid_input.
  Result<Synthesis> synthesize(const SpeechInput& input);

  // libespeak-ng can crash on some text (fuzzing found a SEGV inside espeak_Synth). With a
  // worker set, synthesis runs in a child process (`EXECUTABLE speech-worker`, started on first
  // use and again after a crash): a crash there is an invalid_input error for that text, and
  // the caller lives on. `mien serve` and `mien speak` set it; so does $MIEN_SPEECH_WORKER.
  // Writing to a worker that died raises SIGPIPE: a process using one ignores it.
  void use_worker(const std::string& executable);
  int worker_pid();  // -1 before the first synthesis
  // The worker's side: reads requests on `in`, answers on `out`, until `in` ends (exit code).
  static int serve_worker(int in, int out);

 private:
  SpeechEngine();
  Result<Synthesis> synthesize_here(const SpeechInput& input);
  Result<Synthesis> synthesize_in_worker(const SpeechInput& input, bool retried = false);
  std::string worker_;
  int worker_pid_ = -1, to_worker_ = -1, from_worker_ = -1;
};

// espeak-ng does not give the same samples twice for the same input (its state carries from one
// utterance to the next: a 10 s sentence varies by up to 10 ms), and another version may time
// it differently. So a clip's audio is rebuilt to fit the clip: each phoneme's samples are
// stretched onto the stored phoneme's span (when the phonemes are the same symbols), else the
// whole utterance onto the stored duration. The stretch is a fraction of a percent.
std::vector<int16_t> fit_audio_to_clip(const Synthesis& synthesis, const std::vector<TimedPhoneme>& phonemes,
                                       double duration);

// Where the audio of a clip's input comes from: the engine by default, a cache in the server.
using Synthesizer = std::function<Result<std::shared_ptr<const Synthesis>>(const SpeechInput&)>;
Result<std::shared_ptr<const Synthesis>> synthesize_shared(const SpeechInput& input);
// Where a recorded clip's sound comes from (by its SHA-256): the session's store, or the files
// the command line was given. Without one, recorded clips are silent.
using RecordedSound = std::function<Result<std::shared_ptr<const SoundTrack>>(const SpeechClip&)>;

// The expressions of `synthesis` for a clip: each mark's name looked up with `find` (the
// session's own expressions, then the presets; null when there is none), its parameters kept
// where they differ from `neutral`. Names found nowhere join `unknown`.
using ExpressionFinder =
    std::function<std::optional<std::vector<std::pair<std::string, double>>>(std::string_view name)>;
std::vector<ClipExpression> expression_clip_marks(const Synthesis& synthesis, const ExpressionFinder& find,
                                                  std::vector<UnknownMark>& unknown);

// Whether an IPA phoneme name is a vowel (its first letter is one of IPA's vowels).
bool is_vowel_phoneme(std::string_view symbol);

// Checks the bounds above and that the voice exists; each issue points at its field
// ("/voice": "unknown voice 'xx' (GET /api/v1/voices lists them)").
InputIssues speech_input_issues(const SpeechInput& input);

}  // namespace mien
