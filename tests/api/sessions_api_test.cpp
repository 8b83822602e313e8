// Sessions: their tokens, creation, conditional changes, undo and redo, what survives a restart,
// expiry and the event stream.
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
    // Every 412, whichever route refuses, is one problem: its status and the current ETag.
    for (const auto& refused : {c.Patch(path, bad, R"({"smile": 0.3})", "application/json"),
                                c.Post("/api/v1/sessions/" + s.id + "/undo", bad, "", "application/json"),
                                c.Post("/api/v1/sessions/" + s.id + "/redo", bad, "", "application/json")}) {
      ASSERT_TRUE(refused);
      EXPECT_EQ(refused->status, 412) << tag;
      EXPECT_EQ(refused->get_header_value("ETag"), "\"r2\"") << tag;
      EXPECT_EQ(body_of(refused)["status"], 412) << tag;
      EXPECT_EQ(refused->get_header_value("Content-Type"), "application/problem+json") << tag;
    }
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

}  // namespace
}  // namespace mien
