// A session's parameters, expressions and scene.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <atomic>
#include <csignal>
#include <fstream>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include "api/api_support.hpp"
#include "mien/media/image.hpp"
#include "mien/model/deform.hpp"
#include "mien/model/parameters.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using nlohmann::json;

TEST_F(Api, ParametersPatchMergesPutReplacesAndBadInputChangesNothing) {
  const Created s = create(c);
  const std::string path = "/api/v1/sessions/" + s.id + "/parameters";
  auto patched = c.Patch(path, s.auth(), R"({"jawangle": 12})", "application/json");
  ASSERT_EQ(patched->status, 200);
  EXPECT_EQ(body_of(patched)["revision"], 2);
  EXPECT_EQ(patched->get_header_value("ETag"), "\"r2\"");
  c.Patch(path, s.auth(), R"({"smile": 0.5})", "application/json");
  json now = body_of(c.Get(path, s.auth()));
  EXPECT_EQ(now["parameters"]["jawangle"], 12);
  EXPECT_EQ(now["parameters"]["smile"], 0.5);
  auto put = c.Put(path, s.auth(), R"({"smile": 0.25})", "application/json");
  EXPECT_EQ(body_of(put)["parameters"]["jawangle"], 0);
  // Bad input: 422 with pointers, 400 for malformed JSON, and the state stays.
  auto bad = c.Patch(path, s.auth(), R"({"jawangle": 40, "nose": 1, "eyelid": "shut"})", "application/json");
  EXPECT_EQ(bad->status, 422);
  const json problem = body_of(bad);
  EXPECT_EQ(problem["errors"].size(), 3u);
  EXPECT_EQ(problem["errors"][0]["pointer"], "/eyelid");
  EXPECT_EQ(c.Patch(path, s.auth(), R"({"jawangle": )", "application/json")->status, 400);
  EXPECT_EQ(c.Patch(path, s.auth(), R"([1,2])", "application/json")->status, 422);
  EXPECT_EQ(c.Patch(path, s.auth(), std::string(2 << 20, ' '), "application/json")->status, 413);
  now = body_of(c.Get(path, s.auth()));
  EXPECT_EQ(now["revision"], 4);
  EXPECT_EQ(now["parameters"]["smile"], 0.25);
}

TEST_F(Api, ExpressionsByNameAndBlend) {
  const Created s = create(c);
  const std::string path = "/api/v1/sessions/" + s.id + "/expression";
  auto happy = c.Post(path, s.auth(), R"({"name":"happy"})", "application/json");
  ASSERT_EQ(happy->status, 200);
  EXPECT_EQ(body_of(happy)["parameters"]["smile"], 1.0);
  auto blend = c.Post(path, s.auth(), R"({"blend":{"fear":0.5,"sad":0.5}})", "application/json");
  ASSERT_EQ(blend->status, 200);
  auto bad = c.Post(path, s.auth(), R"({"blend":{"bored":0.5,"sad":2}})", "application/json");
  EXPECT_EQ(bad->status, 422);
  EXPECT_EQ(body_of(bad)["errors"].size(), 2u);
  EXPECT_EQ(c.Post(path, s.auth(), R"({"name":"happy","blend":{}})", "application/json")->status, 422);
}

TEST_F(Api, CustomExpressionsUndoAndRedo) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  c.Patch(base + "/parameters", s.auth(), R"({"smile": 0.7, "eyebrow": 0.4})", "application/json");
  auto saved = c.Put(base + "/expressions/smug", s.auth(), "", "application/json");
  ASSERT_EQ(saved->status, 201);  // new
  EXPECT_EQ(saved->get_header_value("Location"), base + "/expressions/smug");
  auto replaced = c.Put(base + "/expressions/smug", s.auth(), "", "application/json");
  EXPECT_EQ(replaced->status, 200);  // replaced
  EXPECT_EQ(replaced->get_header_value("Location"), "");
  EXPECT_EQ(body_of(c.Get(base + "/expressions/smug", s.auth()))["parameters"]["smile"], 0.7);
  EXPECT_EQ(c.Put(base + "/expressions/happy", s.auth(), "", "application/json")->status, 422);  // a preset
  EXPECT_EQ(c.Put(base + "/expressions/no%20spaces", s.auth(), "", "application/json")->status, 422);
  c.Put(base + "/parameters", s.auth(), R"({})", "application/json");
  ASSERT_EQ(c.Post(base + "/expression", s.auth(), R"({"name": "smug"})", "application/json")->status, 200);
  EXPECT_EQ(body_of(c.Get(base + "/parameters", s.auth()))["parameters"]["eyebrow"], 0.4);
  EXPECT_TRUE(body_of(c.Get(base, s.auth()))["expressions"].contains("smug"));
  // Undo walks back one change at a time; redo forward again.
  c.Patch(base + "/parameters", s.auth(), R"({"jawangle": 3})", "application/json");
  c.Patch(base + "/parameters", s.auth(), R"({"jawangle": 6})", "application/json");
  auto undone = c.Post(base + "/undo", s.auth(), "", "application/json");
  ASSERT_EQ(undone->status, 200);
  EXPECT_EQ(body_of(undone)["parameters"]["jawangle"], 3);
  c.Post(base + "/undo", s.auth(), "", "application/json");
  EXPECT_EQ(body_of(c.Get(base + "/parameters", s.auth()))["parameters"]["jawangle"], 0);
  auto redone = c.Post(base + "/redo", s.auth(), "", "application/json");
  EXPECT_EQ(body_of(redone)["parameters"]["jawangle"], 3);
  c.Post(base + "/redo", s.auth(), "", "application/json");
  EXPECT_EQ(c.Post(base + "/redo", s.auth(), "", "application/json")->status, 409);
  EXPECT_EQ(c.Delete(base + "/expressions/smug", s.auth())->status, 200);
  EXPECT_EQ(c.Get(base + "/expressions/smug", s.auth())->status, 404);
  // At least 100 steps of history.
  for (int i = 0; i < 120; ++i)
    c.Patch(base + "/parameters", s.auth(), json{{"xangle", i * 0.1}}.dump(), "application/json");
  for (int i = 0; i < 100; ++i) ASSERT_EQ(c.Post(base + "/undo", s.auth(), "", "application/json")->status, 200) << i;
  EXPECT_NEAR(body_of(c.Get(base + "/parameters", s.auth()))["parameters"]["xangle"].get<double>(), 1.9, 1e-9);
}

}  // namespace
}  // namespace mien
