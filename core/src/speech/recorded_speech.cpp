#include "mien/speech/recorded_speech.hpp"

#include <cmath>

#include "mien/base/numbers.hpp"
#include "mien/speech/phone_sets.hpp"
#include "mien/speech/prosody.hpp"

namespace mien {

Result<SoundTrack> decode_recording(std::span<const uint8_t> bytes) {
  if (bytes.size() > kMaxRecordingBytes)
    return audio_error("the recording is " + std::to_string(bytes.size()) + " bytes, more than the " +
                       std::to_string(kMaxRecordingBytes) + " allowed");
  return decode_audio(bytes, kMaxRecordingSeconds);
}

Result<std::vector<std::string>> transcript_phonemes(const std::string& text, const std::string& voice) {
  SpeechInput input;
  input.text = text;
  input.voice = voice;
  auto synthesis = SpeechEngine::instance().synthesize(input);
  if (!synthesis.ok()) return synthesis.error();
  std::vector<std::string> out;
  for (const TimedPhoneme& p : synthesis->phonemes)
    if (p.symbol.empty() || p.symbol.front() != '(') out.push_back(p.symbol);  // "(en)": a language switch
  return out;
}

WordPhonemiser word_phonemiser(const std::string& voice) {
  return [voice](const std::string& word) -> Result<std::vector<TimedPhoneme>> {
    SpeechInput input;
    input.text = word;
    input.voice = voice;
    auto synthesis = SpeechEngine::instance().synthesize(input);
    if (!synthesis.ok()) return synthesis.error();
    return synthesis->phonemes;
  };
}

WordPhonemiser shape_only_phonemiser() {
  return [](const std::string&) -> Result<std::vector<TimedPhoneme>> {
    return std::vector<TimedPhoneme>{{"@", 0.0, 0.1}};
  };
}

Result<SpeechClip> clip_from_recording(SpeechClip clip, const SoundTrack& sound, std::string& note,
                                       const RecognitionProgress& progress) {
  Result<RecognizedSpeech> recognised = Error{""};
  if (!clip.input.text.empty()) {
    auto phonemes = transcript_phonemes(clip.input.text, clip.input.voice);
    if (!phonemes.ok()) return Error{"transcript: " + phonemes.error().message, phonemes.error().code};
    recognised = PhoneRecognizer::instance().align(sound, *phonemes, progress);
  } else {
    recognised = PhoneRecognizer::instance().recognize(sound, progress);
  }
  if (!recognised.ok()) return recognised.error();
  note = recognised->note;
  clip.source = ClipSource::audio;
  clip.method = recognised->method;
  clip.phonemes = recognised->phonemes;
  clip.duration = sound.seconds();
  clip.prosody = recording_prosody(clip.phonemes, sound.samples, sound.sample_rate, clip.duration);
  return clip;
}

Result<SpeechClip> clip_from_timings(SpeechClip clip, std::string_view cues, const SoundTrack* sound,
                                     const WordPhonemiser& phonemise, InputIssues& issues) {
  const auto sets = PhoneSets::shared();
  if (!sets) return Error{"the phone tables (phone-sets.json) did not load"};
  auto timings = import_timings(cues, *sets, phonemise, issues);
  if (!timings.ok()) return timings.error();
  clip.source = ClipSource::timings;
  clip.method = timings->format;
  clip.phonemes = timings->phonemes;
  clip.duration = std::max(timings->duration, sound ? sound->seconds() : 0.0);
  if (clip.input.text.empty()) clip.input.text = timings->text;
  if (sound) {
    clip.prosody = recording_prosody(clip.phonemes, sound->samples, sound->sample_rate, clip.duration);
  } else {
    ProsodySource source;  // no sound: stress by length, and the pauses
    source.phonemes = clip.phonemes;
    source.duration = clip.duration;
    clip.prosody = find_prosody(source);
  }
  return clip;
}

}  // namespace mien
