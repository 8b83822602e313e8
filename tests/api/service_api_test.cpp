// The server as a whole: health, the OpenAPI document and its operations, limits, metrics, CORS,
// threads and signals, the API key, and bodies that are not what a route takes.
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

TEST_F(Api, HealthModelAndExpressions) {
  auto health = c.Get("/api/v1/health");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  EXPECT_EQ(body_of(health)["status"], "ok");
  const json model = body_of(c.Get("/api/v1/model"));
  EXPECT_EQ(model["parameters"].size(), test::default_model()->parameters.size());
  EXPECT_EQ(body_of(c.Get("/api/v1/expressions"))["expressions"].size(), 7u);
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

TEST_F(Api, MetricsCountRequestsByRouteAndStatus) {
  c.Get("/api/v1/health");
  c.Get("/api/v1/sessions/0123456789abcdef0123456789abcdef");
  // A request is counted after its answer is sent (its duration is part of the line), so the
  // client can be a moment ahead of the counters, and the two need not be counted in the order
  // they were sent (a clean run saw the 404 counted first): read them until both are in.
  const std::string health = "mien_http_requests_total{method=\"GET\",route=\"/api/v1/health\",status=\"200\"} 1";
  auto both_in = [&](const std::string& body) {
    return body.find("status=\"404\"} 1") != std::string::npos && body.find(health) != std::string::npos;
  };
  auto m = c.Get("/metrics");
  for (int i = 0; i < 100 && m && !both_in(m->body); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    m = c.Get("/metrics");
  }
  ASSERT_EQ(m->status, 200);
  EXPECT_NE(m->body.find(health), std::string::npos) << m->body;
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

// Large answers go gzipped to a client that accepts gzip, also when it accepts Brotli too (as
// every browser does): httplib's Brotli costs over a second per megabyte (docs/performance.md).
TEST_F(Api, LargeAnswersAreGzippedEvenWhenBrotliIsAccepted) {
  Client raw = server->client();
  raw.set_decompress(false);
  const std::string mesh = "/api/v1/models/default/mesh";
  auto plain = c.Get(mesh);
  ASSERT_TRUE(plain);
  ASSERT_EQ(plain->status, 200);
  for (const char* accepted : {"gzip, deflate, br", "br;q=1.0, gzip;q=0.8", "gzip"}) {
    auto r = raw.Get(mesh, {{"Accept-Encoding", accepted}});
    ASSERT_TRUE(r) << accepted;
    EXPECT_EQ(r->get_header_value("Content-Encoding"), "gzip") << accepted;
    EXPECT_LT(r->body.size(), plain->body.size() / 2) << accepted;
    EXPECT_EQ(r->body.substr(0, 2), "\x1f\x8b") << accepted;  // the gzip magic number
  }
  // Brotli alone: the answer is not compressed (identity is always acceptable, RFC 9110 §12.5.3).
  auto brotli_only = raw.Get(mesh, {{"Accept-Encoding", "br"}});
  ASSERT_TRUE(brotli_only);
  EXPECT_EQ(brotli_only->get_header_value("Content-Encoding"), "");
  EXPECT_EQ(brotli_only->body, plain->body);
  // And the client that decompresses gets the same JSON.
  auto decoded = c.Get(mesh, {{"Accept-Encoding", "gzip, deflate, br"}});
  ASSERT_TRUE(decoded);
  EXPECT_EQ(decoded->body, plain->body);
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

TEST_F(Api, AnApiKeyGuardsSessionCreation) {
  Server guarded(dir / "guarded", {"--api-key", "secret"});
  Client g = guarded.client();
  EXPECT_EQ(g.Post("/api/v1/sessions", "", "application/json")->status, 401);
  EXPECT_EQ(g.Post("/api/v1/sessions", {{"X-API-Key", "secret"}}, "", "application/json")->status, 201);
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

}  // namespace
}  // namespace mien
