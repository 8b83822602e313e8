// Text arriving in pieces (a language model's tokens) cut into clauses, each spoken as soon as
// it is complete (docs/live.md, "When speech starts").
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace mien::live {

// A clause that finds no end by this many bytes is cut at its last space (or here).
inline constexpr size_t kMaxClauseBytes = 300;

class ClauseSplitter {
 public:
  void add(std::string_view piece) { text_.append(piece); }
  // The next complete clause, trimmed, if the text holds one. A clause ends at . ! ? ; : or a
  // newline, or at a comma followed by a space, with any closing quotes or brackets after it.
  // Punctuation at the very end of what has come counts too (the next piece may never come
  // soon), except a full stop or comma after a digit ("3." may go on as "3.14"). Clauses of
  // punctuation alone are dropped.
  std::optional<std::string> next();
  std::string flush();  // all that is left, trimmed ("" if nothing)
  void clear() { text_.clear(); }
  size_t pending_bytes() const { return text_.size(); }

 private:
  std::string text_;
};

}  // namespace mien::live
