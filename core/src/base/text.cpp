#include "mien/base/text.hpp"

#include <cctype>

namespace mien {

std::string ascii_lowercase(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = char(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

}  // namespace mien
