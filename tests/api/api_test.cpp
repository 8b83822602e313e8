// The real `mien serve` on a free loopback port, spoken to over HTTP.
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
#include "mien/deform.hpp"
#include "mien/image.hpp"
#include "mien/parameters.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using nlohmann::json;

TEST_F(Api, HealthModelAndExpressions) {
  auto health = c.Get("/api/v1/health");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  EXPECT_EQ(body_of(health)["status"], "ok");
  const json model = body_of(c.Get("/api/v1/model"));
  EXPECT_EQ(model["parameters"].size(), test::default_model()->parameters.size());
  EXPECT_EQ(body_of(c.Get("/api/v1/expressions"))["expressions"].size(), 7u);
}

TEST_F(Api, SessionsNeedTheirToken) {
  const Created s = create(c);
  EXPECT_EQ(s.id.size(), 32u);  // 128 random bits, hex
  EXPECT_GE(s.token.size(), 43u);
  EXPECT_EQ(c.Get("/api/v1/sessions/" + s.id, s.auth())->status, 200);
  auto missing = c.Get("/api/v1/sessions/" + s.id);
  EXPECT_EQ(missing->status, 401);
  EXPECT_EQ(missing->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_EQ(c.Get("/api/v1/sessions/" + s.id, {{"Authorization", "Bearer nope"}})->status, 403);
  EXPECT_EQ(c.Get("/api/v1/sessions/0123456789abcdef0123456789abcdef", s.auth())->status, 404);
  EXPECT_EQ(c.Delete("/api/v1/sessions/" + s.id, s.auth())->status, 204);
  EXPECT_EQ(c.Get("/api/v1/sessions/" + s.id, s.auth())->status, 404);
}

TEST_F(Api, CreatingWithStateAndLocation) {
  auto r = c.Post("/api/v1/sessions", R"({"parameters":{"smile":0.5},"scene":{"mode":"flat"}})", "application/json");
  ASSERT_EQ(r->status, 201);
  const json j = body_of(r);
  EXPECT_EQ(r->get_header_value("Location"), "/api/v1/sessions/" + j["id"].get<std::string>());
  EXPECT_EQ(j["parameters"]["smile"], 0.5);
  EXPECT_EQ(j["scene"]["mode"], "flat");
  EXPECT_EQ(j["revision"], 1);
  auto bad = c.Post("/api/v1/sessions", R"({"parameters":{"smile":3},"colour":1})", "application/json");
  EXPECT_EQ(bad->status, 422);
  EXPECT_EQ(body_of(bad)["errors"].size(), 2u);
}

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

TEST_F(Api, IfMatchWithAStaleRevisionIs412) {
  const Created s = create(c);
  const std::string path = "/api/v1/sessions/" + s.id + "/parameters";
  httplib::Headers h = s.auth();
  h.emplace("If-Match", "\"r1\"");
  EXPECT_EQ(c.Patch(path, h, R"({"smile": 0.1})", "application/json")->status, 200);
  auto stale = c.Patch(path, h, R"({"smile": 0.2})", "application/json");
  EXPECT_EQ(stale->status, 412);
  EXPECT_EQ(stale->get_header_value("ETag"), "\"r2\"");
  EXPECT_EQ(body_of(c.Get(path, s.auth()))["parameters"]["smile"], 0.1);
  // RFC 9110 §13.1.1: any value that names no current ETag is 412, in this API's form or not;
  // a list matches when one of its tags does; weak tags never match (strong comparison).
  for (const char* tag : {"\"r1\"", "garbage", "\"x\"", "W/\"r2\"", "\"r99999999999999999999\""}) {
    httplib::Headers bad = s.auth();
    bad.emplace("If-Match", tag);
    EXPECT_EQ(c.Patch(path, bad, R"({"smile": 0.3})", "application/json")->status, 412) << tag;
    EXPECT_EQ(c.Post("/api/v1/sessions/" + s.id + "/undo", bad, "", "application/json")->status, 412) << tag;
  }
  EXPECT_EQ(body_of(c.Get(path, s.auth()))["parameters"]["smile"], 0.1);
  httplib::Headers listed = s.auth();
  listed.emplace("If-Match", "\"r1\", \"r2\"");
  EXPECT_EQ(c.Patch(path, listed, R"({"smile": 0.4})", "application/json")->status, 200);
  httplib::Headers any = s.auth();
  any.emplace("If-Match", "*");
  EXPECT_EQ(c.Patch(path, any, R"({"smile": 0.5})", "application/json")->status, 200);
}

TEST_F(Api, EightConcurrentEditorsLoseNoUpdate) {
  const Created s = create(c);
  const std::string path = "/api/v1/sessions/" + s.id + "/parameters";
  constexpr int kClients = 8, kEdits = 10;
  std::vector<std::thread> clients;
  std::atomic<int> failures = 0;
  for (int k = 0; k < kClients; ++k)
    clients.emplace_back([&] {
      Client mine = server->client();
      for (int e = 0; e < kEdits;) {
        auto current = mine.Get(path, s.auth());
        if (!current || current->status != 200) {
          ++failures;
          return;
        }
        const json j = json::parse(current->body);
        httplib::Headers h = s.auth();
        h.emplace("If-Match", current->get_header_value("ETag"));
        const double x = j["parameters"]["xangle"].get<double>() + 0.25;
        auto r = mine.Patch(path, h, json{{"xangle", x}}.dump(), "application/json");
        if (!r) {
          ++failures;
          return;
        }
        if (r->status == 200)
          ++e;
        else if (r->status != 412) {
          ++failures;
          return;
        }
      }
    });
  for (auto& t : clients) t.join();
  EXPECT_EQ(failures, 0);
  const json final_state = body_of(c.Get(path, s.auth()));
  EXPECT_DOUBLE_EQ(final_state["parameters"]["xangle"].get<double>(), 0.25 * kClients * kEdits);
  EXPECT_EQ(final_state["revision"], 1 + kClients * kEdits);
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

TEST_F(Api, SceneAndFrames) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  auto scene =
      c.Patch(base + "/scene", s.auth(), R"({"mode":"textured","light":{"color":[1,0.5,0.5]}})", "application/json");
  ASSERT_EQ(scene->status, 200) << scene->body;
  EXPECT_EQ(body_of(scene)["scene"]["mode"], "textured");
  EXPECT_EQ(c.Patch(base + "/scene", s.auth(), R"({"mode":"shaded"})", "application/json")->status, 422);
  // The camera orbits the head: a profile is another picture; out of range is named.
  const std::string front = c.Get(base + "/frame.png?width=64&height=64", s.auth())->body;
  auto side = c.Patch(base + "/scene", s.auth(), R"({"camera":{"azimuth":90}})", "application/json");
  ASSERT_EQ(side->status, 200) << side->body;
  EXPECT_EQ(body_of(side)["scene"]["camera"], (json{{"azimuth", 90.0}, {"elevation", 0.0}}));
  EXPECT_FALSE(c.Get(base + "/frame.png?width=64&height=64", s.auth())->body == front);
  auto below = c.Patch(base + "/scene", s.auth(), R"({"camera":{"elevation":-85}})", "application/json");
  ASSERT_EQ(below->status, 422);
  EXPECT_EQ(body_of(below)["errors"][0]["pointer"], "/camera/elevation") << below->body;
  EXPECT_EQ(c.Patch(base + "/scene", s.auth(), R"({"camera":{"azimuth":0}})", "application/json")->status, 200);
  for (const char* ext : {"png", "bmp", "jpg", "webp"}) {
    auto frame = c.Get(base + "/frame." + ext + "?width=96&height=64", s.auth());
    ASSERT_EQ(frame->status, 200) << ext;
    auto image = decode_image(
        std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(frame->body.data()), frame->body.size()));
    ASSERT_TRUE(image.ok()) << ext;
    EXPECT_EQ(image->width, 96);
    EXPECT_EQ(image->height, 64);
  }
  auto first = c.Get(base + "/frame.png?width=64&height=64", s.auth());
  httplib::Headers h = s.auth();
  h.emplace("If-None-Match", first->get_header_value("ETag"));
  EXPECT_EQ(c.Get(base + "/frame.png?width=64&height=64", h)->status, 304);
  c.Patch(base + "/parameters", s.auth(), R"({"smile":1})", "application/json");
  EXPECT_EQ(c.Get(base + "/frame.png?width=64&height=64", h)->status, 200);
  auto bad = c.Get(base + "/frame.png?width=5&mode=shaded", s.auth());
  EXPECT_EQ(bad->status, 422);
  EXPECT_EQ(body_of(bad)["errors"].size(), 2u);
  EXPECT_EQ(c.Get(base + "/frame.jpg?background=transparent", s.auth())->status, 422);
}

TEST_F(Api, EveryDocumentedOperationExists) {
  const Created s = create(c);
  const json doc = body_of(c.Get("/api/v1/openapi.json"));
  EXPECT_EQ(doc["openapi"], "3.1.0");
  size_t operations = 0;
  for (const auto& [path, methods] : doc["paths"].items()) {
    std::string concrete = path;
    if (const auto at = concrete.find("{id}"); at != std::string::npos) concrete.replace(at, 4, s.id);
    for (const auto& [method, op] : methods.items()) {
      ++operations;
      if (method == "delete") continue;                                            // checked in SessionsNeedTheirToken
      if (path.size() > 7 && path.substr(path.size() - 7) == "/events") continue;  // a stream: EventsReach…
      auto call = [&]() {
        if (method == "get") return c.Get(concrete, s.auth());
        if (method == "post") return c.Post(concrete, s.auth(), "{}", "application/json");
        if (method == "put") return c.Put(concrete, s.auth(), "{}", "application/json");
        return c.Patch(concrete, s.auth(), "{}", "application/json");
      };
      auto r = call();
      ASSERT_TRUE(r) << method << " " << path;
      EXPECT_NE(r->status, 405) << method << " " << path;
      if (r->status == 404) {
        EXPECT_EQ(body_of(r)["detail"].get<std::string>().rfind("no route", 0), std::string::npos) << path;
      }
    }
  }
  EXPECT_GE(operations, 15u);
  EXPECT_EQ(c.Get("/api/v1/nothing")->status, 404);
  EXPECT_EQ(c.Delete("/api/v1/health")->status, 405);
}

// `mien backup` while the server writes; the copy, put in place of the database, is the
// state at the moment of the backup.
TEST_F(Api, AnOnlineBackupRestoresTheStateItWasTakenAt) {
  const Created s = create(c);
  const std::string path = "/api/v1/sessions/" + s.id + "/parameters";
  ASSERT_EQ(c.Patch(path, s.auth(), R"({"smile": 0.6})", "application/json")->status, 200);
  // Writers keep going during the backup.
  std::atomic<bool> writing{true};
  std::thread writer([&] {
    Client w = server->client();
    for (int i = 0; writing; ++i) w.Post("/api/v1/sessions", "", "application/json");
  });
  const std::filesystem::path copy = dir / "backup.sqlite3";
  const std::string command = std::string(MIEN_TEST_CLI) + " backup --data " + (dir / "data").string() + " --out " +
                              copy.string() + " 2>" + (dir / "backup.log").string();
  const int status = std::system(command.c_str());
  writing = false;
  writer.join();
  ASSERT_EQ(status, 0) << command;
  ASSERT_EQ(c.Patch(path, s.auth(), R"({"smile": -0.4})", "application/json")->status, 200);  // after it
  server->stop(SIGTERM);
  // Restore: the copy as the database of a new data directory.
  std::filesystem::create_directories(dir / "restored");
  std::filesystem::copy_file(copy, dir / "restored" / "mien.sqlite3");
  server = std::make_unique<Server>(dir / "restored");
  reconnect();
  const json restored = body_of(client_->Get(path, s.auth()));
  EXPECT_DOUBLE_EQ(restored["parameters"]["smile"].get<double>(), 0.6);
  // Bad input: a message and a non-zero exit, nothing written.
  EXPECT_EQ(WEXITSTATUS(std::system((std::string(MIEN_TEST_CLI) + " backup --data " + (dir / "none").string() +
                                     " --out " + (dir / "x.sqlite3").string() + " 2>/dev/null")
                                        .c_str())),
            1);
  EXPECT_EQ(WEXITSTATUS(std::system((std::string(MIEN_TEST_CLI) + " backup --data " + (dir / "data").string() +
                                     " --out " + (dir / "no" / "such" / "x.sqlite3").string() + " 2>/dev/null")
                                        .c_str())),
            2);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.sqlite3"));
}

TEST_F(Api, SessionsSurviveARestartAndKillNine) {
  const Created s = create(c);
  const std::string path = "/api/v1/sessions/" + s.id + "/parameters";
  ASSERT_EQ(c.Patch(path, s.auth(), R"({"jawangle": 7})", "application/json")->status, 200);
  server->stop(SIGTERM);
  server = std::make_unique<Server>(dir / "data");
  reconnect();
  Client& c = *client_;
  json now = body_of(c.Get(path, s.auth()));
  EXPECT_EQ(now["parameters"]["jawangle"], 7);
  // kill -9 right after acknowledged edits: every one of them is there after the restart.
  for (int i = 1; i <= 5; ++i)
    ASSERT_EQ(c.Patch(path, s.auth(), json{{"smile", i * 0.1}}.dump(), "application/json")->status, 200);
  server->stop(SIGKILL);
  server = std::make_unique<Server>(dir / "data");
  reconnect();
  Client& c2 = *client_;
  now = body_of(c2.Get(path, s.auth()));
  EXPECT_DOUBLE_EQ(now["parameters"]["smile"].get<double>(), 0.5);
  EXPECT_EQ(now["revision"], 7);
}

// Undo and redo are stored with the session: a restart, even kill -9, keeps both.
TEST_F(Api, UndoAndRedoSurviveKillNine) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  for (int i = 1; i <= 4; ++i)
    ASSERT_EQ(c.Patch(base + "/parameters", s.auth(), json{{"jawangle", i}}.dump(), "application/json")->status, 200);
  ASSERT_EQ(c.Post(base + "/undo", s.auth(), "", "application/json")->status, 200);  // jawangle 3, redo holds 4
  server->stop(SIGKILL);
  server = std::make_unique<Server>(dir / "data");
  reconnect();
  Client& c2 = *client_;
  auto jaw = [&] { return body_of(c2.Get(base + "/parameters", s.auth()))["parameters"]["jawangle"].get<double>(); };
  EXPECT_EQ(jaw(), 3);
  ASSERT_EQ(c2.Post(base + "/redo", s.auth(), "", "application/json")->status, 200);
  EXPECT_EQ(jaw(), 4);
  for (double expected : {3.0, 2.0, 1.0, 0.0}) {
    ASSERT_EQ(c2.Post(base + "/undo", s.auth(), "", "application/json")->status, 200);
    EXPECT_EQ(jaw(), expected);
  }
  EXPECT_EQ(c2.Post(base + "/undo", s.auth(), "", "application/json")->status, 409) << "the history began at creation";
  // A new change clears what could be redone, on disk too.
  ASSERT_EQ(c2.Patch(base + "/parameters", s.auth(), R"({"smile": 0.5})", "application/json")->status, 200);
  server->stop(SIGTERM);
  server = std::make_unique<Server>(dir / "data");
  reconnect();
  Client& c3 = *client_;
  EXPECT_EQ(c3.Post(base + "/redo", s.auth(), "", "application/json")->status, 409);
  ASSERT_EQ(c3.Post(base + "/undo", s.auth(), "", "application/json")->status, 200);
  EXPECT_EQ(body_of(c3.Get(base + "/parameters", s.auth()))["parameters"]["smile"], 0);
}

// Only the newest undo steps are kept, in memory and on disk alike.
TEST_F(Api, StoredHistoryIsTrimmedToItsDepth) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  for (int i = 1; i <= 210; ++i)
    ASSERT_EQ(c.Patch(base + "/parameters", s.auth(), json{{"smile", i / 210.0}}.dump(), "application/json")->status,
              200);
  server->stop(SIGTERM);
  server = std::make_unique<Server>(dir / "data");
  reconnect();
  Client& c2 = *client_;
  int undone = 0;
  while (c2.Post(base + "/undo", s.auth(), "", "application/json")->status == 200) ++undone;
  EXPECT_EQ(undone, 200);
  const double smile = body_of(c2.Get(base + "/parameters", s.auth()))["parameters"]["smile"].get<double>();
  EXPECT_NEAR(smile, 10 / 210.0, 1e-9) << "the 200 newest steps, back to the state after edit 10";
}

TEST_F(Api, KeyFramesAndTheAnimationFile) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  c.Patch(base + "/parameters", s.auth(), R"({"jawangle": 10})", "application/json");
  auto first =
      c.Post(base + "/keyframes", s.auth(), R"({"frame": 0, "name": "start", "light": true})", "application/json");
  ASSERT_EQ(first->status, 201) << first->body;
  EXPECT_EQ(first->get_header_value("Location"), base + "/keyframes/0");
  // Parameters default to the current ones: all of them.
  EXPECT_EQ(body_of(first)["keyframes"][0]["parameters"]["jawangle"], 10);
  EXPECT_TRUE(body_of(first)["keyframes"][0].contains("light"));
  auto second =
      c.Post(base + "/keyframes", s.auth(), R"({"frame": 20.5, "parameters": {"jawangle": 0}})", "application/json");
  ASSERT_EQ(second->status, 201);
  EXPECT_EQ(second->get_header_value("Location"), base + "/keyframes/20.5");
  EXPECT_EQ(c.Get(base + "/keyframes", s.auth())->status, 200);
  ASSERT_EQ(c.Put(second->get_header_value("Location"), s.auth(), R"({"frame": 20})", "application/json")->status, 200);
  EXPECT_EQ(c.Post(base + "/keyframes", s.auth(), R"({"frame": 20})", "application/json")->status, 422);  // exists
  EXPECT_EQ(c.Post(base + "/keyframes", s.auth(), R"({"frame": -3})", "application/json")->status, 422);
  auto sampled = body_of(c.Get(base + "/parameters?frame=10", s.auth()));
  EXPECT_NEAR(sampled["parameters"]["jawangle"].get<double>(), 5.0, 1.5);
  EXPECT_EQ(sampled["light"]["position"], json::array({25, 30, 70}));  // the light key at 0 holds
  EXPECT_EQ(sampled["light"]["color"], json::array({1, 1, 1}));
  // PUT moves a key; DELETE removes one; unknown frames are 404.
  auto moved = c.Put(base + "/keyframes/20", s.auth(), R"({"frame": 30})", "application/json");
  ASSERT_EQ(moved->status, 200) << moved->body;
  EXPECT_EQ(body_of(moved)["keyframes"][1]["frame"], 30);
  EXPECT_EQ(body_of(moved)["keyframes"][1]["parameters"]["jawangle"], 0);
  EXPECT_EQ(c.Put(base + "/keyframes/99", s.auth(), R"({})", "application/json")->status, 404);
  EXPECT_EQ(c.Delete(base + "/keyframes/30", s.auth())->status, 200);
  EXPECT_EQ(c.Delete(base + "/keyframes/30", s.auth())->status, 404);
  // The animation file: GET saves, PUT loads (with every problem listed), PATCH changes settings.
  auto saved = c.Get(base + "/animation", s.auth());
  const json file = body_of(saved);
  EXPECT_EQ(file["format"], "mien-animation");
  EXPECT_EQ(file["keyframes"].size(), 1u);
  // What GET saves, PUT loads back as it is.
  EXPECT_EQ(c.Put(base + "/animation", s.auth(), saved->body, "application/json")->status, 200);
  auto bad =
      c.Put(base + "/animation", s.auth(),
            R"({"format":"mien-animation","version":1,"fps":0,"keyframes":[{"frame":1,"parameters":{"nose":1}}]})",
            "application/json");
  EXPECT_EQ(bad->status, 422);
  EXPECT_EQ(body_of(bad)["errors"].size(), 2u);
  EXPECT_EQ(body_of(bad)["errors"][0]["pointer"], "/fps");
  auto loaded = c.Put(
      base + "/animation", s.auth(),
      R"({"format":"mien-animation","version":1,"fps":30,"keyframes":[{"frame":0,"parameters":{"smile":1}},{"frame":10,"parameters":{"smile":0}}]})",
      "application/json");
  ASSERT_EQ(loaded->status, 200) << loaded->body;
  auto patched = c.Patch(base + "/animation", s.auth(),
                         R"({"interpolation":"linear","tracks":{"smile":{"tension":0.2}}})", "application/json");
  ASSERT_EQ(patched->status, 200) << patched->body;
  EXPECT_EQ(body_of(patched)["interpolation"], "linear");
  EXPECT_EQ(body_of(patched)["fps"], 30);
  EXPECT_EQ(c.Patch(base + "/animation", s.auth(), R"({"keyframes":[]})", "application/json")->status, 422);
  EXPECT_DOUBLE_EQ(body_of(c.Get(base + "/parameters?frame=5", s.auth()))["parameters"]["smile"].get<double>(), 0.5);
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

TEST_F(Api, MeshesClipsAndCurves) {
  const size_t vertices = test::default_model()->vertex_count();
  const json mesh = body_of(c.Get("/api/v1/model/mesh"));
  EXPECT_EQ(mesh["vertices"], vertices);
  EXPECT_EQ(mesh["positions"].size(), vertices * 3);
  EXPECT_EQ(mesh["uvs"].size(), vertices * 2);
  EXPECT_EQ(mesh["indices"].size(), test::default_model()->indices.size());
  std::string texture;
  for (const auto& surface : mesh["surfaces"])
    if (surface["name"] == "skin") texture = surface["material"]["texture"];
  auto png = c.Get(texture);
  ASSERT_EQ(png->status, 200) << texture;
  EXPECT_EQ(png->body.substr(1, 3), "PNG");
  EXPECT_EQ(c.Get("/api/v1/model/mesh?format=f32")->body.size(), vertices * 24);
  EXPECT_EQ(c.Get("/api/v1/model/mesh?format=xml")->status, 422);

  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  c.Put(
      base + "/animation", s.auth(),
      R"({"format":"mien-animation","version":1,"interpolation":"linear","keyframes":[{"frame":0,"parameters":{"jawangle":0}},{"frame":10,"parameters":{"jawangle":20}}]})",
      "application/json");
  auto one = c.Get(base + "/mesh?frame=5&format=f32", s.auth());
  ASSERT_EQ(one->status, 200);
  EXPECT_EQ(one->body.size(), vertices * 24);  // float32 positions then normals
  EXPECT_EQ(body_of(c.Get(base + "/mesh", s.auth()))["positions"].size(), vertices * 3);
  auto clip = c.Get(base + "/clip?from=0&to=10&step=2", s.auth());
  ASSERT_EQ(clip->status, 200);
  EXPECT_EQ(clip->get_header_value("X-Mien-Frame-Count"), "6");
  EXPECT_EQ(clip->body.size(), 6 * vertices * 24);
  EXPECT_EQ(c.Get(base + "/clip?from=0&to=1000000&step=0.01", s.auth())->status, 422);
  const json curves = body_of(c.Get(base + "/curves?parameters=jawangle,smile&from=0&to=10&step=5", s.auth()));
  EXPECT_EQ(curves["frames"], json::array({0, 5, 10}));
  EXPECT_EQ(curves["curves"]["jawangle"], json::array({0, 10, 20}));
  EXPECT_EQ(curves["keys"]["jawangle"], json::parse("[[0,0],[10,20]]"));
  EXPECT_EQ(curves["keys"]["smile"], json::array());
  EXPECT_EQ(c.Get(base + "/curves?parameters=nose", s.auth())->status, 422);
  // With the light: one position and colour per sampled frame (no light keys: the scene's).
  const json lit = body_of(c.Get(base + "/curves?parameters=jawangle&from=0&to=10&step=5&light=true", s.auth()));
  ASSERT_EQ(lit["light"]["position"].size(), 3u);
  EXPECT_EQ(lit["light"]["position"][2], json::array({25, 30, 70}));
  EXPECT_EQ(lit["light"]["color"][0], json::array({1, 1, 1}));
  EXPECT_FALSE(curves.contains("light"));
  EXPECT_EQ(c.Get(base + "/curves?parameters=jawangle&light=yes", s.auth())->status, 422);
}

// ?after=R waits for the next revision, so a client can send a change and fetch its mesh at once.
TEST_F(Api, MeshAfterARevisionWaitsForTheChange) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  const std::string rest = c.Get(base + "/mesh?format=f32", s.auth())->body;
  // Already newer: at once.
  auto now = c.Get(base + "/mesh?format=f32&after=0", s.auth());
  ASSERT_EQ(now->status, 200);
  EXPECT_EQ(now->get_header_value("ETag"), "\"r1\"");
  // Not yet: the answer waits for the PATCH sent a moment later, and shows it.
  std::thread patch([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    Client other = server->client();
    other.Patch(base + "/parameters", s.auth(), R"({"jawangle": 18})", "application/json");
  });
  const auto started = std::chrono::steady_clock::now();
  auto waited = c.Get(base + "/mesh?format=f32&after=1", s.auth());
  const auto took = std::chrono::steady_clock::now() - started;
  patch.join();
  ASSERT_EQ(waited->status, 200);
  EXPECT_EQ(waited->get_header_value("ETag"), "\"r2\"");
  EXPECT_NE(waited->body, rest);
  EXPECT_GE(took, std::chrono::milliseconds(250));
  EXPECT_LT(took, std::chrono::seconds(5));
  EXPECT_EQ(c.Get(base + "/mesh?after=-1", s.auth())->status, 422);
  EXPECT_EQ(c.Get(base + "/mesh?after=1.5", s.auth())->status, 422);
  // The token is still checked.
  EXPECT_EQ(c.Get(base + "/mesh?after=99")->status, 401);
}

// Header limits: too many or too large headers are refused before any body is read, with a
// problem body; the server keeps serving.
TEST_F(Api, OversizedHeadersAreRefused) {
  httplib::Headers many;
  for (int i = 0; i < 70; ++i) many.emplace("X-Header-" + std::to_string(i), "v");
  auto r = c.Get("/api/v1/health", many);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 431);
  EXPECT_NE(body_of(r)["detail"].get<std::string>().find("at most 64"), std::string::npos);
  reconnect();
  httplib::Headers big;
  for (int i = 0; i < 3; ++i) big.emplace("X-Big-" + std::to_string(i), std::string(7000, 'b'));
  r = client_->Post("/api/v1/sessions", big, "{}", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 431);
  reconnect();
  // One line over httplib's 8 KiB: a 4xx too.
  r = client_->Get("/api/v1/health", httplib::Headers{{"X-Huge", std::string(9000, 'h')}});
  if (r) {
    EXPECT_GE(r->status, 400);
    EXPECT_LT(r->status, 500);
  }
  reconnect();
  EXPECT_EQ(client_->Get("/api/v1/health")->status, 200);
  EXPECT_EQ(body_of(client_->Get("/api/v1/health"))["sessions"], 0);  // nothing was created
}

// A slider drag sends many changes with one X-Mien-Gesture: they undo as one step.
TEST_F(Api, ChangesOfOneGestureUndoAsOneStep) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  auto jaw = [&] { return body_of(c.Get(base + "/parameters", s.auth()))["parameters"]["jawangle"].get<double>(); };
  auto drag = [&](const std::string& gesture, double value) {
    httplib::Headers h = s.auth();
    h.emplace("X-Mien-Gesture", gesture);
    return c.Patch(base + "/parameters", h, json{{"jawangle", value}}.dump(), "application/json")->status;
  };
  ASSERT_EQ(drag("", 2), 200);  // no gesture: a step of its own
  for (double v : {4.0, 6.0, 8.0}) ASSERT_EQ(drag("drag-1", v), 200);
  for (double v : {10.0, 12.0}) ASSERT_EQ(drag("drag-2", v), 200);
  EXPECT_EQ(jaw(), 12);
  ASSERT_EQ(c.Post(base + "/undo", s.auth(), "", "application/json")->status, 200);
  EXPECT_EQ(jaw(), 8);  // the whole of drag-2
  ASSERT_EQ(c.Post(base + "/undo", s.auth(), "", "application/json")->status, 200);
  EXPECT_EQ(jaw(), 2);  // the whole of drag-1
  // After an undo the same gesture starts a new step instead of rewriting history.
  ASSERT_EQ(drag("drag-1", 5), 200);
  ASSERT_EQ(c.Post(base + "/undo", s.auth(), "", "application/json")->status, 200);
  EXPECT_EQ(jaw(), 2);
  EXPECT_EQ(drag(std::string(65, 'g'), 1), 422);
  EXPECT_EQ(jaw(), 2);
}

// The single-frame mesh is cached per revision: every edit must still show in the next answer.
TEST_F(Api, SessionMeshFollowsEveryEdit) {
  const Created s = create(c);
  const std::string mesh = "/api/v1/sessions/" + s.id + "/mesh?format=f32";
  auto in_process = [](double jawangle) {
    const auto& model = *test::default_model();
    mien::ParameterValues values = mien::default_parameters(model);
    values[size_t(model.find_parameter("jawangle"))] = jawangle;
    const auto deformed = mien::deform(model, values);
    std::string bytes(reinterpret_cast<const char*>(deformed->positions.data()), deformed->positions.size() * 12);
    bytes.append(reinterpret_cast<const char*>(deformed->normals.data()), deformed->normals.size() * 12);
    return bytes;
  };
  const std::string rest = c.Get(mesh, s.auth())->body;
  EXPECT_EQ(rest, in_process(0));
  for (double jaw : {20.0, 7.5, 0.0}) {
    ASSERT_EQ(c.Patch("/api/v1/sessions/" + s.id + "/parameters", s.auth(), json{{"jawangle", jaw}}.dump(),
                      "application/json")
                  ->status,
              200);
    const std::string first = c.Get(mesh, s.auth())->body, again = c.Get(mesh, s.auth())->body;
    EXPECT_EQ(first, in_process(jaw)) << "jawangle " << jaw;
    EXPECT_EQ(again, first);
  }
  ASSERT_EQ(c.Post("/api/v1/sessions/" + s.id + "/undo", s.auth(), "", "application/json")->status, 200);
  EXPECT_EQ(c.Get(mesh, s.auth())->body, in_process(7.5));
}

TEST_F(Api, StatelessRender) {
  auto r = c.Post(
      "/api/v1/render",
      R"({"expression":"happy","parameters":{"yangle":20},"scene":{"mode":"flat"},"width":80,"height":60,"format":"jpeg"})",
      "application/json");
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/jpeg");
  auto image = decode_image(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(r->body.data()), r->body.size()));
  ASSERT_TRUE(image.ok());
  EXPECT_EQ(image->width, 80);
  auto animated = c.Post(
      "/api/v1/render",
      R"({"animation":{"format":"mien-animation","version":1,"keyframes":[{"frame":0,"parameters":{"jawangle":0}},{"frame":10,"parameters":{"jawangle":20}}]},"frame":5,"width":64,"height":64})",
      "application/json");
  EXPECT_EQ(animated->status, 200);
  auto bad =
      c.Post("/api/v1/render", R"({"expression":"bored","width":9000,"format":"gif","size":1})", "application/json");
  EXPECT_EQ(bad->status, 422);
  EXPECT_EQ(body_of(bad)["errors"].size(), 4u);
}

TEST_F(Api, MetricsCountRequestsByRouteAndStatus) {
  c.Get("/api/v1/health");
  c.Get("/api/v1/sessions/0123456789abcdef0123456789abcdef");
  // A request is counted after its answer is sent (its duration is part of the line), so the
  // client can be a moment ahead of the counters: read them until both requests are in.
  auto m = c.Get("/metrics");
  for (int i = 0; i < 100 && m && m->body.find("status=\"404\"} 1") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    m = c.Get("/metrics");
  }
  ASSERT_EQ(m->status, 200);
  EXPECT_NE(m->body.find("mien_http_requests_total{method=\"GET\",route=\"/api/v1/health\",status=\"200\"} 1"),
            std::string::npos)
      << m->body;
  EXPECT_NE(m->body.find("route=\"/api/v1/sessions/{id}\",status=\"404\"} 1"), std::string::npos);
  EXPECT_NE(m->body.find("mien_http_request_duration_seconds_bucket{le=\"+Inf\"}"), std::string::npos);
  EXPECT_NE(m->body.find("mien_sessions 0"), std::string::npos);
  EXPECT_NE(m->body.find("mien_render_queue_depth"), std::string::npos);
}

TEST_F(Api, CorsPreflightWhenAnOriginIsAllowed) {
  Server cors(dir / "cors", {"--cors-origin", "https://editor.example"});
  Client x = cors.client();
  auto preflight =
      x.Options("/api/v1/sessions", {{"Origin", "https://editor.example"}, {"Access-Control-Request-Method", "POST"}});
  ASSERT_TRUE(preflight);
  EXPECT_EQ(preflight->status, 204);
  EXPECT_EQ(preflight->get_header_value("Access-Control-Allow-Origin"), "https://editor.example");
  EXPECT_NE(preflight->get_header_value("Access-Control-Allow-Headers").find("If-Match"), std::string::npos);
  EXPECT_EQ(x.Get("/api/v1/health")->get_header_value("Access-Control-Allow-Origin"), "https://editor.example");
  EXPECT_EQ(c.Get("/api/v1/health")->get_header_value("Access-Control-Allow-Origin"), "");
}

TEST_F(Api, AFullRenderQueueAnswers503WithRetryAfter) {
  Server busy(dir / "busy", {"--threads", "48", "--render-workers", "1"});
  Client setup = busy.client();
  const Created s = create(setup);
  std::atomic<int> ok = 0, unavailable = 0, other = 0;
  std::vector<std::thread> clients;
  for (int i = 0; i < 40; ++i)  // one worker: 16 may wait, one renders
    clients.emplace_back([&] {
      Client mine = busy.client();
      auto r = mine.Get("/api/v1/sessions/" + s.id + "/frame.png?width=1536&height=1536", s.auth());
      if (r && r->status == 200)
        ++ok;
      else if (r && r->status == 503 && r->get_header_value("Retry-After") == "1")
        ++unavailable;
      else
        ++other;
    });
  for (auto& t : clients) t.join();
  EXPECT_EQ(other, 0);
  EXPECT_GE(ok, 1);
  EXPECT_GE(unavailable, 1) << "40 renders at once never filled a queue of 16";
}

// Renderers belong to the render workers: frames from many connections (each on whichever HTTP
// thread takes it) and an export job never make more renderers than there are workers.
TEST_F(Api, RenderersAreOnlyThoseOfTheRenderWorkers) {
  Server pool(dir / "pool", {"--threads", "24", "--render-workers", "2"});
  Client setup = pool.client();
  const Created s = create(setup);
  ASSERT_EQ(
      setup.Post("/api/v1/sessions/" + s.id + "/keyframes", s.auth(), R"({"frame": 0})", "application/json")->status,
      201);
  ASSERT_EQ(setup
                .Post("/api/v1/sessions/" + s.id + "/keyframes", s.auth(),
                      R"({"frame": 4, "parameters": {"jawangle": 15}})", "application/json")
                ->status,
            201);
  auto job = setup.Post("/api/v1/sessions/" + s.id + "/exports", s.auth(), R"({"width": 64, "height": 64})",
                        "application/json");
  ASSERT_EQ(job->status, 202);
  std::atomic<int> frames = 0, failures = 0;
  std::vector<std::thread> clients;
  for (int t = 0; t < 4; ++t)
    clients.emplace_back([&, t] {
      for (int i = 0; i < 5; ++i) {
        Client fresh = pool.client();  // a new connection per request, as curl in a loop
        auto r = fresh.Get("/api/v1/sessions/" + s.id + "/frame.png?width=" + std::to_string(64 + 16 * t) +
                               "&frame=" + std::to_string(i),
                           s.auth());
        if (r && r->status == 200 && r->body.rfind("\x89PNG", 0) == 0)
          ++frames;
        else
          ++failures;
      }
    });
  for (auto& c : clients) c.join();
  EXPECT_EQ(frames, 20);
  EXPECT_EQ(failures, 0);
  const std::string job_path = "/api/v1/jobs/" + body_of(job)["id"].get<std::string>();
  for (int i = 0; i < 200 && body_of(setup.Get(job_path, s.auth()))["state"] != "done"; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  EXPECT_EQ(body_of(setup.Get(job_path, s.auth()))["state"], "done");
  const std::string metrics = setup.Get("/metrics")->body;
  const auto at = metrics.find("\nmien_renderers ");
  ASSERT_NE(at, std::string::npos) << metrics;
  const int renderers = std::stoi(metrics.substr(at + 16));
  EXPECT_GE(renderers, 1);
  EXPECT_LE(renderers, 2) << "more renderers than render workers";
}

// Clients that connect, send half a request line and then nothing hold a thread each until
// their read timeout (10 s); the server starts more threads, so others are still answered.
TEST_F(Api, StalledClientsDoNotStopOthersBeingAnswered) {
  std::vector<int> stalled;
  for (int i = 0; i < 200; ++i) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(uint16_t(server->port()));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
    ASSERT_EQ(::send(fd, "GET /api/v1/hea", 15, 0), 15);
    stalled.push_back(fd);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // every one of them taken up
  Client quick = server->client();
  quick.set_read_timeout(3, 0);  // well under the stalled ones' 10 s
  for (int i = 0; i < 20; ++i) {
    auto health = quick.Get("/api/v1/health");
    ASSERT_TRUE(health) << "no answer while 200 clients stall (request " << i << ")";
    EXPECT_EQ(health->status, 200);
  }
  const std::string metrics = quick.Get("/metrics")->body;
  const auto at = metrics.find("\nmien_http_threads ");
  ASSERT_NE(at, std::string::npos);
  EXPECT_GE(std::stoi(metrics.substr(at + 19)), 200) << "a thread per stalled connection";
  for (int fd : stalled) ::close(fd);
}

TEST_F(Api, IdleSessionsExpire) {
  const Created s = create(c);
  server->stop(SIGTERM);
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  server = std::make_unique<Server>(dir / "data", std::vector<std::string>{"--session-ttl", "0.00001"});  // ~0.9 s
  reconnect();
  EXPECT_EQ(client_->Get("/api/v1/sessions/" + s.id, s.auth())->status, 404);
}

TEST_F(Api, EventsReachEveryEditorOfASession) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  // Two listeners (two editors); each collects what it receives until it saw revision 3.
  auto listen = [&](std::string& received) {
    Client mine = server->client();
    mine.Get(base + "/events", s.auth(), [&](const char* data, size_t length) {
      received.append(data, length);
      return received.find("\"revision\":3") == std::string::npos;
    });
  };
  std::string first, second;
  std::thread a([&] { listen(first); }), b([&] { listen(second); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // both connected
  ASSERT_EQ(c.Patch(base + "/parameters", s.auth(), R"({"smile": 0.5})", "application/json")->status, 200);
  ASSERT_EQ(c.Patch(base + "/scene", s.auth(), R"({"mode": "flat"})", "application/json")->status, 200);
  a.join();
  b.join();
  for (const std::string* r : {&first, &second}) {
    EXPECT_NE(r->find("event: hello"), std::string::npos) << *r;
    EXPECT_NE(r->find("data: {\"changed\":\"parameters\",\"revision\":2}"), std::string::npos) << *r;
    EXPECT_NE(r->find("data: {\"changed\":\"scene\",\"revision\":3}"), std::string::npos) << *r;
  }
  auto unauthorised = c.Get(base + "/events");
  EXPECT_EQ(unauthorised->status, 401);
}

TEST_F(Api, SigtermStopsTheServerEvenWithAnOpenEventStream) {
  const Created s = create(c);
  std::thread listener([&] {
    Client mine = server->client();
    mine.Get("/api/v1/sessions/" + s.id + "/events", s.auth(), [](const char*, size_t) { return true; });
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto start = std::chrono::steady_clock::now();
  server->stop(SIGTERM);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  listener.join();
  EXPECT_LT(seconds, 5.0) << "the server took " << seconds << " s to stop";
}

TEST_F(Api, ExportJobsFromStartToResult) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  c.Put(
      base + "/animation", s.auth(),
      R"({"format":"mien-animation","version":1,"fps":20,"keyframes":[{"frame":0,"parameters":{"jawangle":0}},{"frame":10,"parameters":{"jawangle":20}}]})",
      "application/json");
  auto wait_for = [&](const std::string& job) {
    json status;
    for (int i = 0; i < 600; ++i) {
      status = body_of(c.Get("/api/v1/jobs/" + job, s.auth()));
      if (status["state"] == "done" || status["state"] == "failed") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return status;
  };
  auto started = c.Post(base + "/exports", s.auth(), R"({"format":"gif","width":48,"height":48,"mode":"flat"})",
                        "application/json");
  ASSERT_EQ(started->status, 202) << started->body;
  const std::string job = body_of(started)["id"];
  EXPECT_EQ(started->get_header_value("Location"), "/api/v1/jobs/" + job);
  EXPECT_EQ(body_of(started)["frames_total"], 11);
  const json done = wait_for(job);
  ASSERT_EQ(done["state"], "done") << done.dump();
  EXPECT_EQ(done["frames_done"], 11);
  auto gif = c.Get("/api/v1/jobs/" + job + "/result", s.auth());
  ASSERT_EQ(gif->status, 200);
  EXPECT_EQ(gif->get_header_value("Content-Type"), "image/gif");
  EXPECT_EQ(gif->body.substr(0, 6), "GIF89a");
  size_t frames = 0;
  for (size_t p = 0; (p = gif->body.find("\x21\xF9\x04", p)) != std::string::npos; p += 3) ++frames;
  EXPECT_EQ(frames, 11u);
  // A tar of PNG frames.
  auto tar_job =
      body_of(c.Post(base + "/exports", s.auth(), R"({"format":"png-frames","width":32,"height":32,"from":2,"to":4})",
                     "application/json"))["id"]
          .get<std::string>();
  ASSERT_EQ(wait_for(tar_job)["state"], "done");
  auto tar = c.Get("/api/v1/jobs/" + tar_job + "/result", s.auth());
  ASSERT_EQ(tar->status, 200);
  EXPECT_EQ(tar->get_header_value("Content-Type"), "application/x-tar");
  EXPECT_EQ(tar->body.substr(0, 15), "frame-00000.png");
  EXPECT_EQ(tar->body.substr(257, 5), "ustar");
  EXPECT_NE(tar->body.find("frame-00002.png"), std::string::npos);
  EXPECT_EQ(tar->body.find("frame-00003.png"), std::string::npos);
  // Access and bad requests.
  EXPECT_EQ(c.Get("/api/v1/jobs/" + job)->status, 401);
  EXPECT_EQ(c.Get("/api/v1/jobs/" + job, {{"Authorization", "Bearer nope"}})->status, 403);
  EXPECT_EQ(c.Get("/api/v1/jobs/0123456789abcdef0123456789abcdef", s.auth())->status, 404);
  auto bad = c.Post(base + "/exports", s.auth(), R"({"format":"mp4","to":99999,"width":1})", "application/json");
  EXPECT_EQ(bad->status, 422);
  EXPECT_EQ(body_of(bad)["errors"].size(), 2u);
  EXPECT_EQ(c.Post(base + "/exports", s.auth(), R"({"to":99999})", "application/json")->status, 422);
}

TEST_F(Api, TheOpenApiDocumentPassesRedoclyLint) {
  const auto file = dir / "openapi.json";
  std::ofstream(file) << c.Get("/api/v1/openapi.json")->body;
  const auto tests = test::source_dir() / "tests";
  const std::string command = "cd " + tests.string() + " && REDOCLY_TELEMETRY=off NO_UPDATE_NOTIFIER=1 " +
                              "node_modules/.bin/redocly lint --config redocly.yaml " + file.string() + " > " +
                              (dir / "lint.txt").string() + " 2>&1";
  const int status = std::system(command.c_str());
  std::ifstream in(dir / "lint.txt");
  const std::string output((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(status, 0) << output;
}

TEST_F(Api, GarbageBodiesAndQueriesNeverGive5xx) {
  // A bounded, seeded barrage of malformed, mistyped and out-of-range input at every route
  // that takes a body or query: each answer is 2xx/3xx/4xx and the server keeps serving.
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  const std::vector<std::string> bodies = {"",
                                           "{",
                                           "[]",
                                           "null",
                                           "\"text\"",
                                           "42",
                                           "{\"a\":",
                                           "{}",
                                           R"({"jawangle":1e308})",
                                           R"({"jawangle":-1e308})",
                                           R"({"jawangle":null})",
                                           R"({"jawangle":[1]})",
                                           R"({"jawangle":{"x":1}})",
                                           R"({"name":5})",
                                           R"({"blend":[]})",
                                           R"({"blend":{"sad":"x"}})",
                                           R"({"frame":"ten"})",
                                           R"({"frame":1e999})",
                                           R"({"light":{"position":"up"}})",
                                           R"({"format":"mien-animation","version":1,"keyframes":{}})",
                                           R"({"mode":7,"light":[],"material":"red"})",
                                           R"({"parameters":[],"scene":1,"animation":"x"})",
                                           R"({"format":"gif","width":"wide","from":-1})",
                                           std::string(4000, '['),
                                           "\xff\xfe\xfd",
                                           R"({"\u0000":1})"};
  const std::vector<std::pair<std::string, std::string>> targets = {
      {"POST", "/api/v1/sessions"},        {"PATCH", base + "/parameters"}, {"PUT", base + "/parameters"},
      {"POST", base + "/expression"},      {"PATCH", base + "/scene"},      {"PUT", base + "/animation"},
      {"PATCH", base + "/animation"},      {"POST", base + "/keyframes"},   {"PUT", base + "/keyframes/0"},
      {"PUT", base + "/expressions/mine"}, {"POST", base + "/exports"},     {"POST", "/api/v1/render"}};
  int answered = 0;
  for (const auto& [method, path] : targets)
    for (const std::string& body : bodies) {
      auto r = method == "POST"  ? c.Post(path, s.auth(), body, "application/json")
               : method == "PUT" ? c.Put(path, s.auth(), body, "application/json")
                                 : c.Patch(path, s.auth(), body, "application/json");
      ASSERT_TRUE(r) << method << " " << path << " " << body.substr(0, 40);
      EXPECT_LT(r->status, 500) << method << " " << path << " " << body.substr(0, 40) << " -> " << r->body;
      ++answered;
    }
  for (const char* query : {"?frame=abc", "?frame=-1", "?frame=nan", "?width=0", "?width=99999", "?mode=",
                            "?background=2,2,2", "?format=zip", "?from=5&to=1", "?step=0", "?parameters=,,"}) {
    for (const char* route : {"/parameters", "/frame.png", "/mesh", "/clip", "/curves"}) {
      auto r = c.Get(base + route + query, s.auth());
      ASSERT_TRUE(r);
      EXPECT_LT(r->status, 500) << route << query << " -> " << r->body;
      ++answered;
    }
  }
  EXPECT_EQ(c.Get("/api/v1/health")->status, 200);
  EXPECT_GT(answered, 300);
}

TEST_F(Api, AnApiKeyGuardsSessionCreation) {
  Server guarded(dir / "guarded", {"--api-key", "secret"});
  Client g = guarded.client();
  EXPECT_EQ(g.Post("/api/v1/sessions", "", "application/json")->status, 401);
  EXPECT_EQ(g.Post("/api/v1/sessions", {{"X-API-Key", "secret"}}, "", "application/json")->status, 201);
}

}  // namespace
}  // namespace mien
