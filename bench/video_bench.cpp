// Video. Target (issue #15): WebM export at 512×512 at ≥ 0.5× the render-only frame rate in the
// same run. Also what each quality setting costs: encode time, bytes per second of video, and
// the picture's PSNR against the renders as FFmpeg decodes it (docs/performance.md, "Video").
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "mien/animation/animation.hpp"
#include "mien/animation/animation_sound.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/base/file_io.hpp"
#include "mien/media/webm_writer.hpp"
#include "mien/render/render.hpp"
#include "mien/speech/speech.hpp"

namespace {

using namespace mien;

constexpr int kFrames = 300, kSize = 512;  // 12 s at 25 fps
constexpr double kFps = 25.0;

// A face talking for twelve seconds: a speech clip over a few keyed head and brow moves.
struct Talk {
  Animation animation;
  std::optional<AnimationClip> clip;
  SoundTrack sound;
};

const Talk& talk() {
  static const Talk made = [] {
    Talk t;
    const auto model = bench::default_model();
    SpeechInput input;
    input.text =
        "Good evening. Here is the news, read to you by a face that was built from a few named parameters and "
        "a lot of patience, and it has a great deal to say about it.";
    auto synthesis = SpeechEngine::instance().synthesize(input);
    SpeechClip clip;
    clip.id = "clip-1";
    clip.input = input;
    clip.duration = synthesis->duration;
    clip.phonemes = synthesis->phonemes;
    t.animation.fps = kFps;
    t.animation.speech.push_back(clip);
    t.animation.keyframes = {{0, "", {{"yangle", -10}, {"eyebrows", 0}}},
                             {150, "", {{"yangle", 12}, {"eyebrows", 0.6}}},
                             {299, "", {{"yangle", 0}, {"eyebrows", 0}}}};
    const Scene scene = default_scene(*model);
    t.clip.emplace(*AnimationClip::compile(t.animation, *model, default_parameters(*model), scene.light,
                                           LipSync::shared(*model).get()));
    t.sound = *animation_sound(t.animation);
    return t;
  }();
  return made;
}

// As `mien export` and export jobs do it: each frame into the file as soon as it is rendered.
void render_frames(bool encode, benchmark::State& state) {
  const auto model = bench::default_model();
  const Talk& t = talk();
  auto renderer = Renderer::create(model);
  const Scene scene = default_scene(*model);
  SampledFrame out;
  out.parameters.resize(model->parameters.size());
  size_t bytes = 0;
  for (auto _ : state) {
    std::optional<WebmWriter> webm;
    if (encode) webm.emplace(VideoOptions{kSize, kSize, kFps}, t.sound);
    for (int f = 0; f < kFrames; ++f) {
      t.clip->sample_into(f, out);
      auto frame = (*renderer)->render_parameters(out.parameters, scene, kSize, kSize);
      if (encode) benchmark::DoNotOptimize(webm->add(*frame));
      benchmark::DoNotOptimize(frame->rgba.data());
    }
    if (encode) bytes = webm->finish()->size();
  }
  state.counters["fps"] = benchmark::Counter(kFrames, benchmark::Counter::kIsIterationInvariantRate);
  if (encode) state.counters["kbit_per_s"] = double(bytes) * 8 / (kFrames / kFps) / 1000;
}

void BM_RenderOnly512(benchmark::State& state) {
  render_frames(false, state);
}
void BM_ExportWebm512(benchmark::State& state) {
  render_frames(true, state);
}

// The talk's frames, rendered once, for the encoder alone.
const std::vector<Image>& rendered() {
  static const std::vector<Image> frames = [] {
    const auto model = bench::default_model();
    auto renderer = Renderer::create(model);
    const Scene scene = default_scene(*model);
    std::vector<Image> out;
    for (int f = 0; f < kFrames; ++f)
      out.push_back(*(*renderer)->render_parameters(talk().clip->sample(f).parameters, scene, kSize, kSize));
    return out;
  }();
  return frames;
}

// The lowest PSNR over the frames as ffmpeg decodes the file, against the renders.
double worst_psnr(const std::vector<uint8_t>& webm) {
  const auto file = std::filesystem::temp_directory_path() / "mien-video-bench.webm";
  if (!write_file(file, webm).ok()) return 0;
  FILE* pipe = ::popen(("ffmpeg -v error -i " + file.string() + " -f rawvideo -pix_fmt rgba -").c_str(), "r");
  if (!pipe) return 0;
  std::vector<uint8_t> frame(size_t(kSize) * kSize * 4);
  double worst = 1e9;
  for (const Image& source : rendered()) {
    if (std::fread(frame.data(), 1, frame.size(), pipe) != frame.size()) break;
    double squared = 0;
    for (size_t p = 0; p < frame.size(); p += 4)
      for (size_t c = 0; c < 3; ++c) squared += std::pow(double(frame[p + c]) - source.rgba[p + c], 2);
    worst = std::min(worst, 10 * std::log10(255.0 * 255.0 / (squared / (double(kSize) * kSize * 3))));
  }
  ::pclose(pipe);
  return worst;
}

// Encoding only, at each quality setting: {crf, speed} or {0, speed, bitrate}.
void BM_EncodeQuality(benchmark::State& state) {
  VideoOptions options{kSize, kSize, kFps};
  options.crf = state.range(0) ? int(state.range(0)) : kDefaultCrf;
  options.speed = int(state.range(1));
  options.bitrate_kbps = int(state.range(2));
  const auto& frames = rendered();
  std::vector<uint8_t> bytes;
  for (auto _ : state) {
    WebmWriter webm(options, talk().sound);
    for (const Image& frame : frames) benchmark::DoNotOptimize(webm.add(frame));
    bytes = *webm.finish();
  }
  state.counters["encode_fps"] = benchmark::Counter(kFrames, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["kbit_per_s"] = double(bytes.size()) * 8 / (kFrames / kFps) / 1000;
  state.counters["worst_psnr_db"] = worst_psnr(bytes);
}

}  // namespace

BENCHMARK(BM_RenderOnly512)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();
BENCHMARK(BM_ExportWebm512)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();
BENCHMARK(BM_EncodeQuality)
    ->ArgNames({"crf", "speed", "kbps"})
    ->Args({24, 8, 0})
    ->Args({32, 5, 0})
    ->Args({32, 7, 0})
    ->Args({32, 8, 0})
    ->Args({32, 9, 0})
    ->Args({40, 8, 0})
    ->Args({0, 8, 500})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->UseRealTime();
BENCHMARK_MAIN();
