// Speech text: arbitrary bytes as the text (plain or SSML) handed to libespeak-ng, then through
// the IPA table and co-articulation, as POST …/speech and `mien speak` do after their checks.
// The first byte picks the voice and whether the text is SSML. Checks besides the sanitizers:
// input the checks refuse is refused with issues; the rest synthesises (or fails with a
// message), its phonemes are in time order within the audio, and its mouth keys are at least a
// frame apart.
#include <cstdlib>

#include "fuzz_support.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/speech/speech.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  static const char* const kVoices[] = {"en-us", "de", "fr", "es", "it", "fi", "hi", "cmn", "ja", "ar"};
  mien::SpeechInput input;
  input.voice = kVoices[data[0] % std::size(kVoices)];
  input.ssml = (data[0] & 0x80) != 0;
  input.text = std::string(mien::fuzz::text(data + 1, size - 1));
  if (!mien::speech_input_issues(input).empty()) return 0;
  auto synthesis = mien::SpeechEngine::instance().synthesize(input);
  if (!synthesis.ok()) {
    if (synthesis.error().message.empty()) std::abort();
    return 0;
  }
  double previous = 0.0;
  for (const mien::TimedPhoneme& p : synthesis->phonemes) {
    if (p.start < previous - 1e-9 || p.end < p.start || p.end > synthesis->duration + 1e-6) std::abort();
    previous = p.start;
  }
  static const auto lipsync = mien::LipSync::shared(mien::fuzz::model());
  mien::SpeechClip clip;
  clip.id = "clip-1";
  clip.input = input;
  clip.duration = synthesis->duration;
  clip.phonemes = synthesis->phonemes;
  const mien::ClipMouth mouth = lipsync->mouth(clip, 25.0);
  for (const mien::MouthTrack& t : mouth.tracks)
    for (size_t k = 1; k < t.keys.size(); ++k)
      if (t.keys[k].frame - t.keys[k - 1].frame < 1.0 - 1e-6) std::abort();
  return 0;
}
