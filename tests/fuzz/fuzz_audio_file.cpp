// Recordings (the speech form's `audio`, `mien speak --audio`): arbitrary bytes are refused with
// a reason, or decode to a non-empty mono track within the recording bounds.
#include <cstdlib>

#include "fuzz_support.hpp"
#include "mien/speech/recorded_speech.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto sound = mien::decode_recording(std::span<const uint8_t>(data, size));
  if (!sound.ok()) {
    if (sound.error().message.empty()) std::abort();
    return 0;
  }
  if (sound->samples.empty() || sound->seconds() > mien::kMaxRecordingSeconds) std::abort();
  if (sound->sample_rate < mien::kMinAudioSampleRate || sound->sample_rate > mien::kMaxAudioSampleRate) std::abort();
  return 0;
}
