#include <algorithm>
#include <cmath>

#include "mien/animation/animation.hpp"
#include "mien/animation/animation_sound.hpp"
#include "mien/speech/speech.hpp"

namespace mien {

Result<std::shared_ptr<const Synthesis>> synthesize_shared(const SpeechInput& input) {
  auto made = SpeechEngine::instance().synthesize(input);
  if (!made.ok()) return made.error();
  return std::make_shared<const Synthesis>(std::move(made).value());
}

Result<SoundTrack> animation_sound(const Animation& animation, const Synthesizer& synthesize,
                                   const RecordedSound& recorded) {
  // Each clip's sound first, then one track at the highest of their rates.
  std::vector<std::pair<const SpeechClip*, SoundTrack>> sounds;
  int rate = kSpeechSampleRate;
  for (const SpeechClip& clip : animation.speech) {
    SoundTrack sound;
    if (clip.source == ClipSource::text) {
      auto synthesis = synthesize(clip.input);
      if (!synthesis.ok()) return synthesis.error();
      sound.sample_rate = kSpeechSampleRate;
      sound.samples = fit_audio_to_clip(**synthesis, clip.phonemes, clip.duration);
    } else {
      if (clip.audio.empty() || !recorded) continue;  // a timing file without its sound
      auto found = recorded(clip);
      if (!found.ok()) return found.error();
      sound = **found;
    }
    rate = std::max(rate, sound.sample_rate);
    sounds.emplace_back(&clip, std::move(sound));
  }
  SoundTrack track;
  track.sample_rate = rate;
  const double fps = animation.fps;
  for (auto& [clip, sound] : sounds) {
    auto at_rate = resample(sound, rate);
    if (!at_rate.ok()) return at_rate.error();
    mix_into(track, at_rate->samples, clip->start_frame / fps);
  }
  const size_t length = size_t(std::ceil(animation.last_frame() / fps * rate));
  if (track.samples.size() < length) track.samples.resize(length, 0);
  return track;
}

std::string_view clip_source_name(ClipSource source) {
  switch (source) {
    case ClipSource::text:
      return "text";
    case ClipSource::audio:
      return "audio";
    case ClipSource::timings:
      return "timings";
  }
  return "text";
}

}  // namespace mien
