// The live channel's audio in (docs/live.md, "Audio in") against the real server: PCM and Opus
// lip-synced as they are heard and recorded into the session, the same audio heard alike by the
// pooled decoders, a TTS's own timings, bad chunks named, and interrupts.
#include <algorithm>
#include <cstring>

#include <opus/opus.h>

#include "api/live_support.hpp"
#include "mien/media/audio.hpp"
#include "mien/speech/speech.hpp"

namespace mien {
namespace {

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
    if (t > 0 && t < audio.quiet - 0.1) {
      EXPECT_NEAR(jaw, rest, 0.5) << "the mouth moved in the quiet, at " << t;
    }
    if (t > audio.quiet + 0.1 && t < audio.quiet + audio.speech - 0.1)
      ++in_speech, low = std::min(low, jaw), high = std::max(high, jaw);
  }
  EXPECT_GT(in_speech, size_t(audio.speech * 30 * 0.8)) << "frames went missing while it spoke";
  EXPECT_GT(high - low, 4.0) << "the jaw hardly moved with the speech";
  // The speaker's face follows what is heard: the head nods with its stressed syllables (idle
  // life's drift alone moves it under a degree in these seconds: 0.6° with the behaviour off).
  double nod_low = 1e9, nod_high = -1e9;
  for (const json& f : frames) {
    const double t = f["t"].get<double>() - start, x = f["parameters"]["xangle"];
    if (t > audio.quiet && t < audio.quiet + audio.speech)
      nod_low = std::min(nod_low, x), nod_high = std::max(nod_high, x);
  }
  EXPECT_GT(nod_high - nod_low, 2.5) << "the head did not move with the voice heard";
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
  size_t stresses = 0;
  for (const json& e : clips[0]["prosody"]) stresses += e["kind"] == "stress";
  EXPECT_GE(stresses, 3u) << "the recorded clip keeps the prosody of what was heard";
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

}  // namespace
}  // namespace mien
