// `mien` as a user runs it: a real process, its output, its files and its exit code. Help, info,
// rendering, bad arguments and avatars here; animations, speech and video beside it.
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

TEST_F(Cli, HelpListsTheSubcommands) {
  const ProcessResult run = mien("--help");
  EXPECT_EQ(run.exit_code, 0);
  // Every subcommand in the list, and in the first line too (it once left out speak, voices and
  // migrate); the hidden speech worker in neither.
  const std::string first_line = run.output.substr(0, run.output.find('\n'));
  for (const char* command :
       {"info", "render", "sample", "export", "import", "plot", "speak", "voices", "serve", "backup", "migrate"}) {
    EXPECT_NE(run.output.find(std::string("  ") + command + " "), std::string::npos) << command;
    EXPECT_NE(first_line.find(command), std::string::npos) << command << " in: " << first_line;
  }
  EXPECT_EQ(run.output.find("speech-worker"), std::string::npos);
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

// The libraries that only some commands need are opened when first used
// (core/src/base/shared_library.hpp), so the quick commands start without them: the dynamic
// loader's own record of the files it loads (LD_DEBUG=files) says which were.
TEST_F(Cli, QuickCommandsLoadNoneOfTheLibrariesOpenedOnFirstUse) {
  const char* late[] = {"libOSMesa.so",       "libEGL.so",     "libespeak-ng.so",   "libpq.so",   "libsndfile.so",
                        "libpocketsphinx.so", "libarchive.so", "libOpenImageIO.so", "libaubio.so"};
  const std::string hold = (test::source_dir() / "docs/animation/hold.json").string();
  for (const std::string& command : std::vector<std::string>{"--version", "info", "sample " + hold + " --frame 3"}) {
    const ProcessResult run = mien(command, "LD_DEBUG=files ");
    ASSERT_EQ(run.exit_code, 0) << command << "\n" << run.output;
    ASSERT_NE(run.output.find("file=libstdc++.so"), std::string::npos) << "no loader record:\n" << run.output;
    for (const char* library : late)
      EXPECT_EQ(run.output.find(std::string("file=") + library), std::string::npos) << command << " loads " << library;
  }
  // …and the commands that need one open it.
  const ProcessResult render =
      mien("render --width 32 --height 32 --out " + (dir / "f.png").string(), "LD_DEBUG=files ");
  ASSERT_EQ(render.exit_code, 0) << render.output;
  EXPECT_TRUE(render.output.find("file=libOSMesa.so.8") != std::string::npos ||
              render.output.find("file=libEGL.so.1") != std::string::npos)
      << "render opened neither OSMesa nor EGL";
}

TEST_F(Cli, RenderWritesEachFormat) {
  for (const char* ext : {"png", "bmp", "jpg", "webp"}) {
    const auto out = dir / (std::string("face.") + ext);
    const ProcessResult run = mien("render --expression happy --width 96 --height 80 --out " + out.string());
    ASSERT_EQ(run.exit_code, 0) << run.output;
    // A run that succeeds says what it wrote, on stderr.
    EXPECT_NE(run.output.find("mien render: wrote " + out.string() + " (96×80, "), std::string::npos) << run.output;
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
  // --camera orbits the head: the profile is another picture.
  ASSERT_EQ(mien("render --width 64 --height 64 --out " + (dir / "front.png").string()).exit_code, 0);
  ASSERT_EQ(mien("render --camera 90,0 --width 64 --height 64 --out " + (dir / "side.png").string()).exit_code, 0);
  EXPECT_GT(compare_images(*read_image(dir / "front.png"), *read_image(dir / "side.png"))->mean, 1.0);
  // --zoom comes in on what the framing shows.
  ASSERT_EQ(mien("render --zoom 2 --width 64 --height 64 --out " + (dir / "closer.png").string()).exit_code, 0);
  EXPECT_GT(compare_images(*read_image(dir / "front.png"), *read_image(dir / "closer.png"))->mean, 1.0);
}

TEST_F(Cli, BadArgumentsGiveAClearMessageAndExitCodeTwo) {
  const std::string out = " --out " + (dir / "x.png").string();
  const RefusedCommand cases[] = {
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
      {"render --camera 90" + out, "--camera must be azimuth,elevation in degrees, e.g. 90,0; got '90'"},
      {"render --camera 0,-85" + out, "camera.elevation: value -85 is outside its range -80..80"},
      {"render --zoom 0" + out, "camera.zoom: value 0 is outside its range 0.25..4"},
      {"render --diffuse 2,0,0" + out, "diffuse: component 2 is outside its range 0..1"},
      {"render --shininess 0" + out, "shininess: value 0 is outside its range 1..256"},
      {"render --background transparent --out " + (dir / "x.jpg").string(),
       "--background transparent needs .png or .webp; jpeg has no alpha channel"},
      {"render --out " + (dir / "x.xyz").string(), "--out must end in .png, .bmp, .jpg or .webp"},
      {"render", "--out FILE is required"},
      {"render --context vulkan" + out, "--context must be osmesa or egl, got 'vulkan'"},
      {"render --framing close" + out, "--framing must be face, head or bust, got 'close'"},
  };
  expect_refused(cases);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
  EXPECT_NE(mien("frobnicate").exit_code, 0);
  EXPECT_EQ(mien("render --width abc" + out).exit_code, 2);
}

TEST_F(Cli, RenderAndSpeakTakeAnAvatarWithModel) {
  const std::string command = std::string(MIEN_TEST_MAKE_AVATAR) + " " + dir.string();
  ASSERT_EQ(std::system(command.c_str()), 0);
  const ProcessResult run =
      mien("render --model " + (dir / "avatar.glb").string() +
           " --expression happy --mode textured --width 64 --height 64 --out " + (dir / "avatar.png").string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "avatar.png"));
  // The avatar speaks, and its speech exports as a GIF.
  const ProcessResult spoken = mien("speak \"Hello there.\" --model " + (dir / "avatar.glb").string() +
                                    " --width 32 --height 32 --out " + (dir / "hello.gif").string());
  ASSERT_EQ(spoken.exit_code, 0) << spoken.output;
  EXPECT_GT(std::filesystem::file_size(dir / "hello.gif"), 1000u);
  std::ofstream(dir / "junk.glb") << "glTF but not really";
  const ProcessResult bad =
      mien("render --model " + (dir / "junk.glb").string() + " --out " + (dir / "x.png").string());
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--model: "), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
  // A T-posed avatar's glb stands relaxed, or as its file stood with --rest-pose file.
  const std::string animation = write_animation(dir).string(), tpose = (dir / "avatar-tpose.glb").string();
  for (const char* pose : {"relaxed", "file"}) {
    const ProcessResult exported = mien("export " + animation + " --model " + tpose + " --rest-pose " + pose +
                                        " --out " + (dir / (std::string(pose) + ".glb")).string());
    ASSERT_EQ(exported.exit_code, 0) << exported.output;
  }
  EXPECT_NE(std::filesystem::file_size(dir / "relaxed.glb"), 0u);
  std::ifstream relaxed(dir / "relaxed.glb", std::ios::binary), filed(dir / "file.glb", std::ios::binary);
  EXPECT_NE(std::string(std::istreambuf_iterator<char>(relaxed), {}),
            std::string(std::istreambuf_iterator<char>(filed), {}));
  for (const auto& [arguments, message] : std::vector<std::pair<std::string, std::string>>{
           {" --rest-pose t --out " + (dir / "t.glb").string(), "--rest-pose must be relaxed or file, got 't'"},
           {" --rest-pose file --out " + (dir / "t.gif").string(), "--rest-pose is for glb"}}) {
    const ProcessResult refused = mien("export " + animation + " --model " + tpose + arguments);
    EXPECT_EQ(refused.exit_code, 2) << refused.output;
    EXPECT_NE(refused.output.find(message), std::string::npos) << refused.output;
  }
}

// A .gltf reads its own files beside it, and only those (issue #29).
TEST_F(Cli, AModelReadsOnlyTheFilesBesideIt) {
  const std::string command = std::string(MIEN_TEST_MAKE_AVATAR) + " --tiny " + dir.string();
  ASSERT_EQ(std::system(command.c_str()), 0);
  std::ifstream in(dir / "tiny.glb", std::ios::binary);
  const std::string glb((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // tiny.glb as a .gltf with its buffer in tiny.bin and its picture in picture.png, in a folder.
  const auto folder = dir / "model";
  std::filesystem::create_directories(folder);
  uint32_t json_length = 0, bin_length = 0;
  std::memcpy(&json_length, glb.data() + 12, 4);
  std::memcpy(&bin_length, glb.data() + 20 + json_length, 4);
  std::ofstream(folder / "tiny.bin", std::ios::binary) << glb.substr(28 + json_length, bin_length);
  std::filesystem::copy_file(test::data_dir() / "eye.png", folder / "picture.png");
  std::filesystem::copy_file(test::data_dir() / "eye.png", dir / "outside.png");
  std::filesystem::create_symlink(dir / "outside.png", folder / "link.png");
  auto write_gltf = [&](const std::string& name, const std::string& image_uri) {
    const std::string with_image = test::glb_with_image_uri(glb, image_uri);
    uint32_t length = 0;
    std::memcpy(&length, with_image.data() + 12, 4);
    nlohmann::json document = nlohmann::json::parse(with_image.substr(20, length));
    document["buffers"][0]["uri"] = "tiny.bin";
    std::ofstream(folder / name) << document.dump();
    return (folder / name).string();
  };
  auto render = [&](const std::string& model) {
    return mien("render --model " + model + " --mode textured --width 32 --height 32 --out " +
                (dir / "out.png").string());
  };
  const ProcessResult beside = render(write_gltf("beside.gltf", "picture.png"));
  ASSERT_EQ(beside.exit_code, 0) << beside.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "out.png"));
  // From another working directory too: "beside" is the model's folder, not the caller's.
  const ProcessResult elsewhere = mien("render --model " + write_gltf("sub.gltf", "./picture.png") +
                                       " --width 32 --height 32 --out " + (dir / "out2.png").string());
  EXPECT_EQ(elsewhere.exit_code, 0) << elsewhere.output;

  std::string climb;
  for (int i = 0; i < 16; ++i) climb += "../";
  const auto outside = std::filesystem::absolute(dir / "outside.png");
  const std::vector<std::string> refused_uris = {outside.string(),
                                                 "../outside.png",
                                                 climb + outside.relative_path().string(),
                                                 "%2e%2e/outside.png",
                                                 "file://" + outside.string(),
                                                 "http://127.0.0.1:1/x.png",
                                                 "link.png",
                                                 "missing.png"};
  for (const std::string& uri : refused_uris) {
    std::filesystem::remove(dir / "refused.png");
    const ProcessResult refused = mien("render --model " + write_gltf("refused.gltf", uri) +
                                       " --width 32 --height 32 --out " + (dir / "refused.png").string());
    EXPECT_EQ(refused.exit_code, 2) << uri << ": " << refused.output;
    EXPECT_NE(refused.output.find("/images/0/uri"), std::string::npos) << uri << ": " << refused.output;
    EXPECT_FALSE(std::filesystem::exists(dir / "refused.png")) << uri;
  }
  // A buffer outside is refused the same way.
  nlohmann::json document = nlohmann::json::parse(std::ifstream(folder / "beside.gltf"));
  document["buffers"][0]["uri"] = (dir / "model" / ".." / "model" / "tiny.bin").string();
  std::ofstream(folder / "buffer.gltf") << document.dump();
  const ProcessResult buffer = render((folder / "buffer.gltf").string());
  EXPECT_EQ(buffer.exit_code, 2) << buffer.output;
  EXPECT_NE(buffer.output.find("/buffers/0/uri"), std::string::npos) << buffer.output;
}

}  // namespace
}  // namespace mien
