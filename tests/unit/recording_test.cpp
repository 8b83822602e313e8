// Recordings as a speech clip takes them (mien/speech/recorded_speech.hpp): every format libsndfile
// reads, made by Debian's ffmpeg; each cut short is refused as truncated, never a crash; the
// bounds on length, channels and sample rate.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

#include "mien/media/audio.hpp"
#include "mien/speech/recorded_speech.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

std::vector<uint8_t> read_file(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Two seconds of a tone that comes and goes, as a WAV.
std::filesystem::path tone_wav(const std::filesystem::path& dir, int rate = 22050) {
  SoundTrack t;
  t.sample_rate = rate;
  t.samples.resize(size_t(2 * rate));
  for (size_t i = 0; i < t.samples.size(); ++i)
    t.samples[i] =
        int16_t(8000 * std::sin(double(i) * 2 * M_PI * 220 / rate) * (0.5 + 0.5 * std::sin(double(i) / rate * 6)));
  const auto wav = encode_wav(t);
  EXPECT_TRUE(wav.ok());
  const auto file = dir / "tone.wav";
  std::ofstream(file, std::ios::binary).write(reinterpret_cast<const char*>(wav->data()), std::streamsize(wav->size()));
  return file;
}

std::filesystem::path ffmpeg(const std::filesystem::path& in, const std::filesystem::path& out,
                             const std::string& options) {
  const std::string command =
      "ffmpeg -loglevel error -y -i '" + in.string() + "' " + options + " '" + out.string() + "'";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  return out;
}

TEST(Recording, EveryFormatDecodesAndEachCutShortIsRefusedAsTruncated) {
  const auto dir = test::temporary_directory("recording");
  const auto wav = tone_wav(dir);
  struct Format {
    std::string file, options;
  };
  const Format formats[] = {{"tone.wav", ""},
                            {"tone.flac", ""},
                            {"tone.ogg", "-c:a libvorbis"},
                            {"tone.opus", "-c:a libopus"},
                            {"tone.mp3", ""},
                            {"tone.aiff", ""},
                            {"tone-stereo-48k.flac", "-ac 2 -ar 48000"}};
  for (const Format& f : formats) {
    const auto file = f.file == "tone.wav" ? wav : ffmpeg(wav, dir / f.file, f.options);
    const auto bytes = read_file(file);
    const auto whole = decode_recording(bytes);
    ASSERT_TRUE(whole.ok()) << f.file << ": " << whole.error().message;
    EXPECT_NEAR(whole->seconds(), 2.0, 0.08) << f.file;
    // Cut at 60%: refused with the reason, not read as a shorter sound (and no crash: a cut Ogg
    // once made the decoder ask for SF_COUNT_MAX frames).
    const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + std::ptrdiff_t(bytes.size() * 6 / 10));
    const auto truncated = decode_recording(cut);
    ASSERT_FALSE(truncated.ok()) << f.file << " cut short was read as " << truncated->seconds() << " s";
    EXPECT_EQ(truncated.error().code, ErrorCode::invalid_input);
    EXPECT_NE(truncated.error().message.find("truncated"), std::string::npos)
        << f.file << ": " << truncated.error().message;
  }
  // An MP3 with neither a Xing nor an Info header declares no length: cut, it is a shorter MP3,
  // read to its last whole frame.
  const auto cbr = read_file(ffmpeg(wav, dir / "tone-cbr.mp3", "-write_xing 0 -b:a 64k"));
  ASSERT_TRUE(decode_recording(cbr).ok());
  const auto shorter =
      decode_recording(std::vector<uint8_t>(cbr.begin(), cbr.begin() + std::ptrdiff_t(cbr.size() / 2)));
  ASSERT_TRUE(shorter.ok()) << shorter.error().message;
  EXPECT_NEAR(shorter->seconds(), 1.0, 0.1);
  // A stream's WAV, whose writer never filled in its sizes, is whole.
  const auto streamed = dir / "streamed.wav";
  ASSERT_EQ(
      std::system(("ffmpeg -loglevel error -i '" + wav.string() + "' -f wav - > '" + streamed.string() + "'").c_str()),
      0);
  EXPECT_TRUE(decode_recording(read_file(streamed)).ok());
}

TEST(Recording, BoundsOnLengthChannelsAndRateAreStated) {
  const auto dir = test::temporary_directory("recording-bounds");
  const auto wav = tone_wav(dir);
  // Longer than the ten minutes a clip may last (silence compresses: FLAC keeps the file small).
  const auto long_file = dir / "long.flac";
  ASSERT_EQ(
      std::system(
          ("ffmpeg -loglevel error -f lavfi -i anullsrc=r=8000:cl=mono -t 601 '" + long_file.string() + "'").c_str()),
      0);
  const auto too_long = decode_recording(read_file(long_file));
  ASSERT_FALSE(too_long.ok());
  // Each is the caller's input, at the form's /audio part.
  EXPECT_EQ(too_long.error().code, ErrorCode::invalid_input);
  ASSERT_EQ(too_long.error().issues.size(), 1u);
  EXPECT_EQ(too_long.error().issues[0].pointer, "/audio");
  EXPECT_NE(too_long.error().message.find("600 s"), std::string::npos) << too_long.error().message;
  // 4 kHz is below the 8 kHz the decoder takes; so is a file with no sound in it.
  const auto low = decode_recording(read_file(ffmpeg(wav, dir / "low.wav", "-ar 4000")));
  ASSERT_FALSE(low.ok());
  EXPECT_NE(low.error().message.find("4000 Hz"), std::string::npos) << low.error().message;
  SoundTrack empty;
  const auto nothing = encode_wav(empty);
  ASSERT_TRUE(nothing.ok());
  EXPECT_FALSE(decode_recording(*nothing).ok());
  // More bytes than a recording may have, before any decoding.
  const std::vector<uint8_t> huge(kMaxRecordingBytes + 1, 0);
  const auto big = decode_recording(huge);
  ASSERT_FALSE(big.ok());
  EXPECT_EQ(big.error().code, ErrorCode::invalid_input);
  EXPECT_EQ(big.error().issues.at(0).pointer, "/audio");
  EXPECT_NE(big.error().message.find("bytes"), std::string::npos);
  // Five channels are mixed down to one.
  const auto surround = decode_recording(read_file(ffmpeg(wav, dir / "five.wav", "-ac 5")));
  ASSERT_TRUE(surround.ok()) << surround.error().message;
  EXPECT_NEAR(surround->seconds(), 2.0, 0.01);
}

}  // namespace
}  // namespace mien
