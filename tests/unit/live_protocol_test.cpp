// The live channel's pure parts: clauses from text in pieces, and the messages read.
#include <gtest/gtest.h>

#include <cstring>

#include "live/clause_splitter.hpp"
#include "live/live_protocol.hpp"

namespace mien::live {
namespace {

std::vector<std::string> clauses_of(const std::vector<std::string>& pieces, bool flush = false) {
  ClauseSplitter splitter;
  std::vector<std::string> out;
  for (const std::string& piece : pieces) {
    splitter.add(piece);
    while (auto c = splitter.next()) out.push_back(*c);
  }
  if (flush)
    if (std::string rest = splitter.flush(); !rest.empty()) out.push_back(rest);
  return out;
}

TEST(ClauseSplitter, AClauseIsSpokenAsSoonAsItsEndHasCome) {
  using V = std::vector<std::string>;
  EXPECT_EQ(clauses_of({"Hel", "lo the", "re, ", "how are", " you?"}), (V{"Hello there,", "how are you?"}));
  // Strong punctuation at the end of what has come ends the clause without waiting for more.
  EXPECT_EQ(clauses_of({"Yes."}), (V{"Yes."}));
  EXPECT_EQ(clauses_of({"Really?!", " Wow"}), (V{"Really?!"}));
  EXPECT_EQ(clauses_of({"He said \"no.\" Then"}), (V{"He said \"no.\""}));
  // A comma waits for the space after it; a number's point or comma is not an end.
  EXPECT_EQ(clauses_of({"Well,"}), V{});
  EXPECT_EQ(clauses_of({"Pi is 3."}), V{});
  EXPECT_EQ(clauses_of({"Pi is 3.", "14. Yes"}), (V{"Pi is 3.14."}));
  EXPECT_EQ(clauses_of({"It costs 1,", "000 euros; fine"}), (V{"It costs 1,000 euros;"}));
  EXPECT_EQ(clauses_of({"one\ntwo"}), (V{"one"}));
  EXPECT_EQ(clauses_of({"no end here"}, true), (V{"no end here"}));
  EXPECT_EQ(clauses_of({"  ", ". . "}), V{});
}

TEST(ClauseSplitter, TextWithoutAnEndIsCutAtASpaceBeforeTheLimit) {
  std::string words;
  while (words.size() < kMaxClauseBytes + 50) words += "word ";
  const auto out = clauses_of({words});
  ASSERT_GE(out.size(), 1u);
  EXPECT_LE(out[0].size(), kMaxClauseBytes);
  EXPECT_EQ(out[0].back(), 'd') << "cut between words";
  // One long word of multi-byte characters is cut on a character's boundary.
  std::string long_word;
  while (long_word.size() < kMaxClauseBytes + 10) long_word += "é";
  const auto cut = clauses_of({long_word});
  ASSERT_EQ(cut.size(), 1u);
  EXPECT_EQ(cut[0].size() % 2, 0u);
  // Bytes that are no UTF-8 at all (no character starts in them) are still cut, not looped on
  // (script/fuzz found the hang).
  const auto garbage = clauses_of({std::string(kMaxClauseBytes + 20, '\x80')});
  ASSERT_EQ(garbage.size(), 1u);
  EXPECT_EQ(garbage[0].size(), kMaxClauseBytes);
}

TEST(LiveProtocol, EachBadFieldIsNamed) {
  Command c;
  EXPECT_EQ(parse_command("{", c)[0].pointer, "");
  EXPECT_EQ(parse_command(R"({"type":"text"})", c)[0].pointer, "/text");
  EXPECT_EQ(parse_command(R"({"type":"text","text":"a","flush":1})", c)[0].pointer, "/flush");
  EXPECT_EQ(parse_command(R"({"type":"configure","pitch":-1})", c)[0].pointer, "/pitch");
  EXPECT_EQ(parse_command(R"({"type":"configure","fps":1e999})", c).size(), 1u);
  EXPECT_EQ(parse_command(R"({"type":"configure","outputs":[]})", c)[0].pointer, "/outputs");
  EXPECT_EQ(parse_command(R"({"type":"end","text":"x"})", c)[0].pointer, "/text");
  ASSERT_TRUE(parse_command(R"({"type":"configure","rate":200,"outputs":["arkit"],"record":true})", c).empty());
  EXPECT_EQ(c.kind, Command::Kind::configure);
  EXPECT_EQ(*c.rate, 200.0);
  EXPECT_EQ(*c.outputs, std::vector<std::string>{"arkit"});
  EXPECT_TRUE(*c.record);
  EXPECT_FALSE(c.voice);
  ASSERT_TRUE(parse_command(R"({"type":"text","text":"Hi.","flush":true})", c).empty());
  EXPECT_EQ(c.text, "Hi.");
  EXPECT_TRUE(c.flush);
}

TEST(LiveProtocol, AudioChunksCarryTheirTimeAndRate) {
  const int16_t samples[] = {1, -2, 32767};
  const std::string chunk = encode_audio_chunk(1.25, 22050, samples);
  ASSERT_EQ(chunk.size(), 16u + 6u);
  EXPECT_EQ(chunk.substr(0, 4), "PCM1");
  double t;
  uint32_t rate;
  int16_t last;
  std::memcpy(&t, chunk.data() + 4, 8);
  std::memcpy(&rate, chunk.data() + 12, 4);
  std::memcpy(&last, chunk.data() + 20, 2);
  EXPECT_EQ(t, 1.25);
  EXPECT_EQ(rate, 22050u);
  EXPECT_EQ(last, 32767);
}

}  // namespace
}  // namespace mien::live
