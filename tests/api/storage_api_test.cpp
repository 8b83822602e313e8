// Where the state lives: `mien migrate` copies a database into an empty one (SQLite into
// PostgreSQL on the PostgreSQL run, into another SQLite file on the SQLite run); an older
// database is upgraded when a server opens it and a newer one refused; and, on PostgreSQL, two
// servers on one database are replicas: what one writes the other serves at once, If-Match and
// undo work across them, and one's event stream hears the other's changes.
#include <fstream>
#include <sstream>

#include "api/api_support.hpp"

namespace mien {
namespace {

std::string tiny_avatar() {
  static const std::string bytes = [] {
    const auto d = test::temporary_directory("storage-avatar");
    const std::string command = std::string(MIEN_TEST_MAKE_AVATAR) + " --tiny " + d.string();
    EXPECT_EQ(std::system(command.c_str()), 0) << command;
    std::ifstream in(d / "tiny.glb", std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }();
  return bytes;
}

// Runs `mien ARGS`, returning its exit status and what it wrote to stderr.
std::pair<int, std::string> mien_command(const std::string& args, const std::filesystem::path& log) {
  const int status = std::system((std::string(MIEN_TEST_CLI) + " " + args + " 2>" + log.string()).c_str());
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  return {WEXITSTATUS(status), text.str()};
}

class Storage : public ::testing::Test {
 protected:
  std::filesystem::path dir = test::temporary_directory("storage");
};

TEST_F(Storage, MigrateCopiesEverythingIntoAnEmptyDatabase) {
  // A server on SQLite with a session (and its undo history), an uploaded model and a finished export.
  const std::filesystem::path old_file = dir / "old" / "mien.sqlite3";
  auto old_server = std::make_unique<Server>(dir / "old", std::vector<std::string>{"--database", old_file.string()});
  Client c = old_server->client();
  const Created s = create(c, R"({"parameters": {"smile": 0.2}})");
  const std::string path = "/api/v1/sessions/" + s.id;
  ASSERT_EQ(c.Patch(path + "/parameters", s.auth(), R"({"smile": 0.6})", "application/json")->status, 200);
  ASSERT_EQ(c.Post(path + "/keyframes", s.auth(), R"({"frame": 0})", "application/json")->status, 201);
  ASSERT_EQ(c.Post(path + "/keyframes", s.auth(), R"({"frame": 4, "parameters": {"jawangle": 12}})", "application/json")
                ->status,
            201);
  auto model = c.Post("/api/v1/models?name=tiny", tiny_avatar(), "model/gltf-binary");
  ASSERT_EQ(model->status, 201) << model->body;
  const std::string model_id = body_of(model)["id"];
  auto job = c.Post(path + "/exports", s.auth(), R"({"format": "gif", "width": 48, "height": 48})", "application/json");
  ASSERT_EQ(job->status, 202);
  const std::string job_id = body_of(job)["id"];
  ASSERT_EQ(wait_for_job(c, s, job_id)["state"], "done");
  const std::string gif = c.Get("/api/v1/jobs/" + job_id + "/result", s.auth())->body;
  const json before = body_of(c.Get(path, s.auth()));
  old_server->stop(SIGTERM);

  // Into PostgreSQL on the PostgreSQL run, into a new SQLite file on the SQLite one.
  const std::string target =
      test_postgres().empty() ? (dir / "new" / "mien.sqlite3").string() : postgres_database_for(dir / "new");
  auto [status, said] = mien_command("migrate --from " + old_file.string() + " --to " + target, dir / "migrate.log");
  ASSERT_EQ(status, 0) << said;
  EXPECT_NE(said.find("1 sessions"), std::string::npos) << said;
  EXPECT_NE(said.find("1 models"), std::string::npos) << said;
  EXPECT_NE(said.find("1 jobs"), std::string::npos) << said;

  Server new_server(dir / "new", {"--database", target});
  Client n = new_server.client();
  const json after = body_of(n.Get(path, s.auth()));  // the same token opens it
  EXPECT_EQ(after, before);
  EXPECT_EQ(n.Get("/api/v1/jobs/" + job_id + "/result", s.auth())->body, gif);
  EXPECT_EQ(body_of(n.Get("/api/v1/models"))["models"][1]["id"], model_id);
  // The undo history came too: two key frames, then the smile.
  for (int i = 0; i < 3; ++i) ASSERT_EQ(n.Post(path + "/undo", s.auth(), "", "application/json")->status, 200);
  EXPECT_DOUBLE_EQ(body_of(n.Get(path, s.auth()))["parameters"]["smile"].get<double>(), 0.2);

  // Into a database that already holds something: refused, naming why; bad arguments: exit 2.
  std::tie(status, said) = mien_command("migrate --from " + old_file.string() + " --to " + target, dir / "again.log");
  EXPECT_EQ(status, 1);
  EXPECT_NE(said.find("already holds sessions"), std::string::npos) << said;
  std::tie(status, said) =
      mien_command("migrate --from " + (dir / "none.sqlite3").string() + " --to " + target, dir / "missing.log");
  EXPECT_EQ(status, 2);
  EXPECT_NE(said.find("no database file"), std::string::npos) << said;
}

TEST_F(Storage, AnOlderDatabaseIsUpgradedAndANewerOneRefused) {
  // The schema before migrations had a version table (schema version 1), with a session in it.
  const std::filesystem::path file = dir / "data" / "mien.sqlite3";
  std::filesystem::create_directories(file.parent_path());
  const std::string sql =
      "CREATE TABLE sessions (id TEXT PRIMARY KEY, token_sha256 TEXT NOT NULL, revision INTEGER NOT NULL, "
      "state TEXT NOT NULL, updated_at INTEGER NOT NULL); "
      "CREATE TABLE history (session TEXT NOT NULL, stack INTEGER NOT NULL, position INTEGER NOT NULL, "
      "state TEXT NOT NULL, PRIMARY KEY (session, stack, position)); "
      "INSERT INTO sessions VALUES ('0123456789abcdef0123456789abcdef', "
      // sha256("a-token")
      "'" +
      std::string("9e0f4a6f2f1b4a1fbd54ba0b3b0e8e4bd1af7ef80b0f4ac8f0e3c1d4e1b0c0a1") +
      "', 3, '{\"model\": \"default\", \"parameters\": {\"smile\": 0.5}}', 4102444800);";
  std::ofstream(dir / "v1.sql") << sql;
  ASSERT_EQ(std::system(("sqlite3 " + file.string() + " < " + (dir / "v1.sql").string()).c_str()), 0);
  {
    Server server(dir / "data");
    Client c = server.client();
    EXPECT_EQ(body_of(c.Get("/api/v1/health"))["sessions"], 1);
    // Its token is wrong here (a made-up hash), which is the answer a kept session gives.
    EXPECT_EQ(c.Get("/api/v1/sessions/0123456789abcdef0123456789abcdef",
                    httplib::Headers{{"Authorization", "Bearer a-token"}})
                  ->status,
              403);
  }
  FILE* versions =
      ::popen(("sqlite3 " + file.string() + " 'SELECT group_concat(version) FROM schema_version'").c_str(), "r");
  char line[64] = {};
  ASSERT_TRUE(std::fgets(line, sizeof line, versions));
  ::pclose(versions);
  EXPECT_EQ(std::string(line), "1,2\n");
  // A database a newer server wrote is not touched by this one.
  ASSERT_EQ(std::system(("sqlite3 " + file.string() + " \"INSERT INTO schema_version VALUES (99, 'later')\"").c_str()),
            0);
  const auto [status, said] = mien_command("serve --port 0 --data " + (dir / "data").string(), dir / "newer.log");
  EXPECT_EQ(status, 1);
  EXPECT_NE(said.find("schema version 99, newer than this server's 2"), std::string::npos) << said;
}

// Two servers on one PostgreSQL database: replicas.
class Replicas : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_FALSE(test_postgres().empty()) << "PostgreSQL only (tests/CMakeLists.txt leaves it out on SQLite)";
    const std::string database = postgres_database_for(dir / "shared");
    a = std::make_unique<Server>(dir / "a", std::vector<std::string>{"--database", database, "--replica", "a"});
    b = std::make_unique<Server>(dir / "b", std::vector<std::string>{"--database", database, "--replica", "b"});
    ASSERT_GT(a->port(), 0);
    ASSERT_GT(b->port(), 0);
  }
  std::filesystem::path dir = test::temporary_directory("replicas");
  std::unique_ptr<Server> a, b;
};

TEST_F(Replicas, WhatOneWritesTheOtherServesAtOnce) {
  Client ca = a->client(), cb = b->client();
  EXPECT_EQ(body_of(ca.Get("/api/v1/health"))["replica"], "a");
  const Created s = create(ca, R"({"parameters": {"smile": 0.1}})");
  const std::string path = "/api/v1/sessions/" + s.id;
  // Read on b, changed on b, read on a: the next request sees it.
  ASSERT_EQ(cb.Get(path, s.auth())->status, 200);
  for (int i = 1; i <= 5; ++i) {
    const std::string value = std::to_string(i / 10.0);
    ASSERT_EQ((i % 2 ? cb : ca)
                  .Patch(path + "/parameters", s.auth(), R"({"smile": )" + value + "}", "application/json")
                  ->status,
              200);
    EXPECT_DOUBLE_EQ(body_of((i % 2 ? ca : cb).Get(path, s.auth()))["parameters"]["smile"].get<double>(), i / 10.0);
  }
  // If-Match across them: an ETag a read on a, a change on b, then a's conditional change is 412.
  const std::string etag = ca.Get(path, s.auth())->get_header_value("ETag");
  ASSERT_EQ(cb.Patch(path + "/parameters", s.auth(), R"({"jawangle": 4})", "application/json")->status, 200);
  httplib::Headers conditional = s.auth();
  conditional.emplace("If-Match", etag);
  auto stale = ca.Patch(path + "/parameters", conditional, R"({"jawangle": 9})", "application/json");
  EXPECT_EQ(stale->status, 412);
  EXPECT_NE(stale->get_header_value("ETag"), etag);
  // Undo on a takes back b's change; a drag whose requests alternate between them is one step.
  ASSERT_EQ(ca.Post(path + "/undo", s.auth(), "", "application/json")->status, 200);
  EXPECT_DOUBLE_EQ(body_of(cb.Get(path, s.auth()))["parameters"]["jawangle"].get<double>(), 0.0);
  httplib::Headers drag = s.auth();
  drag.emplace("X-Mien-Gesture", "drag-1");
  for (int i = 0; i < 6; ++i)
    ASSERT_EQ(
        (i % 2 ? ca : cb)
            .Patch(path + "/parameters", drag, R"({"eyebrow": )" + std::to_string(i / 10.0) + "}", "application/json")
            ->status,
        200);
  ASSERT_EQ(cb.Post(path + "/undo", s.auth(), "", "application/json")->status, 200);
  EXPECT_DOUBLE_EQ(body_of(ca.Get(path, s.auth()))["parameters"]["eyebrow"].get<double>(), 0.0);
  // Deleted on b: gone on a.
  ASSERT_EQ(cb.Delete(path, s.auth())->status, 204);
  EXPECT_EQ(ca.Get(path, s.auth())->status, 404);
}

TEST_F(Replicas, EventsModelsAndJobsCrossOver) {
  Client ca = a->client(), cb = b->client();
  const Created s = create(ca);
  const std::string path = "/api/v1/sessions/" + s.id;
  // An event stream on a hears a change made on b.
  std::string events;
  std::atomic<bool> heard{false};
  std::thread listener([&] {
    Client l = a->client();
    l.Get(path + "/events", s.auth(), [&](const char* data, size_t n) {
      events.append(data, n);
      if (events.find("event: change") != std::string::npos) heard = true;
      return !heard;
    });
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_EQ(cb.Patch(path + "/parameters", s.auth(), R"({"smile": 0.7})", "application/json")->status, 200);
  for (int i = 0; i < 100 && !heard; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  listener.join();
  EXPECT_NE(events.find(R"("replica":"a")"), std::string::npos) << events;
  EXPECT_NE(events.find(R"("revision":2)"), std::string::npos) << events;

  // A model uploaded on a is used on b; its mapping reset on b moves its rig on a; deleted on a, gone on b.
  auto uploaded = ca.Post("/api/v1/models?name=tiny", tiny_avatar(), "model/gltf-binary");
  ASSERT_EQ(uploaded->status, 201);
  const json model = body_of(uploaded);
  const httplib::Headers model_auth = {{"Authorization", "Bearer " + model["token"].get<std::string>()}};
  const std::string model_path = "/api/v1/models/" + model["id"].get<std::string>();
  EXPECT_EQ(cb.Get(model_path)->status, 200);
  const Created on_model = create(cb, R"({"model": ")" + model["id"].get<std::string>() + R"("})");
  // A frame's ETag names the rig it was drawn with: the same from either replica, and new on both
  // once the mapping changes.
  const std::string frame = "/api/v1/sessions/" + on_model.id + "/frame.png?width=32&height=32";
  const std::string frame_tag = ca.Get(frame, on_model.auth())->get_header_value("ETag");
  EXPECT_EQ(cb.Get(frame, on_model.auth())->get_header_value("ETag"), frame_tag);
  ASSERT_EQ(cb.Delete(model_path + "/mapping", model_auth)->status, 200);
  EXPECT_NE(ca.Get(frame, on_model.auth())->get_header_value("ETag"), frame_tag);
  ASSERT_EQ(ca.Delete("/api/v1/sessions/" + on_model.id, on_model.auth())->status, 204);
  ASSERT_EQ(ca.Delete(model_path, model_auth)->status, 204);
  EXPECT_EQ(cb.Get(model_path)->status, 404);

  // An export asked of a is polled and fetched on b.
  auto job =
      ca.Post(path + "/exports", s.auth(), R"({"format": "gif", "width": 48, "height": 48})", "application/json");
  ASSERT_EQ(job->status, 202);
  const std::string job_id = body_of(job)["id"];
  EXPECT_EQ(wait_for_job(cb, s, job_id)["state"], "done");
  EXPECT_EQ(cb.Get("/api/v1/jobs/" + job_id + "/result", s.auth())->body.substr(0, 6), "GIF89a");
}

}  // namespace
}  // namespace mien
