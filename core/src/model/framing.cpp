#include "mien/model/framing.hpp"

namespace mien {

std::optional<Framing> parse_framing(std::string_view name) {
  for (Framing f : kFramings)
    if (framing_name(f) == name) return f;
  return std::nullopt;
}

std::string_view framing_name(Framing framing) {
  switch (framing) {
    case Framing::face:
      return "face";
    case Framing::head:
      return "head";
    case Framing::bust:
      return "bust";
  }
  return "bust";
}

}  // namespace mien
