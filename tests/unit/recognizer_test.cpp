// Phones from audio through the real PocketSphinx, on espeak-ng's speech, whose phoneme events
// are the truth: aligned to a transcript, recognised freely, and the fallbacks.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "mien/animation/lipsync.hpp"
#include "mien/media/audio.hpp"
#include "mien/speech/recognizer.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

struct Spoken {
  Synthesis synthesis;
  SoundTrack audio;
  std::vector<std::string> transcript;  // with "" at espeak-ng's pauses
};

Spoken speak_for_recognition(const std::string& text, const std::string& voice = "en-us") {
  SpeechInput input;
  input.text = text;
  input.voice = voice;
  Spoken s;
  auto made = SpeechEngine::instance().synthesize(input);
  EXPECT_TRUE(made.ok());
  s.synthesis = *made;
  s.audio.sample_rate = kSpeechSampleRate;
  s.audio.samples = s.synthesis.samples;
  for (const TimedPhoneme& p : s.synthesis.phonemes)
    if (p.symbol.empty() || p.symbol.front() != '(') s.transcript.push_back(p.symbol);
  return s;
}

// `s` as a microphone hears it: `quiet` seconds of a low noise floor before and after, and the
// speech at `gain` of its level over the same noise. The truth moves by `quiet`.
Spoken as_recorded(Spoken s, double quiet = 0.3, double gain = 1.0, unsigned seed = 1) {
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, 60.0);  // about -55 dBFS
  const size_t pad = size_t(quiet * s.audio.sample_rate);
  std::vector<int16_t> samples(pad * 2 + s.audio.samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    double v = noise(random);
    if (i >= pad && i - pad < s.audio.samples.size()) v += gain * s.audio.samples[i - pad];
    samples[i] = int16_t(std::clamp(v, -32768.0, 32767.0));
  }
  s.audio.samples = std::move(samples);
  for (TimedPhoneme& p : s.synthesis.phonemes) p.start += quiet, p.end += quiet;
  return s;
}

double first_start(const std::vector<TimedPhoneme>& phonemes, const std::string& symbol) {
  for (const TimedPhoneme& p : phonemes)
    if (p.symbol == symbol) return p.start;
  return -1.0;
}

void expect_same_phonemes(const RecognizedSpeech& a, const RecognizedSpeech& b, const std::string& what) {
  EXPECT_EQ(a.method, b.method) << what;
  ASSERT_EQ(a.phonemes.size(), b.phonemes.size()) << what;
  for (size_t i = 0; i < a.phonemes.size(); ++i) {
    EXPECT_EQ(a.phonemes[i].symbol, b.phonemes[i].symbol) << what << ", phoneme " << i;
    EXPECT_EQ(a.phonemes[i].start, b.phonemes[i].start) << what << ", phoneme " << i;
    EXPECT_EQ(a.phonemes[i].end, b.phonemes[i].end) << what << ", phoneme " << i;
  }
}

// The share of 10 ms frames whose viseme is the truth's.
double agreement(const std::vector<TimedPhoneme>& truth, const std::vector<TimedPhoneme>& found, double seconds) {
  const auto lipsync = LipSync::shared(*test::default_model());
  auto frames = [&](const std::vector<TimedPhoneme>& phonemes) {
    std::vector<std::string> out(size_t(seconds * 100), "sil");
    for (const VisemeSpan& s : lipsync->viseme_spans(phonemes))
      for (size_t f = size_t(std::max(0.0, s.start * 100)); f < out.size() && f < size_t(s.end * 100); ++f)
        out[f] = s.viseme;
    return out;
  };
  const auto a = frames(truth), b = frames(found);
  size_t same = 0;
  for (size_t f = 0; f < a.size(); ++f) same += a[f] == b[f];
  return double(same) / double(a.size());
}

void expect_contiguous(const RecognizedSpeech& r) {
  ASSERT_FALSE(r.phonemes.empty());
  EXPECT_NEAR(r.phonemes.front().start, 0.0, 1e-9);
  for (size_t i = 1; i < r.phonemes.size(); ++i) EXPECT_NEAR(r.phonemes[i].start, r.phonemes[i - 1].end, 1e-9) << i;
  EXPECT_NEAR(r.phonemes.back().end, r.seconds, 0.011);
}

TEST(PhoneRecognizer, AlignsATranscriptsPhonemesToItsAudio) {
  ASSERT_TRUE(PhoneRecognizer::instance().available().ok()) << PhoneRecognizer::instance().available().error().message;
  const Spoken s =
      speak_for_recognition("Please call Stella and ask her to bring these things with her from the store.");
  auto r = PhoneRecognizer::instance().align(s.audio, s.transcript);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->method, "aligned") << r->note;
  expect_contiguous(*r);
  // The transcript's phonemes, in its order (a few may be passed over).
  std::vector<std::string> said, found;
  for (const auto& p : s.transcript)
    if (!p.empty()) said.push_back(p);
  for (const TimedPhoneme& p : r->phonemes)
    if (!p.symbol.empty()) found.push_back(p.symbol);
  EXPECT_GE(double(found.size()), 0.9 * double(said.size()));
  size_t at = 0;
  for (const std::string& f : found) {
    while (at < said.size() && said[at] != f) ++at;
    ASSERT_LT(at, said.size()) << f << " is not next in the transcript";
    ++at;
  }
  EXPECT_GE(agreement(s.synthesis.phonemes, r->phonemes, s.audio.seconds()), 0.7);
  // It is the same at another sample rate: the audio is resampled for the model.
  auto at_44k = resample(s.audio, 44100);
  ASSERT_TRUE(at_44k.ok());
  auto again = PhoneRecognizer::instance().align(*at_44k, s.transcript);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->method, "aligned");
  EXPECT_GE(agreement(s.synthesis.phonemes, again->phonemes, s.audio.seconds()), 0.7);
}

TEST(PhoneRecognizer, RecognisesPhonesWithoutATranscript) {
  const Spoken s =
      speak_for_recognition("We will meet at the old bridge tomorrow morning, just after the sun comes up.");
  auto r = PhoneRecognizer::instance().recognize(s.audio);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->method, "recognised");
  expect_contiguous(*r);
  size_t sounds = 0;
  for (const TimedPhoneme& p : r->phonemes) sounds += !p.symbol.empty();
  EXPECT_GT(sounds, 20u);
  // Far from perfect without a transcript (docs/performance.md), far from chance too.
  EXPECT_GE(agreement(s.synthesis.phonemes, r->phonemes, s.audio.seconds()), 0.25);
}

TEST(PhoneRecognizer, ATranscriptThatDoesNotFitFallsBackToRecognition) {
  const Spoken short_audio = speak_for_recognition("Hello.");
  const Spoken long_text = speak_for_recognition(
      "This transcript is a great deal longer than the word that was actually said, by many many phonemes.");
  auto r = PhoneRecognizer::instance().align(short_audio.audio, long_text.transcript);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->method, "recognised");
  EXPECT_NE(r->note.find("did not fit"), std::string::npos) << r->note;
  auto nothing = PhoneRecognizer::instance().align(short_audio.audio, {"", ""});
  ASSERT_TRUE(nothing.ok());
  EXPECT_EQ(nothing->method, "recognised");
  SoundTrack bad;
  bad.sample_rate = 0;
  EXPECT_FALSE(PhoneRecognizer::instance().recognize(bad).ok());
  SoundTrack silent;
  silent.samples.assign(22050, 0);
  auto quiet = PhoneRecognizer::instance().recognize(silent);
  ASSERT_TRUE(quiet.ok()) << quiet.error().message;
  for (const TimedPhoneme& p : quiet->phonemes) EXPECT_TRUE(p.symbol.empty()) << "a sound in silence: " << p.symbol;
}

// Issue #29: a process's first recording was placed right and every later one early, by as
// much as the voice-activity filter had learnt to cut from its quiet start.
TEST(PhoneRecognizer, TheSameRecordingGivesTheSamePhonesWhateverCameBeforeIt) {
  PhoneRecognizer recognizer;
  const Spoken a = as_recorded(speak_for_recognition("Bob bought a big map of Paris, and we went home."));
  auto first = recognizer.align(a.audio, a.transcript);
  ASSERT_TRUE(first.ok()) << first.error().message;
  ASSERT_EQ(first->method, "aligned") << first->note;
  auto first_free = recognizer.recognize(a.audio);
  ASSERT_TRUE(first_free.ok());
  // Placed where it was said, after the quiet.
  const double truth_b = first_start(a.synthesis.phonemes, "b");
  ASSERT_GT(truth_b, 0.3);
  EXPECT_NEAR(first_start(first->phonemes, "b"), truth_b, 0.05);

  // Other work in between: another voice at another level, free recognition, silence, a failure,
  // a transcript that does not fit.
  const Spoken b =
      as_recorded(speak_for_recognition("Thank you very much for your help with the move.", "en"), 0.5, 0.3, 2);
  ASSERT_TRUE(recognizer.align(b.audio, b.transcript).ok());
  ASSERT_TRUE(recognizer.recognize(b.audio).ok());
  SoundTrack silent;
  silent.samples.assign(3 * kSpeechSampleRate, 0);
  ASSERT_TRUE(recognizer.recognize(silent).ok());
  SoundTrack broken;
  broken.sample_rate = 0;
  EXPECT_FALSE(recognizer.recognize(broken).ok());
  ASSERT_TRUE(recognizer.align(a.audio, b.transcript).ok());

  auto again = recognizer.align(a.audio, a.transcript);
  ASSERT_TRUE(again.ok());
  expect_same_phonemes(*first, *again, "aligned again");
  auto again_free = recognizer.recognize(a.audio);
  ASSERT_TRUE(again_free.ok());
  expect_same_phonemes(*first_free, *again_free, "recognised again");
  // And a recogniser that never heard anything else finds the same.
  PhoneRecognizer fresh;
  auto from_fresh = fresh.align(a.audio, a.transcript);
  ASSERT_TRUE(from_fresh.ok());
  expect_same_phonemes(*first, *from_fresh, "a fresh recogniser");
}

// Issue #29: progress went 0, 0.4, 1 whatever the length of the recording.
TEST(PhoneRecognizer, ProgressMovesWithTheWork) {
  const Spoken s = as_recorded(
      speak_for_recognition("Please call Stella and ask her to bring these things with her from the store."));
  for (const bool aligned : {true, false}) {
    std::vector<double> told;
    auto record = [&](double done) { told.push_back(done); };
    auto r = aligned ? PhoneRecognizer::instance().align(s.audio, s.transcript, record)
                     : PhoneRecognizer::instance().recognize(s.audio, record);
    ASSERT_TRUE(r.ok());
    ASSERT_FALSE(told.empty());
    EXPECT_EQ(told.front(), 0.0);
    EXPECT_EQ(told.back(), 1.0);
    size_t between = 0;
    for (size_t i = 0; i < told.size(); ++i) {
      if (i > 0) {
        EXPECT_GE(told[i], told[i - 1]) << "progress went back at " << i;
      }
      between += told[i] > 0.0 && told[i] < 1.0;
    }
    // About every quarter second of the 5 s of audio.
    EXPECT_GE(between, 10u) << (aligned ? "aligned" : "recognised");
  }
}

// ---- streams (the live channel's audio in) ------------------------------------------------------

// Feeds `audio` (at 16 kHz) in pieces of `piece` samples; the phones found when it ends.
std::vector<TimedPhoneme> heard_in_pieces(const SoundTrack& audio, size_t piece) {
  auto at_16k = resample(audio, kRecognitionSampleRate);
  EXPECT_TRUE(at_16k.ok());
  auto recognizer = StreamingRecognizer::open();
  EXPECT_TRUE(recognizer.ok()) << recognizer.error().message;
  if (!recognizer.ok()) return {};
  const std::vector<int16_t>& samples = at_16k->samples;
  for (size_t at = 0; at < samples.size(); at += piece)
    EXPECT_TRUE((*recognizer)->feed(std::span(samples).subspan(at, std::min(piece, samples.size() - at))).ok());
  EXPECT_TRUE((*recognizer)->finish().ok());
  EXPECT_FALSE((*recognizer)->feed(samples).ok()) << "fed after it finished";
  auto phones = (*recognizer)->phonemes();
  EXPECT_TRUE(phones.ok());
  return phones.ok() ? *phones : std::vector<TimedPhoneme>{};
}

TEST(StreamingRecognizer, HearsSpeechAsItArrivesAsWellAsTheRecognitionOfTheWhole) {
  const Spoken s = as_recorded(
      speak_for_recognition("We will meet at the old bridge tomorrow morning, just after the sun comes up."));
  const auto whole = PhoneRecognizer::instance().recognize(s.audio);
  ASSERT_TRUE(whole.ok());
  const auto streamed = heard_in_pieces(s.audio, 320);  // 20 ms
  ASSERT_FALSE(streamed.empty());
  EXPECT_NEAR(streamed.back().end, s.audio.seconds(), 0.03);
  for (size_t i = 1; i < streamed.size(); ++i) EXPECT_NEAR(streamed[i].start, streamed[i - 1].end, 1e-9) << i;
  const double offline = agreement(s.synthesis.phonemes, whole->phonemes, s.audio.seconds());
  const double live = agreement(s.synthesis.phonemes, streamed, s.audio.seconds());
  EXPECT_GE(live, offline - 0.1) << "offline " << offline << ", streamed " << live;
  // The size of the pieces does not matter (the front end keeps what a frame has not used).
  const auto in_tenths = heard_in_pieces(s.audio, 1600);
  EXPECT_NEAR(agreement(streamed, in_tenths, s.audio.seconds()), 1.0, 0.02);
}

TEST(StreamingRecognizer, KeepsTimeOverLongSpeechAndItsDecodersAreReused) {
  // 50 s of speech: PocketSphinx's utterance is ended and begun again twice on the way, and the
  // phones after that stay on time.
  const Spoken s = speak_for_recognition("Peter Piper picked a peck of pickled peppers, and then he went home.");
  SoundTrack long_audio;
  long_audio.sample_rate = s.audio.sample_rate;
  std::vector<double> starts;
  while (long_audio.seconds() < 50) {
    starts.push_back(long_audio.seconds());
    long_audio.samples.insert(long_audio.samples.end(), s.audio.samples.begin(), s.audio.samples.end());
    long_audio.samples.insert(long_audio.samples.end(), size_t(0.5 * s.audio.sample_rate), 0);
  }
  const Spoken noisy = as_recorded(Spoken{s.synthesis, long_audio, {}}, 0.0);
  const auto streamed = heard_in_pieces(noisy.audio, 320);
  ASSERT_FALSE(streamed.empty());
  EXPECT_NEAR(streamed.back().end, long_audio.seconds(), 0.03);
  // Each repetition's phones against the first's, shifted by its start.
  auto within = [&](double from, double to) {
    std::vector<TimedPhoneme> out;
    for (const TimedPhoneme& p : streamed)
      if (p.start >= from - 0.05 && p.start < to) out.push_back({p.symbol, p.start - from, p.end - from});
    return out;
  };
  const double length = s.audio.seconds();
  const auto first = within(starts[0], starts[0] + length);
  // (Phones placed 20 s late, or squeezed to the stream's end, agree on a third of the frames or
  // less. Past a settle the phones also depend a little on what the pooled decoder heard before:
  // 0.69 to 0.72 here for the repetition after the first settle, fresh or reused.)
  for (size_t r = 1; r + 1 < starts.size(); ++r)
    EXPECT_GT(agreement(first, within(starts[r], starts[r] + length), length), 0.6) << "repetition " << r;
  // A recogniser's decoder goes back to the pool and the next one takes it.
  const size_t pooled = StreamingRecognizer::pooled();
  EXPECT_GE(pooled, 1u);
  for (int i = 0; i < 5; ++i) heard_in_pieces(s.audio, 800);
  EXPECT_EQ(StreamingRecognizer::pooled(), pooled);
}

TEST(StreamingRecognizer, ADecoderFromThePoolHearsAsAFreshOneDoes) {
  const Spoken s = as_recorded(speak_for_recognition("Bob bought a big map of Paris, and we went home."));
  const auto first = heard_in_pieces(s.audio, 320);
  for (int again = 0; again < 3; ++again) {
    const auto later = heard_in_pieces(s.audio, 320);
    ASSERT_EQ(later.size(), first.size()) << "use " << again + 2;
    for (size_t i = 0; i < first.size(); ++i) {
      EXPECT_EQ(later[i].symbol, first[i].symbol) << "use " << again + 2 << ", phone " << i;
      EXPECT_EQ(later[i].start, first[i].start) << "use " << again + 2 << ", phone " << i;
    }
  }
}

TEST(StreamingRecognizer, DigitalSilenceIsAPause) {
  SoundTrack quiet;
  quiet.sample_rate = kRecognitionSampleRate;
  quiet.samples.assign(kRecognitionSampleRate * 2, 0);
  const auto heard = heard_in_pieces(quiet, 320);
  for (const TimedPhoneme& p : heard) EXPECT_EQ(p.symbol, "") << p.start;
}

}  // namespace
}  // namespace mien
