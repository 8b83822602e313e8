// Speech over HTTP: voices, visemes, stateless speech and audio, a session's clips with undo,
// If-Match, events and durability, and the sound track.
#include <fstream>
#include <iterator>
#include <set>

#include "api/api_support.hpp"
#include "mien/media/audio.hpp"

namespace mien {
namespace {

std::span<const uint8_t> bytes_of(const std::string& body) {
  return {reinterpret_cast<const uint8_t*>(body.data()), body.size()};
}

TEST_F(Api, VoicesAndVisemesAreListed) {
  const json voices = body_of(c.Get("/api/v1/voices"))["voices"];
  EXPECT_GT(voices.size(), 100u);
  std::set<std::string> languages;
  for (const json& v : voices) languages.insert(v["language"].get<std::string>());
  for (const char* l : {"en-us", "de", "fr-fr", "es", "it", "fi", "hi", "cmn"}) EXPECT_TRUE(languages.count(l)) << l;
  const json visemes = body_of(c.Get("/api/v1/visemes"))["visemes"];
  ASSERT_EQ(visemes.size(), 15u);
  EXPECT_EQ(visemes[0]["name"], "sil");
  EXPECT_EQ(visemes[1]["parameters"]["lippress"], 1.0);
}

TEST_F(Api, StatelessSpeechGivesPhonemesVisemesKeysAndAudio) {
  auto r = c.Post("/api/v1/speech", R"({"text":"Hello, my friend.","voice":"en-us","fps":30})", "application/json");
  ASSERT_EQ(r->status, 200);
  const json j = body_of(r);
  EXPECT_EQ(j["fps"], 30.0);
  EXPECT_GT(j["phonemes"].size(), 8u);
  EXPECT_NEAR(j["end"].get<double>(), j["duration"].get<double>() * 30.0, 1e-6);
  EXPECT_GT(j["keyframes"].size(), 8u);
  EXPECT_EQ(j["animation"]["speech"].size(), 1u);
  std::set<std::string> visemes;
  for (const json& v : j["visemes"]) visemes.insert(v["viseme"].get<std::string>());
  EXPECT_TRUE(visemes.count("PP")) << "the m of 'my'";
  // The animation it returns loads as a session's animation.
  const Created s = create(c, json{{"animation", j["animation"]}}.dump());
  EXPECT_EQ(body_of(c.Get("/api/v1/sessions/" + s.id + "/speech", s.auth()))["clips"].size(), 1u);

  auto wav = c.Post("/api/v1/speech.wav", R"({"text":"Hello, my friend."})", "application/json");
  ASSERT_EQ(wav->status, 200);
  EXPECT_EQ(wav->get_header_value("Content-Type"), "audio/wav");
  const auto audio = decode_audio(bytes_of(wav->body));
  ASSERT_TRUE(audio.ok());
  EXPECT_EQ(audio->sample_rate, 22050);
  EXPECT_NEAR(audio->seconds(), j["duration"].get<double>(), 0.02);
}

TEST_F(Api, BadSpeechInputIs422WithAPointerPerField) {
  auto r = c.Post("/api/v1/speech", R"({"text":"","voice":"xx-none","rate":10,"pitch":200})", "application/json");
  ASSERT_EQ(r->status, 422);
  const json problem = body_of(r);
  std::set<std::string> pointers;
  for (const json& e : problem["errors"]) pointers.insert(e["pointer"].get<std::string>());
  EXPECT_EQ(pointers, (std::set<std::string>{"/text", "/voice", "/rate", "/pitch"}));
  const std::string long_text = json{{"text", std::string(6000, 'a')}}.dump();
  auto too_long = c.Post("/api/v1/speech", long_text, "application/json");
  ASSERT_EQ(too_long->status, 422);
  EXPECT_EQ(body_of(too_long)["errors"][0]["pointer"], "/text");
  EXPECT_EQ(c.Post("/api/v1/speech", R"({"voice":"en-us"})", "application/json")->status, 422);
  EXPECT_EQ(c.Post("/api/v1/speech", R"({"text":"hi","colour":1})", "application/json")->status, 422);
  EXPECT_EQ(c.Post("/api/v1/speech", "{", "application/json")->status, 400);
}

TEST_F(Api, SpeechClipsFollowEachOtherUndoAndSurviveKillNine) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  auto first = c.Post(base + "/speech", s.auth(), R"({"text":"Hello there."})", "application/json");
  ASSERT_EQ(first->status, 201);
  const json one = body_of(first);
  EXPECT_EQ(first->get_header_value("Location"), base + "/speech/" + one["id"].get<std::string>());
  EXPECT_EQ(one["start"], 0.0);
  auto second = c.Post(base + "/speech", s.auth(), R"({"text":"And again.","rate":220})", "application/json");
  ASSERT_EQ(second->status, 201);
  const json two = body_of(second);
  EXPECT_DOUBLE_EQ(two["start"].get<double>(), one["end"].get<double>()) << "a new clip follows the last";
  // Overlaps are refused; If-Match with a stale revision is 412.
  auto overlap = c.Post(base + "/speech", s.auth(), R"({"text":"Overlap.","start":3})", "application/json");
  ASSERT_EQ(overlap->status, 422);
  EXPECT_EQ(body_of(overlap)["errors"][0]["pointer"], "/start");
  httplib::Headers stale = s.auth();
  stale.emplace("If-Match", "\"r1\"");
  EXPECT_EQ(c.Post(base + "/speech", stale, R"({"text":"Late."})", "application/json")->status, 412);
  // The sound track covers both clips from frame 0.
  auto audio = c.Get(base + "/audio.wav", s.auth());
  ASSERT_EQ(audio->status, 200);
  const auto track = decode_audio(bytes_of(audio->body));
  ASSERT_TRUE(track.ok());
  EXPECT_NEAR(track->seconds(), two["end"].get<double>() / 25.0, 0.05);
  httplib::Headers again = s.auth();
  again.emplace("If-None-Match", audio->get_header_value("ETag"));
  EXPECT_EQ(c.Get(base + "/audio.wav", again)->status, 304);
  // Undo removes the second clip; redo brings it back.
  EXPECT_EQ(c.Post(base + "/undo", s.auth(), "", "application/json")->status, 200);
  EXPECT_EQ(body_of(c.Get(base + "/speech", s.auth()))["clips"].size(), 1u);
  EXPECT_EQ(c.Post(base + "/redo", s.auth(), "", "application/json")->status, 200);
  EXPECT_EQ(c.Get(base + "/speech/" + two["id"].get<std::string>(), s.auth())->status, 200);
  // kill -9 and restart: the clips and the audio are back.
  server->stop(SIGKILL);
  server = std::make_unique<Server>(dir / "data");
  reconnect();
  Client& c2 = *client_;
  auto listed = c2.Get(base + "/speech", s.auth());
  ASSERT_TRUE(listed);
  const json clips = body_of(listed)["clips"];
  ASSERT_EQ(clips.size(), 2u) << listed->status << " " << listed->body;  // (once empty on PostgreSQL under load)
  EXPECT_EQ(clips[1]["phonemes"], two["phonemes"]);
  auto rebuilt = c2.Get(base + "/audio.wav", s.auth());
  ASSERT_EQ(rebuilt->status, 200);
  // espeak-ng varies a few milliseconds from run to run; the rebuilt track is fitted to the
  // stored phonemes, so it has the same length and the same loudness where each sound is.
  const auto again_track = decode_audio(bytes_of(rebuilt->body));
  ASSERT_TRUE(again_track.ok());
  ASSERT_EQ(again_track->samples.size(), track->samples.size());
  constexpr size_t kBin = 441;  // 20 ms
  double differ = 0, total = 0;
  for (size_t b = 0; b + kBin <= track->samples.size(); b += kBin) {
    double e1 = 0, e2 = 0;
    for (size_t i = b; i < b + kBin; ++i)
      e1 += std::abs(double(track->samples[i])), e2 += std::abs(double(again_track->samples[i]));
    differ += std::abs(e1 - e2);
    total += e1;
  }
  EXPECT_LT(differ / total, 0.15) << "the rebuilt audio's envelope differs from the first";
  // Delete, then the clip is gone.
  EXPECT_EQ(c2.Delete(base + "/speech/" + one["id"].get<std::string>(), s.auth())->status, 200);
  EXPECT_EQ(c2.Get(base + "/speech/" + one["id"].get<std::string>(), s.auth())->status, 404);
  EXPECT_EQ(c2.Delete(base + "/speech/nope", s.auth())->status, 404);
}

TEST_F(Api, TextThatCrashesEspeakIs422AndTheServerSpeaksOn) {
  // Found by the speech_text fuzzer: libespeak-ng 1.51 can die (SIGSEGV, SIGABRT) inside
  // espeak_Synth on this text in Hindi. Whether it does depends on the library's state, so
  // it is sent several times: every answer is a success or a 422 at /text, never a 5xx, and
  // the server speaks on after each.
  std::ifstream in(test::source_dir() / "tests/data/speech/espeak-crash.txt", std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  ASSERT_FALSE(text.empty());
  for (int attempt = 0; attempt < 6; ++attempt) {
    auto r = c.Post("/api/v1/speech", json{{"text", text}, {"voice", "hi"}, {"ssml", attempt % 2 == 0}}.dump(),
                    "application/json");
    ASSERT_TRUE(r);
    ASSERT_TRUE(r->status == 200 || r->status == 422) << r->status << " " << r->body;
    if (r->status == 422) {
      const json problem = body_of(r);
      EXPECT_EQ(problem["errors"][0]["pointer"], "/text");
      EXPECT_NE(problem["detail"].get<std::string>().find("espeak-ng crashed"), std::string::npos);
    }
    EXPECT_EQ(c.Post("/api/v1/speech", R"({"text":"Still here."})", "application/json")->status, 200);
  }
}

TEST_F(Api, AWorkerThatDiesIsReplacedAndTheNextTextIsSpoken) {
  // The worker is the server's child `mien speech-worker`; kill it between two requests (with
  // SIGKILL: under AddressSanitizer a SIGSEGV's report keeps it alive for a while, racing the
  // next request).
  ASSERT_EQ(c.Post("/api/v1/speech", R"({"text":"One."})", "application/json")->status, 200);
  // (A thread's children are listed under that thread: the worker's parent is an HTTP thread.)
  std::vector<pid_t> workers;
  for (const auto& task : std::filesystem::directory_iterator("/proc/" + std::to_string(server->pid()) + "/task")) {
    std::ifstream children(task.path() / "children");
    for (pid_t pid; children >> pid;) {
      std::ifstream cmdline("/proc/" + std::to_string(pid) + "/cmdline");
      const std::string args((std::istreambuf_iterator<char>(cmdline)), {});
      if (args.find("speech-worker") != std::string::npos) workers.push_back(pid);
    }
  }
  ASSERT_EQ(workers.size(), 1u) << "no speech worker under the server";
  ::kill(workers[0], SIGKILL);
  // Until it is dead (a zombie: the server reaps it on its next request).
  auto state = [&] {
    std::ifstream stat("/proc/" + std::to_string(workers[0]) + "/stat");
    std::string pid, name, s;
    stat >> pid >> name >> s;
    return s;
  };
  for (int i = 0; i < 300 && state() != "Z"; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  auto again = c.Post("/api/v1/speech", R"({"text":"Two."})", "application/json");
  ASSERT_EQ(again->status, 200) << again->body;
  EXPECT_GT(body_of(again)["phonemes"].size(), 2u);
}

TEST_F(Api, SpeechChangesReachTheEventStream) {
  const Created s = create(c);
  const std::string base = "/api/v1/sessions/" + s.id;
  std::string received;
  std::thread listener([&] {
    Client mine = server->client();
    mine.Get(base + "/events", s.auth(), [&](const char* data, size_t length) {
      received.append(data, length);
      return received.find("\"revision\":3") == std::string::npos;
    });
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  auto added = c.Post(base + "/speech", s.auth(), R"({"text":"Hi."})", "application/json");
  ASSERT_EQ(added->status, 201);
  ASSERT_EQ(c.Delete(base + "/speech/" + body_of(added)["id"].get<std::string>(), s.auth())->status, 200);
  listener.join();
  EXPECT_NE(received.find("data: {\"changed\":\"speech\",\"revision\":2}"), std::string::npos) << received;
  EXPECT_NE(received.find("data: {\"changed\":\"speech\",\"revision\":3}"), std::string::npos) << received;
}

}  // namespace
}  // namespace mien
