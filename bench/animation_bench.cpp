// Animation sampling and export. Targets (issue #3): ≤ 20 ns per parameter-sample when
// sampling every parameter of one frame from a 100-key animation; a 300-frame 256×256 GIF
// export at ≥ 0.5× the frame rate of rendering the same frames alone.
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "mien/animation/animation.hpp"
#include "mien/media/gif_writer.hpp"
#include "mien/media/image.hpp"
#include "mien/render/render.hpp"

namespace {

using namespace mien;

AnimationClip clip_for(Interpolation interpolation) {
  const auto model = bench::default_model();
  return *AnimationClip::compile(bench::hundred_keys(*model, interpolation), *model, default_parameters(*model),
                                 Light{});
}

void BM_SampleFrame(benchmark::State& state) {
  const AnimationClip clip = clip_for(Interpolation(state.range(0)));
  SampledFrame out;
  out.parameters.resize(clip.parameter_count());
  double frame = 0.0;
  for (auto _ : state) {
    clip.sample_into(frame, out);
    benchmark::DoNotOptimize(out.parameters.data());
    frame += 0.37;
    if (frame > clip.last_frame()) frame = 0.0;
  }
  state.SetLabel(std::string(interpolation_name(Interpolation(state.range(0)))));
  // Per parameter-sample: one sample of every parameter track per iteration.
  state.counters["parameter_samples"] =
      benchmark::Counter(double(clip.parameter_count()), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_BakeTenThousandFrames(benchmark::State& state) {
  const AnimationClip clip = clip_for(Interpolation::cardinal_hold);
  constexpr int kFrames = 10000;
  std::vector<double> baked(kFrames * clip.parameter_count());
  SampledFrame out;
  out.parameters.resize(clip.parameter_count());
  for (auto _ : state) {
    for (int f = 0; f < kFrames; ++f) {
      clip.sample_into(f * clip.last_frame() / kFrames, out);
      std::copy(out.parameters.begin(), out.parameters.end(), baked.begin() + long(f) * long(clip.parameter_count()));
    }
    benchmark::DoNotOptimize(baked.data());
  }
  state.counters["parameter_samples"] = benchmark::Counter(double(kFrames) * double(clip.parameter_count()),
                                                           benchmark::Counter::kIsIterationInvariantRate);
}

constexpr int kExportFrames = 300, kExportSize = 256;

// As `mien export` and export jobs do it: each frame goes into the GIF as soon as it is rendered.
void render_frames(bool encode, benchmark::State& state) {
  const auto model = bench::default_model();
  const AnimationClip clip = clip_for(Interpolation::cardinal_hold);
  auto renderer = Renderer::create(model);
  const Scene scene = default_scene(*model);
  SampledFrame out;
  out.parameters.resize(clip.parameter_count());
  for (auto _ : state) {
    GifWriter gif(kExportSize, kExportSize, 25.0);
    for (int f = 0; f < kExportFrames; ++f) {
      clip.sample_into(f, out);
      auto frame = (*renderer)->render_parameters(out.parameters, scene, kExportSize, kExportSize);
      if (encode) benchmark::DoNotOptimize(gif.add(*frame));
      benchmark::DoNotOptimize(frame->rgba.data());
    }
    if (encode) benchmark::DoNotOptimize(gif.finish());
  }
  state.counters["fps"] = benchmark::Counter(kExportFrames, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_RenderOnly300(benchmark::State& state) {
  render_frames(false, state);
}
void BM_ExportGif300(benchmark::State& state) {
  render_frames(true, state);
}

}  // namespace

BENCHMARK(BM_SampleFrame)->DenseRange(int(Interpolation::step), int(Interpolation::monotone));
BENCHMARK(BM_BakeTenThousandFrames)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderOnly300)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();
BENCHMARK(BM_ExportGif300)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();
BENCHMARK_MAIN();
