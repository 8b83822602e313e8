// Phones from audio through the real PocketSphinx, on espeak-ng's speech, whose phoneme events
// are the truth: aligned to a transcript, recognised freely, and the fallbacks.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "mien/animation/lipsync.hpp"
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
      if (i > 0) EXPECT_GE(told[i], told[i - 1]) << "progress went back at " << i;
      between += told[i] > 0.0 && told[i] < 1.0;
    }
    // About every quarter second of the 5 s of audio.
    EXPECT_GE(between, 10u) << (aligned ? "aligned" : "recognised");
  }
}

}  // namespace
}  // namespace mien
