// Lip sync from audio. Targets (issue #16): on audio whose phoneme timings are known, the viseme
// at every frame agrees with the truth at ≥ 80% of frames with a transcript and ≥ 60% without;
// recognition runs ≥ 5× faster than real time with a transcript and ≥ 2× without.
//
// The audio is espeak-ng's own, so its phoneme events are the truth: each sentence is
// synthesised (at two rates and two voices), the audio goes through PocketSphinx, and the
// viseme of the recognised phonemes is compared with the viseme of espeak-ng's at 100 frames
// a second. Run it with --benchmark_counters_tabular=true; it prints the confusion table of the
// aligned and the free results after the benchmarks.
#include <cstdio>
#include <map>
#include <set>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "mien/lipsync.hpp"
#include "mien/recognizer.hpp"
#include "mien/speech.hpp"

namespace {

using namespace mien;

const char* const kSentences[] = {
    "The quick brown fox jumps over the lazy dog.",
    "Please call Stella and ask her to bring these things with her from the store.",
    "She sells sea shells by the sea shore, and the shells she sells are surely sea shells.",
    "Peter Piper picked a peck of pickled peppers; how many pickled peppers did he pick?",
    "We will meet at the old bridge tomorrow morning, just after the sun comes up.",
    "Thank you very much for your help with the move, I could not have done it alone.",
    "A big black bug bit a big black bear, and the big black bear bled blood.",
    "Would you like a cup of coffee, or maybe some tea with milk and honey?",
};

struct Case {
  SpeechInput input;
  Synthesis synthesis;
  SoundTrack audio;
  std::vector<std::string> transcript;  // espeak-ng's phonemes of the text, "" at its pauses
};

const std::vector<Case>& cases() {
  static const std::vector<Case> made = [] {
    std::vector<Case> out;
    for (const char* voice : {"en-us", "en"})
      for (const double rate : {150.0, 190.0})
        for (const char* text : kSentences) {
          Case c;
          c.input.text = text;
          c.input.voice = voice;
          c.input.rate = rate;
          c.synthesis = *SpeechEngine::instance().synthesize(c.input);
          c.audio.sample_rate = kSpeechSampleRate;
          c.audio.samples = c.synthesis.samples;
          for (const TimedPhoneme& p : c.synthesis.phonemes)
            if (p.symbol.empty() || p.symbol.front() != '(') c.transcript.push_back(p.symbol);
          out.push_back(std::move(c));
        }
    return out;
  }();
  return made;
}

// The viseme at each 10 ms frame of `seconds`.
std::vector<std::string> frames(const LipSync& lipsync, const std::vector<TimedPhoneme>& phonemes, double seconds) {
  const auto spans = lipsync.viseme_spans(phonemes);
  std::vector<std::string> out(size_t(seconds * 100), "sil");
  for (const VisemeSpan& s : spans)
    for (size_t f = size_t(std::max(0.0, s.start * 100)); f < out.size() && f < size_t(s.end * 100); ++f)
      out[f] = s.viseme;
  return out;
}

using Confusion = std::map<std::string, std::map<std::string, long>>;  // truth → found → frames

void run(benchmark::State& state, bool aligned) {
  const auto lipsync = LipSync::shared(*bench::default_model());
  double audio_seconds = 0;
  long agree = 0, total = 0, fell_back = 0, aligned_agree = 0, aligned_total = 0;
  Confusion confusion;
  for (auto _ : state) {
    for (const Case& c : cases()) {
      auto result = aligned ? PhoneRecognizer::instance().align(c.audio, c.transcript)
                            : PhoneRecognizer::instance().recognize(c.audio);
      if (!result.ok()) {
        state.SkipWithError(result.error().message.c_str());
        return;
      }
      if (aligned && result->method != "aligned") ++fell_back;
      audio_seconds += c.audio.seconds();
      const auto truth = frames(*lipsync, c.synthesis.phonemes, c.audio.seconds());
      const auto found = frames(*lipsync, result->phonemes, c.audio.seconds());
      for (size_t f = 0; f < truth.size(); ++f) {
        ++total;
        agree += truth[f] == found[f];
        ++confusion[truth[f]][found[f]];
        if (result->method == "aligned") ++aligned_total, aligned_agree += truth[f] == found[f];
      }
    }
  }
  state.counters["realtime_x"] = benchmark::Counter(audio_seconds, benchmark::Counter::kIsRate);
  state.counters["frames_agree_pct"] = 100.0 * double(agree) / double(total);
  state.counters["fell_back"] = double(fell_back);
  if (aligned)
    state.counters["when_aligned_pct"] = aligned_total ? 100.0 * double(aligned_agree) / double(aligned_total) : 0;
  static std::map<bool, Confusion> tables;
  tables[aligned] = confusion;
  if (tables.size() == 2)
    for (const auto& [with_transcript, table] : tables) {
      std::set<std::string> names;
      for (const auto& [t, row] : table) {
        names.insert(t);
        for (const auto& [f, n] : row) names.insert(f);
      }
      std::printf("\n%s: rows are the truth, columns what was found, %% of the row's frames\n| |",
                  with_transcript ? "With a transcript" : "Without one");
      for (const auto& n : names) std::printf(" %s |", n.c_str());
      std::printf("\n|---|");
      for (size_t i = 0; i < names.size(); ++i) std::printf("---|");
      for (const auto& t : names) {
        const auto row = table.find(t);
        if (row == table.end()) continue;
        long sum = 0;
        for (const auto& [f, n] : row->second) sum += n;
        std::printf("\n| **%s** |", t.c_str());
        for (const auto& f : names) {
          const auto cell = row->second.find(f);
          const double pct = cell == row->second.end() ? 0.0 : 100.0 * double(cell->second) / double(sum);
          if (pct < 0.5)
            std::printf(" |");
          else
            std::printf(" %.0f |", pct);
        }
      }
      std::printf("\n");
    }
}

void BM_RecogniseWithTranscript(benchmark::State& state) {
  run(state, true);
}
void BM_RecogniseWithoutTranscript(benchmark::State& state) {
  run(state, false);
}

}  // namespace

BENCHMARK(BM_RecogniseWithTranscript)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_RecogniseWithoutTranscript)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK_MAIN();
