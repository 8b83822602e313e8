// `mien speak` and visemes: text with its marks, the speaker's behaviour, recordings and timing files.
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_support.hpp"
#include "mien/animation/animation.hpp"
#include "mien/media/audio.hpp"
#include "mien/media/image.hpp"
#include "unit/media_probe.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

TEST_F(Cli, RenderShapesTheMouthAsAViseme) {
  const auto closed = dir / "sil.png", open = dir / "aa.png";
  ASSERT_EQ(mien("render --viseme sil --width 96 --height 96 --out " + closed.string()).exit_code, 0);
  const ProcessResult aa = mien("render --viseme aa --expression happy --width 96 --height 96 --out " + open.string());
  ASSERT_EQ(aa.exit_code, 0) << aa.output;
  EXPECT_NE(read_image(closed)->rgba, read_image(open)->rgba);
  const ProcessResult bad = mien("render --viseme xx --out " + closed.string());
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.output.find("unknown viseme 'xx' (known: sil, PP"), std::string::npos) << bad.output;
  // A mouth shape reads in a close-up: a viseme is framed on the face unless --framing says
  // otherwise.
  const auto face = dir / "face.png", bust = dir / "bust.png";
  ASSERT_EQ(mien("render --framing face --viseme sil --width 96 --height 96 --out " + face.string()).exit_code, 0);
  ASSERT_EQ(mien("render --framing bust --viseme sil --width 96 --height 96 --out " + bust.string()).exit_code, 0);
  EXPECT_EQ(read_image(closed)->rgba, read_image(face)->rgba);
  EXPECT_NE(read_image(closed)->rgba, read_image(bust)->rgba);
  const auto plain = dir / "plain.png";
  ASSERT_EQ(mien("render --width 96 --height 96 --out " + plain.string()).exit_code, 0);
  EXPECT_EQ(read_image(plain)->rgba, read_image(bust)->rgba) << "without a viseme, the bust is the default";
}

// --behaviour sets the speaker's face: its amount (0 for none) with --seed, and the clip keeps the
// prosody it came from; from a recording, the prosody is the recording's.
// Marks in the text: the clip keeps what they chose, a mark that chose nothing is a warning on
// standard error (the rest is said), and --no-marks speaks them as written.
TEST_F(Cli, SpeakReadsTheTextsMarks) {
  const auto file = dir / "felt.json";
  const ProcessResult said =
      mien("speak \"[happy] We won the cup! [laughs] Then it rained.\" --behaviour 0 --out " + file.string());
  ASSERT_EQ(said.exit_code, 0) << said.output;
  EXPECT_NE(said.output.find("[laughs]: no expression 'laughs'"), std::string::npos) << said.output;
  auto animation = load_animation(file, *test::default_model());
  ASSERT_TRUE(animation.ok()) << animation.error().message;
  const SpeechClip& clip = animation->speech.at(0);
  ASSERT_EQ(clip.expressions.size(), 1u);
  EXPECT_EQ(clip.expressions[0].name, "happy");
  const int middle = int(animation->fps * 0.5 * (clip.expressions[0].start + clip.expressions[0].end));
  const ProcessResult sampled = mien("sample " + file.string() + " --frame " + std::to_string(middle));
  ASSERT_EQ(sampled.exit_code, 0) << sampled.output;
  EXPECT_GT(nlohmann::json::parse(sampled.output)["parameters"]["smile"].get<double>(), 0.8);
  ASSERT_EQ(mien("speak \"[happy] Hi\" --no-marks --out " + file.string()).exit_code, 0);
  const SpeechClip plain = load_animation(file, *test::default_model())->speech.at(0);
  EXPECT_FALSE(plain.input.marks);
  EXPECT_TRUE(plain.expressions.empty());
  EXPECT_GT(plain.phonemes.size(), 6u) << "happy, hi";
}

TEST_F(Cli, SpeakSetsTheSpeakersBehaviour) {
  const auto file = dir / "said.json";
  const std::string text = "\"Is it far? No, it is just past the bridge.\"";
  ASSERT_EQ(mien("speak " + text + " --behaviour 1.5 --seed 4 --out " + file.string()).exit_code, 0);
  auto animation = load_animation(file, *test::default_model());
  ASSERT_TRUE(animation.ok()) << animation.error().message;
  const SpeechClip& clip = animation->speech.at(0);
  EXPECT_EQ(clip.behaviour, (BehaviourSettings{true, 1.5, 4}));
  auto count = [&](const SpeechClip& c, ProsodyKind kind) {
    return std::count_if(c.prosody.begin(), c.prosody.end(), [&](const ProsodyEvent& e) { return e.kind == kind; });
  };
  EXPECT_GT(count(clip, ProsodyKind::stress), 3);
  EXPECT_GE(count(clip, ProsodyKind::accent), 1);
  EXPECT_EQ(count(clip, ProsodyKind::question), 1);
  // The head moves in what `sample` reads.
  double most = 0;
  for (int frame = 0; frame < int(clip.end_frame(animation->fps)); frame += 2) {
    const ProcessResult sampled = mien("sample " + file.string() + " --frame " + std::to_string(frame));
    ASSERT_EQ(sampled.exit_code, 0) << sampled.output;
    most = std::max(most, std::abs(nlohmann::json::parse(sampled.output)["parameters"]["xangle"].get<double>()));
  }
  EXPECT_GT(most, 2.0) << "no nod";

  ASSERT_EQ(mien("speak " + text + " --behaviour 0 --out " + file.string()).exit_code, 0);
  EXPECT_FALSE(load_animation(file, *test::default_model())->speech.at(0).behaviour.enabled);
  const ProcessResult bad = mien("speak " + text + " --behaviour 3 --out " + file.string());
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.output.find("--behaviour: value 3 is outside its range 0..2"), std::string::npos) << bad.output;

  const auto heard = dir / "heard.json";
  const ProcessResult recorded = mien("speak --audio " + (test::source_dir() / "tests/data/speech/hello.wav").string() +
                                      " --out " + heard.string());
  ASSERT_EQ(recorded.exit_code, 0) << recorded.output;
  auto from_audio = load_animation(heard, *test::default_model());
  ASSERT_TRUE(from_audio.ok()) << from_audio.error().message;
  EXPECT_GE(count(from_audio->speech.at(0), ProsodyKind::stress), 1) << "stress from the recording's voice";
  EXPECT_GE(count(from_audio->speech.at(0), ProsodyKind::phrase), 1);
}

TEST_F(Cli, SpeakWritesAnAnimationItsAudioAndFrames) {
  const auto json_file = dir / "hello.json", wav = dir / "hello.wav", gif = dir / "hello.gif";
  const std::string text = "\"Hello, how are you?\"";
  const ProcessResult spoke = mien("speak " + text + " --voice en-us --out " + json_file.string());
  ASSERT_EQ(spoke.exit_code, 0) << spoke.output;
  EXPECT_NE(spoke.output.find("mien speak: wrote " + json_file.string() + " (an animation, "), std::string::npos)
      << spoke.output;
  auto animation = load_animation(json_file, *test::default_model());
  ASSERT_TRUE(animation.ok()) << animation.error().message;
  ASSERT_EQ(animation->speech.size(), 1u);
  EXPECT_EQ(animation->speech[0].input.text, "Hello, how are you?");
  EXPECT_GT(animation->speech[0].phonemes.size(), 10u);
  // The file is what `sample` and `export` read: the mouth moves during the clip.
  const ProcessResult sampled = mien("sample " + json_file.string() + " --frame 12");
  ASSERT_EQ(sampled.exit_code, 0) << sampled.output;
  EXPECT_NE(sampled.output.find("\"jawangle\""), std::string::npos);

  ASSERT_EQ(mien("speak " + text + " --rate 200 --pitch 60 --out " + wav.string()).exit_code, 0);
  std::ifstream in(wav, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  const auto audio = decode_audio({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()});
  ASSERT_TRUE(audio.ok());
  EXPECT_GT(audio->seconds(), 0.7);

  const ProcessResult frames = mien("speak " + text + " --width 64 --height 64 --out " + gif.string());
  ASSERT_EQ(frames.exit_code, 0) << frames.output;
  EXPECT_GT(std::filesystem::file_size(gif), 1000u);

  for (const std::string& bad :
       {std::string("speak \"\" --out ") + json_file.string(), "speak hi --voice nowhere --out " + json_file.string(),
        "speak hi --rate 5 --out " + json_file.string(), std::string("speak hi --out x.mp3")}) {
    const ProcessResult run = mien(bad);
    EXPECT_EQ(run.exit_code, 2) << bad << ": " << run.output;
    EXPECT_NE(run.output.find("speak: "), std::string::npos) << run.output;
  }
}

// ---- lip sync from recordings and timing files ------------------------------------------------

TEST_F(Cli, SpeakFromARecordingWithAndWithoutItsTranscript) {
  const std::string text = "Please call Stella and ask her to bring these things with her from the store.";
  const auto wav = dir / "voice.wav";
  ASSERT_EQ(mien("speak \"" + text + "\" --out " + wav.string()).exit_code, 0);
  for (const bool with_transcript : {true, false}) {
    const auto out = dir / (with_transcript ? "aligned.json" : "free.json");
    const ProcessResult run =
        mien("speak --audio " + wav.string() + (with_transcript ? " --transcript \"" + text + "\"" : std::string()) +
             " --out " + out.string());
    ASSERT_EQ(run.exit_code, 0) << run.output;
    auto animation = load_animation(out, *test::default_model());
    ASSERT_TRUE(animation.ok()) << animation.error().message;
    ASSERT_EQ(animation->speech.size(), 1u);
    const SpeechClip& clip = animation->speech[0];
    EXPECT_EQ(clip.source, ClipSource::audio);
    EXPECT_EQ(clip.method, with_transcript ? "aligned" : "recognised");
    EXPECT_EQ(clip.audio.size(), 64u) << "the sound's SHA-256";
    EXPECT_EQ(clip.audio_file, "voice.wav");
    EXPECT_GT(clip.phonemes.size(), 20u);
    EXPECT_NEAR(clip.duration, 3.7, 0.3);
    // The animation plays the recording: its video has the sound, read from audio_file.
    const auto webm = dir / (with_transcript ? "aligned.webm" : "free.webm");
    ASSERT_EQ(mien("export " + out.string() + " --width 64 --height 64 --out " + webm.string()).exit_code, 0);
    const test::Probe probe = test::probe_media(webm);
    ASSERT_TRUE(probe.stream("audio"));
    int peak = 0;
    for (int16_t v : test::decode_sound(webm)) peak = std::max(peak, std::abs(int(v)));
    EXPECT_GT(peak, 3000);
  }
}

TEST_F(Cli, SpeakFromTimingFilesOfEachFormat) {
  const auto data = test::source_dir() / "tests/data/timings";
  for (const char* file : {"rhubarb.tsv", "rhubarb.json", "azure.json", "visemes.json", "phonemes-arpabet.json",
                           "phonemes-ipa.json", "gentle.json", "words.json", "elevenlabs.json"}) {
    const auto out = dir / "cues.json";
    const ProcessResult run = mien("speak --cues " + (data / file).string() + " --out " + out.string());
    ASSERT_EQ(run.exit_code, 0) << file << ": " << run.output;
    auto animation = load_animation(out, *test::default_model());
    ASSERT_TRUE(animation.ok()) << file;
    EXPECT_EQ(animation->speech[0].source, ClipSource::timings) << file;
    EXPECT_FALSE(animation->speech[0].method.empty()) << file;
    EXPECT_GT(animation->speech[0].phonemes.size(), 2u) << file;
  }
  const auto out = (dir / "x.json").string();
  const RefusedCommand cases[] = {
      {"speak --cues " + (data / "bad-rhubarb.tsv").string() + " --out " + out, "/line/2: shape 'Q'"},
      {"speak --cues " + (data / "bad-azure.json").string() + " --out " + out, "/1/visemeId"},
      {"speak --cues /nonexistent.json --out " + out, "--cues: cannot read /nonexistent.json"},
      {"speak --audio " + (data / "rhubarb.tsv").string() + " --out " + out, "not a sound file that can be read"},
      {"speak hello --audio " + (data / "rhubarb.tsv").string() + " --out " + out, "not both"},
      {"speak --transcript hello --out " + out, "--transcript goes with --audio"},
      {"speak --out " + out, "say something"},
  };
  expect_refused(cases);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.json"));
}

}  // namespace
}  // namespace mien
