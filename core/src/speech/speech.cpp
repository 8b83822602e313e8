// SpeechEngine over libespeak-ng's classic API: only espeak_Initialize with
// espeakINITIALIZE_PHONEME_EVENTS delivers phoneme events (the espeak_ng_* initialisation does
// not), and espeakINITIALIZE_PHONEME_IPA names them in IPA.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <optional>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <cerrno>
#include <chrono>
#include <cstdlib>

#include <espeak-ng/speak_lib.h>
#include <nlohmann/json.hpp>

#include "base/shared_library.hpp"
#include "mien/base/json_reader.hpp"
#include "mien/base/numbers.hpp"
#include "mien/base/text.hpp"
#include "mien/speech/speech.hpp"

namespace mien {
namespace {

std::mutex engine_lock;  // espeak-ng is one global state machine

// What the synthesis callback fills in; reached through espeak's user_data.
struct Collector {
  std::vector<int16_t> samples;
  std::vector<TimedPhoneme> phonemes;
  struct Word {
    int position, length;  // in characters, from 1
    double start;
  };
  std::vector<Word> words;
  double end = 0.0;
};

// The words' text from their character positions in the UTF-8 input.
std::vector<TimedWord> words_of(const std::string& text, const std::vector<Collector::Word>& words) {
  std::vector<size_t> starts;  // byte offset of each character
  for (size_t i = 0; i < text.size(); ++i)
    if ((static_cast<unsigned char>(text[i]) & 0xC0) != 0x80) starts.push_back(i);
  starts.push_back(text.size());
  const auto byte_at = [&](int character) {
    return character < 1 ? 0 : starts[std::min(size_t(character - 1), starts.size() - 1)];
  };
  std::vector<TimedWord> out;
  for (const Collector::Word& w : words) {
    const size_t from = byte_at(w.position), to = byte_at(w.position + std::max(w.length, 0));
    if (to > from) out.push_back({text.substr(from, to - from), w.start, from});
  }
  return out;
}

// The synthesis in progress; set and cleared under engine_lock (synchronous mode calls back on
// the synthesising thread).
Collector* current = nullptr;

int on_synthesis(short* wav, int count, espeak_EVENT* events) {
  Collector* collector = current;
  if (collector == nullptr) return 0;
  for (espeak_EVENT* e = events; e->type != espeakEVENT_LIST_TERMINATED; ++e) {
    const double at = double(e->audio_position) / 1000.0;
    if (e->type == espeakEVENT_PHONEME) {
      // id.string holds up to 8 bytes and is not always NUL-terminated.
      const char* name = e->id.string;
      const std::string symbol(name, strnlen(name, sizeof(e->id.string)));
      if (!collector->phonemes.empty()) collector->phonemes.back().end = at;
      collector->phonemes.push_back({symbol, at, at});
    } else if (e->type == espeakEVENT_WORD) {
      collector->words.push_back({e->text_position, e->length, at});
    } else if (e->type == espeakEVENT_END || e->type == espeakEVENT_MSG_TERMINATED) {
      collector->end = std::max(collector->end, at);
    }
  }
  if (wav != nullptr && count > 0) collector->samples.insert(collector->samples.end(), wav, wav + count);
  return 0;  // continue
}

// ---- stress -------------------------------------------------------------------------------

// The text espeak-ng phonemises for stress: SSML's elements dropped and its five entities read.
std::string plain_text(const std::string& text, bool ssml) {
  if (!ssml) return text;
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '<') {
      const size_t close = text.find('>', i);
      if (close == std::string::npos) break;
      i = close;
      out += ' ';
      continue;
    }
    if (text[i] == '&') {
      static const std::pair<std::string_view, char> kEntities[] = {
          {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
      bool read = false;
      for (const auto& [entity, ch] : kEntities)
        if (std::string_view(text).substr(i, entity.size()) == entity) {
          out += ch;
          i += entity.size() - 1;
          read = true;
          break;
        }
      if (read) continue;
    }
    out += text[i];
  }
  return out;
}

// Each phoneme's stress, from espeak-ng's phonemisation of the same text: its IPA string marks
// stress (ˈ, ˌ) before a syllable, and names the same phonemes the events do, so the events are
// found along it in order. A phoneme not found where expected is searched for a few symbols on
// (espeak's events and its phonemisation differ at times); when too few are found, none is
// trusted and the result is empty.
std::vector<Stress> stress_of(const std::vector<TimedPhoneme>& phonemes, const std::string& ipa) {
  static constexpr std::string_view kPrimary = "ˈ", kSecondary = "ˌ";
  std::vector<Stress> out(phonemes.size(), Stress::none);
  size_t at = 0, found = 0, vowels = 0;
  for (size_t i = 0; i < phonemes.size(); ++i) {
    const std::string& symbol = phonemes[i].symbol;
    if (symbol.empty() || symbol.front() == '(') continue;  // a pause, a language switch
    const bool vowel = is_vowel_phoneme(symbol);
    vowels += vowel;
    const size_t match = ipa.find(symbol, at);
    if (match == std::string::npos || match > at + 24) continue;
    // The last stress mark between here and the vowel (marks stand before the syllable, its
    // onset consonants between them and the vowel).
    Stress stress = Stress::none;
    for (size_t j = at; j < match; ++j) {
      if (ipa.compare(j, kPrimary.size(), kPrimary) == 0) stress = Stress::primary;
      if (ipa.compare(j, kSecondary.size(), kSecondary) == 0) stress = Stress::secondary;
    }
    if (vowel) {
      out[i] = stress;
      ++found;
      at = match + symbol.size();
    } else {
      // A consonant keeps a mark before it for the vowel that follows.
      at = match + symbol.size();
      if (stress != Stress::none) {
        const std::string_view mark = stress == Stress::primary ? kPrimary : kSecondary;
        at = ipa.rfind(std::string(mark), match);
      }
    }
  }
  if (vowels == 0 || found * 10 < vowels * 8) return {};
  return out;
}

// libespeak-ng is opened on first use (base/shared_library.hpp): it brings PulseAudio's client
// libraries, which every start of `mien` paid for while it was linked.
#define MIEN_ESPEAK_FUNCTIONS(X) \
  X(espeak_Initialize)           \
  X(espeak_SetSynthCallback)     \
  X(espeak_ListVoices)           \
  X(espeak_SetVoiceByName)       \
  X(espeak_SetParameter)         \
  X(espeak_Synth)                \
  X(espeak_Synchronize)          \
  X(espeak_TextToPhonemes)
MIEN_LIBRARY_TABLE(EspeakApi, MIEN_ESPEAK_FUNCTIONS);

const Result<const EspeakApi*>& espeak_library() {
  return base::load_library<EspeakApi>("libespeak-ng.so.1", "speech");
}
// (Only after initialisation_error() found none: the library is loaded.)
const EspeakApi& espeak() {
  return **espeak_library();
}

// Initialises once; later calls return the first outcome.
const std::optional<std::string>& initialisation_error() {
  static const std::optional<std::string> error = []() -> std::optional<std::string> {
    if (!espeak_library().ok()) return espeak_library().error().message;
    const int rate = espeak().espeak_Initialize(
        AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr,
        espeakINITIALIZE_PHONEME_EVENTS | espeakINITIALIZE_PHONEME_IPA | espeakINITIALIZE_DONT_EXIT);
    if (rate <= 0) return "espeak-ng could not start (is espeak-ng-data installed?)";
    if (rate != kSpeechSampleRate) return "espeak-ng speaks at " + std::to_string(rate) + " Hz, not 22050";
    espeak().espeak_SetSynthCallback(on_synthesis);
    return std::nullopt;
  }();
  return error;
}

std::vector<Voice> list_voices_locked() {
  std::vector<Voice> voices;
  const espeak_VOICE** list = espeak().espeak_ListVoices(nullptr);
  for (size_t i = 0; list != nullptr && list[i] != nullptr; ++i) {
    const espeak_VOICE* v = list[i];
    Voice voice;
    voice.name = v->name ? v->name : "";
    voice.identifier = v->identifier ? v->identifier : "";
    // languages: a priority byte, then a NUL-terminated name, repeated; the first is the main one.
    if (v->languages && v->languages[0] != 0) voice.language = v->languages + 1;
    voice.gender = v->gender == 1 ? "male" : v->gender == 2 ? "female" : "unknown";
    voices.push_back(std::move(voice));
  }
  std::sort(voices.begin(), voices.end(), [](const Voice& a, const Voice& b) { return a.language < b.language; });
  return voices;
}

// The voice espeak should load for `wanted`: a language ("en-us"), a name or an identifier.
std::optional<std::string> resolve_voice_locked(const std::string& wanted) {
  const std::string w = ascii_lowercase(wanted);
  const std::vector<Voice> voices = list_voices_locked();
  for (const Voice& v : voices)
    if (ascii_lowercase(v.language) == w || ascii_lowercase(v.name) == w || ascii_lowercase(v.identifier) == w)
      return v.identifier;
  // A bare language ("fr") takes its first regional voice ("fr-fr"), as espeak-ng itself does.
  for (const Voice& v : voices)
    if (ascii_lowercase(v.language).rfind(w + "-", 0) == 0) return v.identifier;
  return std::nullopt;
}

}  // namespace

bool is_vowel_phoneme(std::string_view symbol) {
  static constexpr std::string_view kVowels[] = {"a", "e", "i", "o", "u", "y", "æ", "ɐ", "ɑ", "ɒ",
                                                 "ə", "ɚ", "ɛ", "ɜ", "ɝ", "ɞ", "ɘ", "ɤ", "ɨ", "ɪ",
                                                 "ɵ", "ø", "œ", "ɶ", "ɔ", "ʉ", "ʊ", "ʌ", "ɯ", "ʏ"};
  for (std::string_view v : kVowels)
    if (symbol.substr(0, v.size()) == v) return true;
  return false;
}

SpeechEngine& SpeechEngine::instance() {
  static SpeechEngine engine;
  return engine;
}

SpeechEngine::SpeechEngine() {
  if (const char* worker = std::getenv("MIEN_SPEECH_WORKER"); worker && *worker) worker_ = worker;
}

void SpeechEngine::use_worker(const std::string& executable) {
  std::lock_guard lock(engine_lock);
  worker_ = executable;
}

int SpeechEngine::worker_pid() {
  std::lock_guard lock(engine_lock);
  return worker_pid_;
}

Status SpeechEngine::available() {
  std::lock_guard lock(engine_lock);
  if (const auto& error = initialisation_error()) return Error{*error};
  return Status::success();
}

std::vector<Voice> SpeechEngine::voices() {
  std::lock_guard lock(engine_lock);
  if (initialisation_error()) return {};
  return list_voices_locked();
}

InputIssues speech_input_issues(const SpeechInput& input) {
  InputIssues issues;
  if (input.text.find_first_not_of(" \t\r\n") == std::string::npos)
    issues.push_back({"/text", "must not be empty"});
  else if (input.text.size() > kMaxSpeechTextBytes)
    issues.push_back({"/text", "is " + std::to_string(input.text.size()) + " bytes; at most " +
                                   std::to_string(kMaxSpeechTextBytes) + " are allowed"});
  if (!(input.rate >= kMinSpeechRate && input.rate <= kMaxSpeechRate))
    issues.push_back({"/rate", "value " + format_number(input.rate) + " is outside its range " +
                                   format_number(kMinSpeechRate) + ".." + format_number(kMaxSpeechRate) +
                                   " (words per minute)"});
  if (!(input.pitch >= kMinSpeechPitch && input.pitch <= kMaxSpeechPitch))
    issues.push_back({"/pitch", "value " + format_number(input.pitch) + " is outside its range " +
                                    format_number(kMinSpeechPitch) + ".." + format_number(kMaxSpeechPitch)});
  if (input.voice.empty() || input.voice.size() > kMaxVoiceNameLength) {
    issues.push_back({"/voice", "must be 1.." + std::to_string(kMaxVoiceNameLength) + " characters"});
  } else {
    std::lock_guard lock(engine_lock);
    if (!initialisation_error() && !resolve_voice_locked(input.voice))
      issues.push_back(
          {"/voice", "unknown voice '" + input.voice + "' (GET /api/v1/voices or `mien voices` lists them)"});
  }
  return issues;
}

namespace {

// The marks' ranges timed by the words: a range starts as the first word at or after its
// beginning starts, and ends as the first word at or after its end starts (the end of the
// speech when no word follows).
std::vector<TimedExpression> time_marks(const MarkedText& marked, const std::vector<TimedWord>& words,
                                        double duration) {
  auto time_at = [&](size_t byte) {
    for (const TimedWord& w : words)
      if (w.position >= byte) return w.start;
    return duration;
  };
  std::vector<TimedExpression> out;
  for (const ExpressionMark& m : marked.marks) {
    const double start = m.begin == 0 ? 0.0 : time_at(m.begin), end = time_at(m.end);
    if (end > start) out.push_back({m.name, m.intensity, start, end, m.form, m.at, m.mark});
  }
  return out;
}

}  // namespace

Result<Synthesis> SpeechEngine::synthesize(const SpeechInput& input) {
  if (const InputIssues issues = speech_input_issues(input); !issues.empty()) return issues_error(issues);
  // The marks come out of the text here, before the worker: it speaks what they leave.
  MarkedText marked;
  if (input.marks) {
    marked = read_text_marks(input.text, input.ssml, TextMarkTable::shared());
  } else {
    marked.spoken = input.text;
    marked.ssml = input.ssml;
    marked.original_size = input.text.size();
  }
  SpeechInput spoken = input;
  spoken.text = marked.spoken;
  spoken.ssml = marked.ssml;
  Result<Synthesis> made = [&]() -> Result<Synthesis> {
    std::lock_guard lock(engine_lock);
    if (const auto& error = initialisation_error()) return Error{*error};
    return worker_.empty() ? synthesize_here(spoken) : synthesize_in_worker(spoken);
  }();
  if (!made.ok() || !marked.changed()) return made;
  Synthesis synthesis = std::move(made).value();
  // The words back in the caller's text. espeak-ng's positions after an SSML element that
  // follows a sentence's end are a character late (and its length one short), so each word is
  // the run of word characters around where espeak-ng says it is.
  const std::string& text = input.text;
  auto word_char = [&](size_t i) {
    const auto c = static_cast<unsigned char>(text[i]);
    return c >= 0x80 || std::isalnum(c) || c == '\'' || c == '-';
  };
  for (TimedWord& w : synthesis.words) {
    size_t from = std::min(marked.original_of(w.position), text.size());
    while (from < text.size() && !word_char(from) && text[from] != '<') ++from;
    while (from > 0 && word_char(from - 1)) --from;
    size_t to = from;
    while (to < text.size() && word_char(to)) ++to;
    if (to > from) w.text = text.substr(from, to - from);
    w.position = from;
  }
  synthesis.expressions = time_marks(marked, synthesis.words, synthesis.duration);
  synthesis.named_marks = marked.named;
  synthesis.unknown_marks = marked.unknown;
  return synthesis;
}

std::vector<ClipExpression> expression_clip_marks(const Synthesis& synthesis, const ExpressionFinder& find,
                                                  std::vector<UnknownMark>& unknown) {
  std::map<std::string, std::optional<std::vector<std::pair<std::string, double>>>, std::less<>> found;
  auto look_up = [&](const std::string& name) -> const auto& {
    auto it = found.find(name);
    if (it == found.end()) it = found.emplace(name, find(name)).first;
    return it->second;
  };
  for (const NamedMark& m : synthesis.named_marks)
    if (m.name != "neutral" && !look_up(m.name))
      unknown.push_back({m.mark, m.at, "no expression '" + m.name + "' (the presets and the session's own)"});
  std::vector<ClipExpression> out;
  for (const TimedExpression& e : synthesis.expressions)
    if (const auto& parameters = look_up(e.name); parameters && out.size() < kMaxClipExpressions)
      out.push_back({e.name, e.intensity, e.start, e.end, *parameters});
  std::sort(unknown.begin(), unknown.end(), [](const UnknownMark& a, const UnknownMark& b) { return a.at < b.at; });
  return out;
}

// ---- the worker process ---------------------------------------------------------------------
// Requests are one JSON line {text, voice, rate, pitch, ssml}; answers one JSON line
// {ok, error?, duration, phonemes: [[symbol, start, end]…], words: [[text, start]…], samples: N}
// and then N 16-bit
// samples, raw.

namespace {

constexpr int kWorkerTimeoutMs = 60000;  // an utterance of 5 000 bytes takes well under a second

bool write_all(int fd, const void* data, size_t size) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= size_t(n);
  }
  return true;
}

// Reads exactly `size` bytes, waiting at most until `deadline`.
bool read_all(int fd, void* data, size_t size, std::chrono::steady_clock::time_point deadline) {
  char* p = static_cast<char*>(data);
  while (size > 0) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd poll_fd{fd, POLLIN, 0};
    const int ready = ::poll(&poll_fd, 1, int(left.count()));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) return false;
    const ssize_t n = ::read(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= size_t(n);
  }
  return true;
}

bool read_line(int fd, std::string& line, std::chrono::steady_clock::time_point deadline) {
  line.clear();
  char ch;
  while (read_all(fd, &ch, 1, deadline)) {
    if (ch == '\n') return true;
    line += ch;
    if (line.size() > (64u << 20)) return false;
  }
  return false;
}

}  // namespace

int SpeechEngine::serve_worker(int in, int out) {
  ::signal(SIGPIPE, SIG_IGN);
  std::string line;
  const auto forever = std::chrono::steady_clock::time_point::max();
  while (read_line(in, line, forever)) {
    nlohmann::json answer;
    std::vector<int16_t> samples;
    try {
      const nlohmann::json request = nlohmann::json::parse(line);
      SpeechInput input{request.at("text").get<std::string>(), request.at("voice").get<std::string>(),
                        request.at("rate").get<double>(), request.at("pitch").get<double>(),
                        request.at("ssml").get<bool>()};
      std::lock_guard lock(engine_lock);
      auto made = initialisation_error() ? Result<Synthesis>(Error{*initialisation_error()})
                                         : instance().synthesize_here(input);
      if (made.ok()) {
        nlohmann::json phonemes = nlohmann::json::array();
        for (size_t i = 0; i < made->phonemes.size(); ++i) {
          const TimedPhoneme& p = made->phonemes[i];
          phonemes.push_back({p.symbol, p.start, p.end, i < made->stress.size() ? int(made->stress[i]) : -1});
        }
        nlohmann::json words = nlohmann::json::array();
        for (const TimedWord& w : made->words) words.push_back({w.text, w.start, w.position});
        answer = {{"ok", true},
                  {"duration", made->duration},
                  {"phonemes", phonemes},
                  {"words", words},
                  {"samples", made->samples.size()}};
        samples = std::move(made->samples);
      } else {
        nlohmann::json issues = nlohmann::json::array();
        for (const InputIssue& i : made.error().issues) issues.push_back({i.pointer, i.message});
        answer = {{"ok", false}, {"error", made.error().message}, {"code", int(made.error().code)}, {"issues", issues}};
      }
    } catch (const std::exception& e) {
      answer = {{"ok", false}, {"error", std::string("bad request: ") + e.what()}, {"code", 0}};
    }
    const std::string text = answer.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
    if (!write_all(out, text.data(), text.size()) || !write_all(out, samples.data(), samples.size() * sizeof(int16_t)))
      return 1;
  }
  return 0;
}

Result<Synthesis> SpeechEngine::synthesize_in_worker(const SpeechInput& input, bool retried) {
  auto stop_worker = [&] {
    if (to_worker_ >= 0) ::close(to_worker_);
    if (from_worker_ >= 0) ::close(from_worker_);
    to_worker_ = from_worker_ = -1;
    int status = 0;
    if (worker_pid_ > 0) {
      ::kill(worker_pid_, SIGKILL);
      ::waitpid(worker_pid_, &status, 0);
    }
    worker_pid_ = -1;
    return status;
  };
  // A worker that died since the last request (killed, out of memory) is replaced first, so the
  // text it never saw is not blamed for its death.
  if (worker_pid_ > 0) {
    int status = 0;
    if (::waitpid(worker_pid_, &status, WNOHANG) == worker_pid_) {
      worker_pid_ = -1;
      stop_worker();
    }
  }
  if (worker_pid_ <= 0) {
    int down[2], up[2];
    if (::pipe2(down, O_CLOEXEC) != 0) return Error{"speech worker: cannot make a pipe"};
    if (::pipe2(up, O_CLOEXEC) != 0) {
      ::close(down[0]), ::close(down[1]);
      return Error{"speech worker: cannot make a pipe"};
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, down[0], 0);
    posix_spawn_file_actions_adddup2(&actions, up[1], 1);
    // Nothing else of ours (the listening socket, the database) goes to the worker.
    posix_spawn_file_actions_addclosefrom_np(&actions, 3);
    std::string program = worker_, command = "speech-worker";
    char* argv[] = {program.data(), command.data(), nullptr};
    pid_t pid = -1;
    const int spawned = ::posix_spawn(&pid, program.c_str(), &actions, nullptr, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(down[0]);
    ::close(up[1]);
    if (spawned != 0) {
      ::close(down[1]), ::close(up[0]);
      return Error{"speech worker: cannot start " + worker_ + ": " + std::strerror(spawned)};
    }
    worker_pid_ = pid;
    to_worker_ = down[1];
    from_worker_ = up[0];
  }
  const std::string request = nlohmann::json{{"text", input.text},
                                             {"voice", input.voice},
                                             {"rate", input.rate},
                                             {"pitch", input.pitch},
                                             {"ssml", input.ssml}}
                                  .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) +
                              "\n";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(kWorkerTimeoutMs);
  std::string line;
  if (!write_all(to_worker_, request.data(), request.size())) {
    // The worker was gone before this text reached it: a new one gets it.
    stop_worker();
    if (retried) return Error{"the speech worker cannot be started"};
    return synthesize_in_worker(input, true);
  }
  if (!read_line(from_worker_, line, deadline)) {
    const bool timed_out = std::chrono::steady_clock::now() >= deadline;
    const int status = stop_worker();
    // The worker may have died before it read this text (killed between requests, or dying as
    // the request was written): a fresh one tries once more, so only a text that fails twice
    // is blamed.
    if (!retried && !timed_out) return synthesize_in_worker(input, true);
    if (WIFSIGNALED(status) && WTERMSIG(status) != SIGKILL)
      return issues_error({{"/text", "espeak-ng crashed on this text (signal " + std::to_string(WTERMSIG(status)) +
                                         "); it cannot be spoken"}});
    if (timed_out) return Error{"the speech worker took more than a minute on this text; it was stopped"};
    return Error{"the speech worker stopped answering twice; it was restarted"};
  }
  try {
    const nlohmann::json answer = nlohmann::json::parse(line);
    if (!answer.at("ok").get<bool>()) {
      Error error{answer.at("error").get<std::string>(), ErrorCode(answer.value("code", 0))};
      for (const auto& i : answer.value("issues", nlohmann::json::array()))
        error.issues.push_back({i.at(0).get<std::string>(), i.at(1).get<std::string>()});
      return error;
    }
    Synthesis synthesis;
    synthesis.duration = answer.at("duration").get<double>();
    for (const auto& p : answer.at("phonemes")) {
      synthesis.phonemes.push_back({p.at(0).get<std::string>(), p.at(1).get<double>(), p.at(2).get<double>()});
      if (const int stress = p.size() > 3 ? p.at(3).get<int>() : -1; stress >= 0)
        synthesis.stress.push_back(Stress(std::min(stress, 2)));
    }
    if (synthesis.stress.size() != synthesis.phonemes.size()) synthesis.stress.clear();
    for (const auto& w : answer.value("words", nlohmann::json::array()))
      synthesis.words.push_back({w.at(0).get<std::string>(), w.at(1).get<double>(), w.at(2).get<size_t>()});
    synthesis.samples.resize(answer.at("samples").get<size_t>());
    if (!read_all(from_worker_, synthesis.samples.data(), synthesis.samples.size() * sizeof(int16_t), deadline)) {
      stop_worker();
      return Error{"the speech worker stopped answering; it was restarted"};
    }
    return synthesis;
  } catch (const std::exception& e) {
    stop_worker();
    return Error{std::string("the speech worker answered nonsense: ") + e.what()};
  }
}

Result<Synthesis> SpeechEngine::synthesize_here(const SpeechInput& input) {
  const auto identifier = resolve_voice_locked(input.voice);
  if (!identifier) return issues_error({{"/voice", "unknown voice '" + input.voice + "'"}});
  if (espeak().espeak_SetVoiceByName(identifier->c_str()) != EE_OK)
    return Error{"espeak-ng could not load voice '" + input.voice + "'"};
  espeak().espeak_SetParameter(espeakRATE, int(std::lround(input.rate)), 0);
  espeak().espeak_SetParameter(espeakPITCH, int(std::lround(input.pitch)), 0);
  Collector collector;
  current = &collector;
  unsigned flags = espeakCHARS_UTF8 | (input.ssml ? espeakSSML : 0u);
  const espeak_ERROR result =
      espeak().espeak_Synth(input.text.c_str(), input.text.size() + 1, 0, POS_CHARACTER, 0, flags, nullptr, &collector);
  espeak().espeak_Synchronize();
  current = nullptr;
  if (result != EE_OK) return Error{"espeak-ng failed to synthesise the text (error " + std::to_string(result) + ")"};
  Synthesis synthesis;
  synthesis.duration = std::max(collector.end, double(collector.samples.size()) / kSpeechSampleRate);
  if (!collector.phonemes.empty())
    collector.phonemes.back().end = std::max(collector.phonemes.back().end, synthesis.duration);
  synthesis.phonemes = std::move(collector.phonemes);
  synthesis.words = words_of(input.text, collector.words);
  synthesis.samples = std::move(collector.samples);
  // The stress marks: espeak_TextToPhonemes phonemises a clause per call (IPA, mode 0x02).
  const std::string plain = plain_text(input.text, input.ssml);
  std::string ipa;
  const void* next = plain.c_str();
  for (int clauses = 0; next != nullptr && clauses < 10000; ++clauses) {
    const char* clause = espeak().espeak_TextToPhonemes(&next, espeakCHARS_UTF8, 0x02);
    if (clause != nullptr) ipa.append(clause).push_back(' ');
  }
  synthesis.stress = stress_of(synthesis.phonemes, ipa);
  return synthesis;
}

std::vector<int16_t> fit_audio_to_clip(const Synthesis& synthesis, const std::vector<TimedPhoneme>& phonemes,
                                       double duration) {
  // Matching time points (seconds): source → target.
  std::vector<std::pair<double, double>> anchors = {{0.0, 0.0}};
  bool same = synthesis.phonemes.size() == phonemes.size();
  for (size_t i = 0; same && i < phonemes.size(); ++i) same = synthesis.phonemes[i].symbol == phonemes[i].symbol;
  if (same)
    for (size_t i = 0; i < phonemes.size(); ++i)
      if (phonemes[i].start > anchors.back().second && synthesis.phonemes[i].start > anchors.back().first)
        anchors.emplace_back(synthesis.phonemes[i].start, phonemes[i].start);
  const double source_end = double(synthesis.samples.size()) / kSpeechSampleRate;
  if (duration > anchors.back().second && source_end > anchors.back().first) anchors.emplace_back(source_end, duration);
  const size_t count = size_t(std::llround(duration * kSpeechSampleRate));
  std::vector<int16_t> out(count, 0);
  if (synthesis.samples.empty()) return out;
  size_t segment = 0;
  for (size_t n = 0; n < count; ++n) {
    const double t = double(n) / kSpeechSampleRate;
    while (segment + 2 < anchors.size() && t >= anchors[segment + 1].second) ++segment;
    const auto [s0, t0] = anchors[segment];
    const auto [s1, t1] = segment + 1 < anchors.size() ? anchors[segment + 1] : std::make_pair(s0 + 1.0, t0 + 1.0);
    const double source = (s0 + (t - t0) * (s1 - s0) / (t1 - t0)) * kSpeechSampleRate;
    const double i = std::floor(source);
    const double f = source - i;
    const auto at = [&](double k) {
      return k >= 0 && k < double(synthesis.samples.size()) ? double(synthesis.samples[size_t(k)]) : 0.0;
    };
    out[n] = int16_t(std::clamp(std::lround(at(i) * (1 - f) + at(i + 1) * f), -32768L, 32767L));
  }
  return out;
}

}  // namespace mien
