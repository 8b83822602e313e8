#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "mien/model/parameters.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using test::model;  // (test_support.hpp)

TEST(Parameters, TheRigHasTheDocumentedParametersWithTheirRangesAndDefaults) {
  struct Expected {
    const char* name;
    double min, max, default_value;
  };
  const Expected expected[] = {
      {"xangle", -30, 30, 0},   {"yangle", -45, 45, 0},   {"zangle", -30, 30, 0}, {"jawangle", 0, 25, 0},
      {"lipwidth", -1, 1, 0},   {"smile", -1, 1, 0},      {"eyebrow", -1, 1, 0},  {"eyelid", 0, 1, 1},
      {"gazeheight", -1, 1, 0}, {"gazewidth", -1, 1, 0},  {"pupil", 0, 1, 0.5},   {"upperlip", 0, 1, 0},
      {"browinner", -1, 1, 0},  {"browsqueeze", 0, 1, 0}, {"lipround", 0, 1, 0},  {"lippress", 0, 1, 0},
      {"liptuck", 0, 1, 0},     {"tongueup", 0, 1, 0},    {"tongueout", 0, 1, 0}};
  for (const Expected& e : expected) {
    const int index = model().find_parameter(e.name);
    ASSERT_GE(index, 0) << e.name;
    const Parameter& p = model().parameters[size_t(index)];
    EXPECT_EQ(p.min, e.min) << e.name;
    EXPECT_EQ(p.max, e.max) << e.name;
    EXPECT_EQ(p.default_value, e.default_value) << e.name;
    EXPECT_FALSE(p.label.empty()) << e.name;
    EXPECT_FALSE(p.group.empty()) << e.name;
    EXPECT_FALSE(p.description.empty()) << e.name;
    EXPECT_TRUE(!p.morphs.empty() || !p.rotations.empty()) << e.name << " drives nothing";
  }
  EXPECT_EQ(model().parameters.size(), std::size(expected));
}

// The messages are what a user reads (the CLI prints them, a 422 carries them): their words
// are the point, and the code says how a caller answers.
TEST(Parameters, ValidationMessagesNameTheParameterTheValueAndTheRange) {
  const Parameter& jaw = model().parameters[size_t(model().find_parameter("jawangle"))];
  EXPECT_TRUE(validate_parameter(jaw, 12).ok());
  for (const double bad : {40.0, -0.5, std::nan(""), std::numeric_limits<double>::infinity()})
    EXPECT_EQ(validate_parameter(jaw, bad).error().code, ErrorCode::invalid_input) << bad;
  EXPECT_EQ(validate_parameter(jaw, 40).error().message, "parameter 'jawangle': value 40 is outside its range 0..25");
  EXPECT_EQ(validate_parameter(jaw, -0.5).error().message,
            "parameter 'jawangle': value -0.5 is outside its range 0..25");
  EXPECT_EQ(validate_parameter(jaw, std::nan("")).error().message,
            "parameter 'jawangle': value NaN is not a finite number (range 0..25)");
  EXPECT_EQ(validate_parameter(jaw, std::numeric_limits<double>::infinity()).error().message,
            "parameter 'jawangle': value Infinity is not a finite number (range 0..25)");
}

TEST(Parameters, ValidateParametersChecksTheCountAndEveryValue) {
  ParameterValues values = default_parameters(model());
  EXPECT_TRUE(validate_parameters(model(), values).ok());
  values[size_t(model().find_parameter("smile"))] = 1.5;
  EXPECT_EQ(validate_parameters(model(), values).error().message,
            "parameter 'smile': value 1.5 is outside its range -1..1");
  EXPECT_EQ(validate_parameters(model(), values).error().code, ErrorCode::invalid_input);
  values.pop_back();
  EXPECT_EQ(validate_parameters(model(), values).error().message,
            "expected " + std::to_string(model().parameters.size()) + " parameter values, got " +
                std::to_string(model().parameters.size() - 1));
}

TEST(Parameters, ApplyNamedValuesRejectsUnknownNamesAndBadValues) {
  auto ok = apply_named_values(model(), default_parameters(model()), {{"jawangle", 12}, {"smile", 0.5}});
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ((*ok)[size_t(model().find_parameter("jawangle"))], 12);
  EXPECT_EQ(apply_named_values(model(), default_parameters(model()), {{"nose", 1}}).error().message,
            "unknown parameter 'nose'");
  EXPECT_EQ(apply_named_values(model(), default_parameters(model()), {{"nose", 1}}).error().code,
            ErrorCode::invalid_input);
  EXPECT_EQ(apply_named_values(model(), default_parameters(model()), {{"eyelid", 2}}).error().code,
            ErrorCode::invalid_input);
  EXPECT_EQ(apply_named_values(model(), default_parameters(model()), {{"eyelid", 2}}).error().message,
            "parameter 'eyelid': value 2 is outside its range 0..1");
}

TEST(Parameters, ClampPullsValuesIntoRangeAndNaNToTheDefault) {
  const Parameter& eyelid = model().parameters[size_t(model().find_parameter("eyelid"))];
  EXPECT_EQ(clamp_parameter(eyelid, 3.0), 1.0);
  EXPECT_EQ(clamp_parameter(eyelid, -1.0), 0.0);
  EXPECT_EQ(clamp_parameter(eyelid, 0.25), 0.25);
  EXPECT_EQ(clamp_parameter(eyelid, std::nan("")), 1.0);
  ParameterValues values(model().parameters.size(), 1000.0);
  clamp_parameters(model(), values);
  EXPECT_TRUE(validate_parameters(model(), values).ok());
}

TEST(Parameters, NamedValuesRoundTrip) {
  const ParameterValues values = test::with(model(), {{"smile", 0.25}});
  const NamedValues named = to_named_values(model(), values);
  ASSERT_EQ(named.size(), values.size());
  EXPECT_EQ(*apply_named_values(model(), {}, named), values);
}

TEST(Parameters, FormatNumberIsShortestRoundTrip) {
  EXPECT_EQ(format_number(0.1), "0.1");
  EXPECT_EQ(format_number(25), "25");
  EXPECT_EQ(format_number(-1e-9), "-1e-09");
}

TEST(MorphDriver, WeightIsPiecewiseLinearAndHeldOutsideItsKeys) {
  MorphDriver driver{0, {{0.0, 0.0}, {0.5, 1.0}, {1.0, 0.0}}};
  EXPECT_DOUBLE_EQ(driver.weight_at(-1.0), 0.0);
  EXPECT_DOUBLE_EQ(driver.weight_at(0.25), 0.5);
  EXPECT_DOUBLE_EQ(driver.weight_at(0.5), 1.0);
  EXPECT_DOUBLE_EQ(driver.weight_at(0.75), 0.5);
  EXPECT_DOUBLE_EQ(driver.weight_at(2.0), 0.0);
}

}  // namespace
}  // namespace mien
