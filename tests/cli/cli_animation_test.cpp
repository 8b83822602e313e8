// `mien` with animation files: sample, render a frame, export GIF, frames and glb, plot, import
// a Live Link Face take, and what bad input gets.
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

TEST_F(Cli, SamplePrintsTheInBetweensAsJson) {
  const ProcessResult run = mien("sample " + write_animation(dir).string() + " --frame 2.5");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto out = nlohmann::json::parse(run.output);
  EXPECT_DOUBLE_EQ(out["parameters"]["jawangle"].get<double>(), 5.0);
  EXPECT_DOUBLE_EQ(out["parameters"]["smile"].get<double>(), 0.25);
  EXPECT_EQ(out["parameters"]["eyelid"], 1.0);  // no key holds it: the default
  EXPECT_EQ(out["light"]["color"][1], 0.5);     // one light key: constant
}

TEST_F(Cli, RenderSamplesAnAnimationFrame) {
  const auto file = write_animation(dir).string();
  ASSERT_EQ(mien("render --animation " + file + " --frame 0 --width 64 --height 64 --out " + (dir / "a.png").string())
                .exit_code,
            0);
  ASSERT_EQ(mien("render --animation " + file + " --frame 10 --width 64 --height 64 --out " + (dir / "b.png").string())
                .exit_code,
            0);
  // Over the whole 64² image, most of which stays background or shirt.
  EXPECT_GT(compare_images(*read_image(dir / "a.png"), *read_image(dir / "b.png"))->mean, 0.5);
}

TEST_F(Cli, ExportWritesALoopingGifAndImageSequences) {
  const auto file = write_animation(dir).string();
  const ProcessResult gif = mien("export " + file + " --out " + (dir / "a.gif").string() + " --width 48 --height 48");
  ASSERT_EQ(gif.exit_code, 0) << gif.output;
  std::ifstream in(dir / "a.gif", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(bytes.substr(0, 6), "GIF89a");
  EXPECT_NE(bytes.find("NETSCAPE2.0"), std::string::npos) << "no loop extension";
  // 11 frames (0..10), each a graphic control extension with a 1/10 s delay (10 hundredths).
  size_t frames = 0, position = 0;
  while ((position = bytes.find("\x21\xF9\x04", position)) != std::string::npos) {
    EXPECT_EQ(uint8_t(bytes[position + 4]), 10) << "frame delay";
    ++frames;
    position += 3;
  }
  EXPECT_EQ(frames, 11u);
  EXPECT_NE(gif.output.find("mien export: wrote " + (dir / "a.gif").string() + " (11 frames, "), std::string::npos)
      << gif.output;
  // The frames' directory is made when missing.
  const ProcessResult png = mien("export " + file + " --out " + (dir / "frames/%04d.png").string() +
                                 " --from 2 --to 6 --fps 5 --width 32 --height 32");
  ASSERT_EQ(png.exit_code, 0) << png.output;
  EXPECT_NE(png.output.find("mien export: wrote " + (dir / "frames/0000.png").string() + " (3 frames, the first"),
            std::string::npos)
      << png.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "frames/0000.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "frames/0002.png"));
  EXPECT_FALSE(std::filesystem::exists(dir / "frames/0003.png"));  // frames 2, 4, 6 at half the rate
  ASSERT_EQ(
      mien("export " + file + " --out " + (dir / "frames/%03d.bmp").string() + " --width 32 --height 32").exit_code, 0);
  EXPECT_EQ(read_image(dir / "frames/010.bmp")->width, 32);
}

TEST_F(Cli, PlotWritesAnSvgWithTheCurvesAndKeys) {
  const auto file = write_animation(dir).string();
  ASSERT_EQ(mien("plot " + file + " --parameter jawangle --compare --out " + (dir / "p.svg").string()).exit_code, 0);
  std::ifstream in(dir / "p.svg");
  const std::string svg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  for (const char* kind : {"step", "linear", "bspline", "cardinal", "cardinal-hold", "monotone"})
    EXPECT_NE(svg.find(std::string("data-interpolation=\"") + kind + "\""), std::string::npos) << kind;
  size_t keys = 0;
  for (size_t p = 0; (p = svg.find("class=\"key\"", p)) != std::string::npos; ++p) ++keys;
  EXPECT_EQ(keys, 2u);
  const ProcessResult smile = mien("plot " + file + " --parameter smile --out " + (dir / "q.svg").string());
  ASSERT_EQ(smile.exit_code, 0) << smile.output;
  EXPECT_NE(smile.output.find("mien plot: wrote " + (dir / "q.svg").string() + " (smile's curve, "), std::string::npos)
      << smile.output;
}

TEST_F(Cli, AnimationCommandsRejectBadInput) {
  const auto file = write_animation(dir).string();
  const auto bad = write_animation(dir / "..", R"({"format":"mien-animation","version":1,"fps":500})").string();
  const RefusedCommand cases[] = {
      {"sample " + bad + " --frame 1", "/fps: value 500 is outside its range 1..120"},
      {"sample /nonexistent.json --frame 1", "cannot read /nonexistent.json"},
      {"plot " + file + " --parameter nose --out " + (dir / "x.svg").string(), "unknown parameter 'nose'"},
      {"export " + file + " --out " + (dir / "x.mp4").string(),
       "--out must be FILE.webm, FILE.gif, FILE.glb, or a frame pattern"},
      {"export " + file + " --out " + (dir / "x.glb").string() + " --fps 50", "a glb keeps the animation's times"},
      {"export " + file + " --out " + (dir / "x.glb").string() + " --from 8 --to 2", "0 ≤ from ≤ to"},
      {"export " + file + " --out " + (dir / "frames.png").string(), "exactly one %d-style field"},
      {"export " + file + " --out " + (dir / "x.gif").string() + " --from 8 --to 2", "0 ≤ from ≤ to"},
      {"export " + file + " --out " + (dir / "x.gif").string() + " --fps 999", "--fps: value 999 is outside its range"},
      {"render --animation " + bad + " --out " + (dir / "x.png").string(), "--animation:"},
  };
  expect_refused(cases);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.gif"));
  EXPECT_FALSE(std::filesystem::exists(dir / "x.glb"));
}

TEST_F(Cli, ImportTurnsALiveLinkFaceTakeIntoKeyFrames) {
  const auto take = dir / "take.csv";
  std::ofstream(take) << "Timecode,BlendShapeCount,JawOpen,MouthSmileLeft,MouthSmileRight\n"
                         "00:00:00:00.000,61,0,0,0\n00:00:00:01.000,61,0.4,0.5,0.5\n00:00:00:02.000,61,0.8,1,1\n";
  const ProcessResult run = mien("import " + take.string() + " --fps 30 --out " + (dir / "take.json").string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("3 key frames at 30 fps"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("mien import: wrote " + (dir / "take.json").string() + " (3 key frames, "),
            std::string::npos)
      << run.output;
  const ProcessResult sampled = mien("sample " + (dir / "take.json").string() + " --frame 2");
  EXPECT_NE(sampled.output.find("\"jawangle\": 20.0"), std::string::npos) << sampled.output;
  EXPECT_NE(sampled.output.find("\"smile\": 1.0"), std::string::npos) << sampled.output;
  std::ofstream(dir / "bad.csv") << "Timecode,JawOpen\n0,0.5\n1,lots\n";
  const ProcessResult bad = mien("import " + (dir / "bad.csv").string() + " --out " + (dir / "bad.json").string());
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.output.find("/line/3/JawOpen: 'lots' is not a number"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.json"));
}

TEST_F(Cli, ExportWritesAGlbAndSaysHowEachChannelWent) {
  const auto file = write_animation(dir).string();
  const ProcessResult run = mien("export " + file + " --out " + (dir / "face.glb").string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream in(dir / "face.glb", std::ios::binary);
  const std::string glb((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(glb.substr(0, 4), "glTF");
  EXPECT_NE(run.output.find("export: face weights:"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("export: jaw rotation:"), std::string::npos) << run.output;
}

TEST_F(Cli, AnUnwritableOutputIsAFailure) {
  const ProcessResult run = mien("render --width 32 --height 32 --out /nonexistent/dir/face.png");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("cannot write /nonexistent/dir/face.png"), std::string::npos) << run.output;
}

}  // namespace
}  // namespace mien
