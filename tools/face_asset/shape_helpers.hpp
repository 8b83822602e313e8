// Shape helpers the parts share: smooth steps and noise, spherical coordinates about an eye,
// a point's place on the mask (for embedded shells) and the outermost skin along a ray.
#pragma once

#include <algorithm>
#include <optional>
#include <utility>

#include "asset.hpp"
#include "mien/model/geometry.hpp"

namespace face_asset {

using mien::ray_crosses_triangle;

// ---------------------------------------------------------------------------------------------
inline float smoothstep(float edge0, float edge1, float x) {
  const float t = std::clamp((x - edge0) / (edge1 - edge0), 0.0f, 1.0f);
  return t * t * (3.0f - 2.0f * t);
}
inline float gaussian(float distance, float radius) {
  return std::exp(-(distance * distance) / (radius * radius));
}
inline float sign_of(float x) {
  return x < 0.0f ? -1.0f : 1.0f;
}

// Deterministic value noise for the textures.
inline float hash2(int x, int y, int seed) {
  uint32_t h = uint32_t(x) * 374761393u + uint32_t(y) * 668265263u + uint32_t(seed) * 2246822519u;
  h = (h ^ (h >> 13)) * 1274126177u;
  h ^= h >> 16;
  return float(h & 0xffffff) / float(0xffffff);
}
inline float value_noise(float x, float y, int seed) {
  const int xi = int(std::floor(x)), yi = int(std::floor(y));
  const float fx = x - float(xi), fy = y - float(yi);
  const float sx = fx * fx * (3 - 2 * fx), sy = fy * fy * (3 - 2 * fy);
  const float a = hash2(xi, yi, seed), b = hash2(xi + 1, yi, seed);
  const float c = hash2(xi, yi + 1, seed), d = hash2(xi + 1, yi + 1, seed);
  return glm::mix(glm::mix(a, b, sx), glm::mix(c, d, sx), sy);
}
inline float fractal_noise(float x, float y, int seed, int octaves) {
  float sum = 0, amplitude = 0.5f, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amplitude * value_noise(x, y, seed + o * 17);
    norm += amplitude;
    x *= 2.03f;
    y *= 2.03f;
    amplitude *= 0.5f;
  }
  return sum / norm;
}

// ---------------------------------------------------------------------------------------------
// Spherical helpers about an eye centre: a direction as (azimuth about +y from +z, elevation).

struct Spherical {
  float azimuth;
  float elevation;
};
inline Spherical to_spherical(vec3 d) {
  d = glm::normalize(d);
  return {std::atan2(d.x, d.z), std::asin(std::clamp(d.y, -1.0f, 1.0f))};
}
inline vec3 from_spherical(Spherical s) {
  return {std::cos(s.elevation) * std::sin(s.azimuth), std::sin(s.elevation),
          std::cos(s.elevation) * std::cos(s.azimuth)};
}

// ---------------------------------------------------------------------------------------------
// Embedding a generated point in the skin mask, so it follows the mask's morphs and weights.

struct Embedding {
  std::array<uint32_t, 3> corners{};
  vec3 barycentric{0.0f};
};

inline vec3 closest_on_triangle(vec3 p, vec3 a, vec3 b, vec3 c, vec3& bary) {
  // Ericson, Real-Time Collision Detection §5.1.5.
  const vec3 ab = b - a, ac = c - a, ap = p - a;
  const float d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) {
    bary = {1, 0, 0};
    return a;
  }
  const vec3 bp = p - b;
  const float d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) {
    bary = {0, 1, 0};
    return b;
  }
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const float v = d1 / (d1 - d3);
    bary = {1 - v, v, 0};
    return a + v * ab;
  }
  const vec3 cp = p - c;
  const float d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) {
    bary = {0, 0, 1};
    return c;
  }
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const float w = d2 / (d2 - d6);
    bary = {1 - w, 0, w};
    return a + w * ac;
  }
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const float w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    bary = {0, 1 - w, w};
    return b + w * (c - b);
  }
  const float denom = 1.0f / (va + vb + vc);
  const float v = vb * denom, w = vc * denom;
  bary = {1 - v - w, v, w};
  return a + ab * v + ac * w;
}

inline Embedding embed(const Asset& asset, const std::vector<std::array<uint32_t, 3>>& mask, vec3 p) {
  Embedding best;
  float best_distance = INFINITY;
  for (const auto& t : mask) {
    vec3 bary;
    const vec3 q = closest_on_triangle(p, asset.points[t[0]].position, asset.points[t[1]].position,
                                       asset.points[t[2]].position, bary);
    const float d = glm::distance(p, q);
    if (d < best_distance) {
      best_distance = d;
      best = {t, bary};
    }
  }
  return best;
}

// The nearest point of some surfaces' triangles, with the normal there interpolated from the
// area-weighted normals at their corners (so a shell kept off it along that normal is smooth).
class SkinSampler {
 public:
  SkinSampler(const Asset& asset, std::vector<const SurfaceBuild*> surfaces) : asset_(asset) {
    std::map<uint32_t, vec3> normals;
    for (const SurfaceBuild* s : surfaces)
      for (const auto& t : s->triangles) {
        triangles_.push_back(t);
        const vec3 n = glm::cross(position(t[1]) - position(t[0]), position(t[2]) - position(t[0]));
        for (uint32_t v : t) normals[weld_root(v)] += n;
      }
    for (const auto& [v, n] : normals) normals_[v] = glm::normalize(n);
    for (const auto& t : triangles_)
      for (uint32_t v : t) normals_[v] = normals_[weld_root(v)];
  }
  // The outermost crossing of the ray from `origin` along `direction` (Möller–Trumbore), so
  // that a shell laid over it stays outside every layer of skin there, and the normal there.
  std::optional<std::pair<vec3, vec3>> outermost(vec3 origin, vec3 direction) const {
    float best = -INFINITY;
    std::optional<std::pair<vec3, vec3>> found;
    for (const auto& t : triangles_) {
      const auto crossing = ray_crosses_triangle(origin, direction, position(t[0]), position(t[1]), position(t[2]));
      if (!crossing) continue;
      const auto [distance, u, v] = *crossing;
      if (distance <= 0.0f || distance < best) continue;
      best = distance;
      const vec3 n = (1.0f - u - v) * normals_.at(t[0]) + u * normals_.at(t[1]) + v * normals_.at(t[2]);
      found = std::pair{origin + distance * direction, glm::normalize(n)};
    }
    return found;
  }

 private:
  vec3 position(uint32_t v) const { return asset_.points[v].position; }
  uint32_t weld_root(uint32_t v) const {
    return asset_.points[v].weld_with >= 0 ? uint32_t(asset_.points[v].weld_with) : v;
  }
  const Asset& asset_;
  std::vector<std::array<uint32_t, 3>> triangles_;
  std::map<uint32_t, vec3> normals_;
};

}  // namespace face_asset
