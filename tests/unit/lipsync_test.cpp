// Speech on real espeak-ng: phonemes and audio, the IPA → viseme table over eight languages,
// co-articulation's timing, and the speech layer over key frames.
#include <cmath>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "mien/animation/animation.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/media/audio.hpp"
#include "mien/speech/speech.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using test::model;  // (test_support.hpp)
const LipSync& lipsync() {
  static const std::shared_ptr<const LipSync> rig = [] {
    auto loaded = LipSync::load(model(), test::data_dir());
    if (!loaded.ok()) throw std::runtime_error(loaded.error().message);
    return *loaded;
  }();
  return *rig;
}
size_t parameter(const char* name) {
  return size_t(model().find_parameter(name));
}

Synthesis say(const std::string& text, const std::string& voice = "en-us") {
  SpeechInput input;
  input.text = text;
  input.voice = voice;
  auto result = SpeechEngine::instance().synthesize(input);
  EXPECT_TRUE(result.ok()) << voice << ": " << (result.ok() ? "" : result.error().message);
  return result.ok() ? *result : Synthesis{};
}

SpeechClip clip_of(const std::string& text, double start_frame = 0.0) {
  Synthesis s = say(text);
  SpeechClip clip;
  clip.id = "c";
  clip.input.text = text;
  clip.start_frame = start_frame;
  clip.duration = s.duration;
  clip.phonemes = s.phonemes;
  return clip;
}

TEST(Speech, EspeakTimesEachPhonemeInIpaAndGivesTheAudio) {
  const Synthesis s = say("Hello world.");
  std::vector<std::string> symbols;
  for (const TimedPhoneme& p : s.phonemes)
    if (!p.symbol.empty()) symbols.push_back(p.symbol);
  const std::vector<std::string> expected = {"h", "ə", "l", "oʊ", "w", "ɜː", "l", "d"};
  EXPECT_EQ(symbols, expected);
  EXPECT_NEAR(s.duration, 0.73, 0.05);
  EXPECT_NEAR(double(s.samples.size()) / kSpeechSampleRate, s.duration, 0.01);
  for (size_t i = 0; i + 1 < s.phonemes.size(); ++i) {
    EXPECT_LE(s.phonemes[i].start, s.phonemes[i].end);
    EXPECT_DOUBLE_EQ(s.phonemes[i].end, s.phonemes[i + 1].start) << "a phoneme lasts until the next";
  }
  int loud = 0;
  for (int16_t v : s.samples) loud += std::abs(v) > 2000;
  EXPECT_GT(loud, 1000) << "the audio is silent";
}

TEST(Speech, EachWordIsTimedWithItsOwnBytesOfTheText) {
  // Multi-byte characters before a word must not shift it (espeak-ng counts characters).
  const Synthesis s = say("Crème brûlée, please.");
  std::vector<std::string> words;
  for (const TimedWord& w : s.words) words.push_back(w.text);
  EXPECT_EQ(words, (std::vector<std::string>{"Crème", "brûlée", "please"}));
  for (size_t i = 0; i + 1 < s.words.size(); ++i) EXPECT_LT(s.words[i].start, s.words[i + 1].start);
  ASSERT_FALSE(s.words.empty());
  EXPECT_LT(s.words.back().start, s.duration);
}

TEST(Speech, RebuiltAudioIsFittedToTheStoredPhonemes) {
  // espeak-ng's output varies a little from one utterance to the next.
  const std::string text = "The quick brown fox jumps over the lazy dog, again and again.";
  const Synthesis first = say(text), second = say(text);
  const auto fitted = fit_audio_to_clip(second, first.phonemes, first.duration);
  EXPECT_EQ(fitted.size(), size_t(std::llround(first.duration * kSpeechSampleRate)));
  // Fitting a synthesis to its own phonemes changes nothing.
  const auto same = fit_audio_to_clip(first, first.phonemes, double(first.samples.size()) / kSpeechSampleRate);
  EXPECT_EQ(same, first.samples);
  // Different phonemes (another espeak-ng): the whole utterance stretches to the duration.
  const auto stretched = fit_audio_to_clip(first, {{"x", 0.0, 1.0}}, 2.0 * first.duration);
  EXPECT_EQ(stretched.size(), size_t(std::llround(2.0 * first.duration * kSpeechSampleRate)));
}

TEST(Speech, ListsEveryVoiceAndRejectsUnknownOnesRatesAndPitches) {
  const auto voices = SpeechEngine::instance().voices();
  EXPECT_GT(voices.size(), 100u);
  std::set<std::string> languages;
  for (const Voice& v : voices) languages.insert(v.language);
  for (const char* l : {"en-us", "de", "fr-fr", "es", "it", "fi", "hi", "cmn"}) EXPECT_TRUE(languages.count(l)) << l;
  SpeechInput bad;
  bad.text = "";
  bad.voice = "xx-nowhere";
  bad.rate = 1000;
  bad.pitch = -1;
  const InputIssues issues = speech_input_issues(bad);
  std::set<std::string> pointers;
  for (const InputIssue& i : issues) pointers.insert(i.pointer);
  EXPECT_EQ(pointers, (std::set<std::string>{"/text", "/voice", "/rate", "/pitch"}));
  bad = SpeechInput{};
  bad.text = std::string(kMaxSpeechTextBytes + 1, 'a');
  EXPECT_EQ(speech_input_issues(bad).at(0).pointer, "/text");
}

TEST(Speech, SsmlGoesThroughEspeakAndRateChangesTheLength) {
  SpeechInput slow, fast, ssml;
  slow.text = fast.text = "The rain in Spain stays mainly in the plain.";
  slow.rate = 100;
  fast.rate = 300;
  const double slow_s = SpeechEngine::instance().synthesize(slow)->duration;
  const double fast_s = SpeechEngine::instance().synthesize(fast)->duration;
  EXPECT_GT(slow_s, 2.0 * fast_s);
  ssml.text = "<speak>Hello <break time=\"1s\"/> world</speak>";
  ssml.ssml = true;
  const auto with_break = SpeechEngine::instance().synthesize(ssml);
  ASSERT_TRUE(with_break.ok());
  EXPECT_GT(with_break->duration, say("Hello world").duration + 0.7) << "the SSML break was not heard";
  for (const TimedPhoneme& p : with_break->phonemes) EXPECT_EQ(p.symbol.find('<'), std::string::npos) << "tags spoken";
}

TEST(Visemes, TheTableCoversEightLanguagesWithoutTheFallback) {
  const std::pair<const char*, const char*> sentences[] = {
      {"en-us",
       "The quick brown fox jumps over the lazy dog. She measures the thing; judge the church. Pleasure, "
       "vision, hour, boy, coin, cute, singing, butter, little, water, bird, car, air, ear, poor."},
      {"en-gb", "Hot coffee, lot, thought, cure, near, square, start, nurse, goat."},
      {"de", "Zwölf Boxkämpfer jagen Viktor quer über den großen Sylter Deich. Ich möchte Bücher, ach, Pfeife."},
      {"fr", "Portez ce vieux whisky au juge blond qui fume. Un bon vin blanc, la rue, le feu, huit, oui, gagner."},
      {"es", "El veloz murciélago hindú comía feliz cardillo y kiwi. Perro, caro, llama, niño, jamón."},
      {"it", "Quel vituperabile xenofobo zelante assaggia il whisky ed esclama: alleluja! Gnocchi, figlio, sciarpa."},
      {"fi", "Törkylempijävongahdus. Hyvää päivää, mitä kuuluu? Öljy, äiti, ryhmä, lääkäri."},
      {"hi", "नमस्ते, आप कैसे हैं? मेरा नाम राम है। खाना, घर, छोटा, झरना, ठंडा, ढोल, फल, ज़रूर, क़लम, ऋषि"},
      {"cmn", "你好，你好吗？我很好，谢谢。今天天气很好，我们去公园散步吧。中国人民银行，学生，女儿，绿色。"},
  };
  for (const auto& [voice, text] : sentences) {
    const Synthesis s = say(text, voice);
    ASSERT_GT(s.phonemes.size(), 10u) << voice;
    std::vector<std::string> unknown;
    const auto spans = lipsync().viseme_spans(s.phonemes, &unknown);
    EXPECT_TRUE(unknown.empty()) << voice << ": no rule for '" << (unknown.empty() ? "" : unknown.front()) << "'";
    std::set<std::string> used;
    for (const VisemeSpan& v : spans) used.insert(v.viseme);
    EXPECT_GE(used.size(), 8u) << voice << " uses few visemes";
    for (const VisemeSpan& v : spans)
      if (v.viseme == "sil") {
        EXPECT_TRUE(v.phoneme.empty()) << voice << ": '" << v.phoneme << "' became silence";
      }
  }
}

TEST(Visemes, EveryVoiceSpeaksAndItsPhonemesMapWithoutTheFallback) {
  // Numbers are read in each voice's own language: a sample of every one of them.
  std::map<std::string, std::string> unknown_by_voice;
  for (const Voice& voice : SpeechEngine::instance().voices()) {
    SpeechInput input;
    input.text = "0 1 2 3 4 5 6 7 8 9 10 11 12 20 30 100 1000";
    input.voice = voice.language;
    auto s = SpeechEngine::instance().synthesize(input);
    ASSERT_TRUE(s.ok()) << voice.language << ": " << s.error().message;
    // (A few voices' data have no rules for digits — chr, cv, he, nog, qya, sjn, tk — and say
    // next to nothing; they still speak words.)
    if (s->phonemes.size() > 2) {
      EXPECT_GT(s->samples.size(), size_t(kSpeechSampleRate)) << voice.language;
    }
    std::vector<std::string> unknown;
    lipsync().viseme_spans(s->phonemes, &unknown);
    for (const std::string& u : unknown) unknown_by_voice[voice.language] += u + " ";
  }
  EXPECT_TRUE(unknown_by_voice.empty()) << [&] {
    std::string all;
    for (const auto& [voice, symbols] : unknown_by_voice) all += voice + ": " + symbols + "\n";
    return all;
  }();
}

TEST(Visemes, UnknownSymbolsFollowTheStatedRuleAndNeverBecomeSilence) {
  const PhonemeVisemeTable& table = lipsync().table();
  EXPECT_EQ(table.map("p").visemes, std::vector<std::string>{"PP"});
  EXPECT_EQ(table.map("ˈaː").visemes, std::vector<std::string>{"aa"}) << "stress and length marks drop";
  EXPECT_EQ(table.map("ɔ̃").visemes, std::vector<std::string>{"oh"}) << "nasalisation drops";
  EXPECT_EQ(table.map("aɪ").visemes, (std::vector<std::string>{"aa", "ih"})) << "a diphthong splits";
  EXPECT_EQ(table.map("tʃ").visemes, std::vector<std::string>{"CH"}) << "an affricate is one symbol";
  const auto click = table.map("ʘ");
  EXPECT_EQ(click.visemes, std::vector<std::string>{"DD"});
  EXPECT_EQ(click.unknown, std::vector<std::string>{"ʘ"}) << "the fallback is reported";
  // A diphthong's first part holds 60% of it (Rhubarb Lip Sync's split).
  const auto spans = lipsync().viseme_spans({{"aɪ", 1.0, 2.0}});
  ASSERT_EQ(spans.size(), 2u);
  EXPECT_NEAR(spans[0].end, 1.6, 1e-9);
}

// The layered mouth of one clip over a neutral animation, sampled at time t (seconds).
struct SpokenAnimation {
  Animation animation;
  AnimationClip clip;
  double value(const char* name, double seconds) const {
    return clip.sample(seconds * animation.fps).parameters[parameter(name)];
  }
};
SpokenAnimation speak(const std::string& text, double fps = 25.0) {
  SpokenAnimation s;
  s.animation.fps = fps;
  s.animation.speech.push_back(clip_of(text));
  auto compiled = AnimationClip::compile(s.animation, model(), default_parameters(model()), Light{}, &lipsync());
  EXPECT_TRUE(compiled.ok());
  s.clip = std::move(compiled).value();
  return s;
}

TEST(LipSync, BilabialsCloseWithinAFrameBeforeTheirSoundAndVowelsOpenTheJaw) {
  const double fps = 25.0, frame = 1.0 / fps;
  for (const char* sentence : {"Maybe the man will bring a big map.", "Please pass me the apple pie.",
                               "Bob bought a bamboo umbrella from my mom."}) {
    const SpokenAnimation s = speak(sentence, fps);
    const SpeechClip& clip = s.animation.speech.front();
    const ClipMouth mouth = lipsync().mouth(clip, fps);
    const auto& jaw_keys = [&] {
      for (const MouthTrack& t : mouth.tracks)
        if (t.parameter == parameter("lippress")) return t.keys;
      return std::vector<Key>{};
    }();
    int bilabials = 0;
    auto bilabial = [](const std::string& s) { return s == "p" || s == "b" || s == "m"; };
    for (size_t i = 0; i < clip.phonemes.size(); ++i) {
      const TimedPhoneme& p = clip.phonemes[i];
      if (!bilabial(p.symbol)) continue;
      ++bilabials;
      // Closed at the sound's start: pressed lips, jaw shut.
      EXPECT_GT(s.value("lippress", p.start), 0.95) << sentence << " '" << p.symbol << "' at " << p.start;
      EXPECT_LT(s.value("jawangle", p.start), 0.3) << sentence << " '" << p.symbol << "' at " << p.start;
      // The closure is reached no more than one frame before the sound.
      // (The closing key is the last fully pressed key at or before the sound.)
      double closed_at = -INFINITY;
      for (const Key& k : jaw_keys)
        if (k.value > 0.99 && k.frame / fps <= p.start + 1e-9) closed_at = std::max(closed_at, k.frame / fps);
      // (After another bilabial the lips simply stay shut.)
      if (i == 0 || !bilabial(clip.phonemes[i - 1].symbol)) {
        EXPECT_GE(closed_at, p.start - frame - 1e-9) << sentence << " '" << p.symbol << "'";
      }
      EXPECT_LE(closed_at, p.start + 1e-9) << sentence << " '" << p.symbol << "'";
    }
    EXPECT_GE(bilabials, 3) << sentence;
    // Open vowels: the jaw's largest opening around each lies inside it.
    for (const VisemeSpan& v : mouth.visemes) {
      if (v.viseme != "aa" && v.viseme != "E" && v.viseme != "oh") continue;
      if (v.end - v.start < 2 * frame) continue;
      double best = -1, best_t = 0;
      for (double t = v.start - frame; t <= v.end + frame; t += 0.002)
        if (const double j = s.value("jawangle", t); j > best) best = j, best_t = t;
      EXPECT_GE(best_t, v.start - 1e-9) << sentence << " " << v.viseme << " '" << v.phoneme << "'";
      EXPECT_LE(best_t, v.end + 1e-9) << sentence << " " << v.viseme << " '" << v.phoneme << "'";
    }
  }
}

TEST(LipSync, NoShapeIsShorterThanAFrameAndPausesRestAtSilence) {
  for (double fps : {12.0, 25.0, 60.0}) {
    const SpeechClip clip = clip_of("Hi, there. <break> Wait... what is this, exactly?");
    const ClipMouth mouth = lipsync().mouth(clip, fps);
    for (const MouthTrack& t : mouth.tracks)
      for (size_t k = 1; k < t.keys.size(); ++k) EXPECT_GE(t.keys[k].frame - t.keys[k - 1].frame, 1.0 - 1e-6) << fps;
  }
  const SpokenAnimation s = speak("One. Two.");
  const auto& phonemes = s.animation.speech.front().phonemes;
  int pauses = 0;
  for (const TimedPhoneme& p : phonemes)
    if (p.symbol.empty() && p.end - p.start > 0.25 && p.end < s.animation.speech.front().duration - 0.01) {
      ++pauses;
      const double middle = 0.5 * (p.start + p.end);
      for (const char* name : {"jawangle", "lipround", "lippress", "liptuck", "tongueup"})
        EXPECT_NEAR(s.value(name, middle), model().parameters[parameter(name)].default_value, 1e-6) << name;
    }
  EXPECT_GE(pauses, 1);
}

TEST(LipSync, SpeechLayersOverTheKeysAndKeepsTheExpression) {
  // A happy face keyed over the whole clip, speaking.
  Animation a;
  const Expression& happy = *test::default_expressions().find("happy");
  for (double frame : {0.0, 100.0}) {
    KeyFrame key;
    key.frame = frame;
    for (size_t p = 0; p < model().parameters.size(); ++p) key.parameters[model().parameters[p].name] = happy.values[p];
    key.parameters["yangle"] = 10;
    a.keyframes.push_back(key);
  }
  a.speech.push_back(clip_of("Amazing, how are you today?", 5.0));
  auto clip = AnimationClip::compile(a, model(), default_parameters(model()), Light{}, &lipsync());
  ASSERT_TRUE(clip.ok());
  Animation silent = a;
  silent.speech.clear();
  auto keys_only = AnimationClip::compile(silent, model(), default_parameters(model()), Light{}, &lipsync());
  const double end = a.speech.front().end_frame(a.fps);
  double jaw_min = 1e9, jaw_max = -1e9;
  for (double f = 5.0; f <= end; f += 0.5) {
    const auto spoken = clip->sample(f).parameters, plain = keys_only->sample(f).parameters;
    for (const char* untouched :
         {"smile", "upperlip", "yangle", "xangle", "eyebrow", "browinner", "eyelid", "gazewidth"})
      EXPECT_EQ(spoken[parameter(untouched)], plain[parameter(untouched)]) << untouched << " at " << f;
    // lipwidth adds the viseme's offset to the key's 0.45 (clamped): override would drop it.
    const double offset = spoken[parameter("lipwidth")] - plain[parameter("lipwidth")];
    EXPECT_GE(spoken[parameter("lipwidth")], std::min(1.0, plain[parameter("lipwidth")] - 0.61)) << f;
    EXPECT_LE(std::abs(offset), 0.71) << f;
    jaw_min = std::min(jaw_min, spoken[parameter("jawangle")]);
    jaw_max = std::max(jaw_max, spoken[parameter("jawangle")]);
  }
  EXPECT_LT(jaw_min, 0.5) << "jawangle overrides: the key's 5° must give way to the closures";
  EXPECT_GT(jaw_max, 10) << "the mouth does not open for the vowels";
  // Outside the clip (after its fade) the keys rule alone.
  EXPECT_EQ(clip->sample(end + 10).parameters, keys_only->sample(end + 10).parameters);
  EXPECT_EQ(clip->sample(0).parameters, keys_only->sample(0).parameters);
}

TEST(AnimationFile, Version2StoresSpeechClipsAndVersion1StillLoads) {
  Animation a;
  a.speech.push_back(clip_of("Hello there.", 12));
  a.speech.back().id = "greeting";
  const auto text = animation_to_json(a).dump();
  auto back = parse_animation(text, model());
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(*back, a);
  EXPECT_EQ(back->last_frame(), a.speech.back().end_frame(a.fps));
  auto v1 = parse_animation(R"({"format":"mien-animation","version":1,"keyframes":[{"frame":3}]})", model());
  ASSERT_TRUE(v1.ok());
  EXPECT_TRUE(v1->speech.empty());
  auto v1_speech = parse_animation(R"({"format":"mien-animation","version":1,"speech":[]})", model());
  EXPECT_EQ(v1_speech.error().message, "/speech: needs version 2");
  EXPECT_EQ(v1_speech.error().code, ErrorCode::invalid_input);
  // Overlapping clips and duplicate ids are refused with pointers.
  nlohmann::json doc = animation_to_json(a);
  doc["speech"].push_back(doc["speech"][0]);
  doc["speech"][1]["start"] = 13;
  InputIssues issues;
  EXPECT_FALSE(animation_from_json(doc, model(), &issues).ok());
  std::set<std::string> pointers;
  for (const auto& i : issues) pointers.insert(i.pointer);
  EXPECT_TRUE(pointers.count("/speech/1/id"));
  EXPECT_TRUE(pointers.count("/speech/1/start"));
}

TEST(Audio, WavFilesRoundTripThroughLibsndfile) {
  SoundTrack track;
  track.sample_rate = kSpeechSampleRate;
  const Synthesis s = say("Testing.");
  mix_into(track, s.samples, 0.5);
  EXPECT_EQ(track.samples.size(), s.samples.size() + size_t(0.5 * kSpeechSampleRate));
  const auto wav = encode_wav(track);
  ASSERT_TRUE(wav.ok());
  EXPECT_EQ(std::string(wav->begin(), wav->begin() + 4), "RIFF");
  const auto back = decode_audio(*wav);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->sample_rate, kSpeechSampleRate);
  EXPECT_EQ(back->samples, track.samples);
  const std::vector<uint8_t> junk = {1, 2, 3, 4, 5};
  EXPECT_EQ(decode_audio(junk).error().code, ErrorCode::invalid_input);
}

}  // namespace
}  // namespace mien
