#include "mien/model/geometry.hpp"

#include <cmath>

#include <glm/geometric.hpp>

namespace mien {

std::optional<RayCrossing> ray_crosses_triangle(glm::vec3 origin, glm::vec3 direction, glm::vec3 a, glm::vec3 b,
                                                glm::vec3 c) {
  const glm::vec3 e1 = b - a, e2 = c - a;
  const glm::vec3 h = glm::cross(direction, e2);
  const float det = glm::dot(e1, h);
  if (std::abs(det) < kParallelRay) return std::nullopt;
  const glm::vec3 s = origin - a;
  const float u = glm::dot(s, h) / det;
  const glm::vec3 q = glm::cross(s, e1);
  const float v = glm::dot(direction, q) / det;
  if (u < 0.0f || v < 0.0f || u + v > 1.0f) return std::nullopt;
  return RayCrossing{glm::dot(e2, q) / det, u, v};
}

}  // namespace mien
