// Tables between the phone sets that recognisers, aligners and other lip-sync tools use and
// the IPA that Mien's viseme rules take (core/data/phone-sets.json, docs/speech.md).
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mien/base/error.hpp"

namespace mien {

class PhonemeVisemeTable;

class PhoneSets {
 public:
  static Result<PhoneSets> load(const std::filesystem::path& file);
  // The installed tables (loaded once); nullptr when the file is missing or broken.
  static std::shared_ptr<const PhoneSets> shared();

  // An ARPAbet phone as IPA: stress digits (AH0) and Gentle's position suffixes (ah_B) are
  // dropped, case is ignored; "" for silence and noise; nullopt for what no table knows.
  std::optional<std::string> arpabet_to_ipa(std::string_view phone) const;
  // The ARPAbet phones closest to an IPA symbol, for aligning espeak-ng's phonemes with an
  // English acoustic model: the symbol itself, else without its marks, else split greedily;
  // a piece no table knows takes the phone of its viseme. Empty for a pause or a glottal stop.
  std::vector<std::string> ipa_to_arpabet(std::string_view ipa, const PhonemeVisemeTable& visemes) const;
  std::optional<std::string> azure_to_ipa(int viseme_id) const;                // 0..21
  std::optional<std::string> rhubarb_to_viseme(std::string_view shape) const;  // "A".."H", "X"
  const std::vector<std::string>& arpabet_phones() const { return phones_; }   // the 39 of CMUdict

 private:
  std::map<std::string, std::string> arpabet_ipa_, ipa_arpabet_, viseme_arpabet_, azure_, rhubarb_;
  std::vector<std::string> pauses_, phones_;
};

std::filesystem::path default_phone_sets_path();

}  // namespace mien
