// Feeling in the text over HTTP (docs/speech.md, "Feeling in the text"): marks choose the
// session's own expressions and the presets, unknown ones are reported and never spoken, the
// face wears them under the speech in everything that samples the animation, and `marks: false`
// speaks the text as written.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "api/api_support.hpp"

namespace mien {
namespace {

double most(const json& values) {
  double high = -INFINITY;
  for (const json& v : values) high = std::max(high, v.get<double>());
  return high;
}

TEST_F(Api, MarksInTheTextChooseExpressionsUnderTheSpeech) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  // The session's own expression, reached by name.
  ASSERT_EQ(c.Put(base + "/expressions/smug", s.auth(), R"({"parameters":{"smile":0.5,"eyelid":0.6,"zangle":6}})",
                  "application/json")
                ->status,
            201);
  auto said = c.Post(base + "/speech", s.auth(),
                     R"({"text":"[smug] I told you so. [laughs] We won the cup! 😄 )"
                     R"([sad 0.8] But it rained all day. 🦄","behaviour":{"enabled":false}})",
                     "application/json");
  ASSERT_EQ(said->status, 201) << said->body;
  const json clip = body_of(said);
  std::vector<std::string> names;
  for (const json& e : clip["expressions"]) names.push_back(e["name"]);
  EXPECT_EQ(names, (std::vector<std::string>{"smug", "happy", "sad"})) << clip["expressions"].dump();
  EXPECT_DOUBLE_EQ(clip["expressions"][2]["intensity"].get<double>(), 0.8);
  EXPECT_EQ(clip["expressions"][0]["parameters"]["zangle"], 6);
  ASSERT_EQ(clip["unknown_marks"].size(), 2u) << clip["unknown_marks"].dump();
  EXPECT_EQ(clip["unknown_marks"][0]["mark"], "[laughs]");
  EXPECT_EQ(clip["unknown_marks"][1]["mark"], "🦄");
  EXPECT_TRUE(clip["marks"].get<bool>());
  // Never spoken: the same words without the marks give the same phonemes.
  const json plain = body_of(c.Post(
      "/api/v1/speech", {}, R"({"text":"I told you so. We won the cup! But it rained all day."})", "application/json"));
  EXPECT_EQ(clip["phonemes"].size(), plain["phonemes"].size());

  // The curves wear them: smug tilts the head, happy smiles, sad lowers the corners; the jaw
  // still speaks.
  const double fps = clip["end"].get<double>() / clip["duration"].get<double>();
  auto at = [&](size_t k) {
    const double mid =
        0.5 * (clip["expressions"][k]["start"].get<double>() + clip["expressions"][k]["end"].get<double>());
    return std::to_string(int(std::lround(mid * fps)));
  };
  auto curve = [&](const std::string& parameter, size_t k) {
    return body_of(c.Get(base + "/curves?parameters=" + parameter + "&from=" + at(k) + "&to=" + at(k),
                         s.auth()))["curves"][parameter][0]
        .get<double>();
  };
  EXPECT_NEAR(curve("zangle", 0), 6.0, 0.5);
  EXPECT_GT(curve("smile", 1), 0.8);
  EXPECT_LT(curve("smile", 2), -0.4);
  const json jaw = body_of(c.Get(base + "/curves?parameters=jawangle", s.auth()))["curves"]["jawangle"];
  EXPECT_GT(most(jaw), 8.0);
  // ARKit takes them: the mouth's smile shapes in the happy part.
  const json arkit = body_of(c.Get(base + "/arkit", s.auth()));
  const auto& arkit_names = arkit["names"];
  const size_t smile_left =
      size_t(std::find(arkit_names.begin(), arkit_names.end(), "mouthSmileLeft") - arkit_names.begin());
  ASSERT_LT(smile_left, arkit_names.size());
  const size_t happy_frame = size_t(std::stoi(at(1)));
  ASSERT_LT(happy_frame, arkit["frames"].size());
  EXPECT_GT(arkit["frames"][happy_frame]["weights"][smile_left].get<double>(), 0.3);
  // The file keeps them, and glTF samples what they move.
  const json file = body_of(c.Get(base + "/animation", s.auth()));
  EXPECT_EQ(file["speech"][0]["expressions"], clip["expressions"]);
  const std::string glb = c.Get(base + "/export.glb", s.auth())->body;
  uint32_t length = 0;
  std::memcpy(&length, glb.data() + 12, 4);
  const json gltf = json::parse(glb.substr(20, length));
  bool sampled = false;
  for (const json& ch : gltf["animations"][0]["extras"]["mien"]["channels"])
    sampled = sampled || ch.value("reason", "").find("an expression the text chose") != std::string::npos;
  EXPECT_TRUE(sampled) << gltf["animations"][0]["extras"]["mien"].dump();
}

TEST_F(Api, MarksOffSpeakTheTextAsWrittenAndBadMarksNeverFail) {
  auto off = c.Post("/api/v1/speech", {}, R"({"text":"[happy] Hello","marks":false})", "application/json");
  ASSERT_EQ(off->status, 200) << off->body;
  const json spoken = body_of(off);
  EXPECT_TRUE(spoken["unknown_marks"].empty());
  EXPECT_TRUE(spoken["animation"]["speech"][0]["expressions"].empty());
  EXPECT_FALSE(spoken["animation"]["speech"][0]["marks"].get<bool>());
  const json marked = body_of(c.Post("/api/v1/speech", {}, R"({"text":"[happy] Hello"})", "application/json"));
  EXPECT_GT(spoken["phonemes"].size(), marked["phonemes"].size() + 3) << "\"happy\" was spoken";
  EXPECT_EQ(c.Post("/api/v1/speech", {}, R"({"text":"Hi","marks":"yes"})", "application/json")->status, 422);
  // Marks alone, broken ones, and SSML with an unknown element of Mien's: an answer, never an error.
  for (
      const char* text :
      {R"({"text":"[happy]"})", R"({"text":"😀😀😀"})", R"({"text":"[happy 9] [ [] [a"})",
       R"({"text":"<mien:expression name='happy'>Hi <mien:wave/></mien:expression></mien:expression>","ssml":true})"}) {
    auto r = c.Post("/api/v1/speech", {}, text, "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200) << text << " " << r->body;
  }
}

}  // namespace
}  // namespace mien
