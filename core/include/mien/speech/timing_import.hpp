// Timing files from other tools, read as the timed phonemes (or visemes) of a speech clip
// (docs/speech.md, "Timings from other tools"). The format is found from the content:
//
//   rhubarb-tsv   Rhubarb Lip Sync's TSV: "0.00<TAB>X" per line, a shape lasting to the next
//   rhubarb-json  Rhubarb's JSON: {"mouthCues": [{"start", "end", "value": "A".."H" | "X"}]}
//   azure         Azure Speech viseme events: [{"visemeId": 0..21, "audioOffset": 100-ns ticks}]
//   visemes       a timeline of Oculus visemes: [{"viseme": "aa", "start", "end"}]
//   phonemes      a phoneme alignment, ARPAbet or IPA: [{"phoneme": "HH" | "h", "start", "end"}]
//                 (Montreal Forced Aligner's, Gentle's flattened); Gentle's own JSON too
//   words         word timestamps: [{"word", "start", "end"}]
//   characters    ElevenLabs-style {"characters", "character_start_times_seconds",
//                 "character_end_times_seconds"}, also under "alignment"
//
// Words (and characters, grouped into words) become phonemes through espeak-ng in the clip's
// voice, spread over each word's span in proportion to espeak-ng's own durations.
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/base/json_reader.hpp"
#include "mien/speech/speech.hpp"

namespace mien {

class PhoneSets;

inline constexpr size_t kMaxTimingFileBytes = 8u << 20;
inline constexpr size_t kMaxTimingCues = 50000;

struct ImportedTimings {
  std::string format;                  // one of the names above
  std::vector<TimedPhoneme> phonemes;  // contiguous from 0, pauses as ""; visemes set for shape formats
  double duration = 0.0;               // the end of the last cue
  std::string text;                    // the words, for the word and character formats
};

// A word's phonemes as espeak-ng times them (from 0, pauses as ""): SpeechEngine in the voice.
using WordPhonemiser = std::function<Result<std::vector<TimedPhoneme>>(const std::string& word)>;

// Reads `content`; every problem found goes to `issues` with a pointer ("/mouthCues/3/value",
// or "/line/4" for TSV), and the first is the error's message.
Result<ImportedTimings> import_timings(std::string_view content, const PhoneSets& sets, const WordPhonemiser& phonemise,
                                       InputIssues& issues);

}  // namespace mien
