// The live channel's pure parts: clauses from text in pieces, and the messages read.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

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
  // A stop near the limit followed by a run of quotes and stops: the clause still ends within it
  // (script/fuzz found one carried past it).
  std::string quoted(kMaxClauseBytes - 5, 'a');  // appended, not added: GCC 12's bug 105651 warns on `+`
  quoted.append(":").append(40, '"').append(" and on.");
  for (const std::string& clause : clauses_of({quoted}, true)) EXPECT_LE(clause.size(), kMaxClauseBytes) << clause;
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

TEST(LiveProtocol, AudioChunksInAreReadWhatTheServerSendsIsWhatItTakes) {
  const int16_t samples[] = {5, -7, 300, 0};
  AudioChunk chunk;
  ASSERT_TRUE(parse_audio_chunk(encode_audio_chunk(0.5, 16000, samples), chunk).empty());
  EXPECT_EQ(chunk.format, AudioChunk::Format::pcm);
  EXPECT_EQ(chunk.t, 0.5);
  EXPECT_EQ(chunk.rate, 16000u);
  EXPECT_EQ(chunk.samples, (std::vector<int16_t>{5, -7, 300, 0}));
  // Each bad part is named; the header's fields are checked whatever the format.
  auto pointer = [](const std::string& bytes) {
    AudioChunk c;
    const InputIssues issues = parse_audio_chunk(bytes, c);
    return issues.empty() ? std::string("(none)") : issues.front().pointer;
  };
  EXPECT_EQ(pointer("PCM1"), "");
  EXPECT_EQ(pointer(std::string("RIFF") + std::string(20, '\0')), "");
  EXPECT_EQ(pointer(encode_audio_chunk(0, 7, samples)), "/rate");
  EXPECT_EQ(pointer(encode_audio_chunk(0, 96000, samples)), "/rate");
  EXPECT_EQ(pointer(encode_audio_chunk(-0.5, 16000, samples)), "/t");
  EXPECT_EQ(pointer(encode_audio_chunk(std::nan(""), 16000, samples)), "/t");
  EXPECT_EQ(pointer(encode_audio_chunk(0, 16000, {})), "/samples");
  std::string odd = encode_audio_chunk(0, 16000, samples);
  odd.pop_back();
  EXPECT_EQ(pointer(odd), "/samples");
  std::string opus = encode_audio_chunk(0, 48000, {});
  std::memcpy(opus.data(), "OPUS", 4);
  EXPECT_EQ(pointer(opus), "/packet");
  opus += "\x08\x01\x02";
  EXPECT_EQ(pointer(opus), "(none)");
  std::memcpy(opus.data() + 12, "\x44\xac\0\0", 4);  // 44 100 is no Opus rate
  EXPECT_EQ(pointer(opus), "/rate");
}

TEST(LiveProtocol, VerticesAreQuantisedWithinAStepAndNormalsWithinAHalfOf127th) {
  const float low[3] = {-10, -20, -5}, high[3] = {10, 15, 5};
  const VertexBox box = vertex_box(low, high);
  // Twice the largest extent (35) on every axis, around the centre.
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(box.step[a] * 65535.0f, 70.0f, 1e-3f);
  EXPECT_NEAR(box.origin[1], -2.5f - 35.0f, 1e-4f);
  const std::vector<float> positions = {-10, -20, -5, 10, 15, 5, 0.123f, -7.77f, 3.3f, 60, -60, 0};
  const std::vector<float> normals = {1, 0, 0, 0, -1, 0, 0.6f, 0.8f, 0, 0, 0, 1};
  const std::string out = encode_vertices(2.5, box, positions, normals);
  ASSERT_EQ(out.size(), kVertexHeaderBytes + 4 * kVertexBytes);
  EXPECT_EQ(out.substr(0, 4), "VTX1");
  uint32_t n = 0;
  std::memcpy(&n, out.data() + 12, 4);
  EXPECT_EQ(n, 4u);
  for (size_t i = 0; i < 9; ++i) {  // the first three, inside the box
    uint16_t q = 0;
    std::memcpy(&q, out.data() + kVertexHeaderBytes + i * 2, 2);
    EXPECT_NEAR(box.origin[i % 3] + q * box.step[i % 3], positions[i], box.step[i % 3] * 0.51f) << i;
    const auto nq = static_cast<int8_t>(out[kVertexHeaderBytes + 4 * 6 + i]);
    EXPECT_NEAR(nq / 127.0f, normals[i], 0.5f / 127 + 1e-6f) << i;
  }
  // Outside the box: held at its edge, never wrapped round.
  uint16_t far_x = 0, far_y = 0;
  std::memcpy(&far_x, out.data() + kVertexHeaderBytes + 9 * 2, 2);
  std::memcpy(&far_y, out.data() + kVertexHeaderBytes + 10 * 2, 2);
  EXPECT_EQ(far_x, 65535);
  EXPECT_EQ(far_y, 0);
}

}  // namespace
}  // namespace mien::live
