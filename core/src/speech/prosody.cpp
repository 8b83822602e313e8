#include "mien/speech/prosody.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>
#include <string>

#include <aubio/aubio.h>

#include "base/shared_library.hpp"

namespace mien {

// libaubio is opened on first use (base/shared_library.hpp): it links FFmpeg's libraries, over a
// hundred in all, that no other part of a start of `mien` needs.
#define MIEN_AUBIO_FUNCTIONS(X) \
  X(new_aubio_pitch)            \
  X(del_aubio_pitch)            \
  X(aubio_pitch_do)             \
  X(aubio_pitch_set_unit)       \
  X(aubio_pitch_set_silence)    \
  X(aubio_pitch_get_confidence) \
  X(new_fvec)                   \
  X(del_fvec)
// Not in the anonymous namespace: PitchTracker::Aubio, which is not, holds a pointer to it.
MIEN_LIBRARY_TABLE(AubioApi, MIEN_AUBIO_FUNCTIONS);

namespace {

const Result<const AubioApi*>& aubio() {
  return base::load_library<AubioApi>("libaubio.so.5", "pitch tracking");
}

double semitones(double f0, double reference) {
  return 12.0 * std::log2(f0 / reference);
}

bool is_pause(const TimedPhoneme& p) {
  return p.symbol.empty() || p.viseme == "sil";
}

// A syllable's vowel: an IPA vowel, or (for timing files that give mouth shapes) an open mouth.
bool is_nucleus(const TimedPhoneme& p) {
  if (!p.viseme.empty())
    return p.viseme == "aa" || p.viseme == "E" || p.viseme == "ih" || p.viseme == "oh" || p.viseme == "ou";
  return is_vowel_phoneme(p.symbol);
}

// The hops of `pitch` that fall in [from, to) seconds.
std::pair<size_t, size_t> hops(const PitchTrack& pitch, double from, double to) {
  const auto at = [&](double t) { return size_t(std::clamp(std::floor(t / pitch.hop), 0.0, double(pitch.size()))); };
  return {at(from), std::max(at(from), at(to))};
}

}  // namespace

struct PitchTracker::Aubio {
  const AubioApi* api = nullptr;
  aubio_pitch_t* yin = nullptr;
  fvec_t* in = nullptr;
  fvec_t* out = nullptr;
  ~Aubio() {
    if (yin) api->del_aubio_pitch(yin);
    if (in) api->del_fvec(in);
    if (out) api->del_fvec(out);
  }
};

Result<PitchTracker> PitchTracker::open(int rate) {
  const auto& api = aubio();
  if (!api.ok()) return api.error();
  const auto hop = uint_t(std::lround(rate * prosody::kHopSeconds));
  if (hop == 0 || rate <= 0) return Error{"pitch: the rate " + std::to_string(rate) + " Hz is too low"};
  uint_t window = 1;
  while (window < uint_t(rate * prosody::kWindowSeconds)) window *= 2;
  PitchTracker tracker;
  tracker.aubio_ = std::make_unique<Aubio>();
  Aubio& a = *tracker.aubio_;
  a.api = *api;
  // yinfast: YIN's difference function by FFT; the same pitches as "yin", several times faster
  // (docs/performance.md).
  a.yin = a.api->new_aubio_pitch("yinfast", window, hop, uint_t(rate));
  a.in = a.api->new_fvec(hop);
  a.out = a.api->new_fvec(1);
  if (a.yin == nullptr || a.in == nullptr || a.out == nullptr)
    return Error{"pitch: aubio could not make a YIN tracker"};
  a.api->aubio_pitch_set_unit(a.yin, "Hz");
  a.api->aubio_pitch_set_silence(a.yin, -60.0f);
  tracker.hop_ = hop;
  tracker.lag_ = (window / 2) / hop;  // the output lags by half a window: taken off
  tracker.track_.hop = double(hop) / rate;
  return tracker;
}

PitchTracker::PitchTracker(PitchTracker&&) noexcept = default;
PitchTracker& PitchTracker::operator=(PitchTracker&&) noexcept = default;
PitchTracker::~PitchTracker() = default;

void PitchTracker::feed(std::span<const int16_t> samples) {
  const AubioApi& api = *aubio_->api;
  size_t used = 0;
  while (used < samples.size()) {
    const size_t take = std::min(hop_ - partial_.size(), samples.size() - used);
    partial_.insert(partial_.end(), samples.begin() + long(used), samples.begin() + long(used + take));
    used += take;
    if (partial_.size() < hop_) break;
    double sum = 0.0;
    for (size_t i = 0; i < hop_; ++i) {
      const float v = float(partial_[i]) / 32768.0f;
      aubio_->in->data[i] = v;
      sum += double(v) * v;
    }
    partial_.clear();
    api.aubio_pitch_do(aubio_->yin, aubio_->in, aubio_->out);
    const double hz = aubio_->out->data[0];
    const double confidence = api.aubio_pitch_get_confidence(aubio_->yin);
    const bool voiced =
        confidence >= prosody::kVoicedConfidence && hz >= prosody::kMinPitch && hz <= prosody::kMaxPitch;
    f0_.push_back(voiced ? float(hz) : 0.0f);
    track_.energy.push_back(float(std::max(-100.0, 10.0 * std::log10(sum / double(hop_) + 1e-12))));
    if (f0_.size() > lag_) track_.f0.push_back(f0_[f0_.size() - 1 - lag_]);
  }
}

void PitchTracker::finish() {
  const size_t hops = track_.energy.size() + (partial_.empty() ? 0 : 1);
  if (!partial_.empty()) feed(std::vector<int16_t>(hop_ - partial_.size(), 0));
  const std::vector<int16_t> silence(hop_, 0);
  while (track_.f0.size() < hops) {
    const size_t energy = track_.energy.size();
    feed(silence);
    track_.energy.resize(energy);  // (the silence's own loudness is not the sound's)
  }
  track_.f0.resize(hops);
  track_.energy.resize(hops, -100.0f);
}

Result<PitchTrack> measure_pitch(std::span<const int16_t> samples, int rate) {
  auto opened = PitchTracker::open(rate);
  if (!opened.ok()) return opened.error();
  PitchTracker tracker = std::move(opened).value();
  tracker.feed(samples);
  tracker.finish();
  return tracker.track();
}

std::vector<ProsodyEvent> find_prosody(const ProsodySource& source) {
  std::vector<ProsodyEvent> events;
  const auto& phonemes = source.phonemes;
  const PitchTrack* pitch = source.pitch && source.pitch->size() > 0 ? source.pitch : nullptr;

  // Phrase breaks: the pauses, and the silence after the last sound.
  double last_sound = 0.0;
  for (const TimedPhoneme& p : phonemes)
    if (!is_pause(p)) last_sound = std::max(last_sound, p.end);
  for (size_t i = 0; i < phonemes.size(); ++i) {
    const TimedPhoneme& p = phonemes[i];
    if (!is_pause(p)) continue;
    // Adjacent pause phonemes are one pause.
    double end = p.end;
    while (i + 1 < phonemes.size() && is_pause(phonemes[i + 1])) end = phonemes[++i].end;
    if (p.start >= last_sound) {
      if (source.open_end) break;  // the silence so far may be a breath, or the edge of what is heard
      end = std::max(end, source.duration);
    }
    if (end - p.start >= prosody::kMinPauseSeconds && p.start > 0.0)
      events.push_back({ProsodyKind::phrase, p.start, end, std::clamp((end - p.start) / 0.5, 0.0, 1.0)});
  }
  if (!source.open_end && last_sound > 0.0 && (events.empty() || events.back().start < last_sound - 1e-6))
    events.push_back({ProsodyKind::phrase, last_sound, std::max(last_sound, source.duration), 1.0});

  // The voice's median pitch: semitones are counted from it.
  double median = 0.0;
  if (pitch) {
    std::vector<float> voiced;
    for (float f : pitch->f0)
      if (f > 0.0f) voiced.push_back(f);
    if (voiced.size() >= 5) {
      std::nth_element(voiced.begin(), voiced.begin() + long(voiced.size() / 2), voiced.end());
      median = voiced[voiced.size() / 2];
    }
  }
  auto st_at = [&](size_t hop) { return pitch->f0[hop] > 0.0f ? semitones(pitch->f0[hop], median) : NAN; };

  // The syllables: each vowel, with its loudness, length and highest pitch.
  struct Nucleus {
    size_t phoneme;
    double start, end, loudness = -100.0, peak = NAN, peak_time = 0.0;
    bool stressed = false;
  };
  std::vector<Nucleus> nuclei;
  for (size_t i = 0; i < phonemes.size(); ++i) {
    if (!is_nucleus(phonemes[i])) continue;
    Nucleus n{i, phonemes[i].start, std::max(phonemes[i].end, phonemes[i].start + 0.01)};
    if (pitch) {
      const auto [from, to] = hops(*pitch, n.start, n.end);
      for (size_t h = from; h < to; ++h) n.loudness = std::max(n.loudness, double(pitch->energy[h]));
      if (median > 0.0) {
        const auto [pf, pt] = hops(*pitch, n.start - 0.03, n.end + 0.05);
        for (size_t h = pf; h < pt; ++h)
          if (const double st = st_at(h); !std::isnan(st) && (std::isnan(n.peak) || st > n.peak)) {
            n.peak = st;
            n.peak_time = pitch->time(h);
          }
      }
    }
    nuclei.push_back(n);
  }
  if (nuclei.empty()) return events;
  double loudest = -100.0;
  for (const Nucleus& n : nuclei) loudest = std::max(loudest, n.loudness);

  // Stress: espeak-ng's primary marks, else the prominent syllables (long, loud and high, each
  // against the clip's own mean and spread).
  if (source.stress.size() == phonemes.size()) {
    for (Nucleus& n : nuclei) n.stressed = source.stress[n.phoneme] == Stress::primary;
  } else {
    auto z_scores = [&](auto value) {
      std::vector<double> v;
      for (const Nucleus& n : nuclei) v.push_back(value(n));
      const double mean = std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
      double var = 0.0;
      for (double x : v) var += (x - mean) * (x - mean);
      const double sd = std::sqrt(var / double(v.size())) + 1e-9;
      for (double& x : v) x = (x - mean) / sd;
      return v;
    };
    const auto length = z_scores([](const Nucleus& n) { return n.end - n.start; });
    const auto loud = z_scores([](const Nucleus& n) { return n.loudness; });
    const auto high = z_scores([](const Nucleus& n) { return std::isnan(n.peak) ? 0.0 : n.peak; });
    double last = -1.0;
    for (size_t i = 0; i < nuclei.size(); ++i) {
      const double prominence = length[i] + loud[i] + 0.5 * high[i];
      if (prominence > 0.6 && nuclei[i].start - last > 0.2) {
        nuclei[i].stressed = true;
        last = nuclei[i].start;
      }
    }
  }
  for (const Nucleus& n : nuclei) {
    if (!n.stressed) continue;
    const double strength = pitch ? std::clamp((n.loudness - loudest + 18.0) / 18.0, 0.1, 1.0) : 0.7;
    events.push_back({ProsodyKind::stress, n.start, n.end, strength});
  }

  // Pitch accents: a stressed vowel's peak above the median, risen to from a low just before.
  if (pitch && median > 0.0) {
    for (const Nucleus& n : nuclei) {
      if (!n.stressed || std::isnan(n.peak) || n.peak < prosody::kAccentAboveMedian) continue;
      // A peak of the voice's own, not the edge of a higher one next to it.
      {
        const auto [from, to] = hops(*pitch, n.peak_time - prosody::kPeakNeighbourhood,
                                     n.peak_time + prosody::kPeakNeighbourhood + pitch->hop);
        bool highest = true;
        for (size_t h = from; h < to && highest; ++h)
          if (const double st = st_at(h); !std::isnan(st) && st > n.peak) highest = false;
        if (!highest) continue;
      }
      // The peak stands out: risen to from a low before it, or falling to one after (an
      // utterance's first accent often starts high and falls).
      auto lowest = [&](double from_t, double to_t, double& at) {
        const auto [from, to] = hops(*pitch, from_t, to_t);
        double low = n.peak;
        at = n.peak_time;
        for (size_t h = from; h < to; ++h)
          if (const double st = st_at(h); !std::isnan(st) && st < low) {
            low = st;
            at = pitch->time(h);
          }
        return low;
      };
      double before_t = 0.0, after_t = 0.0;
      const double before = lowest(n.peak_time - prosody::kAccentRiseSeconds, n.peak_time, before_t);
      const double after = lowest(n.peak_time, n.peak_time + prosody::kAccentRiseSeconds, after_t);
      const bool rise = n.peak - before >= prosody::kAccentRise;
      // (A fall alone is an accent only from well above the median: else it is the tail of one.)
      const bool fall = n.peak - after >= prosody::kAccentRise && n.peak >= prosody::kFallingAccentAboveMedian;
      if (!rise && !fall) continue;
      const double size = n.peak - (rise ? before : after);
      const double start = std::min(rise ? before_t : n.start, n.peak_time);
      events.push_back({ProsodyKind::accent, start, n.peak_time, std::clamp(size / 4.0, 0.15, 1.0)});
    }
  }

  // Questions: the rise over the last of the voice in each (the text's questions, or for a
  // recording, before each phrase break); a question that falls (what, where) raises the brows
  // at its start.
  auto rise_before = [&](double from, double end, double& rise_start) {
    if (!pitch || median <= 0.0) return 0.0;
    const auto [f, t] = hops(*pitch, std::max(from, end - prosody::kQuestionRiseSeconds), end);
    double low = NAN, high = NAN, low_t = 0.0;
    size_t high_h = f;
    for (size_t h = f; h < t; ++h)
      if (const double st = st_at(h); !std::isnan(st)) {
        if (std::isnan(low) || st < low) low = st, low_t = pitch->time(h);
        high = st, high_h = h;  // the last voiced value
      }
    if (std::isnan(low) || std::isnan(high) || pitch->time(high_h) <= low_t) return 0.0;
    rise_start = low_t;
    return high - low;
  };
  if (source.text_known) {
    for (const auto& [start, end] : source.questions) {
      double voice_end = start;
      for (const TimedPhoneme& p : phonemes)
        if (!is_pause(p) && p.start < end) voice_end = std::max(voice_end, std::min(p.end, end));
      double rise_start = start;
      const double rise = rise_before(start, voice_end, rise_start);
      if (rise >= prosody::kQuestionRise)
        events.push_back({ProsodyKind::question, rise_start, voice_end, std::clamp(rise / 6.0, 0.3, 1.0)});
      else
        events.push_back({ProsodyKind::question, start, std::min(voice_end, start + 0.4), 0.4});
    }
  } else if (pitch) {
    std::vector<ProsodyEvent> found;
    double phrase_start = 0.0;
    for (const ProsodyEvent& e : events) {
      if (e.kind != ProsodyKind::phrase) continue;
      double rise_start = e.start;
      const double rise = rise_before(phrase_start, e.start, rise_start);
      if (rise >= 2.0 * prosody::kQuestionRise)
        found.push_back({ProsodyKind::question, rise_start, e.start, std::clamp(rise / 6.0, 0.3, 1.0)});
      phrase_start = e.end;
    }
    events.insert(events.end(), found.begin(), found.end());
  }
  std::stable_sort(events.begin(), events.end(),
                   [](const ProsodyEvent& a, const ProsodyEvent& b) { return a.start < b.start; });
  if (events.size() > kMaxProsodyEvents) events.resize(kMaxProsodyEvents);
  return events;
}

std::vector<std::pair<double, double>> question_spans(std::string_view text, std::span<const TimedWord> words,
                                                      std::span<const TimedPhoneme> phonemes, double end) {
  std::vector<std::pair<double, double>> spans;
  size_t at = 0;
  std::optional<double> sentence_start;
  for (size_t i = 0; i < words.size(); ++i) {
    const size_t found = text.find(words[i].text, at);
    if (found == std::string_view::npos) continue;
    at = found + words[i].text.size();
    if (!sentence_start) sentence_start = words[i].start;
    // What follows the word, up to the next word: its sentence's end, if any.
    size_t next = at;
    while (next < text.size() && std::string_view(" \t\n\r\"')]»”’").find(text[next]) != std::string_view::npos) ++next;
    while (next < text.size() && text[next] == '<') {  // SSML between: read past the element
      const size_t close = text.find('>', next);
      if (close == std::string_view::npos) break;
      next = close + 1;
      while (next < text.size() && (text[next] == ' ' || text[next] == '\n')) ++next;
    }
    const char c = next < text.size() ? text[next] : '.';
    if (c == '?' || c == '.' || c == '!' || next >= text.size()) {
      if (c == '?') {
        // The question ends where the voice first pauses after its last word begins.
        double stop = i + 1 < words.size() ? words[i + 1].start : end;
        for (const TimedPhoneme& p : phonemes)
          if (is_pause(p) && p.start > words[i].start) {
            stop = std::min(stop, p.start);
            break;
          }
        spans.emplace_back(*sentence_start, std::max(stop, *sentence_start));
      }
      sentence_start.reset();
    }
  }
  return spans;
}

std::vector<ProsodyEvent> synthesis_prosody(const SpeechInput& input, const Synthesis& synthesis,
                                            Status* pitch_status) {
  auto pitch = measure_pitch(synthesis.samples, kSpeechSampleRate);
  if (pitch_status) *pitch_status = pitch.ok() ? Status{} : Status{pitch.error()};
  ProsodySource source;
  source.phonemes = synthesis.phonemes;
  source.stress = synthesis.stress;
  source.pitch = pitch.ok() ? &*pitch : nullptr;
  source.duration = synthesis.duration;
  source.questions = question_spans(input.text, synthesis.words, synthesis.phonemes, synthesis.duration);
  source.text_known = !synthesis.words.empty();
  return find_prosody(source);
}

std::vector<ProsodyEvent> recording_prosody(std::span<const TimedPhoneme> phonemes, std::span<const int16_t> samples,
                                            int rate, double duration, Status* pitch_status) {
  auto pitch = measure_pitch(samples, rate);
  if (pitch_status) *pitch_status = pitch.ok() ? Status{} : Status{pitch.error()};
  ProsodySource source;
  source.phonemes = phonemes;
  source.pitch = pitch.ok() ? &*pitch : nullptr;
  source.duration = duration;
  return find_prosody(source);
}

std::string_view prosody_kind_name(ProsodyKind kind) {
  switch (kind) {
    case ProsodyKind::stress:
      return "stress";
    case ProsodyKind::accent:
      return "accent";
    case ProsodyKind::phrase:
      return "phrase";
    case ProsodyKind::question:
      return "question";
  }
  return "stress";
}

}  // namespace mien
