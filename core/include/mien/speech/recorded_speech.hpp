// Speech clips from a recording or another tool's timing file: what `mien speak --audio/--cues`
// and POST /sessions/{id}/speech (multipart) share (docs/speech.md).
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/media/audio.hpp"
#include "mien/speech/recognizer.hpp"
#include "mien/speech/speech.hpp"
#include "mien/speech/timing_import.hpp"

namespace mien {

// A recording as a clip may have it: at most kMaxRecordingBytes and kMaxRecordingSeconds, and
// within decode_audio's channels and sample rates. Anything else is invalid_input with the reason.
Result<SoundTrack> decode_recording(std::span<const uint8_t> bytes);

// espeak-ng's phonemes of `text` in `voice`, "" at its pauses: what a recording is aligned to.
Result<std::vector<std::string>> transcript_phonemes(const std::string& text, const std::string& voice);
// A word's phonemes in `voice`, for timing files of words.
WordPhonemiser word_phonemiser(const std::string& voice);
// Gives each word one sound without asking espeak-ng: checks a timing file's shape quickly
// (the server's 422 before its job phonemises the words).
WordPhonemiser shape_only_phonemiser();

// `clip` (its id, start, voice, transcript in input.text and audio hash set) with the phones of
// `sound`: aligned to the transcript when there is one, else recognised. Why an alignment fell
// back to recognition goes to `note`.
Result<SpeechClip> clip_from_recording(SpeechClip clip, const SoundTrack& sound, std::string& note,
                                       const RecognitionProgress& progress = {});

// `clip` with the cues of a timing file, lasting to the end of its last cue or of `sound` (when
// given), whichever is later. The file's problems go to `issues`, each with its pointer.
Result<SpeechClip> clip_from_timings(SpeechClip clip, std::string_view cues, const SoundTrack* sound,
                                     const WordPhonemiser& phonemise, InputIssues& issues);

}  // namespace mien
