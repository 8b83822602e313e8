// `mien` as a user runs it: a real process, its output, its files and its exit code.
#include <sys/wait.h>
#include <array>
#include <cstdio>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "mien/image.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

struct ProcessResult {
  int exit_code;
  std::string output;  // stdout and stderr together
};

ProcessResult mien(const std::string& arguments) {
  const std::string command = std::string(MIEN_TEST_CLI) + " " + arguments + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  ProcessResult run{-1, ""};
  if (!pipe) return run;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) run.output.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

class Cli : public ::testing::Test {
 protected:
  std::filesystem::path dir = test::temporary_directory("cli");
};

TEST_F(Cli, HelpListsTheSubcommands) {
  const ProcessResult run = mien("--help");
  EXPECT_EQ(run.exit_code, 0);
  for (const char* command : {"info", "render"}) EXPECT_NE(run.output.find(command), std::string::npos) << command;
  const ProcessResult render_help = mien("render --help");
  EXPECT_EQ(render_help.exit_code, 0);
  for (const char* option : {"--expression", "--blend", "--set", "--mode", "--light-pos", "--background", "--out"})
    EXPECT_NE(render_help.output.find(option), std::string::npos) << option;
}

TEST_F(Cli, InfoPrintsTheModelAsJson) {
  const ProcessResult run = mien("info");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto info = nlohmann::json::parse(run.output);
  EXPECT_EQ(info["vertices"], test::default_model()->vertex_count());
  EXPECT_EQ(info["triangles"], test::default_model()->triangle_count());
  bool found = false;
  for (const auto& p : info["parameters"])
    if (p["name"] == "jawangle") {
      found = true;
      EXPECT_EQ(p["min"], 0);
      EXPECT_EQ(p["max"], 25);
      EXPECT_EQ(p["default"], 0);
      EXPECT_EQ(p["unit"], "degrees");
      EXPECT_EQ(p["group"], "mouth");
      EXPECT_TRUE(p.contains("label"));
    }
  EXPECT_TRUE(found);
  EXPECT_GE(info["surfaces"].size(), 10u);
  EXPECT_EQ(info["expressions"].size(), 7u);
}

TEST_F(Cli, RenderWritesEachFormat) {
  for (const char* ext : {"png", "bmp", "jpg", "webp"}) {
    const auto out = dir / (std::string("face.") + ext);
    const ProcessResult run = mien("render --expression happy --width 96 --height 80 --out " + out.string());
    ASSERT_EQ(run.exit_code, 0) << run.output;
    auto image = read_image(out);
    ASSERT_TRUE(image.ok()) << image.error().message;
    EXPECT_EQ(image->width, 96);
    EXPECT_EQ(image->height, 80);
  }
}

TEST_F(Cli, RenderTakesBlendSetSceneAndTransparency) {
  const auto out = dir / "blend.png";
  const ProcessResult run = mien(
      "render --blend fear=0.5,sad=0.5 --set jawangle=12 --mode textured --light-pos 10,20,60 "
      "--light-color 1,0.9,0.8 --diffuse 0.8,0.6,0.5 --specular 0.2,0.2,0.2 --shininess 30 "
      "--background transparent --width 64 --height 64 --out " +
      out.string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  auto image = read_image(out);
  ASSERT_TRUE(image.ok());
  EXPECT_EQ(image->pixel(0, 0)[3], 0);
  EXPECT_EQ(mien("render --context egl --width 32 --height 32 --out " + (dir / "egl.png").string()).exit_code, 0);
}

TEST_F(Cli, BadArgumentsGiveAClearMessageAndExitCodeTwo) {
  const std::string out = " --out " + (dir / "x.png").string();
  struct Case {
    std::string arguments, message;
  };
  const Case cases[] = {
      {"render --expression bored" + out,
       "unknown expression 'bored' (known: neutral, fear, sad, tired, surprise, angry, happy)"},
      {"render --set nose=1" + out, "--set: unknown parameter 'nose'"},
      {"render --set jawangle=40" + out, "--set: parameter 'jawangle': value 40 is outside its range 0..25"},
      {"render --set jawangle=wide" + out, "--set jawangle: 'wide' is not a number"},
      {"render --set jawangle" + out, "--set: expected NAME=VALUE, got 'jawangle'"},
      {"render --blend sad=2" + out, "--blend: expression 'sad': weight 2 is outside its range 0..1"},
      {"render --expression sad --blend sad=1" + out, "use --expression or --blend, not both"},
      {"render --mode shaded" + out, "--mode must be wireframe, flat, smooth or textured, got 'shaded'"},
      {"render --width 8" + out, "--width: value 8 is outside its range 16..4096"},
      {"render --light-pos 1,2" + out, "--light-pos: expected three numbers x,y,z"},
      {"render --diffuse 2,0,0" + out, "diffuse: component 2 is outside its range 0..1"},
      {"render --shininess 0" + out, "shininess: value 0 is outside its range 1..256"},
      {"render --background transparent --out " + (dir / "x.jpg").string(),
       "--background transparent needs .png or .webp; jpeg has no alpha channel"},
      {"render --out " + (dir / "x.xyz").string(), "--out must end in .png, .bmp, .jpg or .webp"},
      {"render", "--out FILE is required"},
      {"render --context vulkan" + out, "--context must be osmesa or egl, got 'vulkan'"},
  };
  for (const Case& c : cases) {
    const ProcessResult run = mien(c.arguments);
    EXPECT_EQ(run.exit_code, 2) << c.arguments << "\n" << run.output;
    EXPECT_NE(run.output.find(c.message), std::string::npos) << c.arguments << "\n" << run.output;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
  EXPECT_NE(mien("frobnicate").exit_code, 0);
  EXPECT_EQ(mien("render --width abc" + out).exit_code, 2);
}

TEST_F(Cli, AnUnwritableOutputIsAFailure) {
  const ProcessResult run = mien("render --width 32 --height 32 --out /nonexistent/dir/face.png");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.output.find("cannot write /nonexistent/dir/face.png"), std::string::npos) << run.output;
}

}  // namespace
}  // namespace mien
