#include "mien/speech/visemes.hpp"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "mien/base/file_io.hpp"
#include "mien/base/json_reader.hpp"

namespace mien {
namespace {

using nlohmann::json;

// Splits UTF-8 text into code points (each as its bytes).
std::vector<std::string> code_points(std::string_view text) {
  std::vector<std::string> out;
  for (size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    const size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 1;
    out.emplace_back(text.substr(i, std::min(n, text.size() - i)));
    i += n;
  }
  return out;
}

}  // namespace

Result<PhonemeVisemeTable> PhonemeVisemeTable::load(const std::filesystem::path& file) {
  auto doc = read_json_file(file);
  if (!doc.ok()) return doc.error();
  const json& d = *doc;
  if (d.value("format", "") != "mien-phoneme-visemes" || d.value("version", 0) != 1 || !d.contains("phonemes") ||
      !d["phonemes"].is_object())
    return Error{file.string() + ": not a version 1 'mien-phoneme-visemes' file"};
  PhonemeVisemeTable table;
  for (const auto& [symbol, viseme] : d["phonemes"].items()) {
    if (!viseme.is_string()) return Error{file.string() + ": phoneme '" + symbol + "' must map to a viseme name"};
    table.symbols_.emplace_back(symbol, viseme.get<std::string>());
  }
  std::stable_sort(table.symbols_.begin(), table.symbols_.end(),
                   [](const auto& a, const auto& b) { return a.first.size() > b.first.size(); });
  table.ignored_ = code_points(d.value("ignored_marks", ""));
  table.unknown_ = d.value("unknown", "DD");
  return table;
}

PhonemeVisemeTable::Mapping PhonemeVisemeTable::map(std::string_view symbol) const {
  Mapping mapping;
  auto exact = [&](std::string_view s) -> const std::string* {
    for (const auto& [key, viseme] : symbols_)
      if (key == s) return &viseme;
    return nullptr;
  };
  if (const std::string* v = exact(symbol)) {
    mapping.visemes.push_back(*v);
    return mapping;
  }
  std::string bare;
  for (const std::string& cp : code_points(symbol))
    if (std::find(ignored_.begin(), ignored_.end(), cp) == ignored_.end()) bare += cp;
  if (const std::string* v = exact(bare)) {
    mapping.visemes.push_back(*v);
    return mapping;
  }
  for (size_t i = 0; i < bare.size();) {
    bool matched = false;
    for (const auto& [key, viseme] : symbols_)
      if (bare.compare(i, key.size(), key) == 0) {
        if (mapping.visemes.empty() || mapping.visemes.back() != viseme) mapping.visemes.push_back(viseme);
        i += key.size();
        matched = true;
        break;
      }
    if (!matched) {
      const std::string cp = code_points(std::string_view(bare).substr(i)).front();
      mapping.unknown.push_back(cp);
      mapping.visemes.push_back(unknown_);
      i += cp.size();
    }
  }
  return mapping;
}

std::filesystem::path default_phoneme_table_path() {
  return default_data_dir() / "phoneme-visemes.json";
}

}  // namespace mien
