// Frames: a session's, stateless ones, the render queue and its workers, and export jobs.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <atomic>
#include <csignal>
#include <fstream>
#include <map>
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
  EXPECT_EQ(body_of(side)["scene"]["camera"],
            (json{{"azimuth", 90.0}, {"elevation", 0.0}, {"framing", "bust"}, {"zoom", 1.0}}));
  const std::string profile = c.Get(base + "/frame.png?width=64&height=64", s.auth())->body;
  EXPECT_FALSE(profile == front);
  // Zoom comes in on what the framing shows, and is kept with the rest of the camera.
  auto closer = c.Patch(base + "/scene", s.auth(), R"({"camera":{"zoom":2}})", "application/json");
  ASSERT_EQ(closer->status, 200) << closer->body;
  EXPECT_EQ(body_of(closer)["scene"]["camera"]["azimuth"], 90.0);
  EXPECT_EQ(body_of(closer)["scene"]["camera"]["zoom"], 2.0);
  EXPECT_FALSE(c.Get(base + "/frame.png?width=64&height=64", s.auth())->body == profile);
  auto too_close = c.Patch(base + "/scene", s.auth(), R"({"camera":{"zoom":8}})", "application/json");
  ASSERT_EQ(too_close->status, 422);
  EXPECT_EQ(body_of(too_close)["errors"][0]["pointer"], "/camera/zoom") << too_close->body;
  EXPECT_EQ(c.Patch(base + "/scene", s.auth(), R"({"camera":{"zoom":1}})", "application/json")->status, 200);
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

// Framing: in the scene, on a frame's query, in a stateless render's scene and in an export.
TEST_F(Api, FramingsCloseInOnTheFaceEverywhereAFrameIsDrawn) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  auto decode = [](const std::string& body) {
    auto image = decode_image(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(body.data()), body.size()));
    EXPECT_TRUE(image.ok());
    return image.ok() ? std::move(image).value() : Image{};
  };
  // How many pixels are not the background: a closer framing fills more of the picture.
  auto covered = [](const Image& image) {
    int n = 0;
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) n += std::abs(int(image.pixel(x, y)[0]) - 41) > 6;
    return n;
  };
  std::map<std::string, int> coverage;
  std::map<std::string, std::string> etags;
  for (const char* f : {"face", "head", "bust"}) {
    auto frame = c.Get(base + "/frame.png?width=96&height=96&framing=" + f, s.auth());
    ASSERT_EQ(frame->status, 200) << frame->body;
    coverage[f] = covered(decode(frame->body));
    etags[f] = frame->get_header_value("ETag");
  }
  EXPECT_GT(coverage["face"], coverage["head"]);
  EXPECT_GT(coverage["head"], coverage["bust"]);
  EXPECT_NE(etags["face"], etags["bust"]) << "a framing is another picture, with its own ETag";
  // The bust is the default; the scene can choose another, and the query overrides it.
  const std::string bust = c.Get(base + "/frame.png?width=96&height=96", s.auth())->body;
  auto close = c.Patch(base + "/scene", s.auth(), R"({"camera":{"framing":"face"}})", "application/json");
  ASSERT_EQ(close->status, 200) << close->body;
  EXPECT_EQ(body_of(close)["scene"]["camera"]["framing"], "face");
  EXPECT_EQ(body_of(c.Get(base, s.auth()))["scene"]["camera"]["framing"], "face");
  EXPECT_EQ(covered(decode(c.Get(base + "/frame.png?width=96&height=96", s.auth())->body)), coverage["face"]);
  EXPECT_EQ(c.Get(base + "/frame.png?width=96&height=96&framing=bust", s.auth())->body, bust);
  // Bad framings are named.
  auto bad_query = c.Get(base + "/frame.png?framing=close", s.auth());
  ASSERT_EQ(bad_query->status, 422);
  EXPECT_EQ(body_of(bad_query)["errors"][0]["pointer"], "/framing");
  EXPECT_EQ(body_of(bad_query)["errors"][0]["message"], "must be one of face, head, bust");
  auto bad_scene = c.Patch(base + "/scene", s.auth(), R"({"camera":{"framing":7}})", "application/json");
  ASSERT_EQ(bad_scene->status, 422);
  EXPECT_EQ(body_of(bad_scene)["errors"][0]["pointer"], "/camera/framing");
  EXPECT_EQ(body_of(c.Get(base, s.auth()))["scene"]["camera"]["framing"], "face") << "a refused patch changes nothing";
  // A stateless render's scene frames the same way.
  auto stateless =
      c.Post("/api/v1/render", R"({"scene":{"camera":{"framing":"face"}},"width":96,"height":96})", "application/json");
  ASSERT_EQ(stateless->status, 200) << stateless->body;
  EXPECT_EQ(covered(decode(stateless->body)), coverage["face"]);
  // An export takes the scene's framing, or its own.
  c.Put(
      base + "/animation", s.auth(),
      R"({"format":"mien-animation","version":1,"fps":20,"keyframes":[{"frame":0,"parameters":{"jawangle":0}},{"frame":1,"parameters":{"jawangle":20}}]})",
      "application/json");
  auto exported = [&](const std::string& body) {
    auto started = c.Post(base + "/exports", s.auth(), body, "application/json");
    EXPECT_EQ(started->status, 202) << started->body;
    const std::string job = body_of(started)["id"];
    for (int i = 0; i < 600; ++i) {
      const json status = body_of(c.Get("/api/v1/jobs/" + job, s.auth()));
      if (status["state"] == "done" || status["state"] == "failed") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    const std::string tar = c.Get("/api/v1/jobs/" + job + "/result", s.auth())->body;
    // The first member's data starts after its 512-byte header; its size is octal at 124.
    const size_t size = std::stoul(tar.substr(124, 11), nullptr, 8);
    return covered(decode(tar.substr(512, size)));
  };
  EXPECT_EQ(exported(R"({"format":"png-frames","width":96,"height":96,"to":0})"), coverage["face"]);
  EXPECT_EQ(exported(R"({"format":"png-frames","width":96,"height":96,"to":0,"framing":"bust"})"), coverage["bust"]);
  auto bad_export = c.Post(base + "/exports", s.auth(), R"({"format":"glb","framing":"face"})", "application/json");
  ASSERT_EQ(bad_export->status, 422);
  EXPECT_EQ(body_of(bad_export)["errors"][0]["pointer"], "/framing");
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
  Server pool(dir / "pool", {"--threads", "24", "--render-workers", "2", "--warm-up"});
  Client setup = pool.client();
  // Both workers drew a frame before the server answered its first request (mien serve warms
  // them up), so that no client's first frame pays for a GL context and its shaders.
  {
    const std::string metrics = setup.Get("/metrics")->body;
    const auto at = metrics.find("\nmien_renderers ");
    ASSERT_NE(at, std::string::npos) << metrics;
    EXPECT_EQ(std::stoi(metrics.substr(at + 16)), 2);
  }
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

}  // namespace
}  // namespace mien
