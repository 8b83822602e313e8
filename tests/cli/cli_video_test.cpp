// WebM out of `mien export` and `mien speak`: the speech as its sound, kept in step over a minute,
// and bad input refused with no file left.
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

TEST_F(Cli, ExportAndSpeakWriteAWebmWithTheSpeechAsItsSound) {
  const auto json_file = dir / "hello.json", webm = dir / "hello.webm", spoken = dir / "spoken.webm";
  ASSERT_EQ(mien("speak \"Hello, how are you today?\" --out " + json_file.string()).exit_code, 0);
  const ProcessResult run = mien("export " + json_file.string() + " --width 96 --height 80 --out " + webm.string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  auto animation = load_animation(json_file, *test::default_model());
  ASSERT_TRUE(animation.ok());
  const long frames = long(std::floor(animation->last_frame() + 1e-9)) + 1;
  const test::Probe probe = test::probe_media(webm);
  ASSERT_TRUE(probe.stream("video") && probe.stream("audio"));
  EXPECT_EQ(probe.stream("video")->codec, "vp9");
  EXPECT_EQ(probe.stream("video")->width, 96);
  EXPECT_EQ(probe.stream("video")->height, 80);
  EXPECT_EQ(probe.stream("video")->frames, frames);
  EXPECT_EQ(probe.stream("audio")->codec, "opus");
  EXPECT_NEAR(probe.duration, double(frames) / animation->fps, 1.0 / animation->fps);
  // The voice is there: the decoded sound is loud during the clip.
  const auto sound = test::decode_sound(webm);
  int peak = 0;
  for (int16_t v : sound) peak = std::max(peak, std::abs(int(v)));
  EXPECT_GT(peak, 3000);
  // `speak` writes the same kind of file in one step; `--fps` and `--from`/`--to` pick frames.
  ASSERT_EQ(mien("speak \"Hello, how are you today?\" --width 64 --height 64 --out " + spoken.string()).exit_code, 0);
  EXPECT_EQ(test::probe_media(spoken).streams.size(), 2u);
  const auto part = dir / "part.webm";
  ASSERT_EQ(mien("export " + json_file.string() +
                 " --from 5 --to 24 --fps 12.5 --width 64 --height 64 --crf 40 --speed 9 --out " + part.string())
                .exit_code,
            0);
  const test::Probe part_probe = test::probe_media(part);
  ASSERT_TRUE(part_probe.stream("video"));
  EXPECT_EQ(part_probe.stream("video")->frames, 10);  // frames 5, 7, …, 23 at half the rate
  EXPECT_NEAR(part_probe.duration, 0.8, 0.08);
  // Without speech there is no sound track.
  const auto silent = dir / "silent.webm";
  ASSERT_EQ(
      mien("export " + write_animation(dir).string() + " --width 48 --height 48 --out " + silent.string()).exit_code,
      0);
  EXPECT_EQ(test::probe_media(silent).streams.size(), 1u);
}

// The jaw opens at frame 20 and closes at frame 1480 of a 60 s export at 25 fps; the sound
// track (another file, at 22 050 Hz) clicks at both moments. Decoded by FFmpeg, each click and
// the first frame that shows the change lie within one frame of each other.
TEST_F(Cli, WebmSoundAndPictureStayTogetherOverAMinute) {
  constexpr double kFps = 25;
  constexpr int kOpen = 20, kClose = 1480, kFrames = 1500;
  std::ofstream(dir / "jaw.json") << R"({"format":"mien-animation","version":1,"fps":25,"interpolation":"step",
    "keyframes":[{"frame":0,"parameters":{"jawangle":0}},{"frame":20,"parameters":{"jawangle":24}},
                 {"frame":1480,"parameters":{"jawangle":0}},{"frame":1499,"parameters":{"jawangle":0}}]})";
  SoundTrack clicks;
  clicks.sample_rate = 22050;
  clicks.samples.assign(size_t(kFrames / kFps * clicks.sample_rate), 0);
  for (const int frame : {kOpen, kClose}) {
    const size_t at = size_t(std::lround(frame / kFps * clicks.sample_rate));
    for (size_t i = 0; i < 44; ++i) clicks.samples[at + i] = int16_t(i % 8 < 4 ? 24000 : -24000);  // 2 ms
  }
  const auto wav = write_wav(dir / "clicks.wav", clicks), webm = dir / "sync.webm";
  const ProcessResult run = mien("export " + (dir / "jaw.json").string() + " --audio " + wav.string() +
                                 " --width 96 --height 96 --out " + webm.string());
  ASSERT_EQ(run.exit_code, 0) << run.output;

  const auto frames = test::decode_video(webm, 96, 96);
  const auto times = test::video_frame_times(webm);
  ASSERT_EQ(frames.size(), size_t(kFrames));
  ASSERT_EQ(times.size(), size_t(kFrames));
  // A frame "differs" when many pixels changed a lot from the one before: the mouth, not noise.
  std::vector<size_t> changes;
  for (size_t f = 1; f < frames.size(); ++f) {
    int moved = 0;
    for (size_t p = 0; p < frames[f].rgba.size(); p += 4)
      if (std::abs(int(frames[f].rgba[p]) - int(frames[f - 1].rgba[p])) > 40) ++moved;
    if (moved > 20) changes.push_back(f);
  }
  ASSERT_EQ(changes.size(), 2u) << "the jaw moves twice";

  const test::Probe probe = test::probe_media(webm);
  ASSERT_TRUE(probe.stream("audio"));
  const double audio_start = std::max(0.0, probe.stream("audio")->start_time);
  const auto sound = test::decode_sound(webm);
  std::vector<double> click_times;
  for (size_t i = 0; i < sound.size(); ++i)
    if (std::abs(int(sound[i])) > 8000 &&
        (click_times.empty() || double(i) / 48000 + audio_start > click_times.back() + 1)) {
      click_times.push_back(audio_start + double(i) / 48000);
    }
  ASSERT_EQ(click_times.size(), 2u);
  for (size_t e = 0; e < 2; ++e) {
    const double picture = times[changes[e]];
    EXPECT_NEAR(picture, (e == 0 ? kOpen : kClose) / kFps, 0.5 / kFps) << "event " << e;
    EXPECT_NEAR(click_times[e], picture, 1 / kFps)
        << "event " << e << ": click at " << click_times[e] << " s, picture at " << picture << " s";
    RecordProperty(e == 0 ? "start_offset_ms" : "end_offset_ms", std::to_string((click_times[e] - picture) * 1000));
  }
}

TEST_F(Cli, WebmExportRejectsBadInputAndLeavesNoFile) {
  const auto file = write_animation(dir).string();
  const auto out = (dir / "x.webm").string();
  std::ofstream(dir / "notes.wav") << "these are not samples";
  SoundTrack empty;
  const RefusedCommand cases[] = {
      {"export " + file + " --out " + out + " --audio " + (dir / "notes.wav").string(),
       "not a sound file that can be read"},
      {"export " + file + " --out " + out + " --audio /nonexistent.wav", "--audio: cannot read /nonexistent.wav"},
      {"export " + file + " --out " + out + " --fps 500", "--fps: value 500 is outside its range 1..120"},
      {"export " + file + " --out " + out + " --crf 99", "--crf: must be a whole number from 4 to 63"},
      {"export " + file + " --out " + out + " --speed 1", "--speed: must be a whole number from 5 to 9"},
      {"export " + file + " --out " + out + " --bitrate 5", "--bitrate: must be a whole number from 50 to 50000"},
      {"export " + file + " --out " + (dir / "x.gif").string() + " --audio a.wav", "--audio is for video"},
  };
  expect_refused(cases);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.webm"));
  EXPECT_FALSE(std::filesystem::exists(dir / "x.webm.partial"));
  EXPECT_FALSE(std::filesystem::exists(dir / "x.gif"));
}

}  // namespace
}  // namespace mien
