#include "mien/speech/text_marks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <optional>

#include <nlohmann/json.hpp>

#include "mien/base/file_io.hpp"
#include "mien/base/json_reader.hpp"
#include "mien/base/numbers.hpp"

namespace mien {
namespace {

// ---- UTF-8 and emoji -----------------------------------------------------------------------

// The code point at text[i] and its length; a broken sequence is one byte of U+FFFD.
std::pair<char32_t, size_t> code_point_at(std::string_view text, size_t i) {
  const auto c = static_cast<unsigned char>(text[i]);
  const size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
  if (n == 0 || i + n > text.size()) return {0xFFFD, 1};
  if (n == 1) return {c, 1};
  char32_t cp = c & (0x7F >> n);
  for (size_t k = 1; k < n; ++k) {
    const auto b = static_cast<unsigned char>(text[i + k]);
    if ((b & 0xC0) != 0x80) return {0xFFFD, 1};
    cp = (cp << 6) | (b & 0x3F);
  }
  return {cp, n};
}

// Pictographs as Unicode's emoji data lists them (Extended_Pictographic, the blocks that hold
// them), and the two punctuation emoji; not the digits, # and * that are emoji only with U+20E3.
bool is_pictograph(char32_t c) {
  return (c >= 0x1F000 && c <= 0x1FAFF) || (c >= 0x2600 && c <= 0x27BF) || (c >= 0x2B00 && c <= 0x2BFF) ||
         (c >= 0x2190 && c <= 0x21FF && c != 0x2190 && c != 0x2192) || c == 0x203C || c == 0x2049 || c == 0x00A9 ||
         c == 0x00AE || c == 0x2122 || c == 0x231A || c == 0x231B || c == 0x2328 || c == 0x23CF ||
         (c >= 0x23E9 && c <= 0x23FA) || c == 0x24C2 || (c >= 0x25AA && c <= 0x25FE) || c == 0x3030 || c == 0x303D ||
         c == 0x3297 || c == 0x3299;
}
bool is_emoji_modifier(char32_t c) {
  return c == 0xFE0F || c == 0xFE0E || (c >= 0x1F3FB && c <= 0x1F3FF) || c == 0x20E3 || (c >= 0xE0020 && c <= 0xE007F);
}

// The bytes of the emoji sequence starting at text[i] (pictograph, its modifiers, and further
// pictographs joined by U+200D), or 0.
size_t emoji_length(std::string_view text, size_t i) {
  auto [c, n] = code_point_at(text, i);
  if (!is_pictograph(c)) return 0;
  size_t end = i + n;
  while (end < text.size()) {
    const auto [next, m] = code_point_at(text, end);
    if (is_emoji_modifier(next)) {
      end += m;
    } else if (next == 0x200D && end + m < text.size() && is_pictograph(code_point_at(text, end + m).first)) {
      end += m + code_point_at(text, end + m).second;
    } else {
      break;
    }
  }
  return end - i;
}

std::string without_modifiers(std::string_view sequence) {
  std::string out;
  for (size_t i = 0; i < sequence.size();) {
    const auto [c, n] = code_point_at(sequence, i);
    if (!is_emoji_modifier(c)) out.append(sequence.substr(i, n));
    i += n;
  }
  return out;
}

bool name_char(char c, bool first) {
  const bool letter = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
  return first ? letter : letter || (c >= '0' && c <= '9') || c == '_' || c == '-';
}

// ---- what the scan finds ----------------------------------------------------------------------

struct Found {
  std::string name;
  double intensity = 1.0;
  MarkForm form = MarkForm::bracket;
  size_t at = 0, bytes = 0;   // the mark's own bytes, taken out of the spoken text
  size_t begin = 0, end = 0;  // what it colours (for a point mark: from its end; set later)
  bool point = false;         // a [mark] or an empty element: reaches to the next point mark
};

std::optional<double> intensity_of(std::string_view text) {
  if (text.empty() || text.size() > 16) return std::nullopt;
  const std::string copy(text);
  char* end = nullptr;
  const double v = std::strtod(copy.c_str(), &end);
  if (end != copy.c_str() + copy.size() || !std::isfinite(v) || v < 0.0 || v > kMaxMarkIntensity) return std::nullopt;
  return v;
}

// The value of attribute `name` in a start tag's text, or nullopt.
std::optional<std::string> attribute(std::string_view tag, std::string_view name) {
  for (size_t at = tag.find(name); at != std::string_view::npos; at = tag.find(name, at + 1)) {
    if (at > 0 && !std::isspace(static_cast<unsigned char>(tag[at - 1]))) continue;
    size_t i = at + name.size();
    while (i < tag.size() && tag[i] == ' ') ++i;
    if (i >= tag.size() || tag[i] != '=') continue;
    ++i;
    while (i < tag.size() && tag[i] == ' ') ++i;
    if (i >= tag.size() || (tag[i] != '"' && tag[i] != '\'')) return std::nullopt;
    const size_t close = tag.find(tag[i], i + 1);
    if (close == std::string_view::npos) return std::nullopt;
    return std::string(tag.substr(i + 1, close - i - 1));
  }
  return std::nullopt;
}

// Where each sentence starts: after . ! ? … (and their full-width forms) and the space after
// them, and after a line break.
std::vector<size_t> sentence_starts(std::string_view text, bool ssml) {
  std::vector<size_t> starts = {0};
  for (size_t i = 0; i < text.size(); ++i) {
    if (ssml && text[i] == '<') {
      const size_t close = text.find('>', i);
      if (close == std::string_view::npos) break;
      i = close;
      continue;
    }
    const std::string_view rest = text.substr(i);
    size_t stop = 0;
    if (text[i] == '.' || text[i] == '!' || text[i] == '?' || text[i] == '\n')
      stop = 1;
    else if (rest.starts_with("…") || rest.starts_with("。") || rest.starts_with("！") || rest.starts_with("？"))
      stop = 3;
    if (stop == 0) continue;
    size_t next = i + stop;
    while (next < text.size() && (text[next] == '.' || text[next] == '!' || text[next] == '?')) ++next;
    if (next < text.size() && !std::isspace(static_cast<unsigned char>(text[next])) && text[i] != '\n') continue;
    while (next < text.size() && std::isspace(static_cast<unsigned char>(text[next]))) ++next;
    if (next > starts.back() && next < text.size()) starts.push_back(next);
    i = next - 1;
  }
  return starts;
}

bool only_space(std::string_view text) {
  return std::all_of(text.begin(), text.end(), [](char c) { return std::isspace(static_cast<unsigned char>(c)); });
}

std::string percent(double factor, double intensity) {
  const long p = std::lround((factor - 1.0) * intensity * 100.0);
  return (p >= 0 ? "+" : "") + std::to_string(p) + "%";
}

// The SSML prosody element for `voice` at `intensity`, or "" when it changes nothing.
std::string prosody_tag(const MarkVoice& voice, double intensity) {
  std::string tag;
  auto add = [&](const char* name, double factor) {
    if (std::lround((factor - 1.0) * intensity * 100.0) != 0)
      tag += std::string(" ") + name + "=\"" + percent(factor, intensity) + "\"";
  };
  add("pitch", voice.pitch);
  add("range", voice.range);
  add("rate", voice.rate);
  return tag.empty() ? tag : "<prosody" + tag + ">";
}

}  // namespace

// ---- the table ---------------------------------------------------------------------------------

Result<TextMarkTable> TextMarkTable::load(const std::filesystem::path& file) {
  auto doc = read_json_file(file);
  if (!doc.ok()) return doc.error();
  TextMarkTable table;
  try {
    for (const auto& [name, v] : doc->at("voices").items())
      table.voices_[name] = {v.at("pitch").get<double>(), v.at("range").get<double>(), v.at("rate").get<double>()};
    // Kept by the sequence without its variation selectors and skin tones: what a lookup matches.
    for (const auto& [sequence, v] : doc->at("emoji").items())
      table.emoji_[without_modifiers(sequence)] = {v.at("expression").get<std::string>(),
                                                   v.at("intensity").get<double>()};
  } catch (const nlohmann::json::exception& e) {
    return Error{file.string() + ": " + e.what()};
  }
  return table;
}

const TextMarkTable& TextMarkTable::shared() {
  static const TextMarkTable table = [] {
    auto loaded = load(default_data_dir() / "text-marks.json");
    return loaded.ok() ? std::move(loaded).value() : TextMarkTable{};
  }();
  return table;
}

const MarkVoice* TextMarkTable::voice(std::string_view expression) const {
  const auto found = voices_.find(expression);
  return found == voices_.end() ? nullptr : &found->second;
}

const EmojiExpression* TextMarkTable::emoji(std::string_view sequence) const {
  const auto found = emoji_.find(without_modifiers(sequence));
  return found == emoji_.end() ? nullptr : &found->second;
}

std::string_view mark_form_name(MarkForm form) {
  switch (form) {
    case MarkForm::element:
      return "element";
    case MarkForm::bracket:
      return "bracket";
    case MarkForm::emoji:
      return "emoji";
  }
  return "bracket";
}

size_t MarkedText::original_of(size_t spoken_byte) const {
  if (pieces.empty()) return std::min(spoken_byte, original_size);  // (markup alone maps to the end)
  // The last piece starting at or before the byte.
  auto it = std::upper_bound(pieces.begin(), pieces.end(), spoken_byte,
                             [](size_t b, const Piece& p) { return b < p.spoken; });
  if (it == pieces.begin()) return pieces.front().original;
  const Piece& p = *(it - 1);
  if (spoken_byte < p.spoken + p.bytes)  // an escaped character maps to itself
    return p.original + std::min(spoken_byte - p.spoken, p.bytes == p.original_bytes ? p.bytes : 0);
  return it == pieces.end() ? p.original + p.original_bytes : it->original;
}

// ---- reading a text ------------------------------------------------------------------------

MarkedText read_text_marks(std::string_view text, bool ssml, const TextMarkTable& table) {
  MarkedText out;
  out.original_size = text.size();
  std::vector<Found> found;
  std::vector<std::pair<size_t, size_t>> dropped;  // byte ranges taken out: marks
  struct Open {
    size_t found;  // index into `found`, or npos for an unknown element
  };
  std::vector<Open> open;  // <mien:…> elements not yet closed
  for (size_t i = 0; i < text.size();) {
    const char c = text[i];
    if (ssml && c == '<') {
      const size_t close = text.find('>', i);
      if (close == std::string_view::npos) {  // a stray '<': text, and the marks after it are still marks
        ++i;
        continue;
      }
      const std::string_view tag = text.substr(i, close + 1 - i);
      const bool closing = tag.starts_with("</mien:");
      if (tag.starts_with("<mien:") || closing) {
        dropped.emplace_back(i, close + 1);
        const size_t name_at = closing ? 7 : 6;
        size_t name_end = name_at;
        while (name_end < tag.size() && name_char(tag[name_end], name_end == name_at)) ++name_end;
        const std::string_view element = tag.substr(name_at, name_end - name_at);
        const bool empty = tag.ends_with("/>");
        if (closing) {
          if (open.empty()) {
            out.unknown.push_back({std::string(tag), i, "closes no <mien:…> element"});
          } else {
            if (open.back().found != std::string::npos) found[open.back().found].end = i;
            open.pop_back();
          }
        } else if (element != "expression") {
          out.unknown.push_back({std::string(tag), i, "Mien's SSML has one element, <mien:expression>"});
          if (!empty) open.push_back({std::string::npos});
        } else {
          const auto name = attribute(tag, "name");
          const auto intensity_text = attribute(tag, "intensity");
          const auto intensity = intensity_text ? intensity_of(*intensity_text) : std::optional<double>(1.0);
          size_t index = std::string::npos;
          if (!name || name->empty() || name->size() > kMaxMarkNameLength) {
            out.unknown.push_back({std::string(tag), i, "needs name=\"an expression\""});
          } else if (!intensity) {
            out.unknown.push_back({std::string(tag), i, "intensity must be a number from 0 to 1"});
          } else {
            Found f{*name, *intensity, MarkForm::element, i, close + 1 - i, close + 1, text.size(), empty};
            index = found.size();
            found.push_back(std::move(f));
          }
          if (!empty) open.push_back({index});
        }
      }
      i = close + 1;
      continue;
    }
    if (c == '[') {
      // [name] or [name intensity] (or [name:intensity]); anything else is text.
      size_t j = i + 1;
      while (j < text.size() && j - i <= kMaxMarkNameLength && name_char(text[j], j == i + 1)) ++j;
      const size_t close = text.substr(0, std::min(text.size(), i + kMaxMarkNameLength + 21)).find(']', j);
      if (j > i + 1 && close != std::string_view::npos) {
        const std::string_view name = text.substr(i + 1, j - i - 1);
        std::string_view rest = text.substr(j, close - j);
        const bool plain = rest.empty();
        // ("[see above]" is text: an intensity is a number.)
        const bool has_intensity = rest.size() > 1 && (rest.front() == ' ' || rest.front() == ':') &&
                                   (std::isdigit(static_cast<unsigned char>(rest[1])) || rest[1] == '.');
        if (plain || has_intensity) {
          const std::string mark(text.substr(i, close + 1 - i));
          dropped.emplace_back(i, close + 1);
          if (has_intensity) rest.remove_prefix(1);
          const auto intensity = plain ? std::optional<double>(1.0) : intensity_of(rest);
          if (!intensity)
            out.unknown.push_back({mark, i, "intensity must be a number from 0 to 1"});
          else
            found.push_back(
                {std::string(name), *intensity, MarkForm::bracket, i, close + 1 - i, close + 1, text.size(), true});
          i = close + 1;
          continue;
        }
      }
    }
    // An emoji: any pictograph from U+1F000 on; an older symbol (☺ ♥ ✓ © ™ →) only in emoji
    // presentation (with U+FE0F) or when the table knows it, so prose keeps its symbols.
    size_t n = emoji_length(text, i);
    if (n > 0 && code_point_at(text, i).first < 0x1F000 &&
        text.substr(i, n).find("\xEF\xB8\x8F") == std::string_view::npos && table.emoji(text.substr(i, n)) == nullptr)
      n = 0;
    if (n > 0) {
      const std::string sequence(text.substr(i, n));
      dropped.emplace_back(i, i + n);
      if (const EmojiExpression* e = table.emoji(sequence))
        found.push_back({e->expression, e->intensity, MarkForm::emoji, i, n, 0, 0, false});
      else
        out.unknown.push_back({sequence, i, "no expression for this emoji (core/data/text-marks.json)"});
      i += n;
      continue;
    }
    ++i;
  }
  for (const Open& o : open)
    if (o.found != std::string::npos) found[o.found].end = text.size();  // unclosed: to the end

  for (const Found& f : found) {
    out.named.push_back({f.name, std::string(text.substr(f.at, f.bytes)), f.at});
    if (f.point) out.trailing_point = out.named.back();
  }

  // What each mark colours. A point mark reaches to the next one; an emoji, its sentence (the
  // one it ends when it stands just after a sentence's end, which is how emoji are written).
  const std::vector<size_t> starts = sentence_starts(text, ssml);
  std::optional<size_t> previous_point;
  for (size_t k = 0; k < found.size(); ++k) {
    Found& f = found[k];
    if (f.point) {
      if (previous_point) found[*previous_point].end = std::min(found[*previous_point].end, f.at);
      previous_point = k;
    }
    if (f.form != MarkForm::emoji) continue;
    auto s = std::upper_bound(starts.begin(), starts.end(), f.at) - 1;
    if (s != starts.begin() && only_space(text.substr(*s, f.at - *s))) --s;
    f.begin = *s;
    f.end = s + 1 < starts.end() ? *(s + 1) : text.size();
  }

  // Flatten: at each stretch of text the innermost mark holds: a range (an element, an emoji's
  // sentence) over a [mark]'s reach, and of two ranges the one that began last.
  std::vector<size_t> cuts;
  for (const Found& f : found)
    if (f.end > f.begin) cuts.push_back(f.begin), cuts.push_back(f.end);
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  for (size_t c = 0; c + 1 < cuts.size(); ++c) {
    const size_t from = cuts[c], to = cuts[c + 1];
    std::optional<size_t> holder;
    auto rank = [&](size_t k) { return std::make_pair(!found[k].point, found[k].begin); };
    for (size_t k = 0; k < found.size(); ++k)
      if (found[k].begin <= from && found[k].end >= to && found[k].end > found[k].begin &&
          (!holder || rank(k) >= rank(*holder)))
        holder = k;
    if (!holder || found[*holder].name == "neutral") continue;
    const Found& f = found[*holder];
    if (!out.marks.empty() && out.marks.back().end == from && out.marks.back().at == f.at &&
        out.marks.back().name == f.name)
      out.marks.back().end = to;
    else
      out.marks.push_back({f.name, f.intensity, from, to, f.form, f.at, std::string(text.substr(f.at, f.bytes))});
  }

  // The spoken text: the original without its marks, each range with a voice in a prosody
  // element; plain text becomes SSML (escaped) when one is needed.
  std::vector<std::pair<size_t, std::string>> opens, closes;  // at original bytes
  for (const ExpressionMark& m : out.marks)
    if (const MarkVoice* voice = table.voice(m.name)) {
      const std::string tag = prosody_tag(*voice, m.intensity);
      if (tag.empty()) continue;
      opens.emplace_back(m.begin, tag);
      closes.emplace_back(m.end, "</prosody>");
    }
  out.ssml = ssml || !opens.empty();
  const bool escape = !ssml && out.ssml;
  out.spoken_changed = !dropped.empty() || !opens.empty();
  if (!out.spoken_changed) {
    out.spoken = std::string(text);
    return out;
  }
  std::sort(dropped.begin(), dropped.end());
  size_t d = 0, o = 0, cl = 0;
  for (size_t i = 0; i <= text.size();) {
    // Closings before openings at the same byte: a range ends where the next begins.
    while (cl < closes.size() && closes[cl].first <= i) out.spoken += closes[cl++].second;
    while (o < opens.size() && opens[o].first <= i) out.spoken += opens[o++].second;
    if (i == text.size()) break;
    if (d < dropped.size() && dropped[d].first <= i) {
      i = std::max(i, dropped[d++].second);
      continue;
    }
    const size_t run_end = std::min(text.size(), d < dropped.size() ? dropped[d].first : text.size());
    size_t stop = run_end;
    if (o < opens.size()) stop = std::min(stop, std::max(opens[o].first, i + 1));
    if (cl < closes.size()) stop = std::min(stop, std::max(closes[cl].first, i + 1));
    for (size_t k = i; k < stop; ++k) {
      const char ch = text[k];
      const size_t at = out.spoken.size();
      std::string_view piece = escape && ch == '&'   ? "&amp;"
                               : escape && ch == '<' ? "&lt;"
                               : escape && ch == '>' ? "&gt;"
                                                     : std::string_view(&text[k], 1);
      out.spoken += piece;
      MarkedText::Piece* last = out.pieces.empty() ? nullptr : &out.pieces.back();
      if (last && piece.size() == 1 && last->bytes == last->original_bytes && last->spoken + last->bytes == at &&
          last->original + last->original_bytes == k) {
        ++last->bytes, ++last->original_bytes;
      } else {
        out.pieces.push_back({at, k, piece.size(), 1});
      }
    }
    i = stop;
  }
  return out;
}

}  // namespace mien
