// Idle life over HTTP (docs/animation.md, "Idle life"): set by PATCH /animation, kept in the
// file, and applied wherever the session's animation is sampled.
#include <algorithm>
#include <cmath>
#include <utility>

#include "api/api_support.hpp"
#include "mien/animation/animation.hpp"

namespace mien {
namespace {

// Idle life is part of the animation: set by PATCH, kept in the file, and applied wherever the
// animation is sampled (docs/animation.md, "Idle life").
TEST_F(Api, IdleLifeIsSetByPatchAndAppliedWhereverTheAnimationIsSampled) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  auto on = c.Patch(base + "/animation", s.auth(), R"({"idle":{"enabled":true,"seed":7}})", "application/json");
  ASSERT_EQ(on->status, 200) << on->body;
  EXPECT_EQ(body_of(on)["idle"], (json{{"enabled", true}, {"seed", 7}, {"amount", 1.0}}));
  // A partial change keeps the rest; a bad one names its field and changes nothing.
  auto half = c.Patch(base + "/animation", s.auth(), R"({"idle":{"amount":0.5}})", "application/json");
  ASSERT_EQ(half->status, 200) << half->body;
  EXPECT_EQ(body_of(half)["idle"]["seed"], 7);
  auto bad = c.Patch(base + "/animation", s.auth(), R"({"idle":{"amount":5}})", "application/json");
  ASSERT_EQ(bad->status, 422);
  EXPECT_EQ(body_of(bad)["errors"][0]["pointer"], "/idle/amount");
  ASSERT_EQ(c.Patch(base + "/animation", s.auth(), R"({"idle":{"amount":1}})", "application/json")->status, 200);

  // Ten seconds of nothing but idle life: the curves show blinks, glances and the head's drift.
  const json curves = body_of(c.Get(base + "/curves?parameters=eyelid,gazewidth,yangle,jawangle", s.auth()));
  ASSERT_EQ(curves["frames"].size(), 251u) << "idle life alone runs ten seconds at 25 fps";
  auto spread = [&](const char* name) {
    double low = INFINITY, high = -INFINITY;
    for (const json& v : curves["curves"][name]) {
      low = std::min(low, v.get<double>());
      high = std::max(high, v.get<double>());
    }
    return std::pair{low, high};
  };
  EXPECT_LT(spread("eyelid").first, 0.5) << "a blink";
  EXPECT_GT(spread("gazewidth").second - spread("gazewidth").first, 0.01);
  EXPECT_GT(spread("yangle").second - spread("yangle").first, 0.1);
  EXPECT_EQ(spread("jawangle"), (std::pair{0.0, 0.0})) << "the mouth is not idle's";
  // parameters?frame= gives the same values, and frames and meshes follow them.
  size_t blink = 0;
  for (size_t f = 0; f < curves["frames"].size(); ++f)
    if (curves["curves"]["eyelid"][f].get<double>() < curves["curves"]["eyelid"][blink].get<double>()) blink = f;
  const json at = body_of(c.Get(base + "/parameters?frame=" + std::to_string(blink), s.auth()));
  EXPECT_DOUBLE_EQ(at["parameters"]["eyelid"].get<double>(), curves["curves"]["eyelid"][blink].get<double>());
  EXPECT_FALSE(c.Get(base + "/mesh?format=f32&frame=" + std::to_string(blink), s.auth())->body ==
               c.Get(base + "/mesh?format=f32&frame=0", s.auth())->body);
  EXPECT_FALSE(c.Get(base + "/frame.png?width=64&height=64&frame=" + std::to_string(blink), s.auth())->body ==
               c.Get(base + "/frame.png?width=64&height=64&frame=0", s.auth())->body);
  // An export without a range renders those ten seconds.
  auto started = c.Post(base + "/exports", s.auth(), R"({"format":"gif","width":32,"height":32})", "application/json");
  ASSERT_EQ(started->status, 202) << started->body;
  EXPECT_EQ(body_of(started)["frames_total"], 251);
  // A keyed eyelid wins: with keys on it, no blink.
  ASSERT_EQ(
      c.Post(base + "/keyframes", s.auth(), R"({"frame":0,"parameters":{"eyelid":0.9}})", "application/json")->status,
      201);
  const json keyed = body_of(c.Get(base + "/curves?parameters=eyelid&from=0&to=250", s.auth()));
  for (const json& v : keyed["curves"]["eyelid"]) EXPECT_DOUBLE_EQ(v.get<double>(), 0.9);
  // The file keeps it.
  const json file = body_of(c.Get(base + "/animation", s.auth()));
  EXPECT_EQ(file["version"], kAnimationFormatVersion);
  EXPECT_EQ(file["idle"]["enabled"], true);
}

}  // namespace
}  // namespace mien
