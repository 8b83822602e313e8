// Lip sync from recordings: how well the recogniser places a voice's sounds, on voices Mien never
// heard as well as on espeak-ng's, and whether it does so on the thousandth recording as on the
// first (issue #29).
//
// The audio is like recordings: 0.3 to 0.6 s of quiet (a noise floor) before and after the
// speech, at levels that vary from clip to clip. The truth is what the engine that spoke says
// it did: espeak-ng's phoneme events for its voices, Festival's segment times (`utt.save.segs`)
// for Festival's: `festvox-kdlpc16k` (US English, male) and its 8 kHz twin `festvox-kdlpc8k`
// (telephone-band audio) at three speaking rates (Duration_Stretch) and a higher pitch; an
// Italian and a Finnish voice for the transcript route. Nothing in the method knows which
// engine spoke. Two scores per voice, with a transcript (aligned) and without (recognised):
//   - the viseme of every 10 ms frame, Mien's visemes of the truth's phonemes against those of
//     what was found (docs/performance.md before issue #29 measured this one);
//   - agreement in eight mouth classes a viewer can tell apart, every 40 ms: rest (silence),
//     closed (p b m), lip on teeth (f v), tongue between teeth (th dh), open (aa ae ah aw ay),
//     spread (eh ey ih iy y), round (ao ow oy uh uw w er), other consonants.
// Every clip goes through one long-lived recogniser, all of them in shuffled order as a server
// meets them, and again through a fresh recogniser each; the two must find the same.
//
// Festival and its voices: `script/bootstrap --bench` (the 8 kHz voice conflicts with the 16 kHz
// one as Debian packages it, so it is unpacked into build/bench-voices/ rather than installed).
// A voice that is missing is left out, and said so. Run from the checkout:
//   build/bin/mien_bench_recognition [--quick] [--live]
// --live scores the phones a live stream shows of speech as it arrives (StreamingRecognizer)
// against the offline recogniser's, at several delays (docs/performance.md, "The live channel").
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/media/audio.hpp"
#include "mien/speech/phone_sets.hpp"
#include "mien/speech/recognizer.hpp"
#include "mien/speech/recorded_speech.hpp"
#include "mien/speech/speech.hpp"
#include "speech_sentences.hpp"

namespace {

using namespace mien;
namespace fs = std::filesystem;

using speech_sentences::kEnglish, speech_sentences::kFinnish, speech_sentences::kItalian;

// ---- the eight mouth classes ---------------------------------------------------------------

enum MouthClass { kRest, kClosed, kLipOnTeeth, kTongueTeeth, kOpen, kSpread, kRound, kOther, kClassCount };

// An ARPAbet phone (any case, stress digits allowed) as its mouth class.
MouthClass class_of_arpabet(std::string phone) {
  std::string p;
  for (char ch : phone)
    if (std::isalpha(static_cast<unsigned char>(ch))) p += char(std::tolower(static_cast<unsigned char>(ch)));
  static const std::map<std::string, MouthClass> kClasses = {
      {"", kRest},          {"pau", kRest},       {"sil", kRest},  {"h#", kRest},      {"p", kClosed},
      {"b", kClosed},       {"m", kClosed},       {"em", kClosed}, {"f", kLipOnTeeth}, {"v", kLipOnTeeth},
      {"th", kTongueTeeth}, {"dh", kTongueTeeth}, {"aa", kOpen},   {"ae", kOpen},      {"ah", kOpen},
      {"aw", kOpen},        {"ay", kOpen},        {"ax", kOpen},   {"eh", kSpread},    {"ey", kSpread},
      {"ih", kSpread},      {"iy", kSpread},      {"y", kSpread},  {"ix", kSpread},    {"ao", kRound},
      {"ow", kRound},       {"oy", kRound},       {"uh", kRound},  {"uw", kRound},     {"w", kRound},
      {"er", kRound},       {"axr", kRound}};
  const auto found = kClasses.find(p);
  return found == kClasses.end() ? kOther : found->second;
}

// The Italian and Finnish Festival voices' phones (SAMPA-like) as IPA and as their class.
struct ForeignPhone {
  const char* ipa;
  MouthClass mouth;
};
const std::map<std::string, ForeignPhone>& foreign_phones() {
  static const std::map<std::string, ForeignPhone> table = {
      {"#", {"", kRest}},        {"pau", {"", kRest}},      {"_", {"", kRest}},     {"a", {"a", kOpen}},
      {"{", {"æ", kOpen}},       {"@", {"æ", kOpen}},       {"7", {"ø", kRound}},   {"e", {"e", kSpread}},
      {"E", {"ɛ", kSpread}},     {"i", {"i", kSpread}},     {"j", {"j", kSpread}},  {"o", {"o", kRound}},
      {"O", {"ɔ", kRound}},      {"u", {"u", kRound}},      {"y", {"y", kRound}},   {"2", {"ø", kRound}},
      {"w", {"w", kRound}},      {"p", {"p", kClosed}},     {"b", {"b", kClosed}},  {"m", {"m", kClosed}},
      {"f", {"f", kLipOnTeeth}}, {"v", {"v", kLipOnTeeth}}, {"t", {"t", kOther}},   {"d", {"d", kOther}},
      {"k", {"k", kOther}},      {"g", {"ɡ", kOther}},      {"s", {"s", kOther}},   {"z", {"z", kOther}},
      {"S", {"ʃ", kOther}},      {"Z", {"ʒ", kOther}},      {"tS", {"tʃ", kOther}}, {"dZ", {"dʒ", kOther}},
      {"ts", {"ts", kOther}},    {"dz", {"dz", kOther}},    {"n", {"n", kOther}},   {"N", {"ŋ", kOther}},
      {"J", {"ɲ", kOther}},      {"l", {"l", kOther}},      {"L", {"ʎ", kOther}},   {"r", {"r", kOther}},
      {"h", {"h", kOther}},
  };
  return table;
}

// ---- the clips -----------------------------------------------------------------------------

struct Truth {
  std::vector<TimedPhoneme> phonemes;                  // IPA, "" for pauses
  std::vector<std::pair<double, MouthClass>> classes;  // each segment's end and class
};

struct Clip {
  std::string voice;     // the row it is counted in
  std::string language;  // espeak-ng's voice for the transcript
  std::string text;
  SoundTrack audio;                     // as recorded: quiet, noise, a level
  Truth truth;                          // on the recorded audio's clock
  std::vector<std::string> transcript;  // espeak-ng's phonemes of the text
};

// `speech` as a microphone hears it: `lead` and `tail` seconds of a noise floor, the speech at
// `gain`. Deterministic per clip.
SoundTrack as_recorded(const SoundTrack& speech, double lead, double tail, double gain, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, 40.0);  // about -58 dBFS
  SoundTrack out;
  out.sample_rate = speech.sample_rate;
  const size_t before = size_t(lead * speech.sample_rate), after = size_t(tail * speech.sample_rate);
  out.samples.resize(before + speech.samples.size() + after);
  for (size_t i = 0; i < out.samples.size(); ++i) {
    double v = noise(random);
    if (i >= before && i - before < speech.samples.size()) v += gain * speech.samples[i - before];
    out.samples[i] = int16_t(std::clamp(std::lround(v), -32768L, 32767L));
  }
  return out;
}

void shift(Truth& t, double seconds) {
  for (TimedPhoneme& p : t.phonemes) p.start += seconds, p.end += seconds;
  for (auto& [end, c] : t.classes) end += seconds;
}

// Adds the quiet and level of a recording, and the transcript, to a clip of bare speech.
void finish(Clip& c, const SoundTrack& speech, unsigned seed) {
  std::mt19937 random(seed * 7919u + 17u);
  const double lead = std::uniform_real_distribution<double>(0.3, 0.6)(random);
  const double tail = std::uniform_real_distribution<double>(0.3, 0.6)(random);
  const double gain = std::uniform_real_distribution<double>(0.15, 1.0)(random);
  c.audio = as_recorded(speech, lead, tail, gain, seed);
  shift(c.truth, lead);
  // The quiet is rest.
  c.truth.phonemes.insert(c.truth.phonemes.begin(), {"", 0.0, lead});
  c.truth.phonemes.push_back({"", c.truth.phonemes.back().end, c.audio.seconds()});
  c.truth.classes.insert(c.truth.classes.begin(), {lead, kRest});
  c.truth.classes.push_back({c.audio.seconds(), kRest});
  auto transcript = transcript_phonemes(c.text, c.language);
  if (transcript.ok()) c.transcript = *transcript;
}

std::vector<Clip> espeak_clips(bool quick) {
  std::vector<Clip> out;
  const auto sets = PhoneSets::shared();
  const auto table = PhonemeVisemeTable::load(default_phoneme_table_path());
  unsigned seed = 100;
  for (const char* voice : {"en-us", "en"})
    for (const double rate : {150.0, 190.0})
      for (const char* text : kEnglish) {
        if (quick && out.size() >= 4) return out;
        SpeechInput input;
        input.text = text;
        input.voice = voice;
        input.rate = rate;
        auto synthesis = SpeechEngine::instance().synthesize(input);
        if (!synthesis.ok()) continue;
        Clip c;
        c.voice = std::string("espeak-ng ") + voice;
        c.language = voice;
        c.text = text;
        for (const TimedPhoneme& p : synthesis->phonemes) {
          if (!p.symbol.empty() && p.symbol.front() == '(') continue;
          c.truth.phonemes.push_back(p);
          const auto arpabet = p.symbol.empty() ? std::vector<std::string>{} : sets->ipa_to_arpabet(p.symbol, *table);
          c.truth.classes.push_back(
              {p.end, arpabet.empty() ? (p.symbol.empty() ? kRest : kOther) : class_of_arpabet(arpabet.front())});
        }
        SoundTrack speech;
        speech.sample_rate = kSpeechSampleRate;
        speech.samples = synthesis->samples;
        finish(c, speech, seed++);
        out.push_back(std::move(c));
      }
  return out;
}

// ---- Festival ----------------------------------------------------------------------------------

struct FestivalVoice {
  std::string row;       // e.g. "Festival kdlpc16k"
  std::string language;  // espeak-ng's
  std::string setup;     // Scheme that selects it
  bool english = true;   // radio phones (ARPAbet) rather than the SAMPA-like sets
};

// Festival reads its scripts as ISO-8859-1 (the Finnish voice's ä is "@" only then).
std::string latin1(const std::string& utf8) {
  std::string out;
  for (size_t i = 0; i < utf8.size(); ++i) {
    const auto byte = static_cast<unsigned char>(utf8[i]);
    if ((byte == 0xC2 || byte == 0xC3) && i + 1 < utf8.size()) {
      out += char((byte == 0xC3 ? 0x40 : 0x00) + static_cast<unsigned char>(utf8[++i]));
    } else {
      out += char(byte);
    }
  }
  return out;
}

std::string scheme_string(const std::string& text) {
  std::string out = "\"";
  for (char ch : text) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

// The kdlpc8k voice, unpacked by script/bootstrap --bench.
fs::path kdlpc8k_dir() {
  if (const char* dir = std::getenv("MIEN_BENCH_KDLPC8K"); dir && *dir) return dir;
  return "build/bench-voices/kdlpc8k/usr/share/festival/voices/english/ked_diphone";
}

std::vector<FestivalVoice> festival_voices(std::vector<std::string>& missing) {
  std::vector<FestivalVoice> out;
  auto have = [&](const fs::path& p, const std::string& name) {
    if (fs::exists(p)) return true;
    missing.push_back(name + " (" + p.string() + ")");
    return false;
  };
  if (!have("/usr/bin/festival", "festival")) return out;
  const std::string ked = "(voice_ked_diphone)";
  if (have("/usr/share/festival/voices/english/ked_diphone/group/kedlpc16k.group", "festvox-kdlpc16k")) {
    // Three speeds (the voice's own stretch is 1.1) and a higher pitch.
    for (const double stretch : {0.85, 1.1, 1.35})
      out.push_back(
          {"Festival kdlpc16k", "en-us", ked + "(Parameter.set 'Duration_Stretch " + std::to_string(stretch) + ")"});
    out.push_back({"Festival kdlpc16k", "en-us",
                   ked + "(set! int_lr_params '((target_f0_mean 150) (target_f0_std 25) (model_f0_mean 170) "
                         "(model_f0_std 34)))"});
  }
  const fs::path eight = kdlpc8k_dir();
  if (have(eight / "group" / "kedlpc8k.group", "festvox-kdlpc8k")) {
    const std::string load = "(set! ked_diphone_dir " + scheme_string(eight.string() + "/") + ")(set! ked_index_file " +
                             scheme_string((eight / "group" / "kedlpc8k.group").string()) + ")(load " +
                             scheme_string((eight / "festvox" / "ked_diphone.scm").string()) + ")" + ked;
    for (const double stretch : {0.85, 1.1, 1.35})
      out.push_back(
          {"Festival kdlpc8k", "en-us", load + "(Parameter.set 'Duration_Stretch " + std::to_string(stretch) + ")"});
    out.push_back({"Festival kdlpc8k", "en-us",
                   load + "(set! int_lr_params '((target_f0_mean 150) (target_f0_std 25) (model_f0_mean 170) "
                          "(model_f0_std 34)))"});
  }
  if (have("/usr/share/festival/voices/italian/lp_diphone", "festvox-italp16k"))
    out.push_back({"Festival Italian (lp)", "it", "(voice_lp_diphone)", false});
  if (have("/usr/share/festival/voices/finnish/suo_fi_lj_diphone", "festvox-suopuhe-lj"))
    out.push_back({"Festival Finnish (suo_fi_lj)", "fi", "(voice_suo_fi_lj_diphone)", false});
  return out;
}

Truth read_segments(const fs::path& file, bool english) {
  const auto sets = PhoneSets::shared();
  Truth t;
  std::ifstream in(file);
  std::string line;
  double start = 0.0;
  bool body = false;
  while (std::getline(in, line)) {
    if (line == "#") {
      body = true;
      continue;
    }
    if (!body) continue;
    std::istringstream fields(line);
    double end = 0;
    int ignored = 0;
    std::string phone;
    if (!(fields >> end >> ignored >> phone)) continue;
    std::string ipa;
    MouthClass mouth = kOther;
    if (english) {
      mouth = class_of_arpabet(phone);
      ipa = mouth == kRest ? "" : sets->arpabet_to_ipa(phone).value_or("ə");
    } else {
      std::string bare;
      for (char ch : phone)
        if (ch != ':' && !std::isdigit(static_cast<unsigned char>(ch))) bare += ch;
      const auto found = foreign_phones().find(bare);
      ipa = found == foreign_phones().end() ? "ə" : found->second.ipa;
      mouth = found == foreign_phones().end() ? kOther : found->second.mouth;
    }
    t.phonemes.push_back({ipa, start, end});
    t.classes.push_back({end, mouth});
    start = end;
  }
  return t;
}

std::vector<Clip> festival_clips(bool quick, std::vector<std::string>& missing) {
  std::vector<Clip> out;
  const fs::path dir = fs::temp_directory_path() / ("mien-bench-festival-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  unsigned seed = 500;
  int n = 0;
  for (const FestivalVoice& v : festival_voices(missing)) {
    std::vector<std::string> texts;
    if (v.language == "it")
      texts.assign(std::begin(kItalian), std::end(kItalian));
    else if (v.language == "fi")
      texts.assign(std::begin(kFinnish), std::end(kFinnish));
    else
      texts.assign(std::begin(kEnglish), std::end(kEnglish));
    if (quick) texts.resize(1);
    std::ostringstream script;
    script << v.setup << "\n";
    for (size_t i = 0; i < texts.size(); ++i) {
      const std::string stem = (dir / ("clip-" + std::to_string(n + int(i)))).string();
      script << "(set! utt (utt.synth (Utterance Text " << scheme_string(texts[i]) << ")))\n"
             << "(utt.save.wave utt " << scheme_string(stem + ".wav") << " 'riff)\n"
             << "(utt.save.segs utt " << scheme_string(stem + ".segs") << ")\n";
    }
    std::ofstream(dir / "script.scm") << latin1(script.str());
    const std::string command = "festival -b " + (dir / "script.scm").string() + " >/dev/null 2>&1";
    if (std::system(command.c_str()) != 0) {
      missing.push_back(v.row + " (festival failed)");
      continue;
    }
    for (size_t i = 0; i < texts.size(); ++i, ++n) {
      const fs::path stem = dir / ("clip-" + std::to_string(n));
      std::ifstream wav(stem.string() + ".wav", std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(wav)), std::istreambuf_iterator<char>());
      auto speech = decode_audio({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()});
      if (!speech.ok()) {
        missing.push_back(v.row + " (" + speech.error().message + ")");
        continue;
      }
      Clip c;
      c.voice = v.row;
      c.language = v.language;
      c.text = texts[i];
      c.truth = read_segments(stem.string() + ".segs", v.english);
      finish(c, *speech, seed++);
      out.push_back(std::move(c));
    }
  }
  fs::remove_all(dir);
  return out;
}

// ---- scores ------------------------------------------------------------------------------------

std::vector<std::string> viseme_frames(const LipSync& lipsync, const std::vector<TimedPhoneme>& phonemes,
                                       double seconds) {
  std::vector<std::string> out(size_t(seconds * 100), "sil");
  for (const VisemeSpan& s : lipsync.viseme_spans(phonemes))
    for (size_t f = size_t(std::max(0.0, s.start * 100)); f < out.size() && f < size_t(s.end * 100); ++f)
      out[f] = s.viseme;
  return out;
}

// The class at each 40 ms instant (20, 60, 100 ms, …).
std::vector<MouthClass> class_frames(const std::vector<std::pair<double, MouthClass>>& segments, double seconds) {
  std::vector<MouthClass> out;
  size_t at = 0;
  for (double t = 0.02; t < seconds; t += 0.04) {
    while (at < segments.size() && segments[at].first <= t) ++at;
    out.push_back(at < segments.size() ? segments[at].second : kRest);
  }
  return out;
}

std::vector<std::pair<double, MouthClass>> classes_found(const std::vector<TimedPhoneme>& phonemes) {
  const auto sets = PhoneSets::shared();
  const auto table = PhonemeVisemeTable::load(default_phoneme_table_path());
  std::vector<std::pair<double, MouthClass>> out;
  for (const TimedPhoneme& p : phonemes) {
    const auto arpabet = p.symbol.empty() ? std::vector<std::string>{} : sets->ipa_to_arpabet(p.symbol, *table);
    out.push_back({p.end, p.symbol.empty() ? kRest : arpabet.empty() ? kOther : class_of_arpabet(arpabet.front())});
  }
  return out;
}

const char* const kClassNames[kClassCount] = {"rest", "closed", "lip-teeth", "tongue-teeth",
                                              "open", "spread", "round",     "other"};

struct Score {
  long viseme_agree = 0, viseme_total = 0, class_agree = 0, class_total = 0, fell_back = 0, clips = 0;
  long confusion[kClassCount][kClassCount] = {};  // truth, found: 40 ms frames
  double audio_seconds = 0, busy_seconds = 0;
  void add(const Score& o) {
    viseme_agree += o.viseme_agree, viseme_total += o.viseme_total, class_agree += o.class_agree;
    class_total += o.class_total, fell_back += o.fell_back, clips += o.clips;
    audio_seconds += o.audio_seconds, busy_seconds += o.busy_seconds;
    for (int t = 0; t < kClassCount; ++t)
      for (int f = 0; f < kClassCount; ++f) confusion[t][f] += o.confusion[t][f];
  }
  double visemes() const { return viseme_total ? 100.0 * double(viseme_agree) / double(viseme_total) : 0; }
  double classes() const { return class_total ? 100.0 * double(class_agree) / double(class_total) : 0; }
  double speed() const { return busy_seconds > 0 ? audio_seconds / busy_seconds : 0; }
};

Score score(const LipSync& lipsync, const Clip& c, const RecognizedSpeech& found, double busy) {
  Score s;
  s.clips = 1;
  s.audio_seconds = c.audio.seconds();
  s.busy_seconds = busy;
  const auto truth = viseme_frames(lipsync, c.truth.phonemes, c.audio.seconds());
  const auto mine = viseme_frames(lipsync, found.phonemes, c.audio.seconds());
  for (size_t f = 0; f < truth.size(); ++f) s.viseme_total++, s.viseme_agree += truth[f] == mine[f];
  const auto a = class_frames(c.truth.classes, c.audio.seconds());
  const auto b = class_frames(classes_found(found.phonemes), c.audio.seconds());
  for (size_t f = 0; f < a.size() && f < b.size(); ++f) {
    s.class_total++, s.class_agree += a[f] == b[f];
    ++s.confusion[a[f]][b[f]];
  }
  return s;
}

bool same(const RecognizedSpeech& a, const RecognizedSpeech& b) {
  if (a.phonemes.size() != b.phonemes.size() || a.method != b.method) return false;
  for (size_t i = 0; i < a.phonemes.size(); ++i)
    if (a.phonemes[i].symbol != b.phonemes[i].symbol || a.phonemes[i].start != b.phonemes[i].start ||
        a.phonemes[i].end != b.phonemes[i].end)
      return false;
  return true;
}

// ---- live: the phones of speech as it is heard ---------------------------------------------------

// What a live stream shows of each English clip fed as a microphone sends it (20 ms chunks): at
// every 40 ms instant τ, the class the hypothesis held once the audio up to τ + `delay` had been
// heard (the stream shows audio time τ `delay` after τ arrived). Against the truth, as the
// offline scores are.
Score live_score(const Clip& c, double delay, double& busy) {
  Score s;
  s.clips = 1;
  s.audio_seconds = c.audio.seconds();
  auto at_16k = resample(c.audio, kRecognitionSampleRate);
  auto recognizer = StreamingRecognizer::open();
  if (!at_16k.ok() || !recognizer.ok()) return s;
  const std::vector<int16_t>& samples = at_16k->samples;
  const auto truth = class_frames(c.truth.classes, c.audio.seconds());
  std::vector<MouthClass> shown(truth.size(), kRest);
  const size_t chunk = kRecognitionSampleRate / 50;
  size_t next_instant = 0;
  const auto start = std::chrono::steady_clock::now();
  for (size_t at = 0; at < samples.size(); at += chunk) {
    const size_t n = std::min(chunk, samples.size() - at);
    if (!(*recognizer)->feed(std::span(samples).subspan(at, n)).ok()) return s;
    const double arrived = double(at + n) / kRecognitionSampleRate;
    const bool last = at + n >= samples.size();
    if (next_instant >= shown.size() || (!last && 0.02 + 0.04 * double(next_instant) + delay > arrived)) continue;
    auto phonemes = (*recognizer)->phonemes();
    if (!phonemes.ok()) return s;
    const auto classes = class_frames(classes_found(*phonemes), c.audio.seconds());
    for (; next_instant < shown.size() && (last || 0.02 + 0.04 * double(next_instant) + delay <= arrived);
         ++next_instant)
      shown[next_instant] = next_instant < classes.size() ? classes[next_instant] : kRest;
  }
  busy = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  s.busy_seconds = busy;
  for (size_t f = 0; f < truth.size(); ++f) {
    s.class_total++, s.class_agree += truth[f] == shown[f];
    ++s.confusion[truth[f]][shown[f]];
  }
  return s;
}

int live_main(const std::vector<Clip>& clips) {
  const double delays[] = {0.04, 0.08, 0.12, 0.16, 0.2, 10.0};
  std::printf(
      "\nLive: English clips fed in 20 ms chunks, each 40 ms instant shown as the hypothesis had it "
      "once the audio `delay` past it was heard (10 s: the stream's final phones)\n\n"
      "| voice | clips | offline, without a transcript |");
  for (const double d : delays) std::printf(" delay %.0f ms |", d * 1000);
  std::printf(" speed |\n|---|---|---|");
  for (size_t i = 0; i < std::size(delays); ++i) std::printf("---|");
  std::printf("---|\n");
  std::vector<std::string> order;
  std::map<std::string, std::vector<Score>> rows;
  std::map<std::string, Score> offline;
  std::vector<Score> festival(std::size(delays)), espeak(std::size(delays));
  Score festival_offline, espeak_offline;
  const auto lipsync = LipSync::shared(*bench::default_model());
  for (const Clip& c : clips) {
    if (c.language.rfind("en", 0) != 0) continue;
    if (!rows.count(c.voice)) order.push_back(c.voice), rows[c.voice].resize(std::size(delays));
    auto found = PhoneRecognizer::instance().recognize(c.audio);
    if (!found.ok()) return 1;
    const Score o = score(*lipsync, c, *found, 0);
    offline[c.voice].add(o);
    const bool is_festival = c.voice.rfind("Festival", 0) == 0;
    (is_festival ? festival_offline : espeak_offline).add(o);
    for (size_t d = 0; d < std::size(delays); ++d) {
      double busy = 0;
      const Score s = live_score(c, delays[d], busy);
      rows[c.voice][d].add(s);
      (is_festival ? festival : espeak)[d].add(s);
    }
  }
  auto row = [&](const std::string& name, const Score& o, const std::vector<Score>& scores) {
    std::printf("| %s | %ld | %.1f%% |", name.c_str(), o.clips, o.classes());
    for (const Score& s : scores) std::printf(" %.1f%% |", s.classes());
    std::printf(" %.1f× |\n", scores.front().speed());
  };
  for (const std::string& v : order) row(v, offline[v], rows[v]);
  if (festival_offline.clips) row("**Festival English, all**", festival_offline, festival);
  if (espeak_offline.clips) row("**espeak-ng, all**", espeak_offline, espeak);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::string(argv[1]) == "--quick";
  const bool live = argc > 1 && std::string(argv[argc - 1]) == "--live";
  const auto lipsync = LipSync::shared(*bench::default_model());
  if (!lipsync || !PhoneRecognizer::instance().available().ok()) {
    std::fprintf(stderr, "the recogniser is not available\n");
    return 1;
  }
  std::vector<std::string> missing;
  std::vector<Clip> clips = espeak_clips(quick);
  for (Clip& c : festival_clips(quick, missing)) clips.push_back(std::move(c));
  for (const std::string& m : missing) std::printf("left out: %s\n", m.c_str());
  if (live) return live_main(clips);

  // Every clip, aligned and recognised, through one long-lived recogniser in shuffled order.
  struct Job {
    size_t clip;
    bool aligned;
  };
  std::vector<Job> jobs;
  for (size_t i = 0; i < clips.size(); ++i)
    for (const bool aligned : {true, false})
      if (aligned || clips[i].language.rfind("en", 0) == 0) jobs.push_back({i, aligned});  // free: English only
  std::shuffle(jobs.begin(), jobs.end(), std::mt19937(29));
  auto run = [&](PhoneRecognizer& r, const Clip& c, bool aligned, double& busy) {
    const auto start = std::chrono::steady_clock::now();
    auto result = aligned ? r.align(c.audio, c.transcript) : r.recognize(c.audio);
    busy = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
  };
  std::map<std::pair<std::string, bool>, Score> long_lived, fresh;
  std::vector<std::string> order;
  long differing = 0;
  PhoneRecognizer& shared = PhoneRecognizer::instance();
  for (const Job& j : jobs) {
    const Clip& c = clips[j.clip];
    if (std::find(order.begin(), order.end(), c.voice) == order.end()) order.push_back(c.voice);
    double busy = 0, fresh_busy = 0;
    auto found = run(shared, c, j.aligned, busy);
    PhoneRecognizer own;
    if (!own.available().ok()) return 1;
    auto found_fresh = run(own, c, j.aligned, fresh_busy);
    if (!found.ok() || !found_fresh.ok()) {
      std::fprintf(stderr, "%s: %s\n", c.text.c_str(), (found.ok() ? found_fresh : found).error().message.c_str());
      return 1;
    }
    Score s = score(*lipsync, c, *found, busy);
    s.fell_back = j.aligned && found->method != "aligned";
    long_lived[{c.voice, j.aligned}].add(s);
    fresh[{c.voice, j.aligned}].add(score(*lipsync, c, *found_fresh, fresh_busy));
    differing += !same(*found, *found_fresh);
  }

  std::printf(
      "\n%zu clips, %.0f s of audio, %zu recognitions through one long-lived recogniser in shuffled order; "
      "%ld of them differ from a fresh recogniser's\n\n",
      clips.size(),
      [&] {
        double s = 0;
        for (const Clip& c : clips) s += c.audio.seconds();
        return s;
      }(),
      jobs.size(), differing);
  std::printf(
      "| voice | clips | with a transcript: 8 classes / 40 ms | visemes / 10 ms | fell back | speed | "
      "without: 8 classes / 40 ms | visemes / 10 ms | speed | fresh recogniser: with / without, 8 classes |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n");
  Score all_festival[2], all_espeak[2];
  for (const std::string& voice : order) {
    const Score& a = long_lived[{voice, true}];
    const auto free_found = long_lived.find({voice, false});
    const Score none;
    const Score& f = free_found == long_lived.end() ? none : free_found->second;
    const Score& fa = fresh[{voice, true}];
    const auto fresh_free = fresh.find({voice, false});
    const Score& ff = fresh_free == fresh.end() ? none : fresh_free->second;
    const bool english_festival = voice.rfind("Festival kdlpc", 0) == 0;
    if (english_festival) all_festival[0].add(a), all_festival[1].add(f);
    if (voice.rfind("espeak-ng", 0) == 0) all_espeak[0].add(a), all_espeak[1].add(f);
    if (f.clips)
      std::printf("| %s | %ld | %.1f%% | %.1f%% | %ld | %.1f× | %.1f%% | %.1f%% | %.1f× | %.1f%% / %.1f%% |\n",
                  voice.c_str(), a.clips, a.classes(), a.visemes(), a.fell_back, a.speed(), f.classes(), f.visemes(),
                  f.speed(), fa.classes(), ff.classes());
    else
      std::printf("| %s | %ld | %.1f%% | %.1f%% | %ld | %.1f× | | | | %.1f%% / |\n", voice.c_str(), a.clips,
                  a.classes(), a.visemes(), a.fell_back, a.speed(), fa.classes());
  }
  std::printf(
      "| **Festival English, all** | %ld | **%.1f%%** | %.1f%% | %ld | %.1f× | **%.1f%%** | %.1f%% | %.1f× | |\n",
      all_festival[0].clips, all_festival[0].classes(), all_festival[0].visemes(), all_festival[0].fell_back,
      all_festival[0].speed(), all_festival[1].classes(), all_festival[1].visemes(), all_festival[1].speed());
  std::printf("| **espeak-ng, all** | %ld | **%.1f%%** | %.1f%% | %ld | %.1f× | **%.1f%%** | %.1f%% | %.1f× | |\n",
              all_espeak[0].clips, all_espeak[0].classes(), all_espeak[0].visemes(), all_espeak[0].fell_back,
              all_espeak[0].speed(), all_espeak[1].classes(), all_espeak[1].visemes(), all_espeak[1].speed());
  // Where the frames go: rows are the truth's class, columns what was found, % of the row.
  auto confusion = [](const char* title, const Score& score) {
    std::printf("\n%s: rows are the truth, columns what was found, %% of the row's 40 ms frames\n| |", title);
    for (const char* n : kClassNames) std::printf(" %s |", n);
    std::printf("\n|---|");
    for (int i = 0; i < kClassCount; ++i) std::printf("---|");
    for (int t = 0; t < kClassCount; ++t) {
      long sum = 0;
      for (int f = 0; f < kClassCount; ++f) sum += score.confusion[t][f];
      std::printf("\n| **%s** (%ld) |", kClassNames[t], sum);
      for (int f = 0; f < kClassCount; ++f)
        if (sum && 100.0 * double(score.confusion[t][f]) / double(sum) >= 0.5)
          std::printf(" %.0f |", 100.0 * double(score.confusion[t][f]) / double(sum));
        else
          std::printf(" |");
    }
    std::printf("\n");
  };
  confusion("Festival English, with a transcript", all_festival[0]);
  confusion("Festival English, without one", all_festival[1]);
  return differing == 0 ? 0 : 3;
}
