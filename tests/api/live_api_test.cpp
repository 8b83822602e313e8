// The live channel (docs/live.md) against the real server: text in pieces spoken clause by
// clause, the face and the audio on one clock, interrupts, the handshake's refusals, bad
// messages, bounds, recording into the session, the model's shapes and vertices, and a server
// that stops. Audio in: live_audio_api_test.cpp.
#include <algorithm>
#include <cstring>
#include <map>
#include <set>

#include "api/live_support.hpp"
#include "mien/io/arkit.hpp"
#include "mien/model/deform.hpp"
#include "mien/speech/speech.hpp"

namespace mien {
namespace {

TEST_F(Api, LiveTextInPiecesIsSpokenClauseByClauseWithAudioFaceAndEventsOnOneClock) {
  const Created s = create(c);
  LiveClient live;
  json ready;
  ASSERT_TRUE(open_live(live, server->port(), s, &ready)) << live.status << " " << live.body;
  EXPECT_EQ(live.protocol, "mien.live.v1");
  EXPECT_EQ(ready["fps"], 30.0);
  EXPECT_EQ(ready["sample_rate"], kSpeechSampleRate);
  // A language model's tokens: the first clause ends at "there, " and is spoken before the rest.
  for (const char* piece : {"Hel", "lo the", "re, ", "how are", " you to", "day?"})
    live.send({{"type", "text"}, {"text", piece}});
  live.send({{"type", "end"}});
  std::vector<Message> seen;
  ASSERT_TRUE(live.read_until("ended", seen)) << "the stream did not end";
  EXPECT_FALSE(live.read());
  EXPECT_EQ(live.close_code, 1000);

  const auto utterances = texts_of(seen, "utterance");
  ASSERT_EQ(utterances.size(), 2u);
  EXPECT_EQ(utterances[0]["text"], "Hello there,");
  EXPECT_EQ(utterances[1]["text"], "how are you today?");
  EXPECT_GE(utterances[1]["start"].get<double>(), utterances[0]["end"].get<double>() - 1e-6) << "one after another";
  const double speech_start = utterances[0]["start"], speech_end = utterances[1]["end"];

  // The audio: chunks on the same clock, in order and without gaps, as long as the speech.
  double audio_next = speech_start;
  size_t samples = 0;
  for (const Message& m : seen)
    if (m.binary) {
      ASSERT_EQ(m.data.substr(0, 4), "PCM1");
      EXPECT_EQ(m.audio_rate(), uint32_t(kSpeechSampleRate));
      if (std::abs(m.audio_time() - audio_next) > 1e-3) {
        EXPECT_NEAR(m.audio_time(), utterances[1]["start"].get<double>(), 1e-3) << "a chunk starts a new utterance";
      }
      audio_next = m.audio_time() + double(m.audio_samples()) / kSpeechSampleRate;
      samples += m.audio_samples();
    }
  EXPECT_NEAR(double(samples) / kSpeechSampleRate, speech_end - speech_start, 0.05);

  // The face: a frame every 1/30 s, never a gap, and the mouth moves while speaking only.
  const auto frames = texts_of(seen, "frame");
  ASSERT_GT(frames.size(), size_t((speech_end - speech_start) * 30 * 0.9));
  double jaw_low = 1e9, jaw_high = -1e9, jaw_before = frames.front()["parameters"]["jawangle"];
  for (size_t i = 0; i < frames.size(); ++i) {
    const double t = frames[i]["t"], jaw = frames[i]["parameters"]["jawangle"];
    if (i > 0) {
      // (Generous: the sanitizer build on a busy machine; bench/live/latency.mjs times it.)
      EXPECT_LT(t - frames[i - 1]["t"].get<double>(), 0.25) << "a gap in the frames at " << t;
    }
    if (t > speech_start && t < speech_end) jaw_low = std::min(jaw_low, jaw), jaw_high = std::max(jaw_high, jaw);
    if (t < speech_start - 0.15) {
      EXPECT_DOUBLE_EQ(jaw, jaw_before) << "the mouth moved before the speech";
    }
  }
  EXPECT_GT(jaw_high - jaw_low, 3.0) << "the jaw hardly moved while speaking";

  // Words and visemes at their times, within their utterance.
  const auto words = texts_of(seen, "word");
  std::vector<std::string> said;
  for (const json& w : words) said.push_back(w["text"]);
  EXPECT_EQ(said, (std::vector<std::string>{"Hello", "there", "how", "are", "you", "today"}));
  const auto visemes = texts_of(seen, "viseme");
  ASSERT_GT(visemes.size(), 10u);
  for (size_t i = 1; i < visemes.size(); ++i) EXPECT_GE(visemes[i]["t"], visemes[i - 1]["t"]);
  // One turn when the second clause is ready before the first ends (it is, but for a slow machine).
  EXPECT_GE(texts_of(seen, "speaking").size(), 1u);
  EXPECT_EQ(texts_of(seen, "idle").size(), texts_of(seen, "speaking").size());
}

TEST_F(Api, LiveInterruptStopsTheAudioAndRestsTheMouthAtOnce) {
  const Created s = create(c);
  LiveClient live;
  ASSERT_TRUE(open_live(live, server->port(), s));
  live.send({{"type", "text"},
             {"text",
              "This is a long sentence that goes on and on, so that there is time to interrupt it. And "
              "another one waits behind it."}});
  std::vector<Message> seen;
  ASSERT_TRUE(live.read_until("speaking", seen));
  ASSERT_TRUE(live.read_until("viseme", seen));  // well into the first words
  live.send({{"type", "interrupt"}});
  const auto interrupted = live.read_until("interrupted", seen);
  ASSERT_TRUE(interrupted);
  const double cut = (*interrupted)["t"];
  std::vector<Message> after;
  ASSERT_TRUE(live.read_until("idle", after, std::chrono::seconds(5))) << "no idle after the interrupt";
  for (int i = 0; i < 12; ++i)
    if (auto m = live.read()) after.push_back(*m);
  const double rest = texts_of(seen, "frame").front()["parameters"]["jawangle"];
  size_t frames_after = 0;
  for (const Message& m : after) {
    EXPECT_FALSE(m.binary) << "audio was sent after the interrupt";
    if (m.binary) continue;
    const json j = m.json();
    EXPECT_NE(j["type"], "viseme");
    EXPECT_NE(j["type"], "utterance") << "the clause queued behind was spoken";
    if (j["type"] == "frame" && j["t"].get<double>() > cut + 0.1) {
      ++frames_after;
      EXPECT_DOUBLE_EQ(j["parameters"]["jawangle"].get<double>(), rest) << "the mouth is not at rest at " << j["t"];
    }
  }
  EXPECT_GT(frames_after, 5u);
  // The stream goes on: new text is spoken.
  live.send({{"type", "text"}, {"text", "Sorry, go on."}});
  std::vector<Message> more;
  const auto next = live.read_until("utterance", more);
  ASSERT_TRUE(next);
  EXPECT_EQ((*next)["text"], "Sorry,");
}

TEST_F(Api, LiveFramesFollowTheSessionsParametersAndEndWithTheSession) {
  const Created s = create(c);
  LiveClient live;
  ASSERT_TRUE(open_live(live, server->port(), s));
  auto changed = c.Patch("/api/v1/sessions/" + s.id + "/parameters", s.auth(), R"({"smile": 0.8})", "application/json");
  ASSERT_TRUE(changed);
  ASSERT_EQ(changed->status, 200);
  const auto asked = std::chrono::steady_clock::now();
  bool smiling = false;
  while (!smiling && std::chrono::steady_clock::now() - asked < std::chrono::seconds(3)) {
    auto m = live.read();
    ASSERT_TRUE(m);
    if (!m->binary && m->json()["type"] == "frame")
      smiling = std::abs(m->json()["parameters"]["smile"].get<double>() - 0.8) < 1e-6;
  }
  EXPECT_TRUE(smiling) << "the frames did not follow the session's smile";
  ASSERT_EQ(c.Delete("/api/v1/sessions/" + s.id, s.auth())->status, 204);
  while (live.read(std::chrono::seconds(3))) {
  }
  EXPECT_EQ(live.close_code, 1008);
  EXPECT_NE(live.close_reason.find("deleted"), std::string::npos);
}

TEST_F(Api, LiveHandshakesWithoutTheRightTokenOriginOrUpgradeAreRefusedWithProblems) {
  const Created s = create(c);
  struct Case {
    std::string name;
    std::string target;
    std::vector<std::pair<std::string, std::string>> headers;
    int status;
  };
  const std::vector<Case> cases = {
      {"no token", live_path(s), {}, 401},
      {"a wrong token", live_path(s), {{"Sec-WebSocket-Protocol", "mien.live.v1, bearer.nope"}}, 403},
      {"no such session",
       "/api/v1/sessions/0123456789abcdef0123456789abcdef/live",
       {{"Authorization", "Bearer x"}},
       404},
      {"another subprotocol", live_path(s), {{"Sec-WebSocket-Protocol", "chat, bearer." + s.token}}, 400},
      {"another site's page",
       live_path(s),
       {{"Origin", "http://evil.example"}, {"Authorization", "Bearer " + s.token}},
       403},
  };
  for (const Case& k : cases) {
    LiveClient live;
    EXPECT_FALSE(open_logged(live, server->port(), k.target, k.headers)) << k.name;
    EXPECT_EQ(live.status, k.status) << k.name << ": " << live.body;
    const json problem = json::parse(live.body, nullptr, false);
    EXPECT_EQ(problem.value("status", 0), k.status) << k.name << ": " << live.body;
    EXPECT_FALSE(problem.value("detail", "").empty()) << k.name;
  }
  // The header works as well as the subprotocol, and the server's own pages may connect.
  LiveClient own;
  EXPECT_TRUE(own.open(
      server->port(), live_path(s),
      {{"Authorization", "Bearer " + s.token}, {"Origin", "http://127.0.0.1:" + std::to_string(server->port())}}))
      << own.status << " " << own.body;
  EXPECT_EQ(own.protocol, "") << "no subprotocol offered, none chosen";
  // An upgrade on a connection kept alive from an earlier request (as nginx's upstreams are).
  LiveClient reused;
  EXPECT_TRUE(reused.open(server->port(), live_path(s), {{"Authorization", "Bearer " + s.token}}, "/api/v1/health"))
      << reused.status << " " << reused.body;
  EXPECT_EQ(reused.first_status, 200);
  ASSERT_TRUE(reused.read());
  // A plain GET of the channel is told what it is.
  auto plain = c.Get(live_path(s), s.auth());
  ASSERT_TRUE(plain);
  EXPECT_EQ(plain->status, 426);
  EXPECT_EQ(plain->get_header_value("Upgrade"), "websocket");
  EXPECT_EQ(body_of(plain)["status"], 426);
  EXPECT_NE(body_of(plain)["detail"].get<std::string>().find("WebSocket"), std::string::npos);
  // And the rest of the API is served as before on the same port.
  EXPECT_EQ(c.Get("/api/v1/sessions/" + s.id, s.auth())->status, 200);
}

TEST_F(Api, LiveBadMessagesGetErrorsNamingTheFieldAndTheStreamGoesOn) {
  const Created s = create(c);
  LiveClient live;
  ASSERT_TRUE(open_live(live, server->port(), s));
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"nope", ""},
      {"[1]", ""},
      {R"({"type":"dance"})", "/type"},
      {R"({"type":"text"})", "/text"},
      {R"({"type":"text","text":"hi","colour":"red"})", "/colour"},
      {R"({"type":"configure","rate":9999})", "/rate"},
      {R"({"type":"configure","voice":"xx-nowhere"})", "/voice"},
      {R"({"type":"configure","outputs":["vertices?"]})", "/outputs"},
      {R"({"type":"configure","fps":0})", "/fps"},
  };
  for (const auto& [message, pointer] : bad) {
    live.send_text(message);
    std::vector<Message> seen;
    const auto error = live.read_until("error", seen);
    ASSERT_TRUE(error) << message;
    ASSERT_FALSE((*error)["errors"].empty()) << message;
    EXPECT_EQ((*error)["errors"][0]["pointer"], pointer) << message << ": " << error->dump();
    EXPECT_FALSE((*error)["errors"][0]["message"].get<std::string>().empty());
  }
  live.send({{"type", "configure"}, {"voice", "en-gb"}, {"rate", 200}, {"outputs", {"parameters", "arkit"}}});
  std::vector<Message> seen;
  const auto configured = live.read_until("configured", seen);
  ASSERT_TRUE(configured);
  EXPECT_EQ((*configured)["voice"], "en-gb");
  live.send({{"type", "text"}, {"text", "Still here."}});
  ASSERT_TRUE(live.read_until("speaking", seen));
  const auto frame = live.read_until("frame", seen);
  ASSERT_TRUE(frame);
  EXPECT_EQ((*frame)["arkit"].size(), kArkitShapeCount);
  EXPECT_TRUE((*frame)["arkit"].contains("jawOpen"));
  // Too much text waiting is refused piece by piece; a message past the limit closes with 1009.
  live.send({{"type", "text"}, {"text", std::string(kMaxSpeechTextBytes + 1, 'a')}});
  const auto full = live.read_until("error", seen);
  ASSERT_TRUE(full);
  EXPECT_EQ((*full)["errors"][0]["pointer"], "/text");
  live.send_text(std::string((1 << 20) + 1, ' '));
  while (live.read()) {
  }
  EXPECT_EQ(live.close_code, 1009);
}

TEST_F(Api, LiveStreamsRecordedIntoTheSessionBecomeItsSpeechClips) {
  const Created s = create(c);
  LiveClient live;
  ASSERT_TRUE(open_live(live, server->port(), s));
  live.send({{"type", "configure"}, {"record", true}});
  live.send({{"type", "text"}, {"text", "First words. Then more."}});
  live.send({{"type", "end"}});
  std::vector<Message> seen;
  ASSERT_TRUE(live.read_until("ended", seen));
  EXPECT_EQ(texts_of(seen, "recorded").size(), 2u);
  const json session = body_of(c.Get("/api/v1/sessions/" + s.id, s.auth()));
  const json clips = session["animation"]["speech"];
  ASSERT_EQ(clips.size(), 2u) << session.dump();
  EXPECT_EQ(clips[0]["text"], "First words.");
  EXPECT_EQ(clips[1]["text"], "Then more.");
  EXPECT_NEAR(clips[0]["start"].get<double>(), 0.0, 1e-9) << "the first clip starts the animation";
  EXPECT_GT(clips[1]["start"].get<double>(), clips[0]["start"].get<double>());
  // Exported like any other speech: its sound track.
  auto wav = c.Get("/api/v1/sessions/" + s.id + "/audio.wav", s.auth());
  ASSERT_TRUE(wav);
  EXPECT_EQ(wav->status, 200);
  EXPECT_GT(wav->body.size(), 20000u);
}

// The speaker's face moves with live text as with a clip: brows, nods, gaze and blinks from each
// clause's prosody; `configure` {behaviour} turns it off; recorded clips keep its prosody.
TEST_F(Api, LiveSpeechMovesTheSpeakersFaceUnlessConfiguredOff) {
  const Created s = create(c);
  auto range_of = [](const std::vector<Message>& seen, const char* name) {
    double low = INFINITY, high = -INFINITY;
    for (const json& f : texts_of(seen, "frame")) {
      low = std::min(low, f["parameters"][name].get<double>());
      high = std::max(high, f["parameters"][name].get<double>());
    }
    return high - low;
  };
  {
    LiveClient live;
    ASSERT_TRUE(open_live(live, server->port(), s));
    live.send({{"type", "configure"}, {"record", true}, {"behaviour", {{"amount", 1.5}}}});
    live.send({{"type", "text"}, {"text", "Do you know the way to the station? It is past the old bridge."}});
    live.send({{"type", "end"}});
    std::vector<Message> seen;
    ASSERT_TRUE(live.read_until("ended", seen));
    ASSERT_EQ(texts_of(seen, "configured").at(0)["behaviour"], (json{{"enabled", true}, {"amount", 1.5}, {"seed", 0}}));
    EXPECT_GT(range_of(seen, "eyebrow"), 0.2) << "brows";
    EXPECT_GT(range_of(seen, "xangle"), 3.0) << "nods";
    EXPECT_GT(range_of(seen, "yangle"), 1.0) << "turns";
    const json clips = body_of(c.Get("/api/v1/sessions/" + s.id, s.auth()))["animation"]["speech"];
    ASSERT_EQ(clips.size(), 2u);
    EXPECT_FALSE(clips[0]["prosody"].empty());
    EXPECT_EQ(clips[0]["behaviour"]["amount"], 1.5);
  }
  LiveClient live;
  ASSERT_TRUE(open_live(live, server->port(), s));
  live.send({{"type", "configure"}, {"behaviour", {{"enabled", false}}}});
  live.send({{"type", "text"}, {"text", "Do you know the way to the station?"}, {"flush", true}});
  std::vector<Message> seen;
  ASSERT_TRUE(live.read_until("idle", seen));
  EXPECT_GT(range_of(seen, "jawangle"), 5.0) << "the mouth speaks";
  EXPECT_LT(range_of(seen, "eyebrow"), 1e-9) << "no brows";
  EXPECT_LT(range_of(seen, "xangle"), 1.5) << "idle life's drift only";
  live.send({{"type", "configure"}, {"behaviour", {{"amount", 9}}}});
  ASSERT_TRUE(live.read_until("error", seen));
  EXPECT_EQ(texts_of(seen, "error").back()["errors"][0]["pointer"], "/behaviour/amount");
}

// Marks work in live text as in a clip's: a [mark] reaches into the clauses after its own, an
// emoji colours its clause, unknown marks are reported per utterance and never spoken, and the
// frames wear the expressions under the speech; recorded clips keep them.
TEST_F(Api, LiveTextMarksChooseExpressionsAcrossClauses) {
  const Created s = create(c);
  LiveClient live;
  ASSERT_TRUE(open_live(live, server->port(), s));
  live.send({{"type", "configure"}, {"record", true}, {"behaviour", {{"enabled", false}}}});
  // In pieces, a mark split between two of them.
  live.send({{"type", "text"}, {"text", "[hap"}});
  live.send({{"type", "text"}, {"text", "py] We won the cup. And the crowd sang all night. [laughs] "}});
  live.send({{"type", "text"}, {"text", "Then it rained 😢. [neutral] That was all."}});
  live.send({{"type", "end"}});
  std::vector<Message> seen;
  ASSERT_TRUE(live.read_until("ended", seen));
  const auto utterances = texts_of(seen, "utterance");
  ASSERT_EQ(utterances.size(), 4u);
  auto names = [](const json& u) {
    std::vector<std::string> out;
    for (const json& e : u["expressions"]) out.push_back(e["name"]);
    return out;
  };
  EXPECT_EQ(names(utterances[0]), std::vector<std::string>{"happy"});
  EXPECT_EQ(names(utterances[1]), std::vector<std::string>{"happy"}) << "the mark reaches the next clause";
  EXPECT_EQ(utterances[1]["text"], "And the crowd sang all night.");
  EXPECT_EQ(names(utterances[2]), std::vector<std::string>{"sad"});
  ASSERT_EQ(utterances[2]["unknown_marks"].size(), 1u) << utterances[2].dump();
  EXPECT_EQ(utterances[2]["unknown_marks"][0]["mark"], "[laughs]");
  EXPECT_TRUE(names(utterances[3]).empty()) << "[neutral] ended it";
  for (const json& u : utterances)
    for (const json& w : u["words"]) {
      const std::string word = w["text"];
      EXPECT_TRUE(word.find("happy") == std::string::npos && word.find("laughs") == std::string::npos) << word;
    }
  // The frames smile through the first two clauses and frown in the third.
  auto smile_between = [&](double from, double to) {
    double total = 0;
    int n = 0;
    for (const json& f : texts_of(seen, "frame"))
      if (f["t"].get<double>() > from && f["t"].get<double>() < to)
        total += f["parameters"]["smile"].get<double>(), ++n;
    return n ? total / n : 0.0;
  };
  EXPECT_GT(smile_between(utterances[1]["start"].get<double>(), utterances[1]["end"].get<double>()), 0.7);
  EXPECT_LT(smile_between(utterances[2]["start"].get<double>() + 0.3, utterances[2]["end"].get<double>()), -0.3);
  const json clips = body_of(c.Get("/api/v1/sessions/" + s.id, s.auth()))["animation"]["speech"];
  ASSERT_EQ(clips.size(), 4u);
  EXPECT_EQ(clips[1]["expressions"][0]["name"], "happy");
}

TEST_F(Api, LiveFramesCarryTheModelsShapeWeightsAndQuantisedVerticesOnRequest) {
  const Created s = create(c);
  const FaceModel& model = *test::default_model();
  const size_t n = model.vertex_count();
  LiveClient live;
  ASSERT_TRUE(open_live(live, server->port(), s));
  live.send({{"type", "configure"}, {"outputs", {"parameters", "shapes", "vertices"}}});
  std::vector<Message> seen;
  const auto configured = live.read_until("configured", seen);
  ASSERT_TRUE(configured);
  EXPECT_EQ((*configured)["vertex_bytes_per_second"], std::lround((40.0 + 9.0 * double(n)) * 30));
  // A frame's vertices are its parameters' deformed mesh, to within the quantisation.
  seen.clear();
  const auto values_json = live.read_until("frame", seen);
  ASSERT_TRUE(values_json);
  ParameterValues values;
  for (const Parameter& p : model.parameters) values.push_back((*values_json)["parameters"][p.name].get<double>());
  auto deformed = deform(model, values);
  ASSERT_TRUE(deformed.ok());
  std::vector<float> rest;
  for (const glm::vec3& p : deformed->positions) rest.insert(rest.end(), {p.x, p.y, p.z});
  for (const glm::vec3& p : deformed->normals) rest.insert(rest.end(), {p.x, p.y, p.z});
  std::optional<Message> vertices;
  for (int i = 0; i < 4 && !vertices; ++i)
    if (auto m = live.read(); m && m->binary) vertices = m;
  ASSERT_TRUE(vertices) << "no vertices after a frame";
  ASSERT_EQ(vertices->data.substr(0, 4), "VTX1");
  ASSERT_EQ(vertices->data.size(), 40 + 9 * n);
  uint32_t count = 0;
  float origin[3], step[3];
  std::memcpy(&count, vertices->data.data() + 12, 4);
  std::memcpy(origin, vertices->data.data() + 16, 12);
  std::memcpy(step, vertices->data.data() + 28, 12);
  EXPECT_EQ(count, n);
  double worst_position = 0, worst_normal = 0;
  for (size_t i = 0; i < n * 3; ++i) {
    uint16_t q = 0;
    std::memcpy(&q, vertices->data.data() + 40 + i * 2, 2);
    worst_position =
        std::max(worst_position, std::abs(double(origin[i % 3]) + q * double(step[i % 3]) - rest[i]) / step[i % 3]);
    const auto nq = static_cast<int8_t>(vertices->data[40 + n * 6 + i]);
    worst_normal = std::max(worst_normal, std::abs(nq / 127.0 - rest[n * 3 + i]));
  }
  EXPECT_LE(worst_position, 1.0) << "positions are off by more than a step";
  EXPECT_LE(worst_normal, 0.5 / 127 + 1e-3);
  const json first = texts_of(seen, "frame").back();
  EXPECT_FALSE(first.contains("arkit")) << "only what was asked for";
  ASSERT_TRUE(first.contains("shapes"));
  ASSERT_FALSE(first["shapes"].empty());

  // Speech moves the shapes and the vertices.
  live.send({{"type", "text"}, {"text", "Bob opened the map."}, {"flush", true}});
  std::vector<Message> speaking;
  ASSERT_TRUE(live.read_until("idle", speaking));
  std::map<std::string, std::pair<double, double>> range;
  for (const json& f : texts_of(speaking, "frame"))
    for (const auto& [name, w] : f["shapes"].items()) {
      auto [it, fresh] = range.try_emplace(name, w.get<double>(), w.get<double>());
      it->second = {std::min(it->second.first, w.get<double>()), std::max(it->second.second, w.get<double>())};
    }
  double widest = 0;
  for (const auto& [name, r] : range) widest = std::max(widest, r.second - r.first);
  EXPECT_GT(widest, 0.3) << "no shape weight moved with the speech";
  std::set<std::string> distinct;
  for (const Message& m : speaking)
    if (m.binary && m.data.substr(0, 4) == "VTX1") distinct.insert(m.data.substr(40));
  EXPECT_GT(distinct.size(), 10u) << "the vertices did not move with the speech";
}

double live_streams_open(Client& c) {
  const std::string metrics = c.Get("/metrics")->body;
  const size_t at = metrics.find("\nmien_live_streams ");
  return at == std::string::npos ? -1.0 : std::stod(metrics.substr(at + 19));
}

TEST_F(Api, ALiveClientThatGoesAwayWithoutClosingFreesItsStreamAtOnce) {
  const Created s = create(c);
  EXPECT_EQ(live_streams_open(c), 0.0);
  {
    LiveClient live;
    ASSERT_TRUE(open_live(live, server->port(), s));
    live.send({{"type", "text"}, {"text", "Talking to nobody, on and on."}});
    EXPECT_EQ(live_streams_open(c), 1.0);
  }  // the socket closes: no close frame
  double open = 1.0;
  for (int i = 0; i < 100 && open != 0.0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    open = live_streams_open(c);
  }
  EXPECT_EQ(open, 0.0) << "the stream outlived its client";
}

TEST_F(Api, ALiveClientThatReadsTooSlowlyLosesFramesNotAudioAndTheServerNoMemory) {
  const Created s = create(c);
  LiveClient live;
  // A fixed window (no autotuning) that the vertices (50 KB a frame) fill within a second. Not a
  // tiny one: at 4 KiB, Linux's loopback sometimes never reopened it under load.
  live.receive_buffer = 64 << 10;
  ASSERT_TRUE(open_live(live, server->port(), s));
  live.send({{"type", "configure"}, {"outputs", {"parameters", "vertices"}}});
  live.send({{"type", "text"},
             {"text",
              "This is a long text that the client does not read for a while, so that the frames pile up, "
              "and the server has to choose what to keep. It keeps the speech, and drops the frames."}});
  std::this_thread::sleep_for(std::chrono::seconds(7));  // not reading
  std::vector<Message> seen;
  ASSERT_TRUE(live.read_until("idle", seen, std::chrono::seconds(30)))
      << seen.size() << " messages, then closed " << live.close_code << " '" << live.close_reason << "'";
  uint64_t dropped = 0;
  size_t samples = 0;
  double speech = 0.0;
  for (const Message& m : seen) {
    if (m.binary) {
      if (m.data.substr(0, 4) != "VTX1") samples += m.audio_samples();
      continue;
    }
    const json j = m.json();
    if (j["type"] == "frame") dropped = std::max<uint64_t>(dropped, j.value("dropped_frames", uint64_t(0)));
    if (j["type"] == "utterance") speech += j["end"].get<double>() - j["start"].get<double>();
  }
  EXPECT_GT(dropped, 10u) << "a reader this slow should have lost frames";
  EXPECT_NEAR(double(samples) / kSpeechSampleRate, speech, 0.05) << "audio is never dropped";
  const std::string metrics = c.Get("/metrics")->body;
  const size_t at = metrics.find("\nmien_live_frames_dropped_total ");
  ASSERT_NE(at, std::string::npos);
  EXPECT_GE(std::stod(metrics.substr(at + 32)), double(dropped));
}

TEST(LiveServer, StreamsAreBoundedPerServerAndClosedWhenItStops) {
  const auto dir = test::temporary_directory("api");
  Server server(dir / "data", {"--max-live", "1"});
  ASSERT_GT(server.port(), 0);
  Client c = server.client();
  const Created s = create(c);
  LiveClient first, second;
  ASSERT_TRUE(open_live(first, server.port(), s));
  EXPECT_FALSE(open_live(second, server.port(), s));
  EXPECT_EQ(second.status, 503);
  EXPECT_EQ(json::parse(second.body)["status"], 503);
  // Stopping the server closes the stream as "going away", and the server exits.
  const auto asked = std::chrono::steady_clock::now();
  ::kill(server.pid(), SIGTERM);
  while (first.read(std::chrono::seconds(10))) {
  }
  EXPECT_EQ(first.close_code, 1001);
  server.stop(SIGTERM);
  EXPECT_LT(std::chrono::steady_clock::now() - asked, std::chrono::seconds(10));
}

}  // namespace
}  // namespace mien
