// Phonemes to visemes: the rules of core/data/phoneme-visemes.json (docs/speech.md), which the
// lip-sync layer (mien/animation/lipsync.hpp) and the recogniser's phone tables both read.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "mien/base/error.hpp"

namespace mien {

class PhonemeVisemeTable {
 public:
  static Result<PhonemeVisemeTable> load(const std::filesystem::path& file);

  struct Mapping {
    std::vector<std::string> visemes;  // one per segment of the symbol (diphthongs, clusters: several)
    std::vector<std::string> unknown;  // segments no rule knew; they took the table's "unknown" viseme
  };
  // The rule, in order: the symbol as it is; without stress, length, tone and diacritic marks;
  // split greedily into the longest listed symbols; anything left is "unknown" (never silence).
  Mapping map(std::string_view symbol) const;
  const std::string& unknown_viseme() const { return unknown_; }

 private:
  std::vector<std::pair<std::string, std::string>> symbols_;  // longest first
  std::vector<std::string> ignored_;                          // UTF-8 marks dropped before lookup
  std::string unknown_;
};

// core/data/phoneme-visemes.json, where default_data_dir() is.
std::filesystem::path default_phoneme_table_path();

}  // namespace mien
