#include <cmath>

#include "mien/animation.hpp"
#include "mien/speech.hpp"

namespace mien {

Result<std::shared_ptr<const Synthesis>> synthesize_shared(const SpeechInput& input) {
  auto made = SpeechEngine::instance().synthesize(input);
  if (!made.ok()) return made.error();
  return std::make_shared<const Synthesis>(std::move(made).value());
}

Result<SoundTrack> animation_sound(const Animation& animation, const Synthesizer& synthesize) {
  SoundTrack track;
  track.sample_rate = kSpeechSampleRate;
  const double fps = animation.fps;
  for (const SpeechClip& clip : animation.speech) {
    auto synthesis = synthesize(clip.input);
    if (!synthesis.ok()) return synthesis.error();
    mix_into(track, fit_audio_to_clip(**synthesis, clip.phonemes, clip.duration), clip.start_frame / fps);
  }
  const size_t length = size_t(std::ceil(animation.last_frame() / fps * kSpeechSampleRate));
  if (track.samples.size() < length) track.samples.resize(length, 0);
  return track;
}

}  // namespace mien
