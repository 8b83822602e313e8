// Geometry that more than one part of Mien needs: the asset builder, the tests of the head.
#pragma once

#include <optional>

#include <glm/vec3.hpp>

namespace mien {

// Where a ray crosses a triangle: `distance` along its direction (in units of the direction's
// length, negative behind the origin), and the crossing's barycentric coordinates (u toward b,
// v toward c).
struct RayCrossing {
  float distance = 0.0f;
  float u = 0.0f, v = 0.0f;
};

// A ray and a triangle parallel to it within this (|det| of Möller–Trumbore) never cross.
inline constexpr float kParallelRay = 1e-9f;

// Möller–Trumbore: where the line through `origin` along `direction` crosses the triangle
// (a, b, c), or nullopt when it misses it or runs parallel to it.
std::optional<RayCrossing> ray_crosses_triangle(glm::vec3 origin, glm::vec3 direction, glm::vec3 a, glm::vec3 b,
                                                glm::vec3 c);

}  // namespace mien
