// The WebM writer, read back by FFmpeg (ffprobe and ffmpeg, not our code): its streams, frame
// count and duration, its pictures against Mien's own renders, its sound, and its errors.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "mien/animation/animation.hpp"
#include "mien/base/file_io.hpp"
#include "mien/media/webm_writer.hpp"
#include "mien/render/render.hpp"
#include "unit/media_probe.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

// A picture that moves: a diagonal ramp shifted by the frame number, and a square.
Image moving(int w, int h, int frame) {
  Image image{w, h, std::vector<uint8_t>(size_t(w) * size_t(h) * 4, 255)};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = image.pixel(x, y);
      p[0] = uint8_t((x + frame * 3) * 255 / (w + 300));
      p[1] = uint8_t(y * 200 / h + 30);
      const bool square = std::abs(x - (frame * 2) % w) < 8 && std::abs(y - h / 2) < 8;
      p[2] = square ? 250 : uint8_t(((x + y) * 127) / (w + h) + 64);
    }
  return image;
}

SoundTrack tone(double seconds, int rate = 22050, double hz = 440) {
  SoundTrack sound;
  sound.sample_rate = rate;
  sound.samples.resize(size_t(seconds * rate));
  for (size_t i = 0; i < sound.samples.size(); ++i)
    sound.samples[i] = int16_t(8000 * std::sin(2 * std::numbers::pi * hz * double(i) / rate));
  return sound;
}

std::filesystem::path write_video(const std::vector<uint8_t>& bytes, const std::string& name) {
  const auto path = test::temporary_directory("webm") / name;
  EXPECT_TRUE(write_file(path, bytes).ok());
  return path;
}

std::vector<uint8_t> encode(const VideoOptions& options, std::optional<SoundTrack> sound, long frames) {
  WebmWriter writer(options, std::move(sound));
  for (long i = 0; i < frames; ++i) {
    const Status s = writer.add(moving(options.width, options.height, int(i)));
    EXPECT_TRUE(s.ok()) << s.error().message;
  }
  auto bytes = writer.finish();
  EXPECT_TRUE(bytes.ok()) << bytes.error().message;
  return bytes.ok() ? *bytes : std::vector<uint8_t>{};
}

TEST(WebmWriter, FfprobeReadsVp9AndOpusWithTheFramesAndDurationWritten) {
  const VideoOptions options{160, 96, 25.0};
  const auto path = write_video(encode(options, tone(2.0), 50), "tone.webm");
  const test::Probe probe = test::probe_media(path);
  EXPECT_NE(probe.format.find("webm"), std::string::npos);
  const auto* video = probe.stream("video");
  const auto* audio = probe.stream("audio");
  ASSERT_TRUE(video && audio);
  EXPECT_EQ(video->codec, "vp9");
  EXPECT_EQ(video->width, 160);
  EXPECT_EQ(video->height, 96);
  EXPECT_EQ(video->frames, 50);
  EXPECT_EQ(audio->codec, "opus");
  EXPECT_EQ(audio->sample_rate, 48000);
  EXPECT_EQ(audio->channels, 1);
  EXPECT_NEAR(probe.duration, 2.0, 1.0 / 25);
  // The decoded sound is the video's length (pre-skip and the last packet's padding dropped),
  // and it is the tone: its level is the source's (8000 peak: RMS ~5657).
  const auto sound = test::decode_sound(path);
  EXPECT_NEAR(double(sound.size()) / 48000, 2.0, 1.0 / 25);
  double squares = 0;
  for (size_t i = 4800; i < sound.size() - 4800; ++i) squares += double(sound[i]) * sound[i];
  EXPECT_NEAR(std::sqrt(squares / double(sound.size() - 9600)), 5657, 600);
}

TEST(WebmWriter, AShortSoundIsPaddedWithSilenceAndALongOneCut) {
  const VideoOptions options{64, 64, 10.0};
  for (const double seconds : {0.5, 9.0}) {
    const auto path = write_video(encode(options, tone(seconds, 16000), 30), "pad.webm");
    const auto sound = test::decode_sound(path);
    EXPECT_NEAR(double(sound.size()) / 48000, 3.0, 0.1) << "a " << seconds << " s sound under 3 s of video";
    if (seconds < 1 && sound.size() > 48000 * 2) {
      int loudest_after = 0;
      for (size_t i = 48000; i < sound.size(); ++i) loudest_after = std::max(loudest_after, std::abs(int(sound[i])));
      EXPECT_LT(loudest_after, 100) << "silence after the sound ends";
    }
  }
}

TEST(WebmWriter, WithoutASoundTheFileHasNoAudioTrack) {
  const auto path = write_video(encode(VideoOptions{64, 48, 30.0}, std::nullopt, 12), "silent.webm");
  const test::Probe probe = test::probe_media(path);
  ASSERT_EQ(probe.streams.size(), 1u);
  EXPECT_EQ(probe.streams[0].codec, "vp9");
  EXPECT_EQ(probe.streams[0].frames, 12);
  EXPECT_NEAR(probe.duration, 12.0 / 30, 1.0 / 30);
}

TEST(WebmWriter, OddSizesAreKeptExactly) {
  const VideoOptions options{127, 65, 25.0};
  const auto path = write_video(encode(options, std::nullopt, 10), "odd.webm");
  const test::Probe probe = test::probe_media(path);
  ASSERT_TRUE(probe.stream("video"));
  EXPECT_EQ(probe.stream("video")->width, 127);
  EXPECT_EQ(probe.stream("video")->height, 65);
  const auto frames = test::decode_video(path, 127, 65);
  ASSERT_EQ(frames.size(), 10u);
  for (int i = 0; i < 10; ++i) EXPECT_GE(test::psnr(frames[size_t(i)], moving(127, 65, i)), 30) << "frame " << i;
}

// The face as Mien renders it, against the same frames decoded from the video.
TEST(WebmWriter, DecodedFramesMatchMiensRendersAbove35dB) {
  auto model = test::default_model();
  auto renderer = Renderer::create(model);
  ASSERT_TRUE(renderer.ok()) << renderer.error().message;
  Animation animation;
  animation.fps = 25;
  animation.keyframes = {{0, "", {{"jawangle", 0}, {"smile", 0}, {"yangle", -15}}},
                         {12, "", {{"jawangle", 20}, {"smile", 0.5}, {"yangle", 0}}},
                         {24, "", {{"jawangle", 2}, {"smile", 1}, {"yangle", 20}}}};
  const Scene scene = default_scene(*model);
  auto clip = AnimationClip::compile(animation, *model, test::default_expressions().neutral().values, scene.light);
  ASSERT_TRUE(clip.ok()) << clip.error().message;
  constexpr int kSize = 256, kFrames = 25;
  WebmWriter writer(VideoOptions{kSize, kSize, 25.0}, std::nullopt);
  std::vector<Image> rendered;
  for (int i = 0; i < kFrames; ++i) {
    auto image = (*renderer)->render_parameters(clip->sample(i).parameters, scene, kSize, kSize);
    ASSERT_TRUE(image.ok());
    ASSERT_TRUE(writer.add(*image).ok());
    rendered.push_back(std::move(image).value());
  }
  auto bytes = writer.finish();
  ASSERT_TRUE(bytes.ok());
  const auto decoded = test::decode_video(write_video(*bytes, "face.webm"), kSize, kSize);
  ASSERT_EQ(decoded.size(), size_t(kFrames));
  double worst = 1e9;
  for (int i = 0; i < kFrames; ++i) worst = std::min(worst, test::psnr(decoded[size_t(i)], rendered[size_t(i)]));
  EXPECT_GE(worst, 35.0);
  RecordProperty("worst_psnr_db", std::to_string(worst));
}

TEST(WebmWriter, BadOptionsNameTheirField) {
  auto field_of = [](const VideoOptions& o) {
    const auto issues = video_option_issues(o);
    return issues.empty() ? std::string() : issues.front().first;
  };
  EXPECT_EQ(field_of(VideoOptions{}), "");
  EXPECT_EQ(field_of(VideoOptions{0, 64}), "width");
  EXPECT_EQ(field_of(VideoOptions{64, 20000}), "height");
  EXPECT_EQ(field_of(VideoOptions{64, 64, 0.5}), "fps");
  EXPECT_EQ(field_of(VideoOptions{64, 64, 25, 99}), "crf");
  EXPECT_EQ(field_of(VideoOptions{64, 64, 25, kDefaultCrf, 10}), "bitrate");
  EXPECT_EQ(field_of(VideoOptions{64, 64, 25, kDefaultCrf, 0, 2}), "speed");
  WebmWriter bad(VideoOptions{64, 64, 25, 99}, std::nullopt);
  const Status s = bad.add(moving(64, 64, 0));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("crf"), std::string::npos) << s.error().message;
}

TEST(WebmWriter, AFrameOfTheWrongSizeIsAStickyError) {
  WebmWriter writer(VideoOptions{64, 64, 25.0}, tone(1));
  ASSERT_TRUE(writer.add(moving(64, 64, 0)).ok());
  const Status wrong = writer.add(moving(32, 64, 1));
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.error().message.find("64×64"), std::string::npos) << wrong.error().message;
  EXPECT_FALSE(writer.add(moving(64, 64, 2)).ok());
  EXPECT_FALSE(writer.finish().ok());
  WebmWriter empty(VideoOptions{64, 64, 25.0}, std::nullopt);
  EXPECT_FALSE(empty.finish().ok()) << "a video needs a frame";
}

TEST(WebmWriter, ABitrateTargetIsHeldAndAHigherCrfIsSmaller) {
  const auto at = [](VideoOptions o) { return double(encode(o, std::nullopt, 100).size()); };
  const double crf20 = at(VideoOptions{256, 256, 25.0, 20}), crf45 = at(VideoOptions{256, 256, 25.0, 45});
  EXPECT_LT(crf45, crf20 * 0.8);
  const double kbps = at(VideoOptions{256, 256, 25.0, kDefaultCrf, 300}) * 8 / 4.0 / 1000;  // 100 frames = 4 s
  EXPECT_NEAR(kbps, 300, 150);
}

}  // namespace
}  // namespace mien
