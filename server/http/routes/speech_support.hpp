// What the speech routes share (speech.cpp: text and the session's clips; speech_form.cpp:
// recordings and timing files).
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "http/routes/support.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/speech/speech.hpp"
#include "mien/speech/timing_import.hpp"

namespace mien::http::routes {

// A speech form: its recording, a timing file and the small parts, with room for the form's own
// boundaries and headers.
inline constexpr size_t kMaxSpeechFormBytes = kMaxRecordingBytes + kMaxTimingFileBytes + (1u << 20);

// A clip as the API answers it: what the file stores, with its frames, visemes and any phoneme
// symbols that took the table's fallback.
json clip_json(const SpeechClip& clip, double fps, const LipSync& lipsync);
// [{mark, at, reason}]: the marks a text held that chose nothing (none of them was spoken).
json unknown_marks_json(const std::vector<UnknownMark>& marks);

// Puts `clip` into the session at `start` (else after its last clip), with the id `id` names,
// or, when `id` is empty, the next free one (into `id`); a clip that would overlap another or
// end past the last frame is an issue.
void place_clip(sessions::Session& s, SpeechClip clip, std::optional<double> start, std::string& id,
                InputIssues& found);

// POST /sessions/{id}/speech with a multipart/form-data body: 202 and a speech job.
Response post_speech_form(const SessionAccess& access, const Request& request);
// Runs a speech job from what it stored, on whichever replica took it.
Result<sessions::JobOutput> run_speech_job(ApiContext& c, const LipSync& lipsync, const sessions::JobRequest& job,
                                           sessions::JobControl& control);

}  // namespace mien::http::routes
