// Speech. Targets (issue #14): text → clip and audio for 10 s of speech at ≥ 100× real time
// (synthesis on libespeak-ng, phonemes → visemes → co-articulated keys); sampling a frame with
// speech layered over the keys within 1.2× of sampling it without. Issue #32: sampling with the
// speaker's behaviour within 1.2× of sampling the same speech without it, and what the feeling of
// the text's marks adds to that.
#include <cmath>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "mien/animation/animation.hpp"
#include "mien/animation/feeling.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/speech/prosody.hpp"
#include "mien/speech/speech.hpp"

namespace {

using namespace mien;

// About ten seconds at espeak-ng's default rate.
constexpr const char* kTenSeconds =
    "The quick brown fox jumps over the lazy dog, and then it runs around the old barn twice before settling "
    "down under the big apple tree to rest in the warm afternoon sun for a little while longer.";

SpeechInput ten_seconds() {
  SpeechInput input;
  input.text = kTenSeconds;
  input.rate = 165;
  return input;
}

SpeechClip clip_of(const Synthesis& s, double start) {
  SpeechClip clip;
  clip.id = "clip-1";
  clip.input = ten_seconds();
  clip.start_frame = start;
  clip.duration = s.duration;
  clip.phonemes = s.phonemes;
  return clip;
}

// Text to everything a session stores and answers: phonemes, audio, visemes and mouth keys.
void BM_TextToClipAndAudio(benchmark::State& state) {
  const auto model = bench::default_model();
  const auto lipsync = LipSync::shared(*model);
  double seconds = 0.0;
  for (auto _ : state) {
    auto synthesis = SpeechEngine::instance().synthesize(ten_seconds());
    const ClipMouth mouth = lipsync->mouth(clip_of(*synthesis, 0.0), kDefaultFps);
    benchmark::DoNotOptimize(mouth.tracks.data());
    benchmark::DoNotOptimize(synthesis->samples.data());
    seconds = synthesis->duration;
  }
  state.counters["speech_seconds"] = seconds;
  // Seconds of speech made per second of work: the real-time factor.
  state.counters["realtime_x"] = benchmark::Counter(seconds, benchmark::Counter::kIsIterationInvariantRate);
}

// The 100-key animation of mien_bench_animation sampled across its length, with or without a
// ten-second clip layered over its middle.
void BM_SampleFrameWithSpeech(benchmark::State& state) {
  const auto model = bench::default_model();
  Animation animation = bench::hundred_keys(*model, Interpolation::cardinal_hold);
  const bool speech = state.range(0) == 1;
  if (speech) animation.speech.push_back(clip_of(*SpeechEngine::instance().synthesize(ten_seconds()), 20.0));
  const AnimationClip clip =
      *AnimationClip::compile(animation, *model, default_parameters(*model), Light{}, LipSync::shared(*model).get());
  SampledFrame out;
  out.parameters.resize(clip.parameter_count());
  // Frames 20..290: the clip covers all but the first and last frames sampled.
  double frame = 20.0;
  for (auto _ : state) {
    clip.sample_into(frame, out);
    benchmark::DoNotOptimize(out.parameters.data());
    frame += 0.37;
    if (frame > 290.0) frame = 20.0;
  }
  state.SetLabel(speech ? "with speech" : "keys only");
}

// A clip's prosody from its synthesis: aubio's YIN over the audio, then the events.
void BM_ProsodyOfTenSeconds(benchmark::State& state) {
  const auto synthesis = SpeechEngine::instance().synthesize(ten_seconds());
  for (auto _ : state) benchmark::DoNotOptimize(synthesis_prosody(ten_seconds(), *synthesis).data());
  state.counters["realtime_x"] = benchmark::Counter(synthesis->duration, benchmark::Counter::kIsIterationInvariantRate);
}

// The 100-key animation with the keys of what the speaker's behaviour moves taken out (brows,
// head, gaze, lids: else its keys would hold them), and `clip` over it.
AnimationClip speaking_animation(const FaceModel& model, const SpeechClip& clip) {
  Animation animation = bench::hundred_keys(model, Interpolation::cardinal_hold);
  for (KeyFrame& key : animation.keyframes)
    for (const char* name : {"eyebrow", "xangle", "yangle", "zangle", "gazewidth", "gazeheight", "eyelid"})
      key.parameters.erase(name);
  animation.speech.push_back(clip);
  return *AnimationClip::compile(animation, model, default_parameters(model), Light{}, LipSync::shared(model).get());
}

// Samples `compiled` at frames across the clip, 0.37 apart.
void sample_across_the_clip(benchmark::State& state, const AnimationClip& compiled) {
  SampledFrame out;
  out.parameters.resize(compiled.parameter_count());
  double frame = 20.0;
  for (auto _ : state) {
    compiled.sample_into(frame, out);
    benchmark::DoNotOptimize(out.parameters.data());
    frame += 0.37;
    if (frame > 290.0) frame = 20.0;
  }
}

// The clip with its prosody, sampled with the behaviour off and on.
void BM_SampleFrameWithBehaviour(benchmark::State& state) {
  const auto model = bench::default_model();
  const auto synthesis = SpeechEngine::instance().synthesize(ten_seconds());
  SpeechClip clip = clip_of(*synthesis, 20.0);
  clip.prosody = synthesis_prosody(clip.input, *synthesis);
  clip.behaviour.enabled = state.range(0) == 1;
  sample_across_the_clip(state, speaking_animation(*model, clip));
  state.SetLabel(state.range(0) == 1 ? "speech with behaviour" : "speech without behaviour");
}

// The same, behaviour on, with the feeling its marks chose ([happy] for the first half, [sad]
// for the rest: a layer over every frame) or without it.
void BM_SampleFrameWithFeeling(benchmark::State& state) {
  const auto model = bench::default_model();
  SpeechInput marked = ten_seconds();
  marked.text =
      "[happy] The quick brown fox jumps over the lazy dog, and then it runs around the old barn twice. "
      "[sad] Before settling down under the big apple tree to rest in the warm afternoon sun for a little "
      "while longer.";
  const auto synthesis = SpeechEngine::instance().synthesize(marked);
  SpeechClip clip = clip_of(*synthesis, 20.0);
  clip.input = marked;
  clip.prosody = synthesis_prosody(clip.input, *synthesis);
  static const ExpressionLibrary presets = *ExpressionLibrary::load(default_expressions_path(), *model);
  std::vector<UnknownMark> unknown;
  if (state.range(0) == 1)
    clip.expressions = expression_clip_marks(*synthesis, expression_finder(*model, presets), unknown);
  sample_across_the_clip(state, speaking_animation(*model, clip));
  state.SetLabel(state.range(0) == 1 ? "with the text's feeling" : "without it");
}

}  // namespace

BENCHMARK(BM_TextToClipAndAudio)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SampleFrameWithSpeech)->Arg(0)->Arg(1);
BENCHMARK(BM_SampleFrameWithBehaviour)->Arg(0)->Arg(1);
BENCHMARK(BM_SampleFrameWithFeeling)->Arg(0)->Arg(1);
BENCHMARK(BM_ProsodyOfTenSeconds)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
