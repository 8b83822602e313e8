// Feeling in the text (mien/speech/text_marks.hpp, mien/animation/feeling.hpp; docs/speech.md,
// "Feeling in the text"): the three forms of mark, what each colours, that none is spoken, that
// the voice follows, and that the face wears the expression under the speech.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "mien/animation/animation.hpp"
#include "mien/model/parameters.hpp"
#include "mien/speech/prosody.hpp"
#include "mien/speech/speech.hpp"
#include "mien/speech/text_marks.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using test::model;

const TextMarkTable& table() {
  return TextMarkTable::shared();
}

std::string coloured(std::string_view text, const ExpressionMark& m) {
  return std::string(text.substr(m.begin, m.end - m.begin));
}

TEST(TextMarks, TheDataTableMapsCommonEmojiToTheSevenExpressions) {
  ASSERT_GE(table().emoji_count(), 50u);
  for (const char* e : {"😀", "😢", "😡", "😱", "😮", "😴"}) ASSERT_NE(table().emoji(e), nullptr) << e;
  EXPECT_EQ(table().emoji("😀")->expression, "happy");
  EXPECT_EQ(table().emoji("😭")->expression, "sad");
  // Written with a skin tone or a variation selector, the same emoji.
  EXPECT_EQ(table().emoji("☺")->expression, "happy");
  ASSERT_NE(table().voice("happy"), nullptr);
  EXPECT_GT(table().voice("happy")->pitch, 1.0);
  EXPECT_LT(table().voice("sad")->rate, 1.0);
  const ExpressionLibrary& presets = test::default_expressions();
  for (const char* name : {"happy", "sad", "angry", "fear", "surprise", "tired"})
    EXPECT_NE(presets.find(name), nullptr) << name;
}

TEST(TextMarks, BracketsReachToTheNextMarkAndNeutralEndsThem) {
  const std::string text = "[happy] Good morning. [sad 0.5] It rained. [neutral] Anyway.";
  const MarkedText m = read_text_marks(text, false, table());
  ASSERT_EQ(m.marks.size(), 2u);
  EXPECT_EQ(m.marks[0].name, "happy");
  EXPECT_EQ(m.marks[0].intensity, 1.0);
  EXPECT_EQ(coloured(text, m.marks[0]), " Good morning. ");
  EXPECT_EQ(m.marks[1].name, "sad");
  EXPECT_DOUBLE_EQ(m.marks[1].intensity, 0.5);
  EXPECT_EQ(coloured(text, m.marks[1]), " It rained. ");
  EXPECT_TRUE(m.unknown.empty());
  // Never spoken: the marks are gone from what espeak-ng reads, the rest is all there.
  EXPECT_EQ(m.spoken.find("happy"), std::string::npos);
  EXPECT_EQ(m.spoken.find("neutral"), std::string::npos);
  EXPECT_NE(m.spoken.find("Good morning."), std::string::npos);
  EXPECT_NE(m.spoken.find("Anyway."), std::string::npos);
  // Voices are SSML prosody; plain text became SSML for them.
  EXPECT_TRUE(m.ssml);
  EXPECT_NE(m.spoken.find("<prosody pitch=\"+15%\""), std::string::npos) << m.spoken;
}

TEST(TextMarks, SsmlElementsColourTheirWordsAndNestInsideABracket) {
  const std::string text =
      "<speak>[tired] Well. <mien:expression name=\"surprise\" intensity=\"0.6\">Oh my!</mien:expression> "
      "Fine.</speak>";
  const MarkedText m = read_text_marks(text, true, table());
  ASSERT_EQ(m.marks.size(), 3u) << m.spoken;
  EXPECT_EQ(m.marks[0].name, "tired");
  EXPECT_EQ(m.marks[1].name, "surprise");
  EXPECT_DOUBLE_EQ(m.marks[1].intensity, 0.6);
  EXPECT_EQ(coloured(text, m.marks[1]), "Oh my!");
  EXPECT_EQ(m.marks[1].form, MarkForm::element);
  EXPECT_EQ(m.marks[2].name, "tired");  // the bracket's reach goes on after the element
  EXPECT_NE(coloured(text, m.marks[2]).find("Fine."), std::string::npos);
  EXPECT_EQ(m.spoken.find("mien:"), std::string::npos) << m.spoken;
  EXPECT_NE(m.spoken.find("<speak>"), std::string::npos);
}

TEST(TextMarks, AnEmojiColoursTheSentenceItStandsInOrEnds) {
  const std::string text = "I passed the exam! 😄 Then the bus left without me 😢 and it rained.";
  const MarkedText m = read_text_marks(text, false, table());
  ASSERT_EQ(m.marks.size(), 2u);
  EXPECT_EQ(m.marks[0].name, "happy");
  EXPECT_EQ(coloured(text, m.marks[0]).substr(0, 18), "I passed the exam!");
  EXPECT_EQ(m.marks[0].form, MarkForm::emoji);
  EXPECT_EQ(m.marks[1].name, "sad");
  EXPECT_NE(coloured(text, m.marks[1]).find("Then the bus left without me"), std::string::npos);
  EXPECT_EQ(coloured(text, m.marks[1]).find("passed"), std::string::npos);
  EXPECT_EQ(m.spoken.find("😄"), std::string::npos);
  // Over a [mark]'s reach, the emoji's sentence wins.
  const std::string over = "[happy] We won the cup! 😢 Oh no, it broke.";
  const MarkedText o = read_text_marks(over, false, table());
  ASSERT_EQ(o.marks.size(), 2u);
  EXPECT_EQ(o.marks[0].name, "sad");
  EXPECT_NE(coloured(over, o.marks[0]).find("We won the cup!"), std::string::npos);
  EXPECT_EQ(o.marks[1].name, "happy");
  EXPECT_NE(coloured(over, o.marks[1]).find("Oh no"), std::string::npos);
  EXPECT_EQ(m.spoken.find("😢"), std::string::npos);
}

TEST(TextMarks, UnknownMarksAreReportedAndNeverSpokenAndOtherBracketsStayText) {
  const std::string text =
      "<speak>[laughs] See note [1] and [see above]. <mien:gesture kind=\"wave\"/> 🦄 "
      "<mien:expression name=\"happy\" intensity=\"7\">Yes</mien:expression> [happy 3]</speak>";
  const MarkedText m = read_text_marks(text, true, table());
  // [laughs] is a well-formed mark whose name is looked up later; the others are unknown here.
  ASSERT_EQ(m.unknown.size(), 4u);
  EXPECT_EQ(m.unknown[0].mark, "<mien:gesture kind=\"wave\"/>");
  EXPECT_EQ(m.unknown[1].mark, "🦄");
  EXPECT_NE(m.unknown[2].reason.find("intensity"), std::string::npos);
  EXPECT_EQ(m.unknown[3].mark, "[happy 3]");
  EXPECT_EQ(text.substr(m.unknown[1].at, m.unknown[1].mark.size()), "🦄");
  for (const char* gone : {"laughs", "gesture", "🦄", "[happy"})
    EXPECT_EQ(m.spoken.find(gone), std::string::npos) << gone;
  for (const char* kept : {"[1]", "[see above]", "Yes"}) EXPECT_NE(m.spoken.find(kept), std::string::npos) << kept;
}

// Prose keeps its symbols and a stray '<' in SSML does not hide the marks after it.
TEST(TextMarks, SymbolsInProseStayTextAndAStrayAngleBracketHidesNothing) {
  const std::string prose = "© 2026 Mien™: A → B ✓ and ♥";
  const MarkedText p = read_text_marks(prose, false, table());
  EXPECT_TRUE(p.unknown.empty());
  EXPECT_TRUE(p.marks.empty());
  EXPECT_EQ(p.spoken, prose);
  // In emoji presentation (U+FE0F) they are emoji: ♥️ is not in the table, so it is reported.
  const MarkedText e = read_text_marks("I ♥️ it", false, table());
  ASSERT_EQ(e.unknown.size(), 1u);
  EXPECT_EQ(e.unknown[0].mark, "♥️");
  const std::string ssml = "1 < 2 [happy] yes 😀";  // SSML with a '<' that opens no element
  const MarkedText s = read_text_marks(ssml, true, table());
  ASSERT_EQ(s.marks.size(), 1u);
  EXPECT_EQ(s.marks[0].name, "happy");
  EXPECT_EQ(s.spoken.find("[happy]"), std::string::npos);
  EXPECT_EQ(s.spoken.find("😀"), std::string::npos);
}

TEST(TextMarks, OffTheTextIsSpokenAsWritten) {
  SpeechInput input{"[happy] Hello 😀"};
  input.marks = false;
  auto s = SpeechEngine::instance().synthesize(input);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_TRUE(s->expressions.empty());
  EXPECT_TRUE(s->unknown_marks.empty());
  input.marks = true;
  auto marked = SpeechEngine::instance().synthesize(input);
  ASSERT_TRUE(marked.ok());
  // "happy" spoken is longer than the one word left.
  EXPECT_GT(s->phonemes.size(), marked->phonemes.size() + 3);
}

TEST(TextMarks, TheWordsAreTimedInTheCallersTextAndTheMarksByThem) {
  const std::string text = "Hello there. [happy] We won the cup & the <big> prize!";
  auto s = SpeechEngine::instance().synthesize(SpeechInput{text});
  ASSERT_TRUE(s.ok()) << s.error().message;
  std::vector<std::string> words;
  for (const TimedWord& w : s->words) {
    words.push_back(w.text);
    EXPECT_EQ(text.substr(w.position, w.text.size()), w.text);
  }
  ASSERT_GE(words.size(), 7u);
  EXPECT_EQ(words[0], "Hello");
  EXPECT_EQ(words[2], "We");
  ASSERT_EQ(s->expressions.size(), 1u);
  const TimedExpression& e = s->expressions[0];
  EXPECT_EQ(e.name, "happy");
  EXPECT_DOUBLE_EQ(e.start, s->words[2].start);  // from "We"
  EXPECT_DOUBLE_EQ(e.end, s->duration);          // to the end
  EXPECT_EQ(e.at, text.find("[happy]"));
}

// The voice follows the expression: happy speaks higher and sad lower and slower, measured on
// the audio (aubio's YIN) against the same sentence unmarked.
TEST(TextMarks, TheVoiceFollowsTheExpression) {
  const std::string sentence = "We walked along the river to the old stone bridge and back again.";
  auto median_pitch = [](const Synthesis& s) {
    auto track = measure_pitch(s.samples, kSpeechSampleRate);
    EXPECT_TRUE(track.ok());
    std::vector<float> voiced;
    for (float f : track->f0)
      if (f > 0) voiced.push_back(f);
    std::nth_element(voiced.begin(), voiced.begin() + long(voiced.size() / 2), voiced.end());
    return double(voiced[voiced.size() / 2]);
  };
  auto plain = SpeechEngine::instance().synthesize(SpeechInput{sentence});
  auto happy = SpeechEngine::instance().synthesize(SpeechInput{"[happy] " + sentence});
  auto sad = SpeechEngine::instance().synthesize(SpeechInput{"[sad] " + sentence});
  ASSERT_TRUE(plain.ok() && happy.ok() && sad.ok());
  const double p = median_pitch(*plain), h = median_pitch(*happy), s = median_pitch(*sad);
  EXPECT_GT(h, p * 1.06) << p << " " << h;
  EXPECT_LT(s, p * 0.95) << p << " " << s;
  EXPECT_GT(sad->duration, plain->duration * 1.08);
  EXPECT_EQ(plain->phonemes.size(), happy->phonemes.size());
}

NamedValues preset(std::string_view name) {
  const ExpressionLibrary& presets = test::default_expressions();
  NamedValues out;
  const Expression* e = presets.find(name);
  for (size_t p = 0; e && p < model().parameters.size(); ++p)
    if (e->values[p] != presets.neutral().values[p]) out.emplace_back(model().parameters[p].name, e->values[p]);
  return out;
}

// The face wears the expression while the clip speaks: the smile and the brows of happy, with
// the mouth still shaping its visemes over them; it rises before its words and is gone after.
TEST(Feeling, TheExpressionIsBlendedUnderTheSpeech) {
  const std::string text = "Good morning, everyone. [happy] We won the cup!";
  auto s = SpeechEngine::instance().synthesize(SpeechInput{text});
  ASSERT_TRUE(s.ok());
  std::vector<UnknownMark> unknown;
  SpeechClip clip;
  clip.id = "clip-1";
  clip.input.text = text;
  clip.duration = s->duration;
  clip.phonemes = s->phonemes;
  clip.behaviour.enabled = false;
  clip.expressions = expression_clip_marks(
      *s, [](std::string_view name) -> std::optional<NamedValues> { return preset(name); }, unknown);
  EXPECT_TRUE(unknown.empty());
  ASSERT_EQ(clip.expressions.size(), 1u);
  Animation animation;
  animation.speech.push_back(clip);
  auto plain = animation;
  plain.speech[0].expressions.clear();
  auto with = AnimationClip::compile(animation, model(), default_parameters(model()), Light{});
  auto without = AnimationClip::compile(plain, model(), default_parameters(model()), Light{});
  ASSERT_TRUE(with.ok() && without.ok());
  const size_t smile = size_t(model().find_parameter("smile"));
  const size_t jaw = size_t(model().find_parameter("jawangle"));
  const double fps = animation.fps, start = clip.expressions[0].start * fps, end = clip.expressions[0].end * fps;
  const double happy_smile = preset("happy").front().second;  // any of its values will do
  (void)happy_smile;
  double jaw_min = 1e9, jaw_max = -1e9;
  for (double f = start + 1; f < end - 1; f += 1) {
    const SampledFrame a = with->sample(f), b = without->sample(f);
    EXPECT_GT(a.parameters[smile], b.parameters[smile] + 0.3) << f;
    // The mouth speaks: the jaw is the speech's, whatever happy's own jaw.
    EXPECT_NEAR(a.parameters[jaw], b.parameters[jaw], 1e-9) << f;
    jaw_min = std::min(jaw_min, a.parameters[jaw]);
    jaw_max = std::max(jaw_max, a.parameters[jaw]);
  }
  EXPECT_GT(jaw_max - jaw_min, 5.0);
  // Before its words: the first sentence is as it was; rising within the ramp before it.
  EXPECT_NEAR(with->sample(start - kExpressionRampSeconds * fps - 1).parameters[smile],
              without->sample(start - kExpressionRampSeconds * fps - 1).parameters[smile], 1e-9);
  EXPECT_GT(with->sample(start - 1).parameters[smile], without->sample(start - 1).parameters[smile]);
  // And gone after the clip's end.
  const double after = end + kExpressionRampSeconds * fps + 1;
  EXPECT_NEAR(with->sample(after).parameters[smile], without->sample(after).parameters[smile], 1e-9);
}

TEST(Feeling, NamesFoundNowhereAreReportedAtTheirMark) {
  const std::string text = "[smug] Well, [happy] well.";
  auto s = SpeechEngine::instance().synthesize(SpeechInput{text});
  ASSERT_TRUE(s.ok());
  std::vector<UnknownMark> unknown;
  const auto found = expression_clip_marks(
      *s,
      [](std::string_view name) -> std::optional<NamedValues> {
        if (name == "smug") return std::nullopt;
        return preset(name);
      },
      unknown);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].name, "happy");
  ASSERT_EQ(unknown.size(), 1u);
  EXPECT_EQ(unknown[0].mark, "[smug]");
  EXPECT_EQ(unknown[0].at, 0u);
  EXPECT_NE(unknown[0].reason.find("smug"), std::string::npos);
}

TEST(Feeling, ClipExpressionsRoundTripThroughTheFileAndOldFilesSpeakAsWritten) {
  Animation animation;
  SpeechClip clip;
  clip.id = "clip-1";
  clip.input.text = "[happy] Hi";
  clip.duration = 1.0;
  clip.phonemes = {{"h", 0.0, 0.5}, {"aI", 0.5, 1.0}};
  clip.expressions = {{"happy", 0.6, 0.0, 1.0, {{"eyebrow", 0.3}, {"smile", 0.8}}}};
  animation.speech.push_back(clip);
  auto again = animation_from_json(animation_to_json(animation), model());
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ(again->speech[0].expressions, clip.expressions);
  EXPECT_TRUE(again->speech[0].input.marks);
  nlohmann::json old = animation_to_json(animation);
  old["version"] = 5;
  old["speech"][0].erase("expressions");
  old["speech"][0].erase("marks");
  auto five = animation_from_json(old, model());
  ASSERT_TRUE(five.ok()) << five.error().message;
  EXPECT_FALSE(five->speech[0].input.marks);
  // Bad expressions are refused with their pointer.
  nlohmann::json late = animation_to_json(animation), unknown = late;
  late["speech"][0]["expressions"][0]["end"] = 5.0;
  unknown["speech"][0]["expressions"][0]["parameters"]["nosuch"] = 1;
  auto refused = animation_from_json(late, model());
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("/speech/0/expressions/0/end"), std::string::npos) << refused.error().message;
  refused = animation_from_json(unknown, model());
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("/speech/0/expressions/0/parameters/nosuch"), std::string::npos);
}

}  // namespace
}  // namespace mien
