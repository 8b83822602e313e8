// The speaker's face (mien/animation/behaviour.hpp, docs/speech.md "A speaker's face"), measured
// on the speech benchmark's sentences (bench/recognition_bench.cpp) as espeak-ng speaks them:
// brow raises and nods start at the prosody they come from, blinks come at a talking rate and at
// the pauses, the gaze leaves as utterances start and is back by their end, the head moves 2–6°
// while speaking and rests in long silences. Each test samples the compiled animation, as every
// export and frame does, and finds the motions in the parameters themselves.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "mien/animation/animation.hpp"
#include "mien/animation/behaviour.hpp"
#include "mien/model/parameters.hpp"
#include "mien/speech/prosody.hpp"
#include "mien/speech/speech.hpp"
#include "speech_sentences.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using test::model;

// The speech benchmark's sixteen: English, Italian, Finnish (bench/speech_sentences.hpp).
const std::vector<const char*> kSentences = [] {
  std::vector<const char*> all(speech_sentences::kEnglish.begin(), speech_sentences::kEnglish.end());
  all.insert(all.end(), speech_sentences::kItalian.begin(), speech_sentences::kItalian.end());
  all.insert(all.end(), speech_sentences::kFinnish.begin(), speech_sentences::kFinnish.end());
  return all;
}();
const char* voice_of(size_t i) {
  return i < 8 ? "en-us" : i < 12 ? "it" : "fi";
}

constexpr double kFps = 30.0, kRate = 100.0;  // animation frames; samples a second

SpeechClip spoken(const std::string& text, const std::string& voice, double start_frame, bool ssml = false,
                  double rate = kDefaultSpeechRate) {
  SpeechInput input;
  input.text = text;
  input.voice = voice;
  input.ssml = ssml;
  input.rate = rate;
  auto s = SpeechEngine::instance().synthesize(input);
  EXPECT_TRUE(s.ok()) << s.error().message;
  SpeechClip clip;
  clip.id = "c" + std::to_string(int(start_frame));
  clip.input = input;
  clip.start_frame = start_frame;
  clip.duration = s->duration;
  clip.phonemes = s->phonemes;
  Status pitch;
  clip.prosody = synthesis_prosody(input, *s, &pitch);
  EXPECT_TRUE(pitch.ok()) << pitch.error().message;
  return clip;
}

// Every benchmark sentence, one after another with 2 s between them.
const Animation& benchmark_animation() {
  static const Animation animation = [] {
    Animation a;
    a.fps = kFps;
    double at = 15.0;
    // The sixteen sentences, and the English ones again at 140 words a minute: over a minute.
    for (size_t i = 0; i < std::size(kSentences) + 8; ++i) {
      a.speech.push_back(spoken(kSentences[i % std::size(kSentences)], voice_of(i % std::size(kSentences)), at, false,
                                i >= std::size(kSentences) ? 140.0 : kDefaultSpeechRate));
      at = a.speech.back().end_frame(kFps) + 2.0 * kFps;
    }
    return a;
  }();
  return animation;
}

struct Sampled {
  std::vector<double> t;
  std::vector<ParameterValues> rows;
  double at(size_t i, const char* name) const { return rows[i][size_t(model().find_parameter(name))]; }
};

Sampled sample(const Animation& a, double seconds) {
  auto clip = AnimationClip::compile(a, model(), default_parameters(model()), Light{});
  EXPECT_TRUE(clip.ok()) << clip.error().message;
  Sampled out;
  SampledFrame frame;
  frame.parameters.resize(model().parameters.size());
  for (double t = 0.0; t < seconds; t += 1.0 / kRate) {
    clip->sample_into(t * a.fps, frame);
    out.t.push_back(t);
    out.rows.push_back(frame.parameters);
  }
  return out;
}

double seconds_of(const Animation& a) {
  return a.speech.back().end_frame(a.fps) / a.fps + 2.0;
}

// The events of `kind` over the whole animation, in its seconds.
std::vector<ProsodyEvent> events_of(const Animation& a, ProsodyKind kind) {
  std::vector<ProsodyEvent> out;
  for (const SpeechClip& c : a.speech)
    for (ProsodyEvent e : c.prosody)
      if (e.kind == kind) {
        e.start += c.start_frame / a.fps;
        e.end += c.start_frame / a.fps;
        out.push_back(e);
      }
  return out;
}

bool near_any(double t, const std::vector<double>& marks, double within) {
  return std::any_of(marks.begin(), marks.end(), [&](double m) { return std::abs(m - t) <= within; });
}

TEST(Behaviour, BrowRaisesStartAtPitchAccentsAndQuestions) {
  const Animation& a = benchmark_animation();
  std::vector<double> marks;
  for (const auto kind : {ProsodyKind::accent, ProsodyKind::question})
    for (const ProsodyEvent& e : events_of(a, kind)) marks.push_back(e.start);
  ASSERT_GT(marks.size(), 20u) << "the sentences should hold many accents";
  const Sampled s = sample(a, seconds_of(a));
  // A raise: the brows rising by a tenth of their range from where they were.
  std::vector<double> raises;
  double low = 0.0;
  bool rising = false;  // within a raise already found
  for (size_t i = 1; i < s.t.size(); ++i) {
    const double v = s.at(i, "eyebrow"), before = s.at(i - 1, "eyebrow");
    if (v < before || v <= 1e-4) low = v, rising = false;
    if (!rising && v - low > 0.1) {
      size_t j = i;
      while (j > 0 && s.at(j - 1, "eyebrow") < s.at(j, "eyebrow")) --j;
      raises.push_back(s.t[j]);
      rising = true;
    }
  }
  ASSERT_GT(raises.size(), 15u);
  size_t near = 0;
  for (double r : raises) near += near_any(r, marks, 0.15);
  const double share = double(near) / double(raises.size());
  std::printf("brow raises: %zu, %.0f%% within 150 ms of an accent or a question's rise\n", raises.size(), 100 * share);

  EXPECT_GE(share, 0.7);
}

TEST(Behaviour, NodsStartAtStressedSyllablesAndPhraseEnds) {
  const Animation& a = benchmark_animation();
  std::vector<double> marks;
  for (const ProsodyEvent& e : events_of(a, ProsodyKind::stress)) marks.push_back(e.start);
  for (const ProsodyEvent& e : events_of(a, ProsodyKind::phrase)) marks.push_back(e.start);
  const Sampled s = sample(a, seconds_of(a));
  // A nod: the head dipping (xangle falling) by a degree or more from where it was.
  std::vector<double> nods;
  double high = 0.0;
  size_t top = 0;
  for (size_t i = 1; i < s.t.size(); ++i) {
    const double v = s.at(i, "xangle");
    if (v >= s.at(i - 1, "xangle")) high = v, top = i;
    if (high - v > 1.0) {
      if (nods.empty() || s.t[top] - nods.back() > 0.05) nods.push_back(s.t[top]);
      high = v;
    }
  }
  ASSERT_GT(nods.size(), 30u);
  size_t near = 0;
  for (double n : nods) near += near_any(n, marks, 0.15);
  const double share = double(near) / double(nods.size());
  std::printf("nods: %zu, %.0f%% within 150 ms of a stressed syllable or a phrase end\n", nods.size(), 100 * share);
  EXPECT_GE(share, 0.7);
}

TEST(Behaviour, BlinksComeAtATalkingRateAndAtPauses) {
  const Animation& a = benchmark_animation();
  // The phrase boundaries: each pause's edges, and where each utterance begins.
  std::vector<double> breaks;
  for (const ProsodyEvent& e : events_of(a, ProsodyKind::phrase)) breaks.push_back(e.start), breaks.push_back(e.end);
  for (const SpeechClip& c : a.speech)
    for (const TimedPhoneme& p : c.phonemes)
      if (!p.symbol.empty()) {
        breaks.push_back(c.start_frame / a.fps + p.start);
        break;
      }
  const Sampled s = sample(a, seconds_of(a));
  double speaking = 0.0;
  for (const SpeechClip& c : a.speech) speaking += c.duration;
  ASSERT_GT(speaking, 60.0) << "a minute of speech at least";
  std::vector<double> blinks;
  for (size_t i = 1; i < s.t.size(); ++i)
    if (s.at(i, "eyelid") < 0.5 && s.at(i - 1, "eyelid") >= 0.5) blinks.push_back(s.t[i]);
  const double per_minute = double(blinks.size()) / speaking * 60.0;
  size_t near = 0;
  for (double b : blinks) near += near_any(b, breaks, 0.3);
  const double share = double(near) / double(blinks.size());
  std::printf("blinks: %.1f a minute over %.0f s of speech, %.0f%% within 300 ms of a pause\n", per_minute, speaking,
              100 * share);
  EXPECT_GE(per_minute, 20.0);
  EXPECT_LE(per_minute, 32.0);
  EXPECT_GE(share, 0.6);
}

TEST(Behaviour, GazeLeavesAsUtterancesStartAndIsBackByTheirEnd) {
  const Animation& a = benchmark_animation();
  const Sampled s = sample(a, seconds_of(a));
  const double away = 0.1;  // of gazewidth's unit: about 3°
  size_t left = 0, back = 0;
  for (const SpeechClip& c : a.speech) {
    double first = c.duration;  // the voice's first sound
    for (const TimedPhoneme& p : c.phonemes)
      if (!p.symbol.empty()) {
        first = p.start;
        break;
      }
    const double start = c.start_frame / a.fps + first, end = c.end_frame(a.fps) / a.fps;
    bool gone = false;
    for (size_t i = 0; i < s.t.size(); ++i)
      if (s.t[i] >= start && s.t[i] <= start + 0.5 && std::hypot(s.at(i, "gazewidth"), s.at(i, "gazeheight")) > away)
        gone = true;
    left += gone;
    const size_t at_end = std::min(s.t.size() - 1, size_t(end * kRate));
    back += std::hypot(s.at(at_end, "gazewidth"), s.at(at_end, "gazeheight")) < 0.01;
  }
  std::printf("gaze: away within 500 ms of %zu of %zu utterance starts, back by the end of %zu\n", left,
              a.speech.size(), back);
  EXPECT_GE(double(left), 0.6 * double(a.speech.size()));
  EXPECT_EQ(back, a.speech.size());
}

TEST(Behaviour, TheHeadMovesTwoToSixDegreesWhileSpeakingAndRestsInLongSilences) {
  const Animation& a = benchmark_animation();
  const Sampled s = sample(a, seconds_of(a));
  for (const char* axis : {"xangle", "yangle", "zangle"}) {
    double sum = 0.0, squares = 0.0;
    size_t n = 0;
    for (const SpeechClip& c : a.speech)
      for (size_t i = size_t(c.start_frame / a.fps * kRate); i < size_t(c.end_frame(a.fps) / a.fps * kRate); ++i) {
        sum += s.at(i, axis);
        squares += s.at(i, axis) * s.at(i, axis);
        ++n;
      }
    const double mean = sum / double(n), sd = std::sqrt(squares / double(n) - mean * mean);
    std::printf("head %s: standard deviation %.2f° while speaking\n", axis, sd);
    EXPECT_GE(sd, 2.0) << axis;
    EXPECT_LE(sd, 6.0) << axis;
  }
  // A clip silent for three seconds in its middle: after its first second the head is still.
  Animation paused;
  paused.fps = kFps;
  paused.speech.push_back(
      spoken("<speak>We begin here. <break time=\"3s\"/> And we go on after a long pause.</speak>", "en-us", 0, true));
  const SpeechClip& clip = paused.speech.front();
  const ProsodyEvent* longest = nullptr;
  for (const ProsodyEvent& e : clip.prosody)
    if (e.kind == ProsodyKind::phrase && (!longest || e.end - e.start > longest->end - longest->start)) longest = &e;
  ASSERT_TRUE(longest && longest->end - longest->start > 2.5) << "the break should be a phrase break";
  const Sampled q = sample(paused, clip.duration + 1.0);
  double most = 0.0;
  for (size_t i = 0; i < q.t.size(); ++i)
    if (q.t[i] > longest->start + 1.0 && q.t[i] < longest->end - 0.5)
      for (const char* axis : {"xangle", "yangle", "zangle"}) most = std::max(most, std::abs(q.at(i, axis)));
  EXPECT_LT(most, 1e-6) << "the head moved in the silence";
}

TEST(Behaviour, IsSeededScaledAndOffWhenAsked) {
  Animation a;
  a.fps = kFps;
  a.speech.push_back(spoken("Is this the way to the station? I think it is.", "en-us", 0));
  const double seconds = a.speech.front().duration + 1.0;
  const Sampled once = sample(a, seconds), again = sample(a, seconds);
  EXPECT_EQ(once.rows, again.rows) << "the same seed gives the same motion";
  Animation other = a;
  other.speech.front().behaviour.seed = 7;
  EXPECT_NE(sample(other, seconds).rows, once.rows) << "another seed gives another";
  // amount 2 moves the head twice as far; off and amount 0 move nothing but the mouth.
  Animation twice = a, off = a, none = a, session_off = a;
  twice.speech.front().behaviour.amount = 2.0;
  off.speech.front().behaviour.enabled = false;
  none.speech.front().behaviour.amount = 0.0;
  session_off.behaviour.enabled = false;
  const Sampled doubled = sample(twice, seconds);
  double most = 0.0, most_doubled = 0.0;
  for (size_t i = 0; i < once.t.size(); ++i) {
    most = std::max(most, std::abs(once.at(i, "xangle")));
    most_doubled = std::max(most_doubled, std::abs(doubled.at(i, "xangle")));
  }
  EXPECT_NEAR(most_doubled, 2.0 * most, 0.05 * most);
  for (const Animation* still : {&off, &none, &session_off}) {
    const Sampled s = sample(*still, seconds);
    for (size_t i = 0; i < s.t.size(); ++i)
      for (const char* name : {"eyebrow", "xangle", "yangle", "zangle", "gazewidth"})
        ASSERT_EQ(s.at(i, name), 0.0) << name << " moved at " << s.t[i] << " s";
  }
}

// With idle life on, its blinks and glances give way while the speaker leads: inside a clip
// (and the second after it) every blink is one the behaviour chose; outside, idle life's go on.
TEST(Behaviour, IdleLifeLeavesTheEyesToTheSpeakerWhileItLeads) {
  Animation a;
  a.fps = kFps;
  a.idle = {true, 5, 1.0};
  a.speech.push_back(
      spoken("Well, is it far from here? No, it is just past the old bridge, on the left.", "en-us", 10.0 * kFps));
  const double start = 10.0, end = a.speech.front().end_frame(kFps) / kFps + 1.0;
  auto clip = AnimationClip::compile(a, model(), default_parameters(model()), Light{});
  ASSERT_TRUE(clip.ok());
  const auto& chosen = clip->behaviour().decisions().blinks;
  ASSERT_FALSE(chosen.empty());
  const Sampled s = sample(a, end + 10.0);
  size_t inside = 0, outside = 0;
  for (size_t i = 1; i < s.t.size(); ++i)
    if (s.at(i, "eyelid") < 0.5 && s.at(i - 1, "eyelid") >= 0.5) {
      const double t = s.t[i];
      if (t >= start && t < end) {
        ++inside;
        EXPECT_TRUE(near_any(t, chosen, 0.2)) << "a blink at " << t << " s the speaker did not choose";
      } else {
        ++outside;
      }
    }
  EXPECT_EQ(inside, chosen.size());
  EXPECT_GT(outside, 2u) << "idle life blinks before and after";
}

// A hostile file cannot make the layer take the memory or time of hours of motion: a hundred
// hour-long clips, each one phoneme long with 20 000 pauses in it, table at most an hour in all.
TEST(Behaviour, HoursOfClipsTableAnHourAtMost) {
  Animation a;
  a.fps = 1.0;
  for (int k = 0; k < int(kMaxSpeechClips); ++k) {
    SpeechClip clip;
    clip.id = "c" + std::to_string(k);
    clip.start_frame = k * 3600.0;
    clip.duration = 3600.0;
    clip.phonemes = {{"a", 0.0, 3600.0}};
    for (int e = 0; e < int(kMaxProsodyEvents); ++e)
      clip.prosody.push_back({ProsodyKind::phrase, e * 0.18, e * 0.18 + 0.15, 0.5});
    a.speech.push_back(std::move(clip));
  }
  auto clip = AnimationClip::compile(a, model(), default_parameters(model()), Light{});
  ASSERT_TRUE(clip.ok()) << clip.error().message;
  double tabled = 0.0;
  for (const auto& [start, end] : clip->behaviour().spans()) tabled += end - start;
  EXPECT_LE(tabled, behaviour::kMaxSeconds);
  EXPECT_GT(tabled, 0.0);
  (void)clip->sample(100.0);
}

TEST(Behaviour, LeavesKeyedParametersToTheirKeys) {
  Animation a;
  a.fps = kFps;
  a.speech.push_back(spoken("Well, what do you think of that?", "en-us", 0));
  a.keyframes.push_back({0.0, "", {{"xangle", 5.0}, {"eyebrow", -0.2}}, std::nullopt});
  a.keyframes.push_back({60.0, "", {{"xangle", 5.0}, {"eyebrow", -0.2}}, std::nullopt});
  const Sampled s = sample(a, a.speech.front().duration);
  bool turned = false;
  for (size_t i = 0; i < s.t.size(); ++i) {
    ASSERT_DOUBLE_EQ(s.at(i, "xangle"), 5.0);
    ASSERT_DOUBLE_EQ(s.at(i, "eyebrow"), -0.2);
    turned = turned || std::abs(s.at(i, "yangle")) > 0.5;
  }
  EXPECT_TRUE(turned) << "what is not keyed still moves";
}

TEST(Behaviour, ProsodyFindsStressAccentsPhrasesAndQuestions) {
  SpeechInput input;
  input.text = "Bob opened the map, and then he left. Would you like some tea?";
  auto s = SpeechEngine::instance().synthesize(input);
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_EQ(s->stress.size(), s->phonemes.size()) << "espeak-ng's stress marks were not matched";
  // "Bob" and "map" carry primary stress; "the" none.
  auto stress_of_vowel_after = [&](double t) {
    for (size_t i = 0; i < s->phonemes.size(); ++i)
      if (s->phonemes[i].start >= t && is_vowel_phoneme(s->phonemes[i].symbol)) return s->stress[i];
    return Stress::none;
  };
  EXPECT_EQ(stress_of_vowel_after(0.0), Stress::primary);
  const auto events = synthesis_prosody(input, *s);
  size_t phrases = 0, questions = 0, accents = 0;
  auto pitch = measure_pitch(s->samples, kSpeechSampleRate);
  ASSERT_TRUE(pitch.ok()) << pitch.error().message;
  for (const ProsodyEvent& e : events) {
    phrases += e.kind == ProsodyKind::phrase;
    questions += e.kind == ProsodyKind::question;
    if (e.kind == ProsodyKind::accent) {
      ++accents;
      // An accent's end is its peak: the voice is at its highest within 50 ms either side, and
      // 0.8 semitones lower somewhere in the 0.3 s before or after it.
      const long peak = long(std::floor(e.end / pitch->hop));
      ASSERT_GT(pitch->f0[size_t(peak)], 0.0f) << "accent at " << e.end << " s is unvoiced";
      const double top = pitch->f0[size_t(peak)];
      double lowest = top;
      for (long h = std::max(0L, peak - 30); h <= std::min(long(pitch->size()) - 1, peak + 30); ++h) {
        const double f = pitch->f0[size_t(h)];
        if (f <= 0.0) continue;
        if (std::abs(h - peak) <= 5) {
          EXPECT_LE(f, top) << "accent at " << e.end << ": higher " << (h - peak) << " hops off";
        }
        lowest = std::min(lowest, f);
      }
      EXPECT_GE(12.0 * std::log2(top / lowest), 0.8) << "accent at " << e.end << " stands out from nothing";
    }
    EXPECT_LE(e.start, e.end);
    EXPECT_GE(e.strength, 0.0);
    EXPECT_LE(e.strength, 1.0);
  }
  EXPECT_GE(phrases, 3u) << "a comma, a full stop and the end";
  EXPECT_EQ(questions, 1u);
  EXPECT_GE(accents, 2u);
}

// Live audio's pitch, fed as it arrives in 20 ms pieces, is the recording's measured at once;
// and what is in the track while it comes never changes after.
TEST(Behaviour, PitchFedInPiecesIsThePitchMeasuredAtOnce) {
  SpeechInput input;
  input.text = "Is it far from here? No, just past the bridge.";
  auto s = SpeechEngine::instance().synthesize(input);
  ASSERT_TRUE(s.ok());
  auto whole = measure_pitch(s->samples, kSpeechSampleRate);
  ASSERT_TRUE(whole.ok());
  for (size_t piece : {441u, 97u}) {
    auto opened = PitchTracker::open(kSpeechSampleRate);
    ASSERT_TRUE(opened.ok()) << opened.error().message;
    PitchTracker tracker = std::move(opened).value();
    std::vector<float> seen;
    for (size_t at = 0; at < s->samples.size(); at += piece) {
      tracker.feed(std::span(s->samples).subspan(at, std::min(piece, s->samples.size() - at)));
      const PitchTrack& so_far = tracker.track();
      ASSERT_LE(so_far.f0.size(), so_far.energy.size());
      for (size_t i = 0; i < seen.size(); ++i) ASSERT_EQ(so_far.f0[i], seen[i]) << "hop " << i << " changed";
      seen = so_far.f0;
    }
    tracker.finish();
    EXPECT_EQ(tracker.track().f0, whole->f0) << piece;
    EXPECT_EQ(tracker.track().energy, whole->energy) << piece;
  }
}

TEST(Behaviour, PitchIsMeasuredOnASteadyTone) {
  std::vector<int16_t> tone(22050);
  for (size_t i = 0; i < tone.size(); ++i) tone[i] = int16_t(8000 * std::sin(2 * M_PI * 180.0 * double(i) / 22050.0));
  for (int call = 0; call < 3; ++call) {  // the tracker is made afresh each time: the same answer
    auto pitch = measure_pitch(tone, 22050);
    ASSERT_TRUE(pitch.ok()) << pitch.error().message;
    ASSERT_EQ(pitch->size(), 100u);
    for (size_t i = 5; i < 95; ++i) ASSERT_NEAR(pitch->f0[i], 180.0, 2.0) << "hop " << i;
    EXPECT_NEAR(pitch->energy[50], 20 * std::log10(8000.0 / 32768.0 / std::sqrt(2.0)), 0.5);
  }
  std::vector<int16_t> silence(22050, 0);
  auto quiet = measure_pitch(silence, 22050);
  ASSERT_TRUE(quiet.ok());
  for (float f : quiet->f0) ASSERT_EQ(f, 0.0f);
}

}  // namespace
}  // namespace mien
