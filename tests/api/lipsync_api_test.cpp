// Lip sync from a recording or a timing file over HTTP: the multipart form on
// POST /sessions/{id}/speech, its job, the clip it adds, the recording kept with the session (and
// across a restart) as its sound track, and the 4xx each bad form gets with the session unchanged.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <random>
#include <set>

#include "api/api_support.hpp"
#include "mien/media/audio.hpp"

namespace mien {
namespace {

const char* const kSentence = "Please call Stella and ask her to bring these things.";

std::span<const uint8_t> bytes_of(const std::string& body) {
  return {reinterpret_cast<const uint8_t*>(body.data()), body.size()};
}

std::string file_text(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A recording of the sentence: espeak-ng's, through the stateless route.
std::string recording(Client& c, const std::string& text = kSentence) {
  auto wav = c.Post("/api/v1/speech.wav", json{{"text", text}}.dump(), "application/json");
  EXPECT_TRUE(wav && wav->status == 200);
  return wav ? wav->body : std::string();
}

httplib::MultipartFormData part(const std::string& name, const std::string& content, const std::string& filename = "",
                                const std::string& type = "") {
  return {name, content, filename, type};
}

std::string speech_path(const Created& s) {
  return "/api/v1/sessions/" + s.id + "/speech";
}

std::set<std::string> pointers_of(const httplib::Result& r) {
  std::set<std::string> out;
  const json problem = body_of(r);
  for (const json& e : problem["errors"]) out.insert(e["pointer"].get<std::string>());
  return out;
}

std::string messages_of(const httplib::Result& r) {
  std::string out;
  const json problem = body_of(r);
  for (const json& e : problem["errors"])
    out += e["pointer"].get<std::string>() + ": " + e["message"].get<std::string>() + "\n";
  return out;
}

// Posts a form and waits for its job; the finished job's status.
json run_form(Client& c, const Created& s, const httplib::MultipartFormDataItems& items,
              std::vector<double>* progress = nullptr) {
  auto r = c.Post(speech_path(s), s.auth(), items);
  EXPECT_TRUE(r);
  if (!r) return {};
  EXPECT_EQ(r->status, 202) << r->body;
  const json job = body_of(r);
  EXPECT_EQ(job["kind"], "speech");
  EXPECT_EQ(r->get_header_value("Location"), "/api/v1/jobs/" + job.value("id", ""));
  return wait_for_job(c, s, job.value("id", ""), progress);
}

TEST_F(Api, ARecordingWithItsTranscriptIsAlignedByAJobAndBecomesTheSessionsSound) {
  const std::string wav = recording(c);
  ASSERT_GT(wav.size(), 1000u);
  const Created s = create(c);
  std::vector<double> progress;
  const json done =
      run_form(c, s, {part("audio", wav, "voice.wav", "audio/wav"), part("transcript", kSentence), part("start", "10")},
               &progress);
  ASSERT_EQ(done["state"], "done") << done.dump();
  EXPECT_EQ(done["progress"], 1.0);
  EXPECT_FALSE(progress.empty());
  for (size_t i = 1; i < progress.size(); ++i) EXPECT_GE(progress[i], progress[i - 1]) << "progress only grows";

  // The job's result is the clip, as the session now holds it.
  auto result = c.Get(done["result"].get<std::string>(), s.auth());
  ASSERT_EQ(result->status, 200);
  EXPECT_EQ(result->get_header_value("Content-Type"), "application/json");
  const json clip = body_of(result);
  EXPECT_EQ(clip["source"], "audio");
  EXPECT_EQ(clip["method"], "aligned");
  EXPECT_EQ(clip["start"], 10.0);
  EXPECT_EQ(clip["text"], kSentence);
  EXPECT_EQ(clip["audio"].get<std::string>().size(), 64u) << "its SHA-256";
  EXPECT_GT(clip["phonemes"].size(), 30u);
  std::set<std::string> visemes;
  for (const json& v : clip["visemes"]) visemes.insert(v["viseme"].get<std::string>());
  for (const char* v : {"PP", "kk", "SS", "TH"}) EXPECT_TRUE(visemes.count(v)) << v << " (please, call, Stella, these)";
  const json clips = body_of(c.Get(speech_path(s), s.auth()))["clips"];
  ASSERT_EQ(clips.size(), 1u);
  EXPECT_EQ(clips[0]["id"], clip["id"]);

  // The recording is the sound track from the clip's start frame: 10 frames at 25 fps is 0.4 s.
  const auto original = decode_audio(bytes_of(wav));
  ASSERT_TRUE(original.ok());
  auto check_track = [&](Client& client) {
    auto audio = client.Get("/api/v1/sessions/" + s.id + "/audio.wav", s.auth());
    ASSERT_EQ(audio->status, 200);
    const auto track = decode_audio(bytes_of(audio->body));
    ASSERT_TRUE(track.ok());
    ASSERT_EQ(track->sample_rate, original->sample_rate);
    const size_t offset = size_t(std::lround(0.4 * track->sample_rate));
    ASSERT_GE(track->samples.size(), offset + original->samples.size());
    for (size_t i = 0; i < offset; ++i) ASSERT_EQ(track->samples[i], 0) << "silence before the clip, at " << i;
    for (size_t i = 0; i < original->samples.size(); ++i)
      ASSERT_EQ(track->samples[offset + i], original->samples[i]) << "the recording itself, at sample " << i;
  };
  check_track(c);
  // Kept in the session's database: a restarted server still has it.
  server.reset();
  server = std::make_unique<Server>(dir / "data");
  reconnect();
  check_track(*client_);
}

// `wav` as a microphone records it: 0.3 s of a low noise floor before and after.
std::string with_quiet(const std::string& wav, unsigned seed = 1) {
  auto sound = decode_audio(bytes_of(wav));
  EXPECT_TRUE(sound.ok());
  if (!sound.ok()) return wav;
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, 60.0);
  const size_t pad = size_t(0.3 * sound->sample_rate);
  SoundTrack out;
  out.sample_rate = sound->sample_rate;
  out.samples.resize(sound->samples.size() + 2 * pad);
  for (size_t i = 0; i < out.samples.size(); ++i) {
    double v = noise(random);
    if (i >= pad && i - pad < sound->samples.size()) v += sound->samples[i - pad];
    out.samples[i] = int16_t(std::clamp(v, -32768.0, 32767.0));
  }
  auto encoded = encode_wav(out);
  EXPECT_TRUE(encoded.ok());
  return encoded.ok() ? std::string(encoded->begin(), encoded->end()) : wav;
}

// A clip's phonemes and visemes: what recognition decided (its id and place aside).
json recognised_part(const json& clip) {
  json visemes = clip["visemes"];
  for (json& v : visemes) v.erase("frame");  // where the clip is placed
  return {{"method", clip["method"]}, {"phonemes", clip["phonemes"]}, {"visemes", visemes}};
}

// Issue #29: only a process's first recognition was placed right; every later one came early.
TEST_F(Api, TheSameRecordingGivesTheSameClipEveryTime) {
  const std::string bob = with_quiet(recording(c, "Bob bought a big map of Paris, and we went home."));
  auto other =
      c.Post("/api/v1/speech.wav", json{{"text", "Thank you very much."}, {"voice", "en"}}.dump(), "application/json");
  ASSERT_EQ(other->status, 200);
  const std::string thanks = with_quiet(other->body, 2);
  const Created s = create(c);
  std::vector<json> aligned, free;
  for (int round = 0; round < 3; ++round) {
    const json with = run_form(c, s,
                               {part("audio", bob, "bob.wav", "audio/wav"),
                                part("transcript", "Bob bought a big map of Paris, and we went home.")});
    ASSERT_EQ(with["state"], "done") << with.dump();
    aligned.push_back(recognised_part(body_of(c.Get(with["result"].get<std::string>(), s.auth()))));
    // Others in between: another voice, free recognition, a recording that fails.
    EXPECT_EQ(run_form(c, s,
                       {part("audio", thanks, "thanks.wav", "audio/wav"),
                        part("transcript", "Thank you very much.")})["state"],
              "done");
    const json without = run_form(c, s, {part("audio", bob, "bob.wav", "audio/wav")});
    ASSERT_EQ(without["state"], "done") << without.dump();
    free.push_back(recognised_part(body_of(c.Get(without["result"].get<std::string>(), s.auth()))));
    const httplib::MultipartFormDataItems broken = {part("audio", "RIFF, but no sound", "bad.wav", "audio/wav")};
    EXPECT_EQ(c.Post(speech_path(s), s.auth(), broken)->status, 422);
  }
  EXPECT_EQ(aligned[0]["method"], "aligned");
  for (int round = 1; round < 3; ++round) {
    EXPECT_EQ(aligned[size_t(round)], aligned[0]) << "aligned, round " << round + 1;
    EXPECT_EQ(free[size_t(round)], free[0]) << "recognised, round " << round + 1;
  }
  // The first b where it was said: its closure starts as the 0.3 s of quiet ends (every later
  // recognition placed it at 0.1 s, the quiet cut away).
  const json& first_b = *std::find_if(aligned[0]["phonemes"].begin(), aligned[0]["phonemes"].end(),
                                      [](const json& p) { return p["symbol"] == "b"; });
  EXPECT_NEAR(first_b["start"].get<double>(), 0.3, 0.04) << first_b.dump();
}

// Issue #29: a speech job run again after its replica died (having placed its clip, before it
// recorded that it had) placed the clip a second time.
TEST_F(Api, ASpeechJobRunAgainAfterItsReplicaDiedPlacesItsClipOnce) {
  const std::string wav = recording(c);
  const Created s = create(c);
  const httplib::MultipartFormDataItems form = {part("audio", wav, "voice.wav", "audio/wav"),
                                                part("transcript", kSentence)};
  auto posted = c.Post(speech_path(s), s.auth(), form);
  ASSERT_EQ(posted->status, 202);
  const std::string job = body_of(posted)["id"];
  const json done = wait_for_job(c, s, job);
  ASSERT_EQ(done["state"], "done") << done.dump();
  const json before = body_of(c.Get(speech_path(s), s.auth()))["clips"];
  ASSERT_EQ(before.size(), 1u);
  // The replica dies with the job as it was just before it recorded its result: running, its
  // recording still with it, no result.
  server->stop(SIGKILL);
  run_sql(dir / "data",
          "UPDATE jobs SET state = 'running', owner = 'a replica that died', lease_until = 0, done = 0, input = $1, "
          "result = NULL, result_bytes = 0, content_type = '', filename = '' WHERE id = '" +
              job + "'",
          wav);
  server = std::make_unique<Server>(dir / "data");
  reconnect();
  Client& again = *client_;
  const json redone = wait_for_job(again, s, job);
  ASSERT_EQ(redone["state"], "done") << redone.dump();
  // (Done again means run again: its result was taken away above.)
  const json after = body_of(again.Get(speech_path(s), s.auth()))["clips"];
  ASSERT_EQ(after.size(), 1u) << after.dump();
  EXPECT_EQ(after[0]["id"], before[0]["id"]);
  EXPECT_EQ(body_of(again.Get(redone["result"].get<std::string>(), s.auth()))["id"], before[0]["id"]);
}

TEST_F(Api, ARecordingWithoutATranscriptIsRecognisedAndUndoTakesTheClipAway) {
  const Created s = create(c);
  const json done = run_form(c, s, {part("audio", recording(c, "Hello, how are you today?"), "hello.wav")});
  ASSERT_EQ(done["state"], "done") << done.dump();
  const json clip = body_of(c.Get(done["result"].get<std::string>(), s.auth()));
  EXPECT_EQ(clip["method"], "recognised");
  EXPECT_EQ(clip["start"], 0.0) << "after the last clip: there is none";
  EXPECT_GT(clip["phonemes"].size(), 5u);
  EXPECT_EQ(body_of(c.Get(speech_path(s), s.auth()))["clips"].size(), 1u);
  ASSERT_EQ(c.Post("/api/v1/sessions/" + s.id + "/undo", s.auth(), "", "application/json")->status, 200);
  EXPECT_EQ(body_of(c.Get(speech_path(s), s.auth()))["clips"].size(), 0u);
  ASSERT_EQ(c.Post("/api/v1/sessions/" + s.id + "/redo", s.auth(), "", "application/json")->status, 200);
  EXPECT_EQ(body_of(c.Get(speech_path(s), s.auth()))["clips"].size(), 1u);
}

TEST_F(Api, TimingFilesOfEachToolBecomeClipsWithOrWithoutTheirSound) {
  const auto data = test::source_dir() / "tests/data/timings";
  const Created s = create(c);
  struct Case {
    const char* file;
    const char* method;
  };
  const Case cases[] = {
      {"rhubarb.tsv", "rhubarb-tsv"}, {"rhubarb.json", "rhubarb-json"},      {"azure.json", "azure"},
      {"visemes.json", "visemes"},    {"phonemes-arpabet.json", "phonemes"}, {"gentle.json", "phonemes"},
      {"words.json", "words"},        {"elevenlabs.json", "characters"}};
  double start = 0;
  for (const Case& cs : cases) {
    const json done =
        run_form(c, s, {part("cues", file_text(data / cs.file), cs.file), part("start", std::to_string(start))});
    ASSERT_EQ(done["state"], "done") << cs.file << " " << done.dump();
    const json clip = body_of(c.Get(done["result"].get<std::string>(), s.auth()));
    EXPECT_EQ(clip["source"], "timings") << cs.file;
    EXPECT_EQ(clip["method"], cs.method) << cs.file;
    EXPECT_FALSE(clip["visemes"].empty()) << cs.file;
    start = clip["end"].get<double>() + 5;
  }
  EXPECT_EQ(body_of(c.Get(speech_path(s), s.auth()))["clips"].size(), std::size(cases));

  // With its sound: the clip lasts as long as the recording, which is the session's sound.
  const std::string wav = recording(c, "Hello there.");
  const json done = run_form(c, s, {part("cues", file_text(data / "rhubarb.tsv")), part("audio", wav, "take.wav")});
  ASSERT_EQ(done["state"], "done") << done.dump();
  const json clip = body_of(c.Get(done["result"].get<std::string>(), s.auth()));
  EXPECT_EQ(clip["audio"].get<std::string>().size(), 64u);
  const auto original = decode_audio(bytes_of(wav));
  ASSERT_TRUE(original.ok());
  EXPECT_GE(clip["duration"].get<double>(), original->seconds() - 1e-6);
}

TEST_F(Api, AFormBiggerThanAJsonBodyIsTakenButNotPastItsOwnLimit) {
  // A minute of sound at 22 050 Hz is 2.6 MB: more than the 1 MiB a JSON body may be.
  SoundTrack minute;
  minute.samples.resize(60 * 22050);
  for (size_t i = 0; i < minute.samples.size(); ++i)
    minute.samples[i] = int16_t(3000 * std::sin(double(i) * 0.05) * (i / 11025 % 2));
  const auto wav = encode_wav(minute);
  ASSERT_TRUE(wav.ok());
  const Created s = create(c);
  const std::string cues = "0.00\tX\n1.00\tB\n50.00\tX\n";
  const json done = run_form(
      c, s, {part("audio", std::string(wav->begin(), wav->end()), "minute.wav"), part("cues", cues, "minute.tsv")});
  ASSERT_EQ(done["state"], "done") << done.dump();
  EXPECT_NEAR(body_of(c.Get(done["result"].get<std::string>(), s.auth()))["duration"].get<double>(), 60.0, 1e-3);
  // Past the form's own limit (a 64 MiB recording, an 8 MiB timing file and 1 MiB more) it is 413,
  // read to its end so that the client sees the answer.
  auto too_big = c.Post(speech_path(s), s.auth(),
                        httplib::MultipartFormDataItems{part("audio", std::string(74u << 20, '\0'), "huge.wav")});
  ASSERT_TRUE(too_big) << "the connection was not reset";
  EXPECT_EQ(too_big->status, 413);
  EXPECT_NE(too_big->body.find("73 MiB"), std::string::npos) << too_big->body;
  // JSON routes keep their 1 MiB, and a form sent where JSON goes is 415.
  EXPECT_EQ(c.Patch("/api/v1/sessions/" + s.id + "/parameters", s.auth(), std::string(2 << 20, ' '), "application/json")
                ->status,
            413);
  const std::string form = "--b\r\nContent-Disposition: form-data; name=\"smile\"\r\n\r\n1\r\n--b--\r\n";
  auto form_to_json_route =
      c.Patch("/api/v1/sessions/" + s.id + "/parameters", s.auth(), form, "multipart/form-data; boundary=b");
  ASSERT_TRUE(form_to_json_route);
  EXPECT_EQ(form_to_json_route->status, 415);
}

TEST_F(Api, BadFormsAre4xxWithTheirPointersAndLeaveTheSessionAsItWas) {
  const Created s = create(c);
  const std::string wav = recording(c, "Hello there.");
  const int64_t revision = body_of(c.Get("/api/v1/sessions/" + s.id, s.auth()))["revision"];
  struct Case {
    httplib::MultipartFormDataItems items;
    std::string pointer, message;
  };
  const std::vector<Case> cases = {
      {{part("audio", "this is not a sound file at all", "voice.wav")}, "/audio", "not a sound file"},
      {{part("audio", wav.substr(0, wav.size() * 6 / 10), "cut.wav")}, "/audio", "truncated"},
      {{part("audio", std::string(44, '\0'), "zeros.wav")}, "/audio", "not a sound file"},
      {{part("transcript", "hello")}, "/audio", "is required"},
      {{part("audio", wav), part("mood", "cheerful")}, "/mood", "not a part this form takes"},
      {{part("audio", wav), part("audio", wav)}, "/audio", "more than once"},
      {{part("audio", wav), part("start", "soon")}, "/start", "not a number"},
      {{part("audio", wav), part("start", "-3")}, "/start", "outside its range"},
      {{part("audio", wav), part("voice", "xx-none")}, "/voice", "unknown voice"},
      {{part("cues", "0.00\tX\n0.50\tQ\n")}, "/cues/line/2", "shape 'Q'"},
      {{part("cues", R"({"mouthCues":[{"start":0,"end":1,"value":"Z"}]})")}, "/cues/mouthCues/0/value", ""},
      {{part("cues", "0.00\tX\n"), part("transcript", "hi")}, "/transcript", "own timing"},
  };
  for (const Case& cs : cases) {
    auto r = c.Post(speech_path(s), s.auth(), cs.items);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 422) << cs.pointer << " " << r->body;
    EXPECT_TRUE(pointers_of(r).count(cs.pointer)) << cs.pointer << "\n" << r->body;
    EXPECT_NE(messages_of(r).find(cs.message), std::string::npos) << messages_of(r);
  }
  // A form with no parts at all is not a form httplib can read.
  auto empty = c.Post(speech_path(s), s.auth(), httplib::MultipartFormDataItems{});
  ASSERT_TRUE(empty);
  EXPECT_EQ(empty->status, 400);
  EXPECT_NE(empty->body.find("multipart/form-data"), std::string::npos) << empty->body;
  // A stale If-Match is 412 before any work; a session that is not there is 404; no token, 401.
  httplib::Headers stale = s.auth();
  stale.emplace("If-Match", "\"r999\"");
  const auto refused = c.Post(speech_path(s), stale, httplib::MultipartFormDataItems{part("audio", wav)});
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 412);
  EXPECT_EQ(refused->get_header_value("ETag"), c.Get("/api/v1/sessions/" + s.id, s.auth())->get_header_value("ETag"));
  EXPECT_EQ(
      c.Post("/api/v1/sessions/nosuchsession/speech", s.auth(), httplib::MultipartFormDataItems{part("audio", wav)})
          ->status,
      404);
  EXPECT_EQ(c.Post(speech_path(s), httplib::MultipartFormDataItems{part("audio", wav)})->status, 401);
  const json after = body_of(c.Get("/api/v1/sessions/" + s.id, s.auth()));
  EXPECT_EQ(after["revision"], revision) << "no bad form changed the session";
  EXPECT_TRUE(after["animation"]["speech"].empty());

  // A clip that would overlap another fails its job with the pointer, and adds nothing.
  const json first = run_form(c, s, {part("cues", "0.00\tB\n2.00\tX\n"), part("start", "0")});
  ASSERT_EQ(first["state"], "done");
  const json overlapping = run_form(c, s, {part("cues", "0.00\tB\n2.00\tX\n"), part("start", "10")});
  EXPECT_EQ(overlapping["state"], "failed");
  ASSERT_FALSE(overlapping["problems"].empty()) << overlapping.dump();
  EXPECT_EQ(overlapping["problems"][0]["pointer"], "/start");
  EXPECT_EQ(body_of(c.Get(speech_path(s), s.auth()))["clips"].size(), 1u);
  EXPECT_EQ(c.Get(std::string("/api/v1/jobs/") + overlapping["id"].get<std::string>() + "/result", s.auth())->status,
            409);
}

TEST_F(Api, SpeechJobsWaitAFewAtATimeAndThenAre503WithRetryAfter) {
  // Ninety seconds of sound each, recognised freely: seconds of work apiece, against a fraction
  // of a second to send (at 8 kHz, 1.4 MB).
  SoundTrack sound;
  sound.sample_rate = 8000;
  sound.samples.resize(90 * 8000);
  for (size_t i = 0; i < sound.samples.size(); ++i)
    sound.samples[i] = int16_t(3000 * std::sin(double(i) * 0.1) * (i / 2000 % 2));
  const auto wav = encode_wav(sound);
  ASSERT_TRUE(wav.ok());
  const std::string bytes(wav->begin(), wav->end());
  const Created s = create(c);
  std::vector<std::string> accepted;
  int refused = 0;
  for (int i = 0; i < 6; ++i) {
    auto r = c.Post(speech_path(s), s.auth(), httplib::MultipartFormDataItems{part("audio", bytes, "long.wav")});
    ASSERT_TRUE(r);
    if (r->status == 202) {
      accepted.push_back(body_of(r)["id"]);
    } else {
      EXPECT_EQ(r->status, 503) << r->body;
      EXPECT_EQ(r->get_header_value("Retry-After"), "5");
      ++refused;
    }
  }
  EXPECT_EQ(accepted.size(), 4u) << "four wait or run at once";
  EXPECT_EQ(refused, 2);
  ASSERT_FALSE(accepted.empty());
  EXPECT_EQ(wait_for_job(c, s, accepted.front())["state"], "done");
}

TEST(ApiRecordings, ASessionKeepsRecordingsUpToItsLimitDroppingOnlyThoseNoClipUses) {
  const auto dir = test::temporary_directory("api-recordings");
  Server server(dir / "data", {"--recording-storage", "1"});
  Client c = server.client();
  // 0.7 MB each: one fits in the 1 MiB, two do not.
  auto tone = [](double hz) {
    SoundTrack t;
    t.samples.resize(16 * 22050);
    for (size_t i = 0; i < t.samples.size(); ++i)
      t.samples[i] = int16_t(4000 * std::sin(double(i) * hz / 22050 * 6.283));
    const auto wav = encode_wav(t);
    return std::string(wav->begin(), wav->end());
  };
  const std::string a = tone(200), b = tone(300);
  const Created s = create(c);
  const json first = run_form(c, s, {part("cues", "0.00\tB\n2.00\tX\n"), part("audio", a, "a.wav")});
  ASSERT_EQ(first["state"], "done") << first.dump();
  // The second does not fit while the first is in use: the job fails and adds nothing.
  const json second = run_form(c, s, {part("cues", "0.00\tB\n2.00\tX\n"), part("audio", b, "b.wav")});
  EXPECT_EQ(second["state"], "failed");
  EXPECT_NE(second.value("error", "").find("1 MiB a session may keep"), std::string::npos) << second.dump();
  EXPECT_EQ(body_of(c.Get(speech_path(s), s.auth()))["clips"].size(), 1u);

  // In another session, a recording whose clip could not be placed (it overlaps) is stored but
  // unused: the next one takes its room.
  const Created other = create(c);
  ASSERT_EQ(run_form(c, other, {part("cues", "0.00\tB\n4.00\tX\n"), part("start", "0")})["state"], "done");
  const json orphan = run_form(c, other, {part("cues", "0.00\tB\n1.00\tX\n"), part("audio", a), part("start", "10")});
  EXPECT_EQ(orphan["state"], "failed") << "it overlaps the first clip";
  const json taken = run_form(c, other, {part("cues", "0.00\tB\n1.00\tX\n"), part("audio", b), part("start", "200")});
  EXPECT_EQ(taken["state"], "done") << taken.dump();
}

TEST_F(Api, AnAnimationFileWithARecordedClipNeedsItsRecordingInTheSession) {
  const Created s = create(c);
  const json done = run_form(c, s, {part("audio", recording(c, "Hello there."), "hello.wav")});
  ASSERT_EQ(done["state"], "done");
  // The session's own animation goes back as it is.
  const std::string path = "/api/v1/sessions/" + s.id + "/animation";
  json animation = body_of(c.Get(path, s.auth()));
  animation.erase("revision");
  ASSERT_EQ(c.Put(path, s.auth(), animation.dump(), "application/json")->status, 200);
  // Another session does not have the recording: its clip would be silent, so it is refused.
  const Created other = create(c);
  auto r = c.Put("/api/v1/sessions/" + other.id + "/animation", other.auth(), animation.dump(), "application/json");
  ASSERT_EQ(r->status, 422);
  EXPECT_TRUE(pointers_of(r).count("/speech/0/audio")) << r->body;
}

}  // namespace
}  // namespace mien
