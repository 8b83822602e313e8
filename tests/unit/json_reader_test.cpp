#include "mien/base/json_reader.hpp"

#include <gtest/gtest.h>

namespace mien {
namespace {

using nlohmann::json;

InputIssues issues_of(std::string_view text) {
  InputIssues issues;
  EXPECT_FALSE(parse_json(text, issues).has_value()) << text;
  return issues;
}

TEST(ParseJson, AcceptsIJson) {
  InputIssues issues;
  const auto parsed = parse_json(R"({"a": [1, {"b": 2}, {"b": 3}], "c": {"b": 4}})", issues);
  ASSERT_TRUE(parsed.has_value());
  EXPECT_TRUE(issues.empty());
  EXPECT_EQ((*parsed)["a"][2]["b"], 3);
}

TEST(ParseJson, RefusesAMemberNameTwiceAtItsPointer) {
  EXPECT_EQ(issues_of(R"({"jawangle": 1, "jawangle": 2})"),
            (InputIssues{{"/jawangle",
                          "the member name 'jawangle' appears twice in one object (I-JSON, RFC 7493, "
                          "forbids it)"}}));
  // Inside arrays and nested objects, with the pointer's escapes (RFC 6901).
  EXPECT_EQ(issues_of(R"({"k": [0, [1], {"x": 1}, {"a/b": 1, "a/b": 2}]})")[0].pointer, "/k/3/a~1b");
  EXPECT_EQ(issues_of(R"([{"s": {"t": 1}}, {"s": {"t": 1, "t": 2}}])")[0].pointer, "/1/s/t");
  // The same name in two objects is fine.
  InputIssues none;
  EXPECT_TRUE(parse_json(R"([{"t": 1}, {"t": 2}])", none).has_value());
}

TEST(ParseJson, RefusesMalformedTextWithItsPosition) {
  EXPECT_EQ(issues_of("{\n  \"a\": 1,,\n}")[0].message, "malformed JSON at line 2, column 10 (byte 12)");
  EXPECT_EQ(issues_of("")[0].pointer, "");
  EXPECT_EQ(issues_of("[1e999]")[0].message, "malformed JSON: number overflow parsing '1e999'");
  EXPECT_EQ(issues_of("{\"a\": 1} trailing").size(), 1u);
}

TEST(ParseJson, RefusesNestingDeeperThanTheBound) {
  const std::string ok = std::string(kMaxJsonDepth, '[') + std::string(kMaxJsonDepth, ']');
  InputIssues issues;
  EXPECT_TRUE(parse_json(ok, issues).has_value());
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  const InputIssues refused = issues_of(deep);
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_EQ(refused[0].message, "nests deeper than the 64 levels allowed");
}

TEST(JsonReader, ReportsEveryProblemWithItsPointer) {
  const json doc = json::parse(R"({"n": "x", "w": 2.5, "big": 1e300, "s": "abcdef", "v": [1, 2, 9], "extra": 1,
                                    "b": 1, "list": [1, 2, 3]})");
  InputIssues issues;
  const JsonReader r(doc, issues);
  ASSERT_TRUE(r.object(""));
  r.only({"n", "w", "big", "s", "v", "b", "list"});
  EXPECT_FALSE(r["n"].number(0, 1));
  EXPECT_FALSE(r["w"].whole_number(0, 10));
  EXPECT_FALSE(r["big"].number(0, 1e6));
  EXPECT_FALSE(r["s"].string(3));
  EXPECT_FALSE(r["v"].vec3(0, 5));
  EXPECT_FALSE(r["b"].boolean());
  EXPECT_FALSE(r["list"].array("of numbers", 2));
  EXPECT_FALSE(r.required_number("missing", 0, 1));
  EXPECT_FALSE(r.optional_number("absent", 0, 1));  // absent: no issue
  const InputIssues expected = {
      {"/extra", "unknown field 'extra'"},
      {"/n", "must be a number in 0..1"},
      {"/w", "must be a whole number in 0..10"},
      {"/big", "value 1e+300 is outside its range 0..1000000"},
      {"/s", "is 6 bytes long, more than the 3 allowed"},
      {"/v/2", "value 9 is outside its range 0..5"},
      {"/b", "must be true or false"},
      {"/list", "has 3 items, more than the 2 allowed"},
      {"/missing", "is required"},
  };
  EXPECT_EQ(issues, expected);
  EXPECT_EQ(issues_error(issues).message, "/extra: unknown field 'extra' (and 8 more)");
  EXPECT_EQ(issues_error(issues).code, ErrorCode::invalid_input);
}

TEST(JsonReader, ReadsGoodValues) {
  const json doc = json::parse(R"({"n": 0.5, "w": 12.0, "u": 7, "s": "ok", "v": [1, 2, 3], "b": true})");
  InputIssues issues;
  const JsonReader r(doc, issues, "/body");
  EXPECT_EQ(r["n"].number(0, 1), 0.5);
  EXPECT_EQ(r["w"].whole_number(0, 20), 12);  // a whole number written with a fraction
  EXPECT_EQ(r["u"].whole_number(0, 20), 7);
  EXPECT_FALSE(r["u"].whole_number(16, 20));  // below the minimum
  issues.clear();
  EXPECT_EQ(r["s"].string(2), "ok");
  EXPECT_EQ(r["v"].vec3(0, 3), glm::vec3(1, 2, 3));
  EXPECT_EQ(r["b"].boolean(), true);
  EXPECT_EQ(r["n"].pointer(), "/body/n");
  EXPECT_TRUE(issues.empty());
  EXPECT_EQ(json_pointer_token("a~b/c"), "a~0b~1c");
}

}  // namespace
}  // namespace mien
