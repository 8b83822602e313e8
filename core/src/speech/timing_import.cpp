#include "mien/speech/timing_import.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>

#include "mien/base/numbers.hpp"
#include "mien/speech/phone_sets.hpp"

namespace mien {
namespace {

using nlohmann::json;

constexpr double kMaxSeconds = kMaxClipSeconds;
constexpr double kAzureTicksPerSecond = 1e7;  // audioOffset is in 100-ns ticks
constexpr double kLastAzureCueSeconds = 0.1;  // an event lasts to the next; the last this long

// A cue as a file gives it, before the clip's phonemes are made of them.
struct Cue {
  std::string symbol, viseme;
  double start = 0, end = 0;
  std::string pointer;
};

// Cues in time order, as contiguous phonemes from 0: gaps are pauses.
Result<ImportedTimings> finish(std::string format, std::vector<Cue> cues, InputIssues& issues) {
  if (issues.empty() && cues.empty()) issues.push_back({"", "the file holds no cues"});
  for (size_t i = 1; i < cues.size() && issues.empty(); ++i)
    if (cues[i].start < cues[i - 1].start - 1e-9)
      issues.push_back({cues[i].pointer, "starts at " + format_number(cues[i].start) +
                                             " s, before the cue before it (" + format_number(cues[i - 1].start) +
                                             " s): cues must be in time order"});
  if (!issues.empty()) return issues_error(issues);
  ImportedTimings out;
  out.format = std::move(format);
  double t = 0;
  for (const Cue& c : cues) {
    const double start = std::max(c.start, t), end = std::max(c.end, start);
    if (start > t + 1e-9) out.phonemes.push_back({"", t, start});
    if (end > start) {
      // A rest shape (Rhubarb's X, the sil viseme) is a pause like any other.
      const bool rest = c.viseme == "sil";
      out.phonemes.push_back({rest ? "" : c.symbol, start, end, rest ? "" : c.viseme});
    }
    t = std::max(t, end);
  }
  out.duration = t;
  return out;
}

std::optional<double> seconds_at(const JsonReader& r, const char* field) {
  if (!r.has(field)) {
    r.issue(std::string("needs '") + field + "' (seconds)");
    return std::nullopt;
  }
  return r[field].number(0, kMaxSeconds);
}

// [{start, end, <label>}] lists: visemes, phonemes, words, and Rhubarb's mouthCues.
template <class Label>
std::vector<Cue> read_spans(const JsonReader& list, const char* label, const Label& take, InputIssues& issues) {
  std::vector<Cue> cues;
  if (!list.array("[{" + std::string(label) + ", start, end}]", kMaxTimingCues)) return cues;
  for (size_t i = 0; i < list.size(); ++i) {
    const JsonReader item = list[i];
    if (!item.object("{" + std::string(label) + ", start, end}")) continue;
    const auto start = seconds_at(item, "start"), end = seconds_at(item, "end");
    if (!item.has(label)) {
      item.issue(std::string("needs '") + label + "'");
      continue;
    }
    const auto text = item[label].string(256);
    if (!start || !end || !text) continue;
    if (*end < *start) {
      item["end"].issue("is before its start (" + format_number(*start) + " s)");
      continue;
    }
    Cue cue{"", "", *start, *end, item.pointer()};
    if (take(item[label], *text, cue)) cues.push_back(std::move(cue));
  }
  (void)issues;
  return cues;
}

// ---- Rhubarb's TSV --------------------------------------------------------------------------

bool looks_like_tsv(std::string_view text) {
  const size_t tab = text.find('\t'), newline = text.find('\n');
  return tab != std::string_view::npos && (newline == std::string_view::npos || tab < newline) &&
         (std::isdigit(static_cast<unsigned char>(text.front())) || text.front() == '.');
}

std::vector<Cue> read_rhubarb_tsv(std::string_view text, const PhoneSets& sets, InputIssues& issues) {
  std::vector<Cue> cues;
  size_t line_number = 0;
  for (size_t at = 0; at < text.size();) {
    size_t end = text.find('\n', at);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(at, end - at);
    at = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) continue;
    const std::string pointer = "/line/" + std::to_string(line_number);
    const size_t tab = line.find('\t');
    double start = 0;
    const auto parsed = tab == std::string_view::npos ? std::from_chars_result{line.data(), std::errc::invalid_argument}
                                                      : std::from_chars(line.data(), line.data() + tab, start);
    if (parsed.ec != std::errc() || parsed.ptr != line.data() + tab || !std::isfinite(start) || start < 0 ||
        start > kMaxSeconds) {
      issues.push_back({pointer, "must be 'SECONDS<TAB>SHAPE', e.g. '0.25\tD'"});
      continue;
    }
    const std::string shape(line.substr(tab + 1));
    const auto viseme = sets.rhubarb_to_viseme(shape);
    if (!viseme) {
      issues.push_back({pointer, "shape '" + shape + "' is not one of Rhubarb's A, B, C, D, E, F, G, H or X"});
      continue;
    }
    if (!cues.empty()) cues.back().end = start;
    cues.push_back({shape, *viseme, start, start, pointer});
    if (cues.size() > kMaxTimingCues) {
      issues.push_back({pointer, "more than the " + std::to_string(kMaxTimingCues) + " cues a file may have"});
      break;
    }
  }
  // Rhubarb ends with the shape that holds after the sound (X): it has no length.
  return cues;
}

// ---- JSON formats ---------------------------------------------------------------------------

bool phonemes_from_word(const std::string& word, double start, double end, const WordPhonemiser& phonemise,
                        const std::string& pointer, std::vector<Cue>& cues, InputIssues& issues) {
  auto phonemes = phonemise(word);
  if (!phonemes.ok()) {
    issues.push_back({pointer, "espeak-ng could not read '" + word + "': " + phonemes.error().message});
    return false;
  }
  // espeak-ng's own timing, without the pauses around the word, stretched onto its span.
  std::vector<TimedPhoneme> sounds;
  for (const TimedPhoneme& p : *phonemes)
    if (!p.symbol.empty() && p.end > p.start) sounds.push_back(p);
  if (sounds.empty()) return true;  // punctuation, or a word with nothing to say
  const double from = sounds.front().start, to = sounds.back().end;
  const double scale = to > from ? (end - start) / (to - from) : 0;
  for (const TimedPhoneme& p : sounds)
    cues.push_back({p.symbol, "", start + (p.start - from) * scale, start + (p.end - from) * scale, pointer});
  return true;
}

std::vector<Cue> read_characters(const JsonReader& doc, const WordPhonemiser& phonemise, std::string& text,
                                 InputIssues& issues) {
  std::vector<Cue> cues;
  const char* fields[] = {"characters", "character_start_times_seconds", "character_end_times_seconds"};
  for (const char* f : fields)
    if (!doc.has(f)) doc.issue(std::string("needs '") + f + "'");
  if (!issues.empty()) return cues;
  const JsonReader chars = doc["characters"], starts = doc[fields[1]], ends = doc[fields[2]];
  if (!chars.array("[string]", 1u << 20) || !starts.array("[seconds]", 1u << 20) || !ends.array("[seconds]", 1u << 20))
    return cues;
  if (starts.size() != chars.size() || ends.size() != chars.size()) {
    doc.issue("its three arrays must be as long as each other (" + std::to_string(chars.size()) + " characters, " +
              std::to_string(starts.size()) + " starts, " + std::to_string(ends.size()) + " ends)");
    return cues;
  }
  // Characters grouped into words at spaces; punctuation stays with its word and says nothing.
  std::string word;
  double word_start = 0, word_end = 0;
  std::string pointer;
  auto flush = [&]() {
    if (!word.empty()) {
      phonemes_from_word(word, word_start, word_end, phonemise, pointer, cues, issues);
      text += (text.empty() ? "" : " ") + word;
    }
    word.clear();
  };
  for (size_t i = 0; i < chars.size(); ++i) {
    const auto c = chars[i].string(16);
    const auto s = starts[i].number(0, kMaxSeconds), e = ends[i].number(0, kMaxSeconds);
    if (!c || !s || !e) continue;
    if (*e < *s) {
      ends[i].issue("is before its start (" + format_number(*s) + " s)");
      continue;
    }
    if (c->empty() || std::isspace(static_cast<unsigned char>((*c)[0]))) {
      flush();
      continue;
    }
    if (word.empty()) word_start = *s, pointer = chars[i].pointer();
    word += *c;
    word_end = *e;
  }
  flush();
  return cues;
}

// Gentle: {"words": [{"alignedWord", "start", "end", "phones": [{"phone": "hh_B", "duration"}]}]}.
std::vector<Cue> read_gentle(const JsonReader& words, const PhoneSets& sets, InputIssues& issues) {
  std::vector<Cue> cues;
  if (!words.array("[{start, end, phones}]", kMaxTimingCues)) return cues;
  for (size_t i = 0; i < words.size(); ++i) {
    const JsonReader w = words[i];
    if (!w.object("{start, end, phones}")) continue;
    if (!w.has("phones") || !w.has("start")) continue;  // Gentle's words it could not align
    double t = w["start"].number(0, kMaxSeconds).value_or(0);
    const JsonReader phones = w["phones"];
    if (!phones.array("[{phone, duration}]", 1000)) continue;
    for (size_t k = 0; k < phones.size(); ++k) {
      const JsonReader p = phones[k];
      if (!p.object("{phone, duration}") || !p.has("phone") || !p.has("duration")) {
        p.issue("needs 'phone' and 'duration'");
        continue;
      }
      const auto name = p["phone"].string(64);
      const auto duration = p["duration"].number(0, 60);
      if (!name || !duration) continue;
      const auto ipa = sets.arpabet_to_ipa(*name);
      if (!ipa) {
        p["phone"].issue("'" + *name + "' is not an ARPAbet phone");
        continue;
      }
      cues.push_back({*ipa, "", t, t + *duration, p.pointer()});
      t += *duration;
    }
  }
  (void)issues;
  return cues;
}

}  // namespace

Result<ImportedTimings> import_timings(std::string_view content, const PhoneSets& sets, const WordPhonemiser& phonemise,
                                       InputIssues& issues) {
  if (content.size() > kMaxTimingFileBytes) {
    issues.push_back({"", "the file is " + std::to_string(content.size()) + " bytes, more than the " +
                              std::to_string(kMaxTimingFileBytes) + " allowed"});
    return issues_error(issues);
  }
  size_t first = 0;
  while (first < content.size() && std::isspace(static_cast<unsigned char>(content[first]))) ++first;
  content.remove_prefix(first);
  if (content.empty()) {
    issues.push_back({"", "the file is empty"});
    return issues_error(issues);
  }
  if (looks_like_tsv(content)) return finish("rhubarb-tsv", read_rhubarb_tsv(content, sets, issues), issues);
  if (content.front() != '{' && content.front() != '[') {
    issues.push_back({"",
                      "not a timing file Mien reads: expected Rhubarb's TSV ('0.00<TAB>X' lines) or JSON "
                      "(docs/speech.md lists the formats)"});
    return issues_error(issues);
  }
  const auto doc = parse_json(content, issues);
  if (!doc) return issues_error(issues);
  const JsonReader root(*doc, issues);

  if (doc->is_object()) {
    if (doc->contains("mouthCues")) {
      auto cues = read_spans(
          root["mouthCues"], "value",
          [&](const JsonReader& at, const std::string& shape, Cue& cue) {
            const auto viseme = sets.rhubarb_to_viseme(shape);
            if (!viseme) {
              at.issue("'" + shape + "' is not one of Rhubarb's A, B, C, D, E, F, G, H or X");
              return false;
            }
            cue.symbol = shape, cue.viseme = *viseme;
            return true;
          },
          issues);
      return finish("rhubarb-json", std::move(cues), issues);
    }
    const JsonReader characters = doc->contains("characters")  ? root
                                  : doc->contains("alignment") ? root["alignment"]
                                                               : JsonReader(json(), issues, "/none");
    if (characters.pointer() != "/none" && characters.object("{characters, character_start_times_seconds, …}")) {
      std::string text;
      auto cues = read_characters(characters, phonemise, text, issues);
      auto out = finish("characters", std::move(cues), issues);
      if (out.ok()) out.value().text = text;
      return out;
    }
    if (doc->contains("words")) return finish("phonemes", read_gentle(root["words"], sets, issues), issues);
    root.issue(
        "not a timing file Mien reads: an object needs 'mouthCues' (Rhubarb), 'characters' (ElevenLabs) or "
        "'words' (Gentle)");
    return issues_error(issues);
  }

  // A list: what its first item holds says which.
  if (doc->empty() || !(*doc)[0].is_object()) {
    root.issue(doc->empty() ? "the list holds no cues" : "must be a list of objects");
    return issues_error(issues);
  }
  const json& first_item = (*doc)[0];
  if (first_item.contains("visemeId") || first_item.contains("VisemeId")) {
    std::vector<Cue> cues;
    if (!root.array("[{visemeId, audioOffset}]", kMaxTimingCues)) return issues_error(issues);
    for (size_t i = 0; i < root.size(); ++i) {
      const JsonReader e = root[i];
      if (!e.object("{visemeId, audioOffset}")) continue;
      const char* id_field = e.has("visemeId") ? "visemeId" : "VisemeId";
      const char* offset_field = e.has("audioOffset") ? "audioOffset" : "AudioOffset";
      if (!e.has(id_field) || !e.has(offset_field)) {
        e.issue("needs 'visemeId' and 'audioOffset'");
        continue;
      }
      const auto id = e[id_field].whole_number(0, 21);
      const auto ticks = e[offset_field].number(0, kMaxSeconds * kAzureTicksPerSecond);
      if (!id || !ticks) continue;
      const double start = *ticks / kAzureTicksPerSecond;
      if (!cues.empty()) cues.back().end = start;
      cues.push_back({*sets.azure_to_ipa(int(*id)), "", start, start + kLastAzureCueSeconds, e.pointer()});
    }
    return finish("azure", std::move(cues), issues);
  }
  if (first_item.contains("viseme")) {
    static const char* const kVisemes[] = {"sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS",
                                           "nn",  "RR", "aa", "E",  "ih", "oh", "ou"};
    auto cues = read_spans(
        root, "viseme",
        [&](const JsonReader& at, const std::string& name, Cue& cue) {
          std::string bare = name.rfind("viseme_", 0) == 0 ? name.substr(7) : name;  // Ready Player Me's names
          if (bare == "I") bare = "ih";
          if (bare == "O") bare = "oh";
          if (bare == "U") bare = "ou";
          if (std::find(std::begin(kVisemes), std::end(kVisemes), bare) == std::end(kVisemes)) {
            at.issue("'" + name +
                     "' is not an Oculus viseme (sil, PP, FF, TH, DD, kk, CH, SS, nn, RR, aa, E, ih, oh, ou)");
            return false;
          }
          cue.symbol = bare, cue.viseme = bare == "sil" ? "" : bare;
          if (bare == "sil") cue.symbol = "";
          return true;
        },
        issues);
    return finish("visemes", std::move(cues), issues);
  }
  if (first_item.contains("phoneme") || first_item.contains("phone")) {
    const char* label = first_item.contains("phoneme") ? "phoneme" : "phone";
    auto cues = read_spans(
        root, label,
        [&](const JsonReader&, const std::string& name, Cue& cue) {
          // ARPAbet when it reads as ARPAbet ("HH", "AH0", "sil"), else IPA as it is.
          const auto ipa = sets.arpabet_to_ipa(name);
          cue.symbol = ipa ? *ipa : name;
          return true;
        },
        issues);
    return finish("phonemes", std::move(cues), issues);
  }
  if (first_item.contains("word")) {
    std::vector<Cue> cues;
    std::string text;
    auto spans = read_spans(
        root, "word",
        [&](const JsonReader&, const std::string& word, Cue& cue) {
          cue.symbol = word;
          return true;
        },
        issues);
    if (issues.empty())
      for (const Cue& w : spans) {
        phonemes_from_word(w.symbol, w.start, w.end, phonemise, w.pointer, cues, issues);
        text += (text.empty() ? "" : " ") + w.symbol;
      }
    auto out = finish("words", std::move(cues), issues);
    if (out.ok()) out.value().text = text;
    return out;
  }
  JsonReader(first_item, issues, "/0")
      .issue("not a cue Mien reads: expected 'visemeId' (Azure), 'viseme', 'phoneme' or 'word' with 'start' and 'end'");
  return issues_error(issues);
}

}  // namespace mien
