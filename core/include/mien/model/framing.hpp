// How much of the figure a picture frames: the face (brows to chin), the head, or the bust
// (the head and neck as far as they can turn). A close-up is what makes a mouth shape readable
// at 512²; the bust keeps every head turn in the picture.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

namespace mien {

enum class Framing { face, head, bust };
inline constexpr std::array<Framing, 3> kFramings = {Framing::face, Framing::head, Framing::bust};
std::optional<Framing> parse_framing(std::string_view name);
std::string_view framing_name(Framing framing);
inline constexpr const char* kFramingChoices = "must be one of face, head, bust";

// The vertices one framing shows, and their rest bounds.
struct FramedRegion {
  std::vector<uint32_t> vertices;
  glm::vec3 min{0.0f}, max{0.0f};
};

}  // namespace mien
