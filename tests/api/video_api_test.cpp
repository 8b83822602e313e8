// Video export jobs over HTTP: a session that speaks, exported as WebM (VP9 + Opus) and read
// back by ffprobe and ffmpeg; options, odd sizes and the errors each bad field gets.
#include <chrono>
#include <cmath>
#include <fstream>
#include <set>
#include <thread>

#include "api/api_support.hpp"
#include "mien/media/audio.hpp"
#include "unit/media_probe.hpp"

namespace mien {
namespace {

std::filesystem::path save(const std::filesystem::path& file, const std::string& body) {
  std::ofstream(file, std::ios::binary) << body;
  return file;
}

TEST_F(Api, AWebmExportOfASpeakingSessionHasItsPictureAndVoice) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  auto spoken = c.Post(base + "/speech", s.auth(), R"({"text":"Good morning. Here is the news, read by a face."})",
                       "application/json");
  ASSERT_EQ(spoken->status, 201) << spoken->body;
  const json animation = body_of(c.Get(base + "/animation", s.auth()));
  const double fps = animation["fps"];

  auto started =
      c.Post(base + "/exports", s.auth(), R"({"format":"webm","width":160,"height":128})", "application/json");
  ASSERT_EQ(started->status, 202) << started->body;
  const json job = body_of(started);
  std::vector<double> progress;
  const json done = wait_for_job(c, s, job["id"], &progress);
  ASSERT_EQ(done["state"], "done") << done.dump();
  EXPECT_EQ(done["frames_done"], job["frames_total"]);
  auto result = c.Get("/api/v1/jobs/" + job["id"].get<std::string>() + "/result", s.auth());
  ASSERT_EQ(result->status, 200);
  EXPECT_EQ(result->get_header_value("Content-Type"), "video/webm");
  EXPECT_NE(result->get_header_value("Content-Disposition").find("animation.webm"), std::string::npos);
  EXPECT_EQ(done["bytes"], result->body.size());

  const auto file = save(dir / "news.webm", result->body);
  const test::Probe probe = test::probe_media(file);
  ASSERT_TRUE(probe.stream("video") && probe.stream("audio")) << "two streams";
  EXPECT_EQ(probe.stream("video")->codec, "vp9");
  EXPECT_EQ(probe.stream("video")->width, 160);
  EXPECT_EQ(probe.stream("video")->frames, job["frames_total"].get<long>());
  EXPECT_EQ(probe.stream("audio")->codec, "opus");
  const double seconds = job["frames_total"].get<double>() / fps;
  EXPECT_NEAR(probe.duration, seconds, 1 / fps);
  // The sound is the session's audio.wav, encoded: as long, and as loud.
  const auto sound = test::decode_sound(file);
  EXPECT_NEAR(double(sound.size()) / 48000, seconds, 1 / fps);
  auto wav = c.Get(base + "/audio.wav", s.auth());
  auto reference = decode_audio({reinterpret_cast<const uint8_t*>(wav->body.data()), wav->body.size()});
  ASSERT_TRUE(reference.ok());
  auto rms = [](const auto& samples) {
    double sum = 0;
    for (auto v : samples) sum += double(v) * double(v);
    return std::sqrt(sum / double(samples.size()));
  };
  EXPECT_NEAR(rms(sound) / rms(reference->samples), 1.0, 0.15);
}

TEST_F(Api, WebmExportOptionsOddSizesAndAStillAnimation) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  ASSERT_EQ(
      c.Put(
           base + "/animation", s.auth(),
           R"({"format":"mien-animation","version":1,"fps":20,"keyframes":[{"frame":0,"parameters":{"smile":0}},{"frame":19,"parameters":{"smile":1}}]})",
           "application/json")
          ->status,
      200);
  // Odd sizes are kept; fps steps through the frames (20 frames at 20 fps, 10 at 10 fps).
  auto started = c.Post(base + "/exports", s.auth(),
                        R"({"format":"webm","width":101,"height":77,"fps":10,"crf":20,"speed":6})", "application/json");
  ASSERT_EQ(started->status, 202) << started->body;
  EXPECT_EQ(body_of(started)["frames_total"], 10);
  const std::string id = body_of(started)["id"];
  ASSERT_EQ(wait_for_job(c, s, id)["state"], "done");
  const auto file = save(dir / "odd.webm", c.Get("/api/v1/jobs/" + id + "/result", s.auth())->body);
  const test::Probe probe = test::probe_media(file);
  ASSERT_EQ(probe.streams.size(), 1u) << "no speech, no audio track";
  EXPECT_EQ(probe.streams[0].width, 101);
  EXPECT_EQ(probe.streams[0].height, 77);
  EXPECT_EQ(probe.streams[0].frames, 10);
  EXPECT_NEAR(probe.duration, 1.0, 0.1);
  // A bitrate target instead of constant quality.
  auto by_rate = c.Post(base + "/exports", s.auth(), R"({"format":"webm","bitrate":200})", "application/json");
  ASSERT_EQ(by_rate->status, 202) << by_rate->body;
  EXPECT_EQ(wait_for_job(c, s, body_of(by_rate)["id"])["state"], "done");
}

TEST_F(Api, BadWebmExportFieldsAre422WithTheirPointers) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  struct Case {
    const char* body;
    std::vector<std::string> pointers;
  };
  const Case cases[] = {
      {R"({"format":"webm","fps":0})", {"/fps"}},
      {R"({"format":"webm","fps":500})", {"/fps"}},
      {R"({"format":"webm","crf":99,"speed":1,"bitrate":1})", {"/crf", "/bitrate", "/speed"}},
      {R"({"format":"gif","crf":30})", {"/crf"}},
      {R"({"format":"png-frames","speed":8})", {"/speed"}},
      {R"({"format":"webm","width":8})", {"/width"}},
      {R"({"format":"webm","crf":"high"})", {"/crf"}},
  };
  for (const Case& k : cases) {
    auto r = c.Post(base + "/exports", s.auth(), k.body, "application/json");
    ASSERT_EQ(r->status, 422) << k.body << " " << r->body;
    std::set<std::string> got;
    const json problem = body_of(r);
    for (const auto& e : problem["errors"]) got.insert(e["pointer"].get<std::string>());
    EXPECT_EQ(got, std::set<std::string>(k.pointers.begin(), k.pointers.end())) << k.body << " " << r->body;
  }
  auto gif_crf = c.Post(base + "/exports", s.auth(), R"({"format":"gif","crf":30})", "application/json");
  EXPECT_EQ(body_of(gif_crf)["errors"][0]["message"], "is for webm exports only");
}

}  // namespace
}  // namespace mien
