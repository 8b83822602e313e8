// The ARKit mapping (mien/arkit.hpp): the default table, what the expressions become in ARKit's
// terms, the head and eye angles from the rig, refusals of bad tables, Live Link timecodes.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <set>

#include "mien/arkit.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

const FaceModel& model() {
  return *test::default_model();
}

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

TEST(LiveLinkTimecode, IsHoursMinutesSecondsFrameAndMilliseconds) {
  EXPECT_EQ(live_link_timecode(0, 30), "00:00:00:00.000");
  EXPECT_EQ(live_link_timecode(1.5, 30), "00:00:01:15.500");
  EXPECT_EQ(live_link_timecode(3661.04, 25), "01:01:01:01.040");
  EXPECT_EQ(live_link_timecode(0.999, 60), "00:00:00:59.999");
}

}  // namespace
}  // namespace mien
