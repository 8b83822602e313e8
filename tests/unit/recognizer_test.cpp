// Phones from audio through the real PocketSphinx, on espeak-ng's speech, whose phoneme events
// are the truth: aligned to a transcript, recognised freely, and the fallbacks.
#include <gtest/gtest.h>

#include "mien/lipsync.hpp"
#include "mien/recognizer.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

struct Spoken {
  Synthesis synthesis;
  SoundTrack audio;
  std::vector<std::string> transcript;  // with "" at espeak-ng's pauses
};

Spoken speak(const std::string& text, const std::string& voice = "en-us") {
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
  const Spoken s = speak("Please call Stella and ask her to bring these things with her from the store.");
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
  const Spoken s = speak("We will meet at the old bridge tomorrow morning, just after the sun comes up.");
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
  const Spoken short_audio = speak("Hello.");
  const Spoken long_text =
      speak("This transcript is a great deal longer than the word that was actually said, by many many phonemes.");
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

}  // namespace
}  // namespace mien
