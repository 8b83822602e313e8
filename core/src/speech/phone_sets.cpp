#include "mien/speech/phone_sets.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>

#include <nlohmann/json.hpp>

#include "mien/base/file_io.hpp"
#include "mien/base/json_reader.hpp"
#include "mien/speech/visemes.hpp"

namespace mien {
namespace {

std::string upper(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = char(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

// The length in bytes of the UTF-8 code point starting at text[i].
size_t code_point_length(std::string_view text, size_t i) {
  const auto c = static_cast<unsigned char>(text[i]);
  const size_t n = c < 0x80 ? 1 : c < 0xE0 ? 2 : c < 0xF0 ? 3 : 4;
  return std::min(n, text.size() - i);
}

}  // namespace

Result<PhoneSets> PhoneSets::load(const std::filesystem::path& file) {
  auto doc = read_json_file(file);
  if (!doc.ok()) return doc.error();
  PhoneSets sets;
  try {
    auto table = [&](const char* name, std::map<std::string, std::string>& into) {
      for (const auto& [key, value] : doc->at(name).items()) into[key] = value.get<std::string>();
    };
    table("arpabet_to_ipa", sets.arpabet_ipa_);
    table("ipa_to_arpabet", sets.ipa_arpabet_);
    table("viseme_to_arpabet", sets.viseme_arpabet_);
    table("azure_to_ipa", sets.azure_);
    table("rhubarb_to_viseme", sets.rhubarb_);
    for (const auto& p : doc->at("arpabet_pauses")) sets.pauses_.push_back(p.get<std::string>());
  } catch (const nlohmann::json::exception& e) {
    return Error{file.string() + ": " + e.what()};
  }
  for (const auto& [phone, ipa] : sets.arpabet_ipa_)
    if (phone.size() <= 2 && phone != "AX" && phone != "IX" && phone != "UX" && phone != "DX" && phone != "NX" &&
        phone != "EL" && phone != "EM" && phone != "EN" && phone != "Q" && phone != "WH")
      sets.phones_.push_back(phone);
  return sets;
}

std::shared_ptr<const PhoneSets> PhoneSets::shared() {
  static const std::shared_ptr<const PhoneSets> sets = []() -> std::shared_ptr<const PhoneSets> {
    auto loaded = load(default_phone_sets_path());
    return loaded.ok() ? std::make_shared<const PhoneSets>(std::move(loaded).value()) : nullptr;
  }();
  return sets;
}

std::optional<std::string> PhoneSets::arpabet_to_ipa(std::string_view phone) const {
  // ARPAbet is ASCII: anything else (IPA) is not ours to read.
  if (phone.empty() ||
      std::any_of(phone.begin(), phone.end(), [](char c) { return static_cast<unsigned char>(c) >= 0x80; }))
    return std::nullopt;
  std::string bare = upper(phone);
  if (const size_t underscore = bare.find('_'); underscore != std::string::npos && underscore > 0)
    bare.resize(underscore);                                                                       // Gentle: "ah_B"
  while (!bare.empty() && std::isdigit(static_cast<unsigned char>(bare.back()))) bare.pop_back();  // stress
  // Fillers are written +NSN+, <sil> and so on.
  std::string core;
  for (char c : bare)
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '_') core += c;
  if (std::find(pauses_.begin(), pauses_.end(), core) != pauses_.end()) return std::string();
  const auto found = arpabet_ipa_.find(core);
  if (found == arpabet_ipa_.end()) return std::nullopt;
  return found->second;
}

std::vector<std::string> PhoneSets::ipa_to_arpabet(std::string_view ipa, const PhonemeVisemeTable& visemes) const {
  if (ipa.empty()) return {};
  if (const auto found = ipa_arpabet_.find(std::string(ipa)); found != ipa_arpabet_.end())
    return found->second.empty() ? std::vector<std::string>{} : std::vector<std::string>{found->second};
  std::vector<std::string> out;
  const std::string text(ipa);
  for (size_t i = 0; i < text.size();) {
    size_t best = 0;
    std::string phone;
    for (const auto& [symbol, arpabet] : ipa_arpabet_)
      if (symbol.size() > best && text.compare(i, symbol.size(), symbol) == 0) best = symbol.size(), phone = arpabet;
    if (best == 0) {
      const size_t n = code_point_length(text, i);
      const auto mapped = visemes.map(text.substr(i, n));
      // Marks (length, stress, tones) map to nothing and are skipped.
      if (!mapped.visemes.empty() && mapped.unknown.empty()) {
        const auto by_viseme = viseme_arpabet_.find(mapped.visemes.front());
        if (by_viseme != viseme_arpabet_.end() && by_viseme->second != "SIL") phone = by_viseme->second;
      }
      best = n;
    }
    if (!phone.empty() && (out.empty() || out.back() != phone)) out.push_back(phone);
    i += best;
  }
  return out;
}

std::optional<std::string> PhoneSets::azure_to_ipa(int viseme_id) const {
  const auto found = azure_.find(std::to_string(viseme_id));
  if (found == azure_.end()) return std::nullopt;
  return found->second;
}

std::optional<std::string> PhoneSets::rhubarb_to_viseme(std::string_view shape) const {
  const auto found = rhubarb_.find(upper(shape));
  if (found == rhubarb_.end()) return std::nullopt;
  return found->second;
}

std::filesystem::path default_phone_sets_path() {
  return default_data_dir() / "phone-sets.json";
}

}  // namespace mien
