// Timing files from other tools (the speech form's `cues`, `mien speak --cues`): arbitrary
// bytes are refused with at least one pointer, or give contiguous phonemes from 0.
#include <cstdlib>
#include <string_view>

#include "fuzz_support.hpp"
#include "mien/speech/phone_sets.hpp"
#include "mien/speech/recorded_speech.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const auto sets = mien::PhoneSets::shared();
  if (!sets) std::abort();
  mien::InputIssues issues;
  const std::string_view content(reinterpret_cast<const char*>(data), size);
  auto timings = mien::import_timings(content, *sets, mien::shape_only_phonemiser(), issues);
  if (!timings.ok()) {
    if (issues.empty()) std::abort();
    return 0;
  }
  double t = 0;
  for (const mien::TimedPhoneme& p : timings->phonemes) {
    if (!(p.start >= t - 1e-9) || !(p.end >= p.start)) std::abort();
    t = p.end;
  }
  return 0;
}
