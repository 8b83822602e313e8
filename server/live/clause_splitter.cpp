#include "live/clause_splitter.hpp"

#include <algorithm>
#include <cctype>

namespace mien::live {

namespace {

bool space(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}
bool closing(char c) {
  return c == '"' || c == '\'' || c == ')' || c == ']' || c == '}';
}

std::string trimmed(std::string_view s) {
  size_t from = 0, to = s.size();
  while (from < to && space(s[from])) ++from;
  while (to > from && space(s[to - 1])) --to;
  return std::string(s.substr(from, to - from));
}

}  // namespace

std::optional<std::string> ClauseSplitter::next() {
  for (;;) {
    size_t end = std::string::npos;  // one past the clause's last byte
    // (An end past kMaxClauseBytes does not count: the clause is cut before it.)
    const size_t scanned = std::min(text_.size(), kMaxClauseBytes);
    for (size_t i = 0; i < scanned && end == std::string::npos; ++i) {
      const char c = text_[i];
      if (c == '\n') {
        end = i + 1;
        continue;
      }
      const bool strong = c == '.' || c == '!' || c == '?' || c == ';' || c == ':';
      if (!strong && c != ',') continue;
      // Closing quotes and more stops go with it, but never past kMaxClauseBytes (fuzzing found
      // a run of quotes that carried a clause past it).
      size_t after = i + 1;
      while (after < text_.size() && after < kMaxClauseBytes &&
             (closing(text_[after]) || text_[after] == '.' || text_[after] == '!' || text_[after] == '?'))
        ++after;
      if (after < text_.size()) {
        if (space(text_[after])) end = after;
      } else {
        const bool after_digit = i > 0 && std::isdigit(static_cast<unsigned char>(text_[i - 1]));
        if (!((c == '.' || c == ',') && after_digit) && c != ',') end = after;
      }
    }
    if (end == std::string::npos && text_.size() > kMaxClauseBytes) {
      end = text_.rfind(' ', kMaxClauseBytes);
      if (end == std::string::npos || end == 0) {
        end = kMaxClauseBytes;
        // Not inside a UTF-8 character.
        while (end > 0 && (static_cast<unsigned char>(text_[end]) & 0xC0) == 0x80) --end;
        if (end == 0) end = kMaxClauseBytes;  // no character starts there: bytes that are no UTF-8
      }
    }
    if (end == std::string::npos) return std::nullopt;
    std::string clause = trimmed(std::string_view(text_).substr(0, end));
    text_.erase(0, end);
    // Punctuation alone says nothing (espeak-ng would read some of it out).
    const bool says_something = std::any_of(clause.begin(), clause.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || static_cast<unsigned char>(c) >= 0x80;
    });
    if (says_something) return clause;
  }
}

std::string ClauseSplitter::flush() {
  std::string rest = trimmed(text_);
  text_.clear();
  return rest;
}

}  // namespace mien::live
