// The ARKit mapping (mien/io/arkit.hpp): the default table, what the expressions become in ARKit's
// terms, the head and eye angles from the rig, refusals of bad tables, Live Link timecodes.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <set>

#include "mien/io/arkit.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using test::model;  // (test_support.hpp)

size_t shape(std::string_view name) {
  for (size_t i = 0; i < kArkitShapeCount; ++i)
    if (kArkitShapes[i] == name) return i;
  ADD_FAILURE() << name;
  return 0;
}

std::array<double, kArkitShapeCount> weights_of(const char* expression) {
  const auto mapping = ArkitMapping::shared(model());
  std::array<double, kArkitShapeCount> w{};
  mapping->weights(test::default_expressions().find(expression)->values, w);
  return w;
}

TEST(ArkitMapping, TheDefaultTableLoadsAndNamesEachShapeOnce) {
  ASSERT_NE(ArkitMapping::shared(model()), nullptr);
  std::set<std::string_view> names(kArkitShapes.begin(), kArkitShapes.end());
  EXPECT_EQ(names.size(), kArkitShapeCount);
  EXPECT_EQ(kArkitShapes[shape("jawOpen")], "jawOpen");
}

TEST(ArkitMapping, ExpressionsBecomeTheShapesThatMeanTheSame) {
  const auto neutral = weights_of("neutral");
  for (size_t s = 0; s < kArkitShapeCount; ++s) EXPECT_EQ(neutral[s], 0.0) << kArkitShapes[s];
  const auto happy = weights_of("happy");
  EXPECT_GT(happy[shape("mouthSmileLeft")], 0.5);
  EXPECT_EQ(happy[shape("mouthSmileLeft")], happy[shape("mouthSmileRight")]);
  EXPECT_EQ(happy[shape("mouthFrownLeft")], 0.0);
  const auto surprise = weights_of("surprise");
  EXPECT_NEAR(surprise[shape("jawOpen")], 17.0 / 25.0, 1e-9);
  EXPECT_NEAR(surprise[shape("browOuterUpLeft")], 1.0, 1e-9);
  const auto sad = weights_of("sad");
  EXPECT_GT(sad[shape("browInnerUp")], 0.9);
  EXPECT_GT(sad[shape("mouthFrownRight")], 0.5);
  EXPECT_NEAR(sad[shape("eyeBlinkLeft")], 0.45, 1e-9);  // eyelid 0.55
  EXPECT_GT(sad[shape("eyeLookDownLeft")], 0.4);
  const auto angry = weights_of("angry");
  EXPECT_GT(angry[shape("browDownLeft")], 0.9);
  EXPECT_GT(angry[shape("mouthUpperUpLeft")], 0.5);
}

TEST(ArkitMapping, HeadAndEyeAnglesComeFromTheRigInRadians) {
  const auto mapping = ArkitMapping::shared(model());
  const ParameterValues p = test::with(model(), {{"yangle", 30}, {"xangle", 10}, {"zangle", -5}, {"gazewidth", 0.5}});
  std::array<double, kLiveLinkPoseCount> pose{};
  mapping->pose(p, pose);
  const double degree = M_PI / 180;
  EXPECT_NEAR(pose[0], 30 * degree, 1e-12);   // HeadYaw
  EXPECT_NEAR(pose[1], -10 * degree, 1e-12);  // HeadPitch: about x, + looks down
  EXPECT_NEAR(pose[2], -5 * degree, 1e-12);   // HeadRoll
  EXPECT_NEAR(pose[3], 14 * degree, 1e-12);   // LeftEyeYaw: 28° per unit of gazewidth
  EXPECT_NEAR(pose[6], 14 * degree, 1e-12);   // RightEyeYaw
}

TEST(ArkitMapping, ABadTableSaysWhatIsWrong) {
  auto table = [](const char* shapes) {
    return nlohmann::json::parse(std::string(R"({"format": "mien-arkit-mapping", "version": 1, "shapes": )") + shapes +
                                 "}");
  };
  auto unknown = ArkitMapping::parse(table(R"({"jawOpenWide": []})"), model());
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().message.find("'jawOpenWide' is not one of ARKit's 52"), std::string::npos);
  auto parameter = ArkitMapping::parse(table(R"({"jawOpen": [{"parameter": "chin", "keys": [[0, 0]]}]})"), model());
  ASSERT_FALSE(parameter.ok());
  EXPECT_NE(parameter.error().message.find("no parameter 'chin'"), std::string::npos);
  auto order =
      ArkitMapping::parse(table(R"({"jawOpen": [{"parameter": "jawangle", "keys": [[5, 0], [1, 1]]}]})"), model());
  ASSERT_FALSE(order.ok());
  EXPECT_FALSE(ArkitMapping::parse(nlohmann::json::object(), model()).ok());
}

// docs/interchange.md's table is the mapping file's, row for row.
TEST(ArkitMapping, TheDocumentedTableIsTheDataFile) {
  std::ifstream in(test::source_dir() / "docs/interchange.md");
  const std::string doc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto mapping = ArkitMapping::shared(model());
  auto number = [](double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%g", std::abs(v));
    return (v < 0 ? std::string("\u2212") : std::string()) + text;
  };
  for (size_t s = 0; s < kArkitShapeCount; ++s) {
    const auto& drivers = mapping->drivers_of(s);
    const std::string name = "`" + std::string(kArkitShapes[s]) + "`";
    if (drivers.empty()) {
      EXPECT_EQ(doc.find("| " + name + " |"), std::string::npos) << name;
      EXPECT_TRUE(doc.find(name + ",") != std::string::npos || doc.find(name + ".") != std::string::npos)
          << name << " is not listed among the shapes that stay 0";
      continue;
    }
    std::string row = "| " + name + " | ";
    for (size_t d = 0; d < drivers.size(); ++d) {
      row += (d ? "; `" : "`") + model().parameters[drivers[d].parameter].name + "` ";
      for (size_t k = 0; k < drivers[d].keys.size(); ++k)
        row += (k ? ", (" : "(") + number(drivers[d].keys[k].first) + ", " + number(drivers[d].keys[k].second) + ")";
    }
    EXPECT_NE(doc.find(row + " |"), std::string::npos) << row;
  }
}

TEST(LiveLinkTimecode, IsHoursMinutesSecondsFramesAndThousandthsOfAFrame) {
  EXPECT_EQ(live_link_timecode(0, 30), "00:00:00:00.000");
  EXPECT_EQ(live_link_timecode(1.5, 30), "00:00:01:15.000");
  EXPECT_EQ(live_link_timecode(3661.04, 25), "01:01:01:01.000");
  EXPECT_EQ(live_link_timecode(0.05, 30), "00:00:00:01.500");  // half a frame after frame 1
  EXPECT_EQ(live_link_timecode(59.0 / 60, 60), "00:00:00:59.000");
}

// A take written the way recordings differ: lower-case names, `BlendshapeCount`, pairs swapped,
// a column we do not know, only some shapes.
TEST(LiveLinkTake, ColumnsAreReadByNameIgnoringCaseAndOrder) {
  const std::string csv =
      "timecode,BlendshapeCount,jawopen,MOUTHSMILERIGHT,MouthSmileLeft,eyeBlinkRight,EyeBlinkLeft,Confidence,"
      "HeadYaw\r\n"
      "10:20:30:00.000,61,0.5,0.25,0.25,0,0,1,0.1\r\n"
      "10:20:30:01.000,61,0.6,0.30,0.30,1,1,1,0.1\r\n"
      "10:20:30:59.000,61,0.7,0.35,0.35,0,0,1,0.2\r\n";
  InputIssues issues;
  auto take = parse_live_link_csv(csv, issues);
  ASSERT_TRUE(take.ok()) << take.error().message;
  EXPECT_EQ(take->fps, 60.0);  // frame numbers reach 59
  ASSERT_EQ(take->seconds.size(), 3u);
  EXPECT_NEAR(take->seconds[1], 1.0 / 60, 1e-12);
  EXPECT_NEAR(take->seconds[2], 59.0 / 60, 1e-12);
  EXPECT_TRUE(take->has_shape[shape("jawOpen")]);
  EXPECT_FALSE(take->has_shape[shape("browInnerUp")]);
  EXPECT_EQ(take->weights[1][shape("mouthSmileRight")], 0.30);
  EXPECT_EQ(take->ignored_columns, std::vector<std::string>{"Confidence"});
  EXPECT_TRUE(take->has_pose[0]);
  EXPECT_FALSE(take->has_pose[1]);

  // Seconds instead of timecodes: the rate from the rows' spacing; or given.
  auto seconds = parse_live_link_csv("Time,JawOpen\n0,0\n0.04,0.5\n0.08,1\n", issues);
  ASSERT_TRUE(seconds.ok()) << seconds.error().message;
  EXPECT_NEAR(seconds->fps, 25.0, 1e-9);
  auto given = parse_live_link_csv(csv, issues, 30);
  ASSERT_TRUE(given.ok());
  EXPECT_EQ(given->fps, 30.0);
}

TEST(LiveLinkTake, BadTakesSayWhereAndWhy) {
  auto first_issue = [](const std::string& csv) {
    InputIssues issues;
    auto take = parse_live_link_csv(csv, issues);
    EXPECT_FALSE(take.ok()) << csv;
    return issues.empty() ? InputIssue{} : issues.front();
  };
  EXPECT_EQ(first_issue("").message, "a Live Link Face CSV needs its header and at least one row");
  EXPECT_EQ(first_issue("JawOpen\n0.5\n").pointer, "/column/Timecode");
  EXPECT_EQ(first_issue("Timecode,Happiness\n0,1\n").pointer, "/column");
  EXPECT_EQ(first_issue("Timecode,JawOpen,jawopen\n0,1,1\n").pointer, "/column/jawopen");
  EXPECT_EQ(first_issue("Timecode,JawOpen\n0,0.5\n1,\n").pointer, "/line/3/JawOpen");
  EXPECT_EQ(first_issue("Timecode,JawOpen\n0,0.5\n1,0.2,7\n").pointer, "/line/3");
  EXPECT_EQ(first_issue("Timecode,JawOpen\n00:00:61:00.0,0.5\n").pointer, "/line/2/Timecode");
  EXPECT_EQ(first_issue("Timecode,JawOpen\n1,0.5\n0.5,0.2\n").pointer, "/line/3");
  std::string many = "Timecode,JawOpen\n";
  for (size_t i = 0; i <= kMaxTakeRows; ++i) many += std::to_string(i) + ",0\n";
  EXPECT_NE(first_issue(many).message.find("key frames an animation may hold"), std::string::npos);
}

// What ARKit weights Mien's own expressions give, fitted back: the same weights, and the
// parameters that the weights determine.
TEST(LiveLinkTake, FittedKeyFramesGiveTheTakesWeights) {
  const auto mapping = ArkitMapping::shared(model());
  LiveLinkTake take;
  take.fps = 30;
  take.has_shape.fill(true);
  const char* names[] = {"neutral", "happy", "sad", "surprise", "angry", "fear", "tired"};
  for (size_t i = 0; i < std::size(names); ++i) {
    std::array<double, kArkitShapeCount> w{};
    mapping->weights(test::default_expressions().find(names[i])->values, w);
    take.seconds.push_back(double(i) / 30);
    take.weights.push_back(w);
    take.pose.push_back({});
  }
  TakeFit fit;
  auto animation = animation_from_take(model(), *mapping, take, default_parameters(model()), fit);
  ASSERT_TRUE(animation.ok()) << animation.error().message;
  EXPECT_EQ(animation->fps, 30.0);
  ASSERT_EQ(animation->keyframes.size(), std::size(names));
  EXPECT_LT(fit.rms, 1e-6);
  EXPECT_LT(fit.worst, 1e-5) << fit.worst_shape;
  // Each key frame's parameters reproduce the row's weights.
  for (size_t i = 0; i < std::size(names); ++i) {
    ParameterValues values = default_parameters(model());
    for (const auto& [name, value] : animation->keyframes[i].parameters)
      values[size_t(model().find_parameter(name))] = value;
    std::array<double, kArkitShapeCount> w{};
    mapping->weights(values, w);
    for (size_t s = 0; s < kArkitShapeCount; ++s)
      EXPECT_NEAR(w[s], take.weights[i][s], 1e-5) << names[i] << " " << kArkitShapes[s];
    const ParameterValues& truth = test::default_expressions().find(names[i])->values;
    for (const char* p : {"jawangle", "smile", "lipwidth", "eyelid", "upperlip"})
      EXPECT_NEAR(animation->keyframes[i].parameters.at(p), truth[size_t(model().find_parameter(p))], 1e-4)
          << names[i] << " " << p;
  }
  // A turned head comes from the angle columns.
  take.has_pose[0] = true;
  take.pose[1][0] = 20 * M_PI / 180;
  animation = animation_from_take(model(), *mapping, take, default_parameters(model()), fit);
  ASSERT_TRUE(animation.ok());
  EXPECT_NEAR(animation->keyframes[1].parameters.at("yangle"), 20.0, 1e-9);
}

}  // namespace
}  // namespace mien
