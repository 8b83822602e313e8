// The speaker's face over HTTP (docs/speech.md, "A speaker's face"): a clip's behaviour is set
// when it is said and by PATCH, off per clip or per session, kept in the file, and in everything
// that samples the animation (curves, ARKit, glTF); the stateless route gives it as key frames.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "api/api_support.hpp"

namespace mien {
namespace {

std::pair<double, double> spread(const json& values) {
  double low = INFINITY, high = -INFINITY;
  for (const json& v : values) {
    low = std::min(low, v.get<double>());
    high = std::max(high, v.get<double>());
  }
  return {low, high};
}

TEST_F(Api, ASpeakersFaceMovesWithTheSpeechAndIsOffWhenAsked) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  auto said = c.Post(base + "/speech", s.auth(),
                     R"({"text":"Do you know the way to the station? It is past the old bridge, on the left.",)"
                     R"("behaviour":{"amount":1.5,"seed":3}})",
                     "application/json");
  ASSERT_EQ(said->status, 201) << said->body;
  const json clip = body_of(said);
  EXPECT_EQ(clip["behaviour"], (json{{"enabled", true}, {"amount", 1.5}, {"seed", 3}}));
  std::map<std::string, size_t> kinds;
  for (const json& e : clip["prosody"]) ++kinds[e["kind"].get<std::string>()];
  EXPECT_GT(kinds["stress"], 5u);
  EXPECT_GT(kinds["accent"], 1u);
  EXPECT_GT(kinds["phrase"], 1u);
  EXPECT_EQ(kinds["question"], 1u);
  const std::string id = clip["id"];

  const std::string curves_of = base + "/curves?parameters=eyebrow,xangle,yangle,eyelid,gazewidth,jawangle";
  const json moving = body_of(c.Get(curves_of, s.auth()));
  EXPECT_GT(spread(moving["curves"]["eyebrow"]).second, 0.2) << "brows rise";
  EXPECT_GT(spread(moving["curves"]["xangle"]).second - spread(moving["curves"]["xangle"]).first, 3.0) << "nods";
  EXPECT_GT(spread(moving["curves"]["yangle"]).second - spread(moving["curves"]["yangle"]).first, 1.0) << "turns";
  EXPECT_LT(spread(moving["curves"]["eyelid"]).first, 0.5) << "blinks";
  EXPECT_GT(spread(moving["curves"]["gazewidth"]).second - spread(moving["curves"]["gazewidth"]).first, 0.1)
      << "the gaze leaves";
  // ARKit takes it: the brows and the head's pitch move.
  const json arkit = body_of(c.Get(base + "/arkit", s.auth()));
  const auto& names = arkit["names"];
  const size_t brow = size_t(std::find(names.begin(), names.end(), "browInnerUp") - names.begin());
  ASSERT_LT(brow, names.size());
  double brow_most = 0, pitch_most = 0;
  for (const json& f : arkit["frames"]) {
    brow_most = std::max(brow_most, f["weights"][brow].get<double>());
    pitch_most = std::max(pitch_most, std::abs(f["pose"][1].get<double>()));
  }
  EXPECT_GT(brow_most, 0.1);
  EXPECT_GT(pitch_most, 2.0 * M_PI / 180);

  // glTF takes it: the head's rotation is animated (the mouth alone would not turn it).
  auto glb_json = [&] {
    const std::string glb = c.Get(base + "/export.glb", s.auth())->body;
    uint32_t length = 0;
    std::memcpy(&length, glb.data() + 12, 4);
    return json::parse(glb.substr(20, length));
  };
  auto head_keys = [](const json& gltf) {  // animations[0].extras.mien tells each channel's keys
    for (const json& ch : gltf["animations"][0]["extras"]["mien"]["channels"])
      if (ch["node"] == "head" && ch["path"] == "rotation") return ch["keys"].get<int>();
    return 0;
  };
  EXPECT_GT(head_keys(glb_json()), 50);

  // Off for the clip: only the mouth moves; the amount and seed stay.
  auto off = c.Patch(base + "/speech/" + id, s.auth(), R"({"behaviour":{"enabled":false}})", "application/json");
  ASSERT_EQ(off->status, 200) << off->body;
  EXPECT_EQ(body_of(off)["behaviour"], (json{{"enabled", false}, {"amount", 1.5}, {"seed", 3}}));
  const json still = body_of(c.Get(curves_of, s.auth()));
  for (const char* name : {"eyebrow", "xangle", "yangle", "gazewidth"})
    EXPECT_EQ(spread(still["curves"][name]), (std::pair{0.0, 0.0})) << name;
  EXPECT_GT(spread(still["curves"]["jawangle"]).second, 5.0) << "the mouth still speaks";
  EXPECT_EQ(head_keys(glb_json()), 2) << "nothing turns the head: two keys hold it";
  // On again for the clip, off for the session: still again; the file keeps both.
  ASSERT_EQ(c.Patch(base + "/speech/" + id, s.auth(), R"({"behaviour":{"enabled":true}})", "application/json")->status,
            200);
  EXPECT_EQ(body_of(c.Get(curves_of, s.auth()))["curves"], moving["curves"]) << "the same motion again";
  ASSERT_EQ(c.Patch(base + "/animation", s.auth(), R"({"behaviour":{"enabled":false}})", "application/json")->status,
            200);
  EXPECT_EQ(spread(body_of(c.Get(curves_of, s.auth()))["curves"]["xangle"]), (std::pair{0.0, 0.0}));
  const json file = body_of(c.Get(base + "/animation", s.auth()));
  EXPECT_EQ(file["behaviour"]["enabled"], false);
  EXPECT_EQ(file["speech"][0]["behaviour"]["enabled"], true);
  EXPECT_EQ(file["speech"][0]["prosody"], clip["prosody"]);

  // Bad settings name their field; an unknown clip is 404.
  auto bad = c.Patch(base + "/speech/" + id, s.auth(), R"({"behaviour":{"amount":5}})", "application/json");
  ASSERT_EQ(bad->status, 422) << bad->body;
  EXPECT_EQ(body_of(bad)["errors"][0]["pointer"], "/behaviour/amount");
  auto unknown = c.Patch(base + "/speech/" + id, s.auth(), R"({"behaviour":{"nods":true}})", "application/json");
  ASSERT_EQ(unknown->status, 422);
  EXPECT_EQ(body_of(unknown)["errors"][0]["pointer"], "/behaviour/nods");
  EXPECT_EQ(c.Patch(base + "/speech/clip-99", s.auth(), R"({"behaviour":{}})", "application/json")->status, 404);
  auto bad_say =
      c.Post(base + "/speech", s.auth(), R"({"text":"Hello.","behaviour":{"seed":"three"}})", "application/json");
  ASSERT_EQ(bad_say->status, 422) << bad_say->body;
  EXPECT_EQ(body_of(bad_say)["errors"][0]["pointer"], "/behaviour/seed");
}

TEST_F(Api, TheStatelessRouteGivesTheBehaviourAsKeyFramesTheSameEachTime) {
  const std::string body = R"({"text":"Would you like a cup of tea?","fps":25})";
  json first;
  for (int call = 0; call < 20; ++call) {  // the twentieth as the first
    auto r = c.Post("/api/v1/speech", body, "application/json");
    ASSERT_EQ(r->status, 200) << r->body;
    const json answer = body_of(r);
    if (call == 0) first = answer;
    ASSERT_EQ(answer["behaviour_keyframes"], first["behaviour_keyframes"]) << "call " << call;
  }
  const json& keys = first["behaviour_keyframes"];
  ASSERT_GT(keys.size(), 25u);
  double nod = 0, brow = 0;
  for (const json& k : keys) {
    nod = std::min(nod, k["parameters"]["xangle"].get<double>());
    brow = std::max(brow, k["parameters"]["eyebrow"].get<double>());
  }
  EXPECT_LT(nod, -1.5) << "the head nods (down is negative)";
  EXPECT_GT(brow, 0.2) << "the brows rise for the question";
  auto off = c.Post("/api/v1/speech", R"({"text":"Would you like a cup of tea?","behaviour":{"enabled":false}})",
                    "application/json");
  ASSERT_EQ(off->status, 200);
  EXPECT_TRUE(body_of(off)["behaviour_keyframes"].empty());
}

}  // namespace
}  // namespace mien
