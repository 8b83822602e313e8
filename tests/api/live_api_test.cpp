// The live channel (docs/live.md) against the real server: text in pieces spoken clause by
// clause, the face and the audio on one clock, interrupts, the handshake's refusals, bad
// messages, bounds, recording into the session, and a server that stops.
#include <algorithm>
#include <cstring>
#include <map>
#include <set>

#include <opus/opus.h>

#include "api/api_support.hpp"
#include "api/live_client.hpp"
#include "mien/io/arkit.hpp"
#include "mien/media/audio.hpp"
#include "mien/model/deform.hpp"
#include "mien/speech/speech.hpp"

namespace mien {
namespace {

using test::LiveClient;
using Message = LiveClient::Message;

std::string live_path(const Created& s) {
  return "/api/v1/sessions/" + s.id + "/live";
}

// Opens the channel, and logs the handshake's answer for validate_responses.mjs as Client does.
bool open_logged(LiveClient& live, int port, const std::string& path,
                 std::vector<std::pair<std::string, std::string>> headers) {
  const bool opened = live.open(port, path, std::move(headers));
  if (live.status) log_response("GET", path, live.status, live.content_type, live.body);
  return opened;
}

// Opens a stream with the token offered as a subprotocol, as a browser must, and reads `ready`.
bool open_live(LiveClient& live, int port, const Created& s, json* ready = nullptr) {
  if (!open_logged(live, port, live_path(s), {{"Sec-WebSocket-Protocol", "mien.live.v1, bearer." + s.token}}))
    return false;
  auto first = live.read();
  if (!first || first->binary) return false;
  if (ready) *ready = first->json();
  return first->json()["type"] == "ready";
}

std::vector<json> texts_of(const std::vector<Message>& seen, const std::string& type) {
  std::vector<json> out;
  for (const Message& m : seen)
    if (!m.binary && m.json()["type"] == type) out.push_back(m.json());
  return out;
}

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
    if (t < speech_start - 0.15) EXPECT_DOUBLE_EQ(jaw, jaw_before) << "the mouth moved before the speech";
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

// ---- audio in -----------------------------------------------------------------------------------

// espeak-ng saying `text`, with `quiet` seconds of silence before and after, as a microphone
// would send it.
struct Spoken {
  std::vector<int16_t> samples;  // kSpeechSampleRate
  std::vector<TimedPhoneme> phonemes;
  double quiet = 0.0, speech = 0.0;
  double seconds() const { return double(samples.size()) / kSpeechSampleRate; }
};
Spoken spoken(const std::string& text, double quiet = 0.4) {
  SpeechInput input;
  input.text = text;
  auto made = SpeechEngine::instance().synthesize(input);
  EXPECT_TRUE(made.ok());
  Spoken out;
  out.quiet = quiet;
  out.speech = made->duration;
  out.phonemes = made->phonemes;
  const size_t pad = size_t(quiet * kSpeechSampleRate);
  out.samples.assign(pad, 0);
  out.samples.insert(out.samples.end(), made->samples.begin(), made->samples.end());
  out.samples.insert(out.samples.end(), pad, 0);
  return out;
}

std::string pcm_chunk(double t, uint32_t rate, std::span<const int16_t> samples) {
  std::string out(16 + samples.size() * 2, '\0');
  std::memcpy(out.data(), "PCM1", 4);
  std::memcpy(out.data() + 4, &t, 8);
  std::memcpy(out.data() + 12, &rate, 4);
  std::memcpy(out.data() + 16, samples.data(), samples.size() * 2);
  return out;
}

// Sends the audio in 20 ms chunks, all at once (a client faster than real time: the face still
// shows each sound at its time on the audio's clock).
void send_audio(LiveClient& live, const Spoken& audio, double chunk_seconds = 0.02) {
  const size_t n = size_t(chunk_seconds * kSpeechSampleRate);
  for (size_t at = 0; at < audio.samples.size(); at += n)
    live.send_binary(pcm_chunk(double(at) / kSpeechSampleRate, kSpeechSampleRate,
                               std::span(audio.samples).subspan(at, std::min(n, audio.samples.size() - at))));
}

// Reads frames (and all else) until the stream's clock passes `t`.
void read_until_time(LiveClient& live, std::vector<Message>& seen, double t) {
  for (auto frame = live.read_until("frame", seen); frame && (*frame)["t"].get<double>() < t;
       frame = live.read_until("frame", seen)) {
  }
}

std::vector<json> of_utterance(const std::vector<json>& messages, const std::string& id) {
  std::vector<json> out;
  for (const json& m : messages)
    if (m.value("utterance", "") == id) out.push_back(m);
  return out;
}

TEST_F(Api, LiveAudioInIsLipSyncedAsItIsHeardAndRecordedIntoTheSession) {
  const Created s = create(c);
  LiveClient live;
  json ready;
  ASSERT_TRUE(open_live(live, server->port(), s, &ready));
  EXPECT_EQ(ready["audio"]["delay"], 0.1);
  live.send({{"type", "configure"}, {"record", true}});
  const Spoken audio = spoken("Bob bought a big map of Paris, and we went home.");
  send_audio(live, audio);
  live.send({{"type", "flush"}});
  std::vector<Message> seen;
  const auto heard = live.read_until("heard", seen);
  ASSERT_TRUE(heard) << "the audio was not heard to its end";
  // Heard faster than it plays: the frames show it on the audio's clock, after.
  read_until_time(live, seen, (*heard)["end"].get<double>() + 0.3);
  EXPECT_EQ(texts_of(seen, "recorded").size(), 1u);
  const auto listening = texts_of(seen, "listening");
  ASSERT_EQ(listening.size(), 1u);
  const double start = listening[0]["start"];
  EXPECT_EQ((*heard)["utterance"], "a1");
  EXPECT_EQ((*heard)["method"], "recognised");
  EXPECT_FALSE((*heard)["cut"].get<bool>());
  EXPECT_NEAR((*heard)["end"].get<double>() - start, audio.seconds(), 0.05) << "all of the audio was heard";

  // The mouth rests in the quiet and moves with the speech, at the speech's times.
  const auto frames = texts_of(seen, "frame");
  const double rest = frames.front()["parameters"]["jawangle"];
  double low = 1e9, high = -1e9;
  size_t in_speech = 0;
  for (const json& f : frames) {
    const double t = f["t"].get<double>() - start, jaw = f["parameters"]["jawangle"];
    if (t > 0 && t < audio.quiet - 0.1) EXPECT_NEAR(jaw, rest, 0.5) << "the mouth moved in the quiet, at " << t;
    if (t > audio.quiet + 0.1 && t < audio.quiet + audio.speech - 0.1)
      ++in_speech, low = std::min(low, jaw), high = std::max(high, jaw);
  }
  EXPECT_GT(in_speech, size_t(audio.speech * 30 * 0.8)) << "frames went missing while it spoke";
  EXPECT_GT(high - low, 4.0) << "the jaw hardly moved with the speech";
  const auto visemes = of_utterance(texts_of(seen, "viseme"), "a1");
  ASSERT_GT(visemes.size(), 12u);
  for (const json& v : visemes) {
    if (v["viseme"] == "sil") continue;
    EXPECT_GE(v["t"].get<double>(), start + audio.quiet - 0.15) << v.dump();
    EXPECT_LE(v["t"].get<double>(), start + audio.quiet + audio.speech + 0.15) << v.dump();
  }
  EXPECT_EQ(texts_of(seen, "speaking").size(), 1u);

  // Kept as a clip of recorded audio, exported like any other.
  const json session = body_of(c.Get("/api/v1/sessions/" + s.id, s.auth()));
  const json clips = session["animation"]["speech"];
  ASSERT_EQ(clips.size(), 1u) << session.dump();
  EXPECT_EQ(clips[0]["source"], "audio");
  EXPECT_EQ(clips[0]["method"], "recognised");
  EXPECT_NEAR(clips[0]["duration"].get<double>(), audio.seconds(), 0.05);
  auto wav = c.Get("/api/v1/sessions/" + s.id + "/audio.wav", s.auth());
  ASSERT_TRUE(wav);
  EXPECT_EQ(wav->status, 200);
  auto sound = decode_audio({reinterpret_cast<const uint8_t*>(wav->body.data()), wav->body.size()});
  ASSERT_TRUE(sound.ok());
  EXPECT_NEAR(sound->seconds(), audio.seconds(), 0.1);
}

TEST_F(Api, LiveAudioHeardAgainIsHeardTheSameByTheDecodersTheStreamsShare) {
  const Created s = create(c);
  const Spoken audio = spoken("Thank you very much for your help.", 0.3);
  std::vector<std::vector<std::pair<std::string, double>>> runs;
  // Three utterances on one stream (the audio's clock starting again at 0 begins the next), then
  // another stream: every one is heard alike.
  for (int stream = 0; stream < 2; ++stream) {
    LiveClient live;
    ASSERT_TRUE(open_live(live, server->port(), s));
    for (int i = 0; i < (stream == 0 ? 3 : 1); ++i) {
      send_audio(live, audio);
      live.send({{"type", "flush"}});
      std::vector<Message> seen;
      const auto heard = live.read_until("heard", seen);
      ASSERT_TRUE(heard);
      // Visemes come as their time shows: wait until past the end.
      read_until_time(live, seen, (*heard)["end"].get<double>() + 0.3);
      const auto listening = texts_of(seen, "listening");
      ASSERT_EQ(listening.size(), 1u);
      std::vector<std::pair<std::string, double>> run;
      for (const json& v : of_utterance(texts_of(seen, "viseme"), (*heard)["utterance"]))
        run.push_back({v["viseme"], v["t"].get<double>() - listening[0]["start"].get<double>()});
      runs.push_back(run);
    }
  }
  ASSERT_EQ(runs.size(), 4u);
  ASSERT_GT(runs[0].size(), 8u);
  for (size_t r = 1; r < runs.size(); ++r) {
    ASSERT_EQ(runs[r].size(), runs[0].size()) << "run " << r;
    for (size_t i = 0; i < runs[0].size(); ++i) {
      EXPECT_EQ(runs[r][i].first, runs[0][i].first) << "run " << r << ", viseme " << i;
      EXPECT_NEAR(runs[r][i].second, runs[0][i].second, 1e-3) << "run " << r << ", viseme " << i;
    }
  }
}

TEST_F(Api, LiveAudioWithItsSpeechEnginesTimingsIsShapedByThem) {
  const Created s = create(c);
  LiveClient live;
  ASSERT_TRUE(open_live(live, server->port(), s));
  live.send({{"type", "configure"}, {"record", true}});
  // Rhubarb's cues for the audio, as a TTS that times its own speech sends them: closed lips
  // (A) for half a second, then wide open (D).
  const Spoken audio = spoken("Mama.", 0.2);
  live.send({{"type", "timing"},
             {"at", 0.0},
             {"cues",
              {{"mouthCues",
                {{{"start", 0.0}, {"end", 0.5}, {"value", "A"}}, {{"start", 0.5}, {"end", 1.0}, {"value", "D"}}}}}}});
  send_audio(live, audio);
  live.send({{"type", "flush"}});
  std::vector<Message> seen;
  const auto heard = live.read_until("heard", seen);
  ASSERT_TRUE(heard);
  EXPECT_EQ((*heard)["method"], "rhubarb-json");
  EXPECT_NEAR((*heard)["end"].get<double>() - (*heard)["start"].get<double>(), std::max(1.0, audio.seconds()), 0.05);
  read_until_time(live, seen, (*heard)["end"].get<double>() + 0.3);
  EXPECT_EQ(texts_of(seen, "recorded").size(), 1u);
  const double start = texts_of(seen, "listening").at(0)["start"];
  double closed = 0, open = 0;
  size_t closed_n = 0, open_n = 0;
  for (const json& f : texts_of(seen, "frame")) {
    const double t = f["t"].get<double>() - start, jaw = f["parameters"]["jawangle"];
    if (t > 0.15 && t < 0.4) closed += jaw, ++closed_n;
    if (t > 0.65 && t < 0.9) open += jaw, ++open_n;
  }
  ASSERT_GT(closed_n, 3u);
  ASSERT_GT(open_n, 3u);
  EXPECT_GT(open / double(open_n), closed / double(closed_n) + 5.0) << "the cues did not shape the mouth";
  const json clips = body_of(c.Get("/api/v1/sessions/" + s.id, s.auth()))["animation"]["speech"];
  ASSERT_EQ(clips.size(), 1u);
  EXPECT_EQ(clips[0]["source"], "timings");
  EXPECT_EQ(clips[0]["method"], "rhubarb-json");
}

TEST_F(Api, LiveOpusAudioIsHeardAsPcmIs) {
  const Created s = create(c);
  LiveClient live;
  ASSERT_TRUE(open_live(live, server->port(), s));
  const Spoken audio = spoken("Bob bought a big map of Paris.", 0.3);
  auto at_48k = resample(SoundTrack{kSpeechSampleRate, audio.samples}, 48000);
  ASSERT_TRUE(at_48k.ok());
  int error = 0;
  OpusEncoder* encoder = opus_encoder_create(48000, 1, OPUS_APPLICATION_VOIP, &error);
  ASSERT_EQ(error, OPUS_OK);
  const size_t frame = 960;  // 20 ms
  std::vector<int16_t> samples = at_48k->samples;
  samples.resize((samples.size() + frame - 1) / frame * frame, 0);
  for (size_t at = 0; at < samples.size(); at += frame) {
    unsigned char packet[1500];
    const int n = opus_encode(encoder, samples.data() + at, int(frame), packet, sizeof packet);
    ASSERT_GT(n, 0);
    std::string chunk(16, '\0');
    std::memcpy(chunk.data(), "OPUS", 4);
    const double t = double(at) / 48000;
    const uint32_t rate = 48000;
    std::memcpy(chunk.data() + 4, &t, 8);
    std::memcpy(chunk.data() + 12, &rate, 4);
    chunk.append(reinterpret_cast<const char*>(packet), size_t(n));
    live.send_binary(chunk);
  }
  opus_encoder_destroy(encoder);
  live.send({{"type", "flush"}});
  std::vector<Message> seen;
  const auto heard = live.read_until("heard", seen);
  ASSERT_TRUE(heard);
  EXPECT_NEAR((*heard)["end"].get<double>() - (*heard)["start"].get<double>(), double(samples.size()) / 48000, 0.05);
  const auto until = (*heard)["end"].get<double>() + 0.2;
  for (auto f = live.read_until("frame", seen); f && (*f)["t"].get<double>() < until;
       f = live.read_until("frame", seen)) {
  }
  EXPECT_GT(of_utterance(texts_of(seen, "viseme"), "a1").size(), 8u);
  double low = 1e9, high = -1e9;
  for (const json& f : texts_of(seen, "frame"))
    low = std::min(low, f["parameters"]["jawangle"].get<double>()),
    high = std::max(high, f["parameters"]["jawangle"].get<double>());
  EXPECT_GT(high - low, 4.0);
}

TEST_F(Api, LiveBadAudioGetsErrorsNamingTheFieldAndInterruptStopsAudioBeingHeard) {
  const Created s = create(c);
  LiveClient live;
  ASSERT_TRUE(open_live(live, server->port(), s));
  const std::vector<int16_t> some(320, 100);
  std::string odd = pcm_chunk(0, 16000, some);
  odd.pop_back();
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"WAVE and more than sixteen bytes", ""},
      {pcm_chunk(0, 100, some), "/rate"},
      {odd, "/samples"},
      {pcm_chunk(-1, 16000, some), "/t"},
      {std::string("OPUS") + std::string(8, '\0') + std::string("\x80\xbb\0\0", 4), "/packet"},
  };
  for (const auto& [message, pointer] : bad) {
    live.send_binary(message);
    std::vector<Message> seen;
    const auto error = live.read_until("error", seen);
    ASSERT_TRUE(error) << pointer;
    EXPECT_EQ((*error)["errors"][0]["pointer"], pointer) << error->dump();
  }
  // Chunks must follow one another on the audio's clock.
  const std::vector<int16_t> longer(3200, 100);  // 0.2 s
  live.send_binary(pcm_chunk(0.0, 16000, longer));
  live.send_binary(pcm_chunk(0.1, 16000, longer));
  std::vector<Message> seen;
  const auto overlap = live.read_until("error", seen);
  ASSERT_TRUE(overlap);
  EXPECT_EQ((*overlap)["errors"][0]["pointer"], "/t");

  // (The chunk that was taken is speech of its own: it ends here.)
  live.send({{"type", "flush"}});
  ASSERT_TRUE(live.read_until("heard", seen));

  // Speech heard, then interrupted while it shows: it is cut, and the mouth rests.
  const Spoken audio = spoken("This is a long sentence that goes on and on, so that there is time to interrupt it.");
  send_audio(live, Spoken{audio.samples, {}, 0, 0}, 0.02);
  for (auto v = live.read_until("viseme", seen); v; v = live.read_until("viseme", seen))
    if ((*v)["utterance"] == "a2" && (*v)["viseme"] != "sil") break;
  live.send({{"type", "interrupt"}});
  const auto interrupted = live.read_until("interrupted", seen);
  ASSERT_TRUE(interrupted);
  const double cut = (*interrupted)["t"];
  std::vector<Message> after;
  const auto heard = live.read_until("heard", after, std::chrono::seconds(5));
  ASSERT_TRUE(heard);
  EXPECT_TRUE((*heard)["cut"].get<bool>());
  EXPECT_LE((*heard)["end"].get<double>(), cut + 1e-3);
  ASSERT_TRUE(live.read_until("idle", after, std::chrono::seconds(5)));
  for (int i = 0; i < 10; ++i) after.push_back(*live.read());
  const double rest = texts_of(seen, "frame").front()["parameters"]["jawangle"];
  size_t resting = 0;
  for (const json& f : texts_of(after, "frame"))
    if (f["t"].get<double>() > cut + 0.1) {
      ++resting;
      EXPECT_NEAR(f["parameters"]["jawangle"].get<double>(), rest, 1e-6) << "at " << f["t"];
    }
  EXPECT_GT(resting, 5u);
  EXPECT_TRUE(texts_of(after, "viseme").empty()) << "visemes after the interrupt";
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
  live.receive_buffer = 4096;
  ASSERT_TRUE(open_live(live, server->port(), s));
  live.send({{"type", "text"},
             {"text",
              "This is a long text that the client does not read for a while, so that the frames pile up, "
              "and the server has to choose what to keep. It keeps the speech, and drops the frames."}});
  std::this_thread::sleep_for(std::chrono::seconds(7));  // not reading
  std::vector<Message> seen;
  ASSERT_TRUE(live.read_until("idle", seen, std::chrono::seconds(30)));
  uint64_t dropped = 0;
  size_t samples = 0;
  double speech = 0.0;
  for (const Message& m : seen) {
    if (m.binary) {
      samples += m.audio_samples();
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
