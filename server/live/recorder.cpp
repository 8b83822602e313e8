#include "live/recorder.hpp"

#include "http/routes/speech_support.hpp"
#include "mien/media/audio.hpp"
#include "mien/speech/recognizer.hpp"
#include "security/secrets.hpp"
#include "sessions/session_service.hpp"

namespace mien::live {

std::string record_clip(http::ApiContext& context, const std::string& session, SpeechClip clip,
                        std::vector<int16_t> samples, double start, std::optional<double>& origin,
                        InputIssues& issues) {
  if (!samples.empty()) {
    SoundTrack sound;
    sound.sample_rate = kRecognitionSampleRate;
    sound.samples = std::move(samples);
    auto wav = encode_wav(sound);
    if (!wav.ok()) {
      issues.push_back({"/record", wav.error().message});
      return "";
    }
    const std::string bytes(wav->begin(), wav->end());
    clip.audio = secrets::sha256_hex(bytes);
    if (Status s = context.sessions->store_recording(session, clip.audio, bytes); !s.ok()) {
      issues.push_back({"/record", s.error().message});
      return "";
    }
  }
  std::string id;
  auto changed = context.sessions->mutate(
      session, std::nullopt,
      [&](sessions::Session& s) {
        // The first recorded utterance goes after the session's own speech; later ones keep
        // their distance from it, as they were spoken.
        if (!origin) origin = s.animation.end_of_speech() / s.animation.fps - start;
        http::routes::place_clip(s, clip, (*origin + start) * s.animation.fps, id, issues);
        return issues.empty();
      },
      "live speech");
  if (!changed.ok()) {
    if (issues.empty()) issues.push_back({"/record", changed.error().message});
    return "";
  }
  return id;
}

}  // namespace mien::live
