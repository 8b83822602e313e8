#include <fstream>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "mien/model/deform.hpp"
#include "mien/model/expressions.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using test::model;  // (test_support.hpp)
const ExpressionLibrary& library() {
  return test::default_expressions();
}

TEST(Expressions, ThePresetsExistAndUseTheParametersThePaperListsForThem) {
  // Parke-style presets as the paper defines them (§5): each names at least these parameters.
  const std::map<std::string, std::vector<std::string>> paper = {
      {"fear", {"yangle", "jawangle", "eyebrow", "eyelid"}},
      {"sad", {"jawangle", "eyebrow", "eyelid"}},
      {"tired", {"yangle", "eyelid", "zangle"}},
      {"surprise", {"jawangle", "eyebrow", "eyelid"}},
      {"angry", {"jawangle", "eyebrow", "eyelid"}},
      {"happy", {"jawangle", "eyelid", "lipwidth", "smile"}}};
  std::ifstream in(test::data_dir() / "expressions.json");
  const nlohmann::json file = nlohmann::json::parse(in);
  std::map<std::string, nlohmann::json> by_name;
  for (const auto& e : file["expressions"]) by_name[e["name"]] = e["parameters"];
  ASSERT_NE(library().find("neutral"), nullptr);
  for (const auto& [name, parameters] : paper) {
    ASSERT_NE(library().find(name), nullptr) << name;
    for (const std::string& p : parameters) EXPECT_TRUE(by_name[name].contains(p)) << name << " does not set " << p;
    EXPECT_NE(library().find(name)->values, library().neutral().values) << name << " equals neutral";
  }
}

TEST(Expressions, NeutralIsTheModelDefault) {
  EXPECT_EQ(library().neutral().values, default_parameters(model()));
}

TEST(Expressions, BlendFollowsTheParameterSpaceFormula) {
  auto blended = blend_expressions(model(), library(), {{"fear", 0.5}, {"sad", 0.5}});
  ASSERT_TRUE(blended.ok());
  const auto& n = library().neutral().values;
  const auto& f = library().find("fear")->values;
  const auto& s = library().find("sad")->values;
  for (size_t i = 0; i < n.size(); ++i) {
    const double expected = clamp_parameter(model().parameters[i], n[i] + 0.5 * (f[i] - n[i]) + 0.5 * (s[i] - n[i]));
    EXPECT_NEAR((*blended)[i], expected, 1e-12) << model().parameters[i].name;
  }
  EXPECT_EQ(*blend_expressions(model(), library(), {{"happy", 1.0}}), library().find("happy")->values);
  EXPECT_EQ(*blend_expressions(model(), library(), {{"happy", 0.0}}), n);
}

TEST(Expressions, BlendedMorphVerticesAreTheWeightedSumOfDeltaShapes) {
  // Two parameter sets that use only morph parameters with linear drivers over these values
  // (eyelid and pupil follow in-between shapes, so their blends take that path instead).
  const ParameterValues neutral = library().neutral().values;
  const ParameterValues a = test::with(model(), {{"smile", 0.8}, {"eyebrow", 0.5}, {"upperlip", 0.4}});
  const ParameterValues b = test::with(model(), {{"smile", 0.3}, {"browinner", 0.6}, {"lipwidth", 0.5}});
  const double wa = 0.35, wb = 0.6;
  auto blended = blend_parameters(model(), neutral, {{&a, wa}, {&b, wb}});
  ASSERT_TRUE(blended.ok());
  const auto v0 = *deform(model(), neutral), va = *deform(model(), a), vb = *deform(model(), b);
  const auto v = *deform(model(), *blended);
  for (size_t i = 0; i < v.positions.size(); ++i) {
    const glm::vec3 expected = v0.positions[i] + float(wa) * (va.positions[i] - v0.positions[i]) +
                               float(wb) * (vb.positions[i] - v0.positions[i]);
    ASSERT_LT(glm::distance(v.positions[i], expected), 1e-4f) << "vertex " << i;
  }
}

TEST(Expressions, BlendRejectsUnknownNamesAndWeightsOutsideZeroToOne) {
  EXPECT_EQ(blend_expressions(model(), library(), {{"bored", 0.5}}).error().message, "unknown expression 'bored'");
  for (const auto& [name, weight] :
       std::vector<std::pair<std::string, double>>{{"bored", 0.5}, {"sad", 1.5}, {"sad", -0.1}})
    EXPECT_EQ(blend_expressions(model(), library(), {{name, weight}}).error().code, ErrorCode::invalid_input)
        << name << " " << weight;
  EXPECT_EQ(blend_expressions(model(), library(), {{"sad", 1.5}}).error().message,
            "expression 'sad': weight 1.5 is outside its range 0..1");
  EXPECT_EQ(blend_expressions(model(), library(), {{"sad", -0.1}}).error().message,
            "expression 'sad': weight -0.1 is outside its range 0..1");
  const ParameterValues wrong(3, 0.0);
  EXPECT_EQ(blend_parameters(model(), library().neutral().values, {{&wrong, 0.5}}).error().message,
            "blend: an expression has the wrong size");
}

TEST(Expressions, BlendsAreClampedIntoRange) {
  auto blended = blend_expressions(model(), library(), {{"surprise", 1.0}, {"fear", 1.0}});
  ASSERT_TRUE(blended.ok());
  EXPECT_TRUE(validate_parameters(model(), *blended).ok());
}

TEST(Expressions, LoadingRejectsBadFiles) {
  const auto dir = test::temporary_directory("expressions");
  auto write = [&](const std::string& text) {
    std::ofstream(dir / "e.json") << text;
    return ExpressionLibrary::load(dir / "e.json", model());
  };
  EXPECT_EQ(ExpressionLibrary::load(dir / "missing.json", model()).error().message,
            "expressions " + (dir / "missing.json").string() + ": cannot open the file");
  EXPECT_NE(write("{").error().message.find("parse error"), std::string::npos);
  EXPECT_EQ(write(R"({"format":"x","version":1})").error().message,
            "expressions " + (dir / "e.json").string() + ": not a version 1 'mien-expressions' file");
  EXPECT_EQ(
      write(R"({"format":"mien-expressions","version":1,"expressions":[{"name":"neutral","parameters":{"nose":1}}]})")
          .error()
          .message,
      "expressions " + (dir / "e.json").string() + ": 'neutral': unknown parameter 'nose'");
  EXPECT_EQ(write(R"({"format":"mien-expressions","version":1,"expressions":[{"name":"happy","parameters":{}}]})")
                .error()
                .message,
            "expressions " + (dir / "e.json").string() + ": the first entry must be 'neutral'");
}

}  // namespace
}  // namespace mien
