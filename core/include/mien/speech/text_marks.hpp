// Feeling in the text (docs/speech.md, "Feeling in the text"): marks that choose expressions over
// an utterance and the voice that goes with them. Three forms:
//   <mien:expression name="happy" intensity="0.6">…</mien:expression>   SSML: the element's words
//   <mien:expression name="happy"/>, [happy], [happy 0.6]               from here to the next mark
//   😀                                                                    its sentence (a table)
// `[neutral]` ends what a mark began. Marks are never spoken: the text espeak-ng gets has them
// taken out, and the spans with a voice (core/data/text-marks.json) wrapped in SSML prosody.
#pragma once

#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mien/base/error.hpp"

namespace mien {

// How an expression's voice differs from the speaker's own, as factors at full intensity
// (a mark's intensity scales them toward 1).
struct MarkVoice {
  double pitch = 1.0, range = 1.0, rate = 1.0;
};

struct EmojiExpression {
  std::string expression;
  double intensity = 1.0;
};

// The emoji table and the voices, read from core/data/text-marks.json.
class TextMarkTable {
 public:
  static Result<TextMarkTable> load(const std::filesystem::path& file);
  // The default data's table, loaded on first use; an empty table when it cannot be read (the
  // marks are still taken out of the text; no emoji is known and no voice changes).
  static const TextMarkTable& shared();

  const MarkVoice* voice(std::string_view expression) const;
  // An emoji sequence as written, or without its variation selectors and skin tones.
  const EmojiExpression* emoji(std::string_view sequence) const;
  size_t emoji_count() const { return emoji_.size(); }

 private:
  std::map<std::string, MarkVoice, std::less<>> voices_;
  std::map<std::string, EmojiExpression, std::less<>> emoji_;  // by the sequence without its modifiers
};

inline constexpr size_t kMaxMarkNameLength = 64;
inline constexpr double kMaxMarkIntensity = 1.0;

enum class MarkForm { element, bracket, emoji };
std::string_view mark_form_name(MarkForm form);

// One expression over a range of the text: bytes [begin, end) of the original text it colours,
// and where its mark stands (`at`, `mark`: the mark as written).
struct ExpressionMark {
  std::string name;
  double intensity = 1.0;
  size_t begin = 0, end = 0;
  MarkForm form = MarkForm::bracket;
  size_t at = 0;
  std::string mark;
};

// A mark that chooses nothing: an unknown element or emoji, a bad intensity, or (reported when
// a clip is made from the text) a name that is no expression. Never spoken either way.
struct UnknownMark {
  std::string mark;  // as written
  size_t at = 0;     // byte offset in the text
  std::string reason;

  bool operator==(const UnknownMark&) const = default;
};

// A mark that names an expression, as written (whether or not any of the text is left to it).
struct NamedMark {
  std::string name;
  std::string mark;
  size_t at = 0;

  bool operator==(const NamedMark&) const = default;
};

struct MarkedText {
  std::string spoken;  // what espeak-ng reads
  bool ssml = false;   // whether `spoken` is SSML (plain text becomes SSML when a voice changes)
  // The ranges, flattened: never overlapping, in text order; an inner range (an element within
  // another, an emoji's sentence within a [mark]'s reach) wins where they meet.
  std::vector<ExpressionMark> marks;
  std::vector<UnknownMark> unknown;
  std::vector<NamedMark> named;  // every mark that names an expression, in text order
  // The last [mark] (or empty element) of the text, which would reach into text after it.
  std::optional<NamedMark> trailing_point;

  // The original text's byte for a byte of `spoken` (what it was copied from; inserted markup
  // maps to the byte after it).
  size_t original_of(size_t spoken_byte) const;
  bool changed() const { return !marks.empty() || !unknown.empty() || spoken_changed; }

  // Runs of `spoken` copied from the original (an escaped character is a run of its own).
  struct Piece {
    size_t spoken, original, bytes, original_bytes;
  };
  std::vector<Piece> pieces;
  bool spoken_changed = false;
  size_t original_size = 0;  // the original text's bytes
};

// Finds the marks in `text` (SSML when `ssml`) and builds what espeak-ng is to read.
MarkedText read_text_marks(std::string_view text, bool ssml, const TextMarkTable& table);

// The expression marks of a text, timed: seconds from the start of its utterance.
struct TimedExpression {
  std::string name;
  double intensity = 1.0;
  double start = 0.0, end = 0.0;
  MarkForm form = MarkForm::bracket;
  size_t at = 0;     // where its mark stands in the text
  std::string mark;  // as written

  bool operator==(const TimedExpression&) const = default;
};

}  // namespace mien
