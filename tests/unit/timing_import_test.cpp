// Timing files from other tools (tests/data/timings/): each format read to the clip's phonemes
// and visemes, and each bad file refused with a pointer to what is wrong.
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "mien/animation/lipsync.hpp"
#include "mien/speech/phone_sets.hpp"
#include "mien/speech/timing_import.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

std::string file_text(const std::string& name) {
  std::ifstream in(test::source_dir() / "tests/data/timings" / name, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

Result<std::vector<TimedPhoneme>> espeak_word(const std::string& word) {
  SpeechInput input;
  input.text = word;
  auto made = SpeechEngine::instance().synthesize(input);
  if (!made.ok()) return made.error();
  return made->phonemes;
}

struct Imported {
  Result<ImportedTimings> result;
  InputIssues issues;
};

Imported import(const std::string& name) {
  Imported out{Error{""}, {}};
  out.result = import_timings(file_text(name), *PhoneSets::shared(), espeak_word, out.issues);
  return out;
}

// The viseme shown at `seconds`, as the clip's mouth would take it.
std::string viseme_at(const ImportedTimings& t, double seconds) {
  const auto lipsync = LipSync::shared(*test::default_model());
  for (const VisemeSpan& s : lipsync->viseme_spans(t.phonemes))
    if (s.start <= seconds && seconds < s.end) return s.viseme;
  return "sil";
}

void expect_contiguous(const ImportedTimings& t) {
  ASSERT_FALSE(t.phonemes.empty());
  EXPECT_DOUBLE_EQ(t.phonemes.front().start, 0.0);
  for (size_t i = 1; i < t.phonemes.size(); ++i) EXPECT_NEAR(t.phonemes[i].start, t.phonemes[i - 1].end, 1e-9) << i;
  EXPECT_DOUBLE_EQ(t.duration, t.phonemes.back().end);
}

TEST(TimingImport, RhubarbTsvAndJsonGiveTheSameShapes) {
  for (const char* file : {"rhubarb.tsv", "rhubarb.json"}) {
    const Imported r = import(file);
    ASSERT_TRUE(r.result.ok()) << file << ": " << r.result.error().message;
    const ImportedTimings& t = *r.result;
    EXPECT_EQ(t.format, std::string(file).ends_with("tsv") ? "rhubarb-tsv" : "rhubarb-json");
    expect_contiguous(t);
    EXPECT_NEAR(t.duration, 0.71, 1e-9);
    EXPECT_EQ(viseme_at(t, 0.1), "aa");  // D: wide open
    EXPECT_EQ(viseme_at(t, 0.29), "E");  // C: open
    EXPECT_EQ(viseme_at(t, 0.5), "PP");  // A: closed
    EXPECT_EQ(viseme_at(t, 0.6), "ou");  // F: puckered
    EXPECT_EQ(viseme_at(t, 0.45), "sil");
  }
}

TEST(TimingImport, AzureVisemeIdsAndTicks) {
  const Imported r = import("azure.json");
  ASSERT_TRUE(r.result.ok()) << r.result.error().message;
  const ImportedTimings& t = *r.result;
  EXPECT_EQ(t.format, "azure");
  expect_contiguous(t);
  EXPECT_EQ(viseme_at(t, 0.02), "sil");  // before the first event
  EXPECT_EQ(viseme_at(t, 0.24), "nn");   // 14 is l: the tongue up
  EXPECT_EQ(viseme_at(t, 0.35), "oh");   // 8: ow
  EXPECT_NEAR(t.duration, 0.42 + 0.1, 1e-9);
}

TEST(TimingImport, OculusVisemeTimelinesIncludingReadyPlayerMeNames) {
  const Imported r = import("visemes.json");
  ASSERT_TRUE(r.result.ok()) << r.result.error().message;
  EXPECT_EQ(r.result->format, "visemes");
  expect_contiguous(*r.result);
  EXPECT_EQ(viseme_at(*r.result, 0.15), "PP");
  EXPECT_EQ(viseme_at(*r.result, 0.2), "aa");
  EXPECT_EQ(viseme_at(*r.result, 0.4), "ih");
  EXPECT_EQ(viseme_at(*r.result, 0.55), "sil");
}

TEST(TimingImport, PhonemeAlignmentsInArpabetIpaAndGentles) {
  for (const char* file : {"phonemes-arpabet.json", "phonemes-ipa.json", "gentle.json"}) {
    const Imported r = import(file);
    ASSERT_TRUE(r.result.ok()) << file << ": " << r.result.error().message;
    EXPECT_EQ(r.result->format, "phonemes");
    expect_contiguous(*r.result);
    std::vector<std::string> symbols;
    for (const TimedPhoneme& p : r.result->phonemes)
      if (!p.symbol.empty()) symbols.push_back(p.symbol);
    ASSERT_GE(symbols.size(), 4u) << file;
    EXPECT_EQ(symbols[0], "h") << file;
    EXPECT_EQ(symbols[2], "l") << file;
    EXPECT_EQ(symbols[3], "oʊ") << file;
    EXPECT_EQ(viseme_at(*r.result, 0.4), "oh") << file;
  }
}

TEST(TimingImport, WordsAndCharactersAreSpreadByEspeakDurations) {
  const Imported words = import("words.json");
  ASSERT_TRUE(words.result.ok()) << words.result.error().message;
  EXPECT_EQ(words.result->format, "words");
  EXPECT_EQ(words.result->text, "hello world");
  expect_contiguous(*words.result);
  // Each word's phonemes fill exactly its span; the gap between words is a pause.
  double first_sound = 1e9, last_sound = 0;
  for (const TimedPhoneme& p : words.result->phonemes)
    if (!p.symbol.empty()) first_sound = std::min(first_sound, p.start), last_sound = std::max(last_sound, p.end);
  EXPECT_NEAR(first_sound, 0.1, 1e-9);
  EXPECT_NEAR(last_sound, 1.1, 1e-9);
  EXPECT_EQ(viseme_at(*words.result, 0.55), "sil");
  EXPECT_EQ(viseme_at(*words.result, 0.62), "ou") << "world starts with w";

  const Imported chars = import("elevenlabs.json");
  ASSERT_TRUE(chars.result.ok()) << chars.result.error().message;
  EXPECT_EQ(chars.result->format, "characters");
  EXPECT_EQ(chars.result->text, "Hi there!");
  expect_contiguous(*chars.result);
  EXPECT_NEAR(chars.result->duration, 0.7, 0.02);
}

TEST(TimingImport, BadFilesPointAtWhatIsWrong) {
  struct Case {
    const char* file;
    std::string pointer, message;
  };
  const Case cases[] = {
      {"bad-rhubarb.tsv", "/line/2", "shape 'Q' is not one of Rhubarb's"},
      {"bad-rhubarb.json", "/mouthCues/1/end", "is before its start"},
      {"bad-azure.json", "/1/visemeId", "outside its range 0..21"},
      {"bad-visemes.json", "/1/viseme", "'zz' is not an Oculus viseme"},
      {"bad-words.json", "/0", "needs 'end'"},
  };
  for (const Case& c : cases) {
    const Imported r = import(c.file);
    ASSERT_FALSE(r.result.ok()) << c.file;
    ASSERT_FALSE(r.issues.empty()) << c.file;
    EXPECT_EQ(r.issues.front().pointer, c.pointer) << c.file << ": " << r.issues.front().message;
    EXPECT_NE(r.issues.front().message.find(c.message), std::string::npos)
        << c.file << ": " << r.issues.front().message;
  }
  // The TSV's third line is reported too: every problem at once.
  EXPECT_EQ(import("bad-rhubarb.tsv").issues.size(), 2u);
  InputIssues issues;
  const auto sets = PhoneSets::shared();
  for (const char* text : {"", "hello", "{\"neither\": 1}", "[1, 2]", "[{\"start\": 0}]", "{\"mouthCues\": [}"}) {
    issues.clear();
    EXPECT_FALSE(import_timings(text, *sets, espeak_word, issues).ok()) << text;
    EXPECT_FALSE(issues.empty()) << text;
  }
  // Out of order.
  issues.clear();
  const auto backwards = import_timings(
      R"([{"viseme":"aa","start":0.5,"end":0.6},{"viseme":"PP","start":0.2,"end":0.3}])", *sets, espeak_word, issues);
  ASSERT_FALSE(backwards.ok());
  EXPECT_EQ(issues.front().pointer, "/1");
  EXPECT_NE(issues.front().message.find("time order"), std::string::npos);
}

TEST(PhoneSets, ArpabetAndIpaBothWays) {
  const auto sets = PhoneSets::shared();
  ASSERT_TRUE(sets);
  EXPECT_EQ(sets->arpabet_phones().size(), 39u);
  EXPECT_EQ(sets->arpabet_to_ipa("AH0"), "ʌ");
  EXPECT_EQ(sets->arpabet_to_ipa("hh_B"), "h");
  EXPECT_EQ(sets->arpabet_to_ipa("ow"), "oʊ");
  EXPECT_EQ(sets->arpabet_to_ipa("sil"), "");
  EXPECT_EQ(sets->arpabet_to_ipa("+NSN+"), "");
  EXPECT_EQ(sets->arpabet_to_ipa("XYZ"), std::nullopt);
  const auto lipsync = LipSync::shared(*test::default_model());
  const auto& table = lipsync->table();
  EXPECT_EQ(sets->ipa_to_arpabet("aɪ", table), std::vector<std::string>{"AY"});
  EXPECT_EQ(sets->ipa_to_arpabet("iː", table), std::vector<std::string>{"IY"});  // the length mark dropped
  EXPECT_EQ(sets->ipa_to_arpabet("ˈɛ", table), std::vector<std::string>{"EH"});
  EXPECT_EQ(sets->ipa_to_arpabet("", table), std::vector<std::string>{});
  EXPECT_EQ(sets->ipa_to_arpabet("ʔ", table), std::vector<std::string>{});
  // Every symbol espeak-ng's phonemes use maps to something an English model knows.
  for (const char* symbol : {"ɐ", "ɔː", "ʏ", "ɲ", "ʎ", "ɣ", "ʁ", "ɜː", "ɾ", "ts", "pf", "ç", "x"})
    EXPECT_FALSE(sets->ipa_to_arpabet(symbol, table).empty()) << symbol;
  EXPECT_EQ(sets->azure_to_ipa(21), "p");
  EXPECT_EQ(sets->azure_to_ipa(0), "");
  EXPECT_EQ(sets->azure_to_ipa(22), std::nullopt);
  EXPECT_EQ(sets->rhubarb_to_viseme("a"), "PP");
  EXPECT_EQ(sets->rhubarb_to_viseme("Z"), std::nullopt);
}

}  // namespace
}  // namespace mien
