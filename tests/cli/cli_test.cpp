// `mien` as a user runs it: a real process, its output, its files and its exit code.
#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <cstring>
#include <fstream>

#include <gtest/gtest.h>

#include <algorithm>

#include <cstdlib>
#include <nlohmann/json.hpp>

#include "mien/animation/animation.hpp"
#include "mien/media/audio.hpp"
#include "mien/media/image.hpp"
#include "unit/media_probe.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

struct ProcessResult {
  int exit_code;
  std::string output;  // stdout and stderr together
};

// `environment` is prefixed to the command line: "NAME=value " assignments.
ProcessResult mien(const std::string& arguments, const std::string& environment = "") {
  const std::string command = environment + std::string(MIEN_TEST_CLI) + " " + arguments + " 2>&1";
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
  for (const Case& c : cases) {
    const ProcessResult run = mien(c.arguments);
    EXPECT_EQ(run.exit_code, 2) << c.arguments << "\n" << run.output;
    EXPECT_NE(run.output.find(c.message), std::string::npos) << c.arguments << "\n" << run.output;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
  EXPECT_NE(mien("frobnicate").exit_code, 0);
  EXPECT_EQ(mien("render --width abc" + out).exit_code, 2);
}

const char* const kAnimation = R"({ "format": "mien-animation", "version": 1, "fps": 10,
  "interpolation": "linear",
  "keyframes": [ { "frame": 0, "parameters": { "jawangle": 0, "smile": 0 } },
                 { "frame": 10, "parameters": { "jawangle": 20, "smile": 1 },
                   "light": { "position": [0, 0, 80], "color": [1, 0.5, 0.5] } } ] })";

std::filesystem::path write_animation(const std::filesystem::path& dir, const std::string& text = kAnimation) {
  const auto file = dir / "anim.json";
  std::ofstream(file) << text;
  return file;
}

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
  struct Case {
    std::string arguments, message;
  };
  const Case cases[] = {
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
  for (const Case& c : cases) {
    const ProcessResult run = mien(c.arguments);
    EXPECT_EQ(run.exit_code, 2) << c.arguments << "\n" << run.output;
    EXPECT_NE(run.output.find(c.message), std::string::npos) << c.arguments << "\n" << run.output;
  }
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

}  // namespace
}  // namespace mien

namespace mien {
namespace {

// ---- video ------------------------------------------------------------------------------------

std::filesystem::path write_wav(const std::filesystem::path& file, const SoundTrack& track) {
  auto wav = encode_wav(track);
  EXPECT_TRUE(wav.ok());
  std::ofstream(file, std::ios::binary).write(reinterpret_cast<const char*>(wav->data()), std::streamsize(wav->size()));
  return file;
}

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
  struct Case {
    std::string arguments, message;
  };
  const Case cases[] = {
      {"export " + file + " --out " + out + " --audio " + (dir / "notes.wav").string(),
       "not a sound file that can be read"},
      {"export " + file + " --out " + out + " --audio /nonexistent.wav", "--audio: cannot read /nonexistent.wav"},
      {"export " + file + " --out " + out + " --fps 500", "--fps: value 500 is outside its range 1..120"},
      {"export " + file + " --out " + out + " --crf 99", "--crf: must be a whole number from 4 to 63"},
      {"export " + file + " --out " + out + " --speed 1", "--speed: must be a whole number from 5 to 9"},
      {"export " + file + " --out " + out + " --bitrate 5", "--bitrate: must be a whole number from 50 to 50000"},
      {"export " + file + " --out " + (dir / "x.gif").string() + " --audio a.wav", "--audio is for video"},
  };
  for (const Case& c : cases) {
    const ProcessResult run = mien(c.arguments);
    EXPECT_EQ(run.exit_code, 2) << c.arguments << "\n" << run.output;
    EXPECT_NE(run.output.find(c.message), std::string::npos) << c.arguments << "\n" << run.output;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "x.webm"));
  EXPECT_FALSE(std::filesystem::exists(dir / "x.webm.partial"));
  EXPECT_FALSE(std::filesystem::exists(dir / "x.gif"));
}

}  // namespace
}  // namespace mien

namespace mien {
namespace {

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
  struct Case {
    std::string arguments, message;
  };
  const auto out = (dir / "x.json").string();
  const Case cases[] = {
      {"speak --cues " + (data / "bad-rhubarb.tsv").string() + " --out " + out, "/line/2: shape 'Q'"},
      {"speak --cues " + (data / "bad-azure.json").string() + " --out " + out, "/1/visemeId"},
      {"speak --cues /nonexistent.json --out " + out, "--cues: cannot read /nonexistent.json"},
      {"speak --audio " + (data / "rhubarb.tsv").string() + " --out " + out, "not a sound file that can be read"},
      {"speak hello --audio " + (data / "rhubarb.tsv").string() + " --out " + out, "not both"},
      {"speak --transcript hello --out " + out, "--transcript goes with --audio"},
      {"speak --out " + out, "say something"},
  };
  for (const Case& c : cases) {
    const ProcessResult run = mien(c.arguments);
    EXPECT_EQ(run.exit_code, 2) << c.arguments << "\n" << run.output;
    EXPECT_NE(run.output.find(c.message), std::string::npos) << c.arguments << "\n" << run.output;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "x.json"));
}

}  // namespace
}  // namespace mien
