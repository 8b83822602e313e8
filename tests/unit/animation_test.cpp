#include <gtest/gtest.h>

#include "mien/animation/animation.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using test::model;  // (test_support.hpp)

const char* const kExample = R"({ "format": "mien-animation", "version": 1, "fps": 25,
  "interpolation": "cardinal-hold", "tension": 0.5,
  "tracks": { "eyelid": { "interpolation": "linear" } },
  "keyframes": [ { "frame": 0, "name": "start", "parameters": { "jawangle": 0, "eyelid": 1 },
                   "light": { "position": [2, 2, 5], "color": [1, 1, 1] } },
                 { "frame": 20, "parameters": { "jawangle": 10, "eyelid": 0 } },
                 { "frame": 10, "parameters": { "jawangle": 10 },
                   "light": { "position": [4, 2, 5], "color": [0.5, 0.5, 1] } } ] })";

Animation example() {
  auto animation = parse_animation(kExample, model());
  EXPECT_TRUE(animation.ok()) << (animation.ok() ? "" : animation.error().message);
  return animation.ok() ? *animation : Animation{};
}

int parameter_index(const char* name) {
  return model().find_parameter(name);
}

TEST(AnimationFile, ReadsTheDocumentedFormatAndSortsKeys) {
  const Animation a = example();
  EXPECT_EQ(a.fps, 25);
  EXPECT_EQ(a.interpolation, Interpolation::cardinal_hold);
  EXPECT_EQ(a.tension, 0.5);
  ASSERT_EQ(a.keyframes.size(), 3u);
  EXPECT_EQ(a.keyframes[0].name, "start");
  EXPECT_EQ(a.keyframes[1].frame, 10);
  EXPECT_EQ(a.keyframes[2].frame, 20);
  EXPECT_EQ(a.tracks.at("eyelid").interpolation, Interpolation::linear);
  EXPECT_EQ(a.last_frame(), 20);
}

TEST(AnimationFile, SaveThenLoadGivesTheIdenticalAnimation) {
  const Animation a = example();
  const auto dir = test::temporary_directory("animation");
  ASSERT_TRUE(save_animation(a, dir / "a.json").ok());
  auto back = load_animation(dir / "a.json", model());
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(*back, a);
  EXPECT_EQ(animation_to_json(*back), animation_to_json(a));
}

// Tangents set at keys (version 7) are kept by the file, shape the clip's curve there, and are
// refused where the key does not hold the parameter or the slope is beyond its range per frame.
TEST(AnimationFile, TangentsSetAtKeysRoundTripAndShapeTheCurve) {
  const char* const text = R"({"format":"mien-animation","version":7,"interpolation":"cardinal","keyframes":[
    {"frame":0,"parameters":{"jawangle":0}},
    {"frame":10,"parameters":{"jawangle":10},"tangents":{"jawangle":2}},
    {"frame":20,"parameters":{"jawangle":0}}]})";
  auto a = parse_animation(text, model());
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->keyframes[1].tangents.at("jawangle"), 2);
  auto back = parse_animation(animation_to_json(*a).dump(), model());
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(*back, *a);
  EXPECT_EQ(animation_to_json(*a)["keyframes"][1]["tangents"], (nlohmann::json{{"jawangle", 2.0}}));
  EXPECT_FALSE(animation_to_json(*a)["keyframes"][0].contains("tangents")) << "written only where set";
  const int jaw = parameter_index("jawangle");
  auto clip = AnimationClip::compile(*a, model(), default_parameters(model()), Light{});
  ASSERT_TRUE(clip.ok());
  const double e = 1e-4;
  EXPECT_NEAR((clip->sample(10 + e).parameters[size_t(jaw)] - clip->sample(10).parameters[size_t(jaw)]) / e, 2, 1e-2);
  for (const auto& [tangents, message] : std::vector<std::pair<std::string, std::string>>{
           {R"({"smile":1})", "/keyframes/0/tangents/smile: the key frame does not hold smile"},
           {R"({"jawangle":26})", "/keyframes/0/tangents/jawangle: value 26 is outside its range -25..25"},
           {R"({"nose":1})", "/keyframes/0/tangents/nose: unknown parameter 'nose'"},
           {R"([1])", "/keyframes/0/tangents: must be an object"}}) {
    const std::string bad =
        R"({"format":"mien-animation","version":7,"keyframes":[{"frame":0,"parameters":{"jawangle":5},"tangents":)" +
        tangents + "}]}";
    auto refused = parse_animation(bad, model());
    ASSERT_FALSE(refused.ok()) << tangents;
    EXPECT_NE(refused.error().message.find(message), std::string::npos) << refused.error().message;
  }
}

TEST(AnimationFile, RejectsEachKindOfBadInputWithAPointerAndAReason) {
  struct Case {
    std::string text, message;
  };
  const std::string head = R"({"format":"mien-animation","version":1,)";
  const Case cases[] = {
      {"[1]", "/: must be an object (an animation document"},
      {R"({"format":"mien-animation","version":1,"speed":2})", "/speed: unknown field 'speed'"},
      {R"({"version":1})", "/format: is required (\"mien-animation\")"},
      {R"({"format":"gltf","version":1})", "/format: must be \"mien-animation\""},
      {R"({"format":"mien-animation","version":8})", "/version: unsupported version 8 (this Mien reads versions 1..7)"},
      {head + R"("keyframes":[{"frame":0,"parameters":{"jawangle":5},"tangents":{"jawangle":1}}]})",
       "/keyframes/0/tangents: needs version 7"},
      {R"({"format":"mien-animation","version":4,"behaviour":{"enabled":true}})", "/behaviour: needs version 5"},
      {R"({"format":"mien-animation","version":5,"behaviour":{"amount":2.5}})",
       "/behaviour/amount: value 2.5 is outside its range 0..2"},
      {R"({"format":"mien-animation","version":5,"behaviour":{"nods":1}})", "/behaviour/nods: unknown field 'nods'"},
      {R"({"format":"mien-animation","version":5,"speech":[{"id":"a","text":"","voice":"en-us","start":0,"duration":1,)"
       R"("phonemes":[],"prosody":[{"kind":"wink","start":0,"end":0.1,"strength":0.5}]}]})",
       "/speech/0/prosody/0/kind: must be stress, accent, phrase or question"},
      {R"({"format":"mien-animation","version":5,"speech":[{"id":"a","text":"","voice":"en-us","start":0,"duration":1,)"
       R"("phonemes":[],"prosody":[{"kind":"accent","start":0.5,"end":0.1,"strength":0.5}]}]})",
       "/speech/0/prosody/0/end: is before the event's start 0.5"},
      {R"({"format":"mien-animation","version":5,"speech":[{"id":"a","text":"","voice":"en-us","start":0,"duration":1,)"
       R"("phonemes":[],"prosody":[],"behaviour":{"seed":-3}}]})",
       "/speech/0/behaviour/seed: "},
      {R"({"format":"mien-animation","version":3,"idle":{"enabled":true}})", "/idle: needs version 4"},
      {R"({"format":"mien-animation","version":4,"idle":{"enabled":"yes"}})", "/idle/enabled: must be true or false"},
      {R"({"format":"mien-animation","version":4,"idle":{"seed":-1}})", "/idle/seed: "},
      {R"({"format":"mien-animation","version":4,"idle":{"amount":3}})",
       "/idle/amount: value 3 is outside its range 0..2"},
      {R"({"format":"mien-animation","version":4,"idle":{"blinks":3}})", "/idle/blinks: unknown field 'blinks'"},
      {head + R"("fps":0})", "/fps: value 0 is outside its range 1..120"},
      {head + R"("fps":"fast"})", "/fps: must be a number in 1..120"},
      {head + R"("interpolation":"spline"})",
       "/interpolation: unknown interpolation 'spline' (known: step, linear, bspline, cardinal, cardinal-hold, "
       "monotone)"},
      {head + R"("tension":1.5})", "/tension: value 1.5 is outside its range 0..1"},
      {head + R"("tracks":{"nose":{}}})", "/tracks/nose: unknown parameter 'nose'"},
      {head + R"("tracks":{"smile":{"easing":1}}})", "/tracks/smile/easing: unknown field 'easing'"},
      {head + R"("keyframes":[{"parameters":{}}]})", "/keyframes/0/frame: is required"},
      {head + R"("keyframes":[{"frame":-1}]})", "/keyframes/0/frame: value -1 is outside its range 0..1000000"},
      {head + R"("keyframes":[{"frame":1e308}]})", "/keyframes/0/frame: value 1e+308 is outside its range 0..1000000"},
      {head + R"("fps":30,"fps":25})", "/fps: the member name 'fps' appears twice in one object"},
      {head + R"("keyframes":[{"frame":0},{"frame":1,"parameters":{"smile":0.1,"smile":0.2}}]})",
       "/keyframes/1/parameters/smile: the member name 'smile' appears twice"},
      {head + R"("keyframes":[{"frame":0,"name":")" + std::string(129, 'x') + R"("}]})",
       "/keyframes/0/name: is 129 bytes long, more than the 128 allowed"},
      {std::string(65, '[') + std::string(65, ']'),
       "/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/0/"
       "0/0/0/0/0/0/0/0/0: nests deeper than the 64 levels allowed"},
      {head + R"("keyframes":[{"frame":1e999}]})", "/: malformed JSON: number overflow parsing '1e999'"},
      {head + R"("keyframes":[{"frame":1},{"frame":1}]})",
       "/keyframes/1/frame: duplicate frame 1 (also /keyframes/0/frame)"},
      {head + R"("keyframes":[{"frame":0,"parameters":{"jawangle":40}}]})",
       "/keyframes/0/parameters/jawangle: value 40 is outside its range 0..25"},
      {head + R"("keyframes":[{"frame":0,"parameters":{"nose":1}}]})",
       "/keyframes/0/parameters/nose: unknown parameter 'nose'"},
      {head + R"("keyframes":[{"frame":0,"parameters":{"smile":"big"}}]})",
       "/keyframes/0/parameters/smile: must be a number in -1..1"},
      {head + R"("keyframes":[{"frame":0,"light":{"position":[1,2]}}]})",
       "/keyframes/0/light/position: must be an array of three numbers"},
      {head + R"("keyframes":[{"frame":0,"light":{"position":[1,2,3],"color":[2,0,0]}}]})",
       "/keyframes/0/light/color/0: value 2 is outside its range 0..1"},
      {head + R"("keyframes":[{"frame":0,"tag":1}]})", "/keyframes/0/tag: unknown field 'tag'"},
      {"{\n  \"format\": \"mien-animation\",\n  \"version\": 1,,\n}", "/: malformed JSON at line 3, column 16"},
  };
  for (const Case& c : cases) {
    auto result = parse_animation(c.text, model());
    ASSERT_FALSE(result.ok()) << c.text;
    EXPECT_EQ(result.error().message.substr(0, c.message.size()), c.message) << c.text;
  }
  std::string many = head + R"("keyframes":[)";
  for (size_t i = 0; i <= kMaxKeyFrames; ++i)
    many += (i ? "," : "") + std::string("{\"frame\":") + std::to_string(i) + "}";
  many += "]}";
  EXPECT_EQ(parse_animation(many, model()).error().message, "/keyframes: has 10001 items, more than the 10000 allowed");
  EXPECT_EQ(parse_animation(many, model()).error().code, ErrorCode::invalid_input);
  InputIssues issues;
  (void)parse_animation(head + R"("fps":0,"tension":9})", model(), &issues);
  EXPECT_EQ(issues.size(), 2u);
}

TEST(AnimationClip, SamplesTracksThroughTheirKeysAndHoldsOutside) {
  const Animation a = example();
  const ParameterValues base = test::with(model(), {{"smile", 0.4}});
  auto clip = AnimationClip::compile(a, model(), base, Light{});
  ASSERT_TRUE(clip.ok());
  const int jaw = parameter_index("jawangle"), eyelid = parameter_index("eyelid"), smile = parameter_index("smile");
  // A parameter no key holds keeps its base value.
  EXPECT_EQ(clip->sample(7).parameters[size_t(smile)], 0.4);
  // jawangle: 0 → 10 → 10, cardinal-hold: flat from 10 to 20, never above 10.
  for (double f = 10; f <= 20; f += 0.5) EXPECT_EQ(clip->sample(f).parameters[size_t(jaw)], 10);
  EXPECT_EQ(clip->sample(-5).parameters[size_t(jaw)], 0);
  EXPECT_EQ(clip->sample(99).parameters[size_t(jaw)], 10);
  // eyelid is linear (its track override) over keys at 0 and 20 only.
  EXPECT_DOUBLE_EQ(clip->sample(5).parameters[size_t(eyelid)], 0.75);
  // The light's tracks: keys at 0 and 10; held after the last light key.
  EXPECT_FLOAT_EQ(clip->sample(0).light.position.x, 2);
  EXPECT_FLOAT_EQ(clip->sample(10).light.position.x, 4);
  EXPECT_FLOAT_EQ(clip->sample(15).light.color.r, 0.5f);
}

TEST(AnimationClip, SampledValuesAreClampedToTheParameterRange) {
  // Catmull-Rom overshoots between 25 and 0 keys: the jaw must stay within 0..25.
  Animation a;
  a.interpolation = Interpolation::cardinal;
  a.tension = 0.0;
  a.keyframes = {{0, "", {{"jawangle", 0}}, {}},
                 {5, "", {{"jawangle", 25}}, {}},
                 {6, "", {{"jawangle", 25}}, {}},
                 {30, "", {{"jawangle", 0}}, {}}};
  auto clip = AnimationClip::compile(a, model(), default_parameters(model()), Light{});
  for (double f = 0; f <= 30; f += 0.1) {
    const double v = clip->sample(f).parameters[size_t(parameter_index("jawangle"))];
    EXPECT_GE(v, 0.0);
    EXPECT_LE(v, 25.0);
  }
}

TEST(AnimationClip, CompileChecksTheBase) {
  EXPECT_EQ(AnimationClip::compile(Animation{}, model(), ParameterValues(2), Light{}).error().message,
            "animation: the base parameters have the wrong size");
}

}  // namespace
}  // namespace mien
