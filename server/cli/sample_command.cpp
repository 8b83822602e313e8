// mien sample: an animation file's in-betweens at one frame, as numbers.
#include <unistd.h>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>

#include "cli/animation_support.hpp"
#include "cli/commands.hpp"
#include "cli/frame_options.hpp"
#include "mien/animation/animation.hpp"
#include "mien/animation/frame_export.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/base/file_io.hpp"
#include "mien/io/arkit.hpp"
#include "mien/io/gltf_export.hpp"
#include "mien/media/audio.hpp"
#include "mien/media/gif_writer.hpp"
#include "mien/media/image.hpp"
#include "mien/media/webm_writer.hpp"
#include "mien/render/render.hpp"
#include "mien/speech/recorded_speech.hpp"
#include "mien/speech/speech.hpp"

namespace mien::cli {

namespace {

// ---- sample ---------------------------------------------------------------------------------

struct SampleOptions {
  std::string file;
  double frame = 0.0;
};

int run_sample(const SampleOptions& o) {
  if (!std::isfinite(o.frame)) return fail("sample: --frame must be a finite number", kExitUsage);
  auto loaded = load_with_animation(o.file);
  if (!loaded.ok()) return fail("sample: " + loaded.error().message, kExitUsage);
  const FaceModel& model = *loaded->model.model;
  const Scene scene = default_scene(model);
  auto clip = AnimationClip::compile(loaded->animation, model, loaded->model.expressions.neutral().values, scene.light);
  if (!clip.ok()) return fail("sample: " + clip.error().message);
  const SampledFrame sampled = clip->sample(o.frame);
  nlohmann::json parameters = nlohmann::json::object();
  for (size_t i = 0; i < model.parameters.size(); ++i) parameters[model.parameters[i].name] = sampled.parameters[i];
  const auto& l = sampled.light;
  const nlohmann::json out = {
      {"frame", o.frame},
      {"parameters", parameters},
      {"light",
       {{"position", {l.position.x, l.position.y, l.position.z}}, {"color", {l.color.r, l.color.g, l.color.b}}}}};
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

}  // namespace

Command add_sample_command(CLI::App& app) {
  auto o = std::make_shared<SampleOptions>();
  CLI::App* c = app.add_subcommand("sample", "Print an animation's sampled parameters at one frame as JSON");
  c->add_option("file", o->file, "Animation file (JSON)")->required();
  c->add_option("--frame", o->frame, "The frame to sample (a real number)")->required();
  return [o]() { return run_sample(*o); };
}

}  // namespace mien::cli
