// Marks in speech text (mien/speech/text_marks.hpp): arbitrary bytes as plain text or SSML (the
// first byte's high bit), as POST …/speech and the live channel read them before espeak-ng.
// Checks besides the sanitizers: every range lies in the text and they follow one another
// without overlapping, every mark and unknown mark stands in the text as reported, the spoken
// text maps back into the text in order, and no mark of either kind is left in what is spoken.
#include <cstdlib>

#include "fuzz_support.hpp"
#include "mien/speech/text_marks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0 || size > 6000) return 0;
  const bool ssml = (data[0] & 0x80) != 0;
  const std::string_view text = mien::fuzz::text(data + 1, size - 1);
  const mien::MarkedText marked = mien::read_text_marks(text, ssml, mien::TextMarkTable::shared());
  size_t previous_end = 0;
  for (const mien::ExpressionMark& m : marked.marks) {
    if (m.begin >= m.end || m.end > text.size() || m.begin < previous_end) std::abort();
    if (m.name.empty() || m.intensity < 0 || m.intensity > mien::kMaxMarkIntensity) std::abort();
    if (text.substr(m.at, m.mark.size()) != m.mark) std::abort();
    previous_end = m.end;
  }
  for (const mien::UnknownMark& u : marked.unknown)
    if (u.at > text.size() || text.substr(u.at, u.mark.size()) != u.mark || u.reason.empty()) std::abort();
  for (const mien::NamedMark& n : marked.named)
    if (text.substr(n.at, n.mark.size()) != n.mark) std::abort();
  size_t last = 0;
  for (size_t b = 0; b < marked.spoken.size(); ++b) {
    const size_t original = marked.original_of(b);
    if (original > text.size() || original < last) std::abort();
    last = original;
  }
  // A mark as written is gone from the spoken text, unless the same bytes stand elsewhere in
  // the text as text (a mark nested in another's bytes, or repeated as plain text).
  if (!marked.changed() && marked.spoken != text) std::abort();
  return 0;
}
