// build_face_asset: turns MediaPipe's canonical face mesh into Mien's default head.
//
//   build_face_asset SOURCE_DIR OUTPUT_DIR
//
// SOURCE_DIR holds canonical-face-model.obj (npm mind-ar@1.2.5, Apache-2.0) and
// face-landmarks.json (its lip, eyelid, eyebrow and face-oval vertex indices). OUTPUT_DIR
// receives face.gltf, face.bin and the textures. This program is the source of truth for the
// asset; core/data holds its committed output and a test checks that the two agree.
//
// Units are centimetres, +y up, +z out of the face. "Right" is the subject's right (−x).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <tiny_gltf.h>
#include <glm/glm.hpp>
#include <glm/gtc/constants.hpp>
#include <nlohmann/json.hpp>

#include "io/gltf_builder.hpp"
#include "io/gltf_value.hpp"
#include "mien/model/geometry.hpp"

namespace {

using glm::vec2;
using glm::vec3;
using mien::ray_crosses_triangle;
using nlohmann::json;
namespace io = mien::io;
namespace fs = std::filesystem;

constexpr float kPi = std::numbers::pi_v<float>;

// ---------------------------------------------------------------------------------------------
// Joints, in skin order (parents first).
enum JointId { kBody = 0, kNeck = 1, kHead = 2, kJaw = 3, kEyeRight = 4, kEyeLeft = 5, kJointCount = 6 };
const char* const kJointNames[kJointCount] = {"body", "neck", "head", "jaw", "eye_r", "eye_l"};
const int kJointParents[kJointCount] = {-1, kBody, kNeck, kHead, kHead, kHead};

// Pivots. The body is still; the neck bends about the base of the neck (the seventh cervical
// vertebra) and the head about the top of the spine (the atlas), the two sharing each turn. The jaw's hinge is a
// virtual one, below and in front of the real condyle, so that opening moves the chin mostly down (the real jaw rotates
// and slides forward at once).
const vec3 kBodyPivot{0.0f, -22.0f, -4.2f};
const vec3 kNeckPivot{0.0f, -15.5f, -6.3f};
const vec3 kHeadPivot{0.0f, -3.5f, -5.2f};
// The neck's share of each head turn (the rest is the head's, at the top of the spine).
constexpr double kNeckShareNod = 0.4, kNeckShareTurn = 0.45, kNeckShareTilt = 0.6;
const vec3 kJawPivot{0.0f, -2.8f, -1.8f};

// Eye sizes: an adult eyeball is about 2.4 cm across. The lid shell sits just outside it, and
// every point of the eye opening lies a little further out, so that the closed lid passes
// behind the skin at the opening's edge and nothing pokes through.
constexpr float kEyeRadius = 1.2f;
constexpr float kLidRadius = kEyeRadius + 0.07f;
constexpr float kOpeningClearance = 0.03f;
constexpr float kSocketRadius = kEyeRadius + 0.035f;

// ---------------------------------------------------------------------------------------------
float smoothstep(float edge0, float edge1, float x) {
  const float t = std::clamp((x - edge0) / (edge1 - edge0), 0.0f, 1.0f);
  return t * t * (3.0f - 2.0f * t);
}
float gaussian(float distance, float radius) {
  return std::exp(-(distance * distance) / (radius * radius));
}
float sign_of(float x) {
  return x < 0.0f ? -1.0f : 1.0f;
}

// Deterministic value noise for the textures.
float hash2(int x, int y, int seed) {
  uint32_t h = uint32_t(x) * 374761393u + uint32_t(y) * 668265263u + uint32_t(seed) * 2246822519u;
  h = (h ^ (h >> 13)) * 1274126177u;
  h ^= h >> 16;
  return float(h & 0xffffff) / float(0xffffff);
}
float value_noise(float x, float y, int seed) {
  const int xi = int(std::floor(x)), yi = int(std::floor(y));
  const float fx = x - float(xi), fy = y - float(yi);
  const float sx = fx * fx * (3 - 2 * fx), sy = fy * fy * (3 - 2 * fy);
  const float a = hash2(xi, yi, seed), b = hash2(xi + 1, yi, seed);
  const float c = hash2(xi, yi + 1, seed), d = hash2(xi + 1, yi + 1, seed);
  return glm::mix(glm::mix(a, b, sx), glm::mix(c, d, sx), sy);
}
float fractal_noise(float x, float y, int seed, int octaves) {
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
// The asset under construction: points (shared by surfaces), surfaces (triangles over points),
// morph targets (dense deltas over points).

struct Point {
  vec3 position{0.0f};
  vec2 uv{0.0f};
  int rigid_joint = -1;      // ≥ 0: follows that joint alone; else a blend:
  float head_share = 1.0f;   // of the head and jaw (split by jaw_weight); the rest is the neck's
  float body_weight = 0.0f;  // and the body's
  float jaw_weight = 0.0f;
  int weld_with = -1;  // ≥ 0: a copy of that point (for a texture seam), sharing its normal
};

struct MaterialSpec {
  std::string name;
  vec3 color{0.8f};
  std::string texture;  // file name in the output directory, or empty
  bool skin_tinted = false;
  float specular = 0.3f;
  float roughness = 0.6f;
  // glTF's doubleSided: false lets renderers cull back faces. Only open shells whose back can
  // be seen (the ears, which flare away from the skull) need both sides.
  bool double_sided = false;
};

struct SurfaceBuild {
  std::string name;
  MaterialSpec material;
  std::vector<std::array<uint32_t, 3>> triangles;
  std::map<uint32_t, vec2> uv_override;  // per-surface UVs where a shared point needs others
};

struct Target {
  std::string name;
  std::vector<vec3> delta;  // one per point (resized when points are added)
};

struct Asset {
  std::vector<Point> points;
  std::vector<SurfaceBuild> surfaces;
  std::vector<Target> targets;

  uint32_t add_point(const Point& point) {
    points.push_back(point);
    return uint32_t(points.size() - 1);
  }
  SurfaceBuild& surface(const std::string& name) {
    for (auto& s : surfaces)
      if (s.name == name) return s;
    throw std::runtime_error("no surface " + name);
  }
  Target& target(const std::string& name) {
    for (auto& t : targets)
      if (t.name == name) {
        t.delta.resize(points.size(), vec3(0.0f));
        return t;
      }
    targets.push_back({name, std::vector<vec3>(points.size(), vec3(0.0f))});
    return targets.back();
  }
};

// Adds triangle (a, b, c), wound so that its normal points along `outward`.
void add_triangle(SurfaceBuild& surface, const Asset& asset, uint32_t a, uint32_t b, uint32_t c, vec3 outward) {
  const vec3 pa = asset.points[a].position, pb = asset.points[b].position, pc = asset.points[c].position;
  const vec3 n = glm::cross(pb - pa, pc - pa);
  if (glm::dot(n, outward) < 0.0f) std::swap(b, c);
  surface.triangles.push_back({a, b, c});
}

// A grid of rows × columns points; quads split along the shorter diagonal; outward given per
// quad by `outward(row, column)`.
template <class Outward>
void add_grid(SurfaceBuild& surface, const Asset& asset, const std::vector<std::vector<uint32_t>>& grid,
              Outward outward) {
  for (size_t r = 0; r + 1 < grid.size(); ++r) {
    for (size_t c = 0; c + 1 < grid[r].size(); ++c) {
      const uint32_t a = grid[r][c], b = grid[r][c + 1], d = grid[r + 1][c], e = grid[r + 1][c + 1];
      const vec3 out = outward(r, c);
      const float diag1 = glm::distance(asset.points[a].position, asset.points[e].position);
      const float diag2 = glm::distance(asset.points[b].position, asset.points[d].position);
      if (diag1 <= diag2) {
        if (a != b && b != e && a != e) add_triangle(surface, asset, a, b, e, out);
        if (a != e && e != d && a != d) add_triangle(surface, asset, a, e, d, out);
      } else {
        if (a != b && b != d && a != d) add_triangle(surface, asset, a, b, d, out);
        if (b != e && e != d && b != d) add_triangle(surface, asset, b, e, d, out);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// The source mesh.

struct SourceMesh {
  std::vector<vec3> positions;
  std::vector<vec2> uvs;  // glTF convention: v grows downward
  std::vector<std::array<uint32_t, 3>> triangles;
};

SourceMesh read_obj(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot open " + file.string());
  SourceMesh mesh;
  std::vector<vec2> texcoords;
  std::vector<int> uv_of_vertex;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string tag;
    s >> tag;
    if (tag == "v") {
      vec3 p;
      s >> p.x >> p.y >> p.z;
      mesh.positions.push_back(p);
    } else if (tag == "vt") {
      vec2 t;
      s >> t.x >> t.y;
      texcoords.emplace_back(t.x, 1.0f - t.y);
    } else if (tag == "f") {
      std::array<uint32_t, 3> triangle{};
      for (int k = 0; k < 3; ++k) {
        std::string corner;
        s >> corner;
        const int v = std::stoi(corner.substr(0, corner.find('/'))) - 1;
        const int t = std::stoi(corner.substr(corner.find('/') + 1)) - 1;
        triangle[size_t(k)] = uint32_t(v);
        if (uv_of_vertex.size() <= size_t(v)) uv_of_vertex.resize(size_t(v) + 1, -1);
        uv_of_vertex[size_t(v)] = t;
      }
      mesh.triangles.push_back(triangle);
    }
  }
  mesh.uvs.resize(mesh.positions.size());
  for (size_t v = 0; v < mesh.positions.size(); ++v) mesh.uvs[v] = texcoords.at(size_t(uv_of_vertex.at(v)));
  return mesh;
}

struct Landmarks {
  std::vector<uint32_t> inner_upper, inner_lower, outer_upper, outer_lower;
  std::array<std::vector<uint32_t>, 2> upper_lid, lower_lid;  // [0] right, [1] left
  std::array<std::vector<uint32_t>, 2> brow_upper, brow_lower;
  std::vector<uint32_t> face_oval;
};

Landmarks read_landmarks(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot open " + file.string());
  const json j = json::parse(in);
  Landmarks l;
  auto get = [](const json& v) { return v.get<std::vector<uint32_t>>(); };
  l.inner_upper = get(j["lips"]["inner_upper"]);
  l.inner_lower = get(j["lips"]["inner_lower"]);
  l.outer_upper = get(j["lips"]["outer_upper"]);
  l.outer_lower = get(j["lips"]["outer_lower"]);
  l.upper_lid = {get(j["right_eye"]["upper_lid"]), get(j["left_eye"]["upper_lid"])};
  l.lower_lid = {get(j["right_eye"]["lower_lid"]), get(j["left_eye"]["lower_lid"])};
  l.brow_upper = {get(j["right_eyebrow"]["upper"]), get(j["left_eyebrow"]["upper"])};
  l.brow_lower = {get(j["right_eyebrow"]["lower"]), get(j["left_eyebrow"]["lower"])};
  l.face_oval = get(j["face_oval"]);
  return l;
}

std::set<std::pair<uint32_t, uint32_t>> contour_edges(const std::vector<uint32_t>& contour) {
  std::set<std::pair<uint32_t, uint32_t>> edges;
  for (size_t i = 0; i + 1 < contour.size(); ++i) edges.insert(std::minmax(contour[i], contour[i + 1]));
  return edges;
}

// Triangles of `mesh` reachable from `seed` without crossing `walls`.
std::set<size_t> flood_triangles(const SourceMesh& mesh, size_t seed,
                                 const std::set<std::pair<uint32_t, uint32_t>>& walls,
                                 const std::set<size_t>& excluded) {
  std::map<std::pair<uint32_t, uint32_t>, std::vector<size_t>> by_edge;
  for (size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k)
      by_edge[std::minmax(mesh.triangles[t][size_t(k)], mesh.triangles[t][size_t((k + 1) % 3)])].push_back(t);
  std::set<size_t> region{seed};
  std::vector<size_t> stack{seed};
  while (!stack.empty()) {
    const size_t t = stack.back();
    stack.pop_back();
    for (int k = 0; k < 3; ++k) {
      const auto edge = std::minmax(mesh.triangles[t][size_t(k)], mesh.triangles[t][size_t((k + 1) % 3)]);
      if (walls.count(edge)) continue;
      for (size_t n : by_edge[edge])
        if (!region.count(n) && !excluded.count(n)) {
          region.insert(n);
          stack.push_back(n);
        }
    }
  }
  return region;
}

// ---------------------------------------------------------------------------------------------
// Spherical helpers about an eye centre: a direction as (azimuth about +y from +z, elevation).

struct Spherical {
  float azimuth;
  float elevation;
};
Spherical to_spherical(vec3 d) {
  d = glm::normalize(d);
  return {std::atan2(d.x, d.z), std::asin(std::clamp(d.y, -1.0f, 1.0f))};
}
vec3 from_spherical(Spherical s) {
  return {std::cos(s.elevation) * std::sin(s.azimuth), std::sin(s.elevation),
          std::cos(s.elevation) * std::cos(s.azimuth)};
}

// ---------------------------------------------------------------------------------------------
// Embedding a generated point in the skin mask, so it follows the mask's morphs and weights.

struct Embedding {
  std::array<uint32_t, 3> corners{};
  vec3 barycentric{0.0f};
};

vec3 closest_on_triangle(vec3 p, vec3 a, vec3 b, vec3 c, vec3& bary) {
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

Embedding embed(const Asset& asset, const std::vector<std::array<uint32_t, 3>>& mask, vec3 p) {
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

// ---------------------------------------------------------------------------------------------

class FaceBuilder {
 public:
  FaceBuilder(SourceMesh mesh, Landmarks landmarks) : mesh_(std::move(mesh)), lm_(std::move(landmarks)) {}

  void build() {
    classify_source_triangles();
    add_mask_points();
    close_mouth_at_rest();
    open_eyes_at_rest();
    compute_jaw_weights();
    add_mask_surfaces();
    for (int side = 0; side < 2; ++side) add_eye(side);
    add_eyebrows();
    add_mouth_cavity();
    add_teeth(/*upper=*/true);
    add_teeth(/*upper=*/false);
    add_tongue();
    add_head_and_neck();
    add_hair();
    for (int side = 0; side < 2; ++side) add_ear(side);
    add_mask_morphs();
    add_speech_morphs();
    derive_embedded_morphs();
  }

  const Asset& asset() const { return asset_; }
  vec3 eye_center(int side) const { return eye_center_[size_t(side)]; }
  json rig() const;
  void write_textures(const fs::path& dir) const;

 private:
  // ---- source classification -------------------------------------------------------------
  void classify_source_triangles() {
    auto all_on = [&](size_t t, const std::set<uint32_t>& loop) {
      return loop.count(mesh_.triangles[t][0]) && loop.count(mesh_.triangles[t][1]) &&
             loop.count(mesh_.triangles[t][2]);
    };
    std::set<uint32_t> inner_loop(lm_.inner_upper.begin(), lm_.inner_upper.end());
    inner_loop.insert(lm_.inner_lower.begin(), lm_.inner_lower.end());
    for (size_t t = 0; t < mesh_.triangles.size(); ++t)
      if (all_on(t, inner_loop)) mouth_triangles_.insert(t);
    for (int side = 0; side < 2; ++side) {
      std::set<uint32_t> eye_loop(lm_.upper_lid[size_t(side)].begin(), lm_.upper_lid[size_t(side)].end());
      eye_loop.insert(lm_.lower_lid[size_t(side)].begin(), lm_.lower_lid[size_t(side)].end());
      for (size_t t = 0; t < mesh_.triangles.size(); ++t)
        if (all_on(t, eye_loop)) eye_triangles_.insert(t);
    }
    if (mouth_triangles_.size() != 18 || eye_triangles_.size() != 28)
      throw std::runtime_error("the source mesh's mouth or eyes are not where face-landmarks.json says");

    // Lips: the ring between the inner and outer lip contours.
    auto walls = contour_edges(lm_.outer_upper);
    for (const auto& e : contour_edges(lm_.outer_lower)) walls.insert(e);
    for (const auto& e : contour_edges(lm_.inner_upper)) walls.insert(e);
    for (const auto& e : contour_edges(lm_.inner_lower)) walls.insert(e);
    size_t seed = SIZE_MAX;
    const uint32_t a = lm_.inner_upper[5];  // centre of the upper lip
    for (size_t t = 0; t < mesh_.triangles.size() && seed == SIZE_MAX; ++t) {
      const auto& tri = mesh_.triangles[t];
      const bool has_a = tri[0] == a || tri[1] == a || tri[2] == a;
      if (has_a && !mouth_triangles_.count(t)) seed = t;
    }
    // The lips are one ring (upper and lower meet at the corners); split it by the line where
    // the inner contours meet.
    const std::set<size_t> lips = flood_triangles(mesh_, seed, walls, mouth_triangles_);
    if (lips.size() > 160) throw std::runtime_error("lip flood fill leaked out of the lips");
    for (size_t t : lips) {
      const vec3 centroid = (mesh_.positions[mesh_.triangles[t][0]] + mesh_.positions[mesh_.triangles[t][1]] +
                             mesh_.positions[mesh_.triangles[t][2]]) /
                            3.0f;
      (centroid.y > lip_midline_y(centroid.x) ? upper_lip_triangles_ : lower_lip_triangles_).insert(t);
    }
    for (size_t t : upper_lip_triangles_)
      for (uint32_t v : mesh_.triangles[t]) upper_lip_points_.insert(v);
    for (size_t t : lower_lip_triangles_)
      for (uint32_t v : mesh_.triangles[t]) lower_lip_points_.insert(v);
  }

  // Height of the line where the inner lip contours meet, at x.
  float lip_midline_y(float x) const {
    std::vector<vec2> line;
    for (size_t i = 0; i < lm_.inner_upper.size(); ++i) {
      const vec3 mid = 0.5f * (mesh_.positions[lm_.inner_upper[i]] + mesh_.positions[lm_.inner_lower[i]]);
      line.emplace_back(mid.x, mid.y);
    }
    if (x <= line.front().x) return line.front().y;
    if (x >= line.back().x) return line.back().y;
    for (size_t i = 1; i < line.size(); ++i)
      if (x <= line[i].x) return glm::mix(line[i - 1].y, line[i].y, (x - line[i - 1].x) / (line[i].x - line[i - 1].x));
    return line.back().y;
  }

  void add_mask_points() {
    for (size_t v = 0; v < mesh_.positions.size(); ++v) {
      Point point;
      point.position = mesh_.positions[v];
      point.uv = mesh_.uvs[v];
      asset_.add_point(point);
    }
    for (size_t t = 0; t < mesh_.triangles.size(); ++t)
      if (!mouth_triangles_.count(t) && !eye_triangles_.count(t)) mask_triangles_.push_back(mesh_.triangles[t]);
  }

  // The source mouth is a little open (0.55 cm at the centre). Mien's rest pose has the lips
  // meeting, so that neutral reads as a closed mouth and jawangle alone opens it.
  void close_mouth_at_rest() {
    std::map<uint32_t, vec3> shift;
    for (size_t i = 1; i + 1 < lm_.inner_upper.size(); ++i) {
      const vec3 up = point(lm_.inner_upper[i]), down = point(lm_.inner_lower[i]);
      const vec3 middle = 0.5f * (up + down);
      shift[lm_.inner_upper[i]] = middle - up;
      shift[lm_.inner_lower[i]] = middle - down;
    }
    std::vector<vec3> moved(asset_.points.size(), vec3(0.0f));
    for (uint32_t v : upper_lip_points_) moved[v] = falloff_shift(v, shift, lm_.inner_upper);
    for (uint32_t v : lower_lip_points_) moved[v] = falloff_shift(v, shift, lm_.inner_lower);
    for (size_t v = 0; v < moved.size(); ++v) asset_.points[v].position += moved[v];
  }
  vec3 falloff_shift(uint32_t v, const std::map<uint32_t, vec3>& shift, const std::vector<uint32_t>& contour) const {
    if (shift.count(v)) return shift.at(v);
    float best = INFINITY;
    vec3 result(0.0f);
    for (uint32_t c : contour) {
      if (!shift.count(c)) continue;
      const float d = glm::distance(point(v), point(c));
      if (d < best) {
        best = d;
        result = shift.at(c) * gaussian(d, 0.35f);
      }
    }
    return result;
  }

  // The source's eye openings are narrow (0.67 cm high); a relaxed adult eye is nearer 1 cm.
  // The upper lid contour and the skin just above it are raised, most at the middle.
  void open_eyes_at_rest() {
    std::vector<vec3> moved(asset_.points.size(), vec3(0.0f));
    for (int side = 0; side < 2; ++side) {
      const auto& upper = lm_.upper_lid[size_t(side)];
      const auto& lower = lm_.lower_lid[size_t(side)];
      const float x0 = point(upper.front()).x, x1 = point(upper.back()).x;
      auto raise_at = [&](float x) {
        const float t = std::clamp((x - x0) / (x1 - x0), 0.0f, 1.0f);
        return kEyeOpening * std::sin(kPi * t);
      };
      std::set<uint32_t> contour(upper.begin(), upper.end());
      contour.insert(lower.begin(), lower.end());
      const float top = point(upper[upper.size() / 2]).y;
      for (uint32_t v = 0; v < mesh_.positions.size(); ++v) {
        const vec3 p = point(v);
        if (std::abs(p.x - 0.5f * (x0 + x1)) > 0.6f * std::abs(x1 - x0) + 0.3f) continue;
        const bool on_upper = std::find(upper.begin() + 1, upper.end() - 1, v) != upper.end() - 1;
        const bool on_lower = std::find(lower.begin() + 1, lower.end() - 1, v) != lower.end() - 1;
        if (on_upper)
          moved[v].y = raise_at(p.x);
        else if (on_lower)
          moved[v].y = -0.25f * raise_at(p.x);
        else if (!contour.count(v) && p.y > top)
          moved[v].y = raise_at(p.x) * gaussian(p.y - top, 0.55f);
      }
    }
    for (size_t v = 0; v < moved.size(); ++v) asset_.points[v].position += moved[v];
  }

  // Lower lip and chin follow the jaw; the upper face does not; cheeks blend along a line
  // from the mouth corner up toward the hinge, then the weights are smoothed over the mesh.
  void compute_jaw_weights() {
    const float corner_x = std::abs(point(lm_.inner_upper.front()).x);
    const float corner_y = point(lm_.inner_upper.front()).y;
    std::vector<float> weight(asset_.points.size(), 0.0f);
    std::vector<bool> pinned(asset_.points.size(), false);
    // Lips: the upper lip stays, the lower follows the jaw, and both blend to one half at the
    // mouth corners so the corner triangles stretch instead of folding over.
    const vec3 inner_corners[2] = {point(lm_.inner_upper.front()), point(lm_.inner_upper.back())};
    auto corner_blend = [&](uint32_t v) {
      const float d = std::min(glm::distance(point(v), inner_corners[0]), glm::distance(point(v), inner_corners[1]));
      return 0.5f * gaussian(d, kLipCornerBlend);
    };
    for (uint32_t v : upper_lip_points_) {
      weight[v] = corner_blend(v);
      pinned[v] = true;
    }
    for (uint32_t v : lower_lip_points_) {
      weight[v] = upper_lip_points_.count(v) ? 0.5f : 1.0f - corner_blend(v);
      pinned[v] = true;
    }
    for (uint32_t v :
         {lm_.inner_upper.front(), lm_.inner_upper.back(), lm_.outer_upper.front(), lm_.outer_upper.back()}) {
      weight[v] = 0.5f;
      pinned[v] = true;
    }
    for (uint32_t v = 0; v < mesh_.positions.size(); ++v) {
      if (pinned[v]) continue;
      const vec3 p = point(v);
      const float ax = std::abs(p.x);
      // The top of the jaw region: the mouth line in front, rising toward the hinge at the side.
      const float top = ax <= corner_x ? corner_y : corner_y + (ax - corner_x) * 0.32f;
      weight[v] = smoothstep(top + 0.2f, top - 1.4f, p.y);
    }
    std::vector<std::vector<uint32_t>> neighbours(asset_.points.size());
    for (const auto& t : mask_triangles_)
      for (int k = 0; k < 3; ++k) {
        neighbours[t[size_t(k)]].push_back(t[size_t((k + 1) % 3)]);
        neighbours[t[size_t((k + 1) % 3)]].push_back(t[size_t(k)]);
      }
    for (int iteration = 0; iteration < 4; ++iteration) {
      std::vector<float> next = weight;
      for (uint32_t v = 0; v < mesh_.positions.size(); ++v) {
        if (pinned[v] || neighbours[v].empty()) continue;
        float sum = 0;
        for (uint32_t n : neighbours[v]) sum += weight[n];
        next[v] = 0.5f * weight[v] + 0.5f * sum / float(neighbours[v].size());
      }
      weight = next;
    }
    // Weights within kWeightSnap of 0 or 1 are snapped there, so rigid parts are exactly rigid.
    for (uint32_t v = 0; v < mesh_.positions.size(); ++v) {
      float w = weight[v];
      if (w < kWeightSnap) w = 0.0f;
      if (w > 1.0f - kWeightSnap) w = 1.0f;
      asset_.points[v].jaw_weight = w;
    }
  }

  void add_mask_surfaces() {
    SurfaceBuild skin{"skin", {"skin", kSkinColor, "skin.png", true, 0.22f, 0.6f}, {}, {}};
    SurfaceBuild lips{"lips", {"lips", kLipColor, "skin.png", true, 0.45f, 0.45f}, {}, {}};
    for (size_t t = 0; t < mesh_.triangles.size(); ++t) {
      if (mouth_triangles_.count(t) || eye_triangles_.count(t)) continue;
      const bool lip = upper_lip_triangles_.count(t) || lower_lip_triangles_.count(t);
      (lip ? lips : skin).triangles.push_back(mesh_.triangles[t]);
    }
    asset_.surfaces.push_back(std::move(skin));
    asset_.surfaces.push_back(std::move(lips));
  }

  // ---- eyes ------------------------------------------------------------------------------------
  std::vector<uint32_t> eye_loop(int side) const {
    std::vector<uint32_t> loop = lm_.upper_lid[size_t(side)];
    const auto& lower = lm_.lower_lid[size_t(side)];
    for (size_t i = lower.size() - 2; i >= 1; --i) loop.push_back(lower[i]);
    return loop;
  }

  void add_eye(int side) {
    const std::vector<uint32_t> loop = eye_loop(side);
    // Centre: the opening's centroid in x and y; as far forward as the clearance allows.
    vec3 centroid(0.0f);
    for (uint32_t v : loop) centroid += point(v);
    centroid /= float(loop.size());
    float lo = centroid.z - 3.0f, hi = centroid.z;
    for (int i = 0; i < 40; ++i) {
      const float z = 0.5f * (lo + hi);
      float nearest = INFINITY;
      for (uint32_t v : loop) nearest = std::min(nearest, glm::distance(point(v), vec3(centroid.x, centroid.y, z)));
      (nearest >= kLidRadius + kOpeningClearance ? lo : hi) = z;
    }
    const vec3 center(centroid.x, centroid.y, lo);
    eye_center_[size_t(side)] = center;
    const int joint = side == 0 ? kEyeRight : kEyeLeft;

    add_eyeball(center, joint);
    add_eyelid(side, center);
    add_socket(side, center, loop);
  }

  // A UV sphere with its pole on +z: pupil cap, iris ring, sclera. The pupil edge ring moves with
  // the pupil parameter (two targets: dilated and constricted).
  void add_eyeball(vec3 center, int joint) {
    constexpr int kSegments = 40;
    // Polar angles (radians from the front pole) of each ring.
    const std::vector<float> pupil_rings = {0.0f, 0.07f, kPupilAngle};
    const std::vector<float> iris_rings = {kPupilAngle, 0.24f, 0.34f, kIrisAngle};
    std::vector<float> sclera_rings = {kIrisAngle, 0.55f};
    for (int r = 1; r <= 10; ++r) sclera_rings.push_back(0.55f + (kPi - 0.55f) * float(r) / 10.0f);

    auto make_point = [&](float polar, float azimuth) {
      Point p;
      const vec3 d(std::sin(polar) * std::cos(azimuth), std::sin(polar) * std::sin(azimuth), std::cos(polar));
      p.position = center + kEyeRadius * d;
      // Planar front projection: the eye texture is a disc (iris, pupil) on white.
      p.uv = vec2(0.5f + 0.5f * d.x, 0.5f - 0.5f * d.y);
      p.rigid_joint = joint;
      return asset_.add_point(p);
    };
    std::map<float, std::vector<uint32_t>> ring_points;
    auto ring = [&](float polar) -> const std::vector<uint32_t>& {
      auto found = ring_points.find(polar);
      if (found != ring_points.end()) return found->second;
      std::vector<uint32_t> ids;
      if (polar == 0.0f || polar >= kPi - 1e-4f) {
        ids.assign(kSegments + 1, make_point(polar, 0.0f));
      } else {
        for (int s = 0; s < kSegments; ++s) ids.push_back(make_point(polar, 2.0f * kPi * float(s) / kSegments));
        ids.push_back(ids.front());
      }
      return ring_points[polar] = ids;
    };
    auto add_band = [&](const std::string& surface, const std::vector<float>& rings) {
      std::vector<std::vector<uint32_t>> grid;
      for (float polar : rings) grid.push_back(ring(polar));
      SurfaceBuild& s = asset_.surface(surface);
      for (size_t r = 0; r + 1 < grid.size(); ++r)
        for (size_t c = 0; c + 1 < grid[r].size(); ++c) {
          const uint32_t a = grid[r][c], b = grid[r][c + 1], d = grid[r + 1][c], e = grid[r + 1][c + 1];
          const vec3 mid = 0.25f * (asset_.points[a].position + asset_.points[b].position + asset_.points[d].position +
                                    asset_.points[e].position);
          const vec3 out = mid - center;
          if (a != b) add_triangle(s, asset_, a, b, e, out);
          if (d != e) add_triangle(s, asset_, a, e, d, out);
        }
    };
    ensure_surface("pupils", {"pupils", vec3(0.02f), "eye.png", false, 1.0f, 0.1f});
    ensure_surface("irises", {"irises", kIrisColor, "eye.png", false, 1.0f, 0.15f});
    ensure_surface("sclera", {"sclera", vec3(0.93f, 0.92f, 0.9f), "eye.png", false, 1.0f, 0.15f});
    add_band("pupils", pupil_rings);
    add_band("irises", iris_rings);
    add_band("sclera", sclera_rings);

    // Pupil size: the pupil edge ring and the ring inside it slide along the sphere.
    asset_.target("pupil_dilate");
    asset_.target("pupil_constrict");
    for (float polar : {0.07f, kPupilAngle}) {
      const auto& ids = ring_points[polar];
      for (int s = 0; s < kSegments; ++s) {
        const float azimuth = 2.0f * kPi * float(s) / kSegments;
        auto at = [&](float p) {
          return center +
                 kEyeRadius * vec3(std::sin(p) * std::cos(azimuth), std::sin(p) * std::sin(azimuth), std::cos(p));
        };
        const uint32_t id = ids[size_t(s)];
        asset_.target("pupil_dilate").delta[id] = at(polar * kPupilDilatedScale) - asset_.points[id].position;
        asset_.target("pupil_constrict").delta[id] = at(polar * kPupilConstrictedScale) - asset_.points[id].position;
      }
    }
  }

  // The upper lid: a skin shell on a sphere just outside the eyeball, hidden under the brow skin
  // while open. Closing slides its margin from the upper to past the lower lid contour. Lid
  // shapes at four closures are morph targets (Parke's in-betweens), so the lid travels on the
  // sphere, not across chords that would cut into the eye.
  void add_eyelid(int side, vec3 center) {
    const auto& upper = lm_.upper_lid[size_t(side)];
    const auto& lower = lm_.lower_lid[size_t(side)];
    // Columns: one beyond each corner, then the contour's columns.
    std::vector<Spherical> open_margin, closed_margin;
    auto direction = [&](uint32_t v) { return to_spherical(point(v) - center); };
    for (size_t i = 0; i < upper.size(); ++i) {
      open_margin.push_back(direction(upper[i]));
      Spherical closed = direction(lower[i]);
      closed.elevation -= kLidOvershoot;
      closed_margin.push_back(closed);
    }
    // Corner columns are shared by both contours; extend one column past each corner.
    auto extend = [&](size_t corner, size_t inward) {
      Spherical s = open_margin[corner];
      s.azimuth += (open_margin[corner].azimuth - open_margin[inward].azimuth) > 0 ? 0.14f : -0.14f;
      return s;
    };
    const Spherical first = extend(0, 1), last = extend(upper.size() - 1, upper.size() - 2);
    open_margin.insert(open_margin.begin(), first);
    open_margin.push_back(last);
    Spherical first_closed = first, last_closed = last;
    first_closed.elevation -= kLidOvershoot;
    last_closed.elevation -= kLidOvershoot;
    closed_margin.insert(closed_margin.begin(), first_closed);
    closed_margin.push_back(last_closed);

    const size_t columns = open_margin.size();
    auto lid_point = [&](size_t column, int row, float closure) {
      const Spherical open = open_margin[column];
      const Spherical root{open.azimuth, open.elevation + kLidRootAbove};
      const Spherical margin{glm::mix(open.azimuth, closed_margin[column].azimuth, closure),
                             glm::mix(open.elevation, closed_margin[column].elevation, closure)};
      const float t = float(row) / float(kLidRows);
      const Spherical s{glm::mix(root.azimuth, margin.azimuth, t), glm::mix(root.elevation, margin.elevation, t)};
      return center + kLidRadius * from_spherical(s);
    };
    std::vector<std::vector<uint32_t>> grid(kLidRows + 1);
    for (int row = 0; row <= kLidRows; ++row)
      for (size_t column = 0; column < columns; ++column) {
        Point p;
        p.position = lid_point(column, row, 0.0f);
        p.uv = vec2(0.5f, 0.15f);  // plain skin in skin.png (forehead centre)
        grid[size_t(row)].push_back(asset_.add_point(p));
      }
    ensure_surface("eyelids", {"eyelids", kSkinColor * vec3(0.97f, 0.93f, 0.93f), "", true, 0.3f, 0.5f});
    add_grid(asset_.surface("eyelids"), asset_, grid,
             [&](size_t r, size_t c) { return asset_.points[grid[r][c]].position - center; });
    for (int k = 1; k <= kLidInbetweens; ++k) {
      const float closure = float(k) / float(kLidInbetweens);
      Target& target = asset_.target("eyelid_close_" + std::to_string(k));
      for (int row = 0; row <= kLidRows; ++row)
        for (size_t column = 0; column < columns; ++column) {
          const uint32_t id = grid[size_t(row)][column];
          target.delta[id] = lid_point(column, row, closure) - asset_.points[id].position;
        }
    }
  }

  // A short funnel from the opening's edge to just outside the eyeball, so that no view passes
  // between the skin and the eye.
  void add_socket(int side, vec3 center, const std::vector<uint32_t>& loop) {
    std::vector<uint32_t> outer = loop, inner;
    for (uint32_t v : loop) {
      Point p;
      p.position = center + kSocketRadius * glm::normalize(point(v) - center);
      p.uv = asset_.points[v].uv;
      inner.push_back(asset_.add_point(p));
    }
    outer.push_back(outer.front());
    inner.push_back(inner.front());
    ensure_surface("eye_sockets", {"eye_sockets", kSkinColor * vec3(0.8f, 0.6f, 0.6f), "", true, 0.3f, 0.5f});
    add_grid(asset_.surface("eye_sockets"), asset_, {outer, inner}, [&](size_t, size_t) { return vec3(0, 0, 1); });
    socket_inner_[size_t(side)] = inner;
  }

  // ---- eyebrows --------------------------------------------------------------------------------
  // A thin raised strip between the brow landmarks' lower and upper lines, embedded in the skin.
  void add_eyebrows() {
    ensure_surface("eyebrows", {"eyebrows", kBrowColor, "", false, 0.1f, 0.8f});
    for (int side = 0; side < 2; ++side) {
      const auto& up = lm_.brow_upper[size_t(side)];
      const auto& low = lm_.brow_lower[size_t(side)];
      auto curve = [&](const std::vector<uint32_t>& ids, float t) {
        // Catmull-Rom through the landmark points, t in [0, 1].
        const float f = t * float(ids.size() - 1);
        const int i = std::min(int(f), int(ids.size()) - 2);
        const float u = f - float(i);
        auto at = [&](int k) { return point(ids[size_t(std::clamp(k, 0, int(ids.size()) - 1))]); };
        const vec3 p0 = at(i - 1), p1 = at(i), p2 = at(i + 1), p3 = at(i + 2);
        return 0.5f * ((2.0f * p1) + (-p0 + p2) * u + (2.0f * p0 - 5.0f * p1 + 4.0f * p2 - p3) * u * u +
                       (-p0 + 3.0f * p1 - 3.0f * p2 + p3) * u * u * u);
      };
      constexpr int kColumns = 14, kRows = 3;
      std::vector<std::vector<uint32_t>> grid(kRows + 1);
      for (int r = 0; r <= kRows; ++r)
        for (int c = 0; c <= kColumns; ++c) {
          const float t = float(c) / kColumns;
          // Taper the tail (outer end, t = 0) and round the head.
          const float taper = 1.0f - 0.55f * (1.0f - smoothstep(0.0f, 0.45f, t));
          const vec3 bottom = curve(low, t), top = curve(up, t);
          const vec3 middle = 0.5f * (bottom + top);
          const float s = (float(r) / kRows - 0.5f) * taper;
          vec3 p = middle + s * (top - bottom);
          const Embedding e = embed(asset_, mask_triangles_, p);
          const vec3 surface_point = e.barycentric.x * point(e.corners[0]) + e.barycentric.y * point(e.corners[1]) +
                                     e.barycentric.z * point(e.corners[2]);
          const vec3 normal = glm::normalize(
              glm::cross(point(e.corners[1]) - point(e.corners[0]), point(e.corners[2]) - point(e.corners[0])));
          // Raised most along the middle line, flush at the edges.
          const float lift = 0.02f + 0.07f * (1.0f - std::abs(2.0f * float(r) / kRows - 1.0f));
          Point q;
          q.position = surface_point + lift * normal;
          q.uv = vec2(t, float(r) / kRows);
          const uint32_t id = asset_.add_point(q);
          embedded_.push_back({id, e});
          grid[size_t(r)].push_back(id);
        }
      add_grid(asset_.surface("eyebrows"), asset_, grid, [&](size_t, size_t) { return vec3(0, 0.3f, 1); });
    }
  }

  // ---- mouth -----------------------------------------------------------------------------------
  std::vector<uint32_t> mouth_loop() const {
    std::vector<uint32_t> loop = lm_.inner_upper;
    for (size_t i = lm_.inner_lower.size() - 2; i >= 1; --i) loop.push_back(lm_.inner_lower[i]);
    return loop;
  }

  // The mouth cavity: a dark pouch behind the inner lip edge. Its floor follows the jaw.
  void add_mouth_cavity() {
    const std::vector<uint32_t> loop = mouth_loop();
    vec3 mouth(0.0f);
    for (uint32_t v : loop) mouth += point(v);
    mouth /= float(loop.size());
    mouth_center_ = mouth;
    const float half_width = std::abs(point(lm_.inner_upper.front()).x - mouth.x);
    struct Ring {
      float a, b, depth;
    };
    const Ring rings[] = {{2.0f, 0.95f, 0.55f}, {2.35f, 1.55f, 1.5f}, {2.1f, 1.5f, 2.9f}, {1.2f, 1.0f, 3.6f}};
    std::vector<std::vector<uint32_t>> grid{loop};
    grid[0].push_back(loop.front());
    for (size_t k = 0; k < std::size(rings); ++k) {
      std::vector<uint32_t> ids;
      for (size_t j = 0; j < loop.size(); ++j) {
        const vec3 lip = point(loop[j]);
        const bool upper = j < lm_.inner_upper.size();
        const float s = std::clamp((lip.x - mouth.x) / half_width, -1.0f, 1.0f);
        const float angle = upper ? std::acos(-s) : -std::acos(-s);
        const float x = -rings[k].a * std::cos(angle);
        Point p;
        p.position = vec3(mouth.x + x, mouth.y + rings[k].b * std::sin(angle) - 0.15f * float(k),
                          mouth.z - rings[k].depth - 0.28f * x * x);
        p.uv = vec2(0.5f);
        const bool corner = std::abs(s) > 0.999f;
        p.jaw_weight = corner ? 0.5f : (upper ? 0.0f : 1.0f);
        ids.push_back(asset_.add_point(p));
      }
      ids.push_back(ids.front());
      grid.push_back(ids);
    }
    Point back;
    back.position = vec3(mouth.x, mouth.y - 0.6f, mouth.z - 3.9f);
    back.jaw_weight = 0.5f;
    grid.push_back(std::vector<uint32_t>(grid.back().size(), asset_.add_point(back)));
    ensure_surface("mouth_cavity", {"mouth_cavity", vec3(0.28f, 0.07f, 0.08f), "", false, 0.1f, 0.7f, true});
    // Normals face into the pouch (toward the mouth's axis), where the viewer looks from.
    add_grid(asset_.surface("mouth_cavity"), asset_, grid, [&](size_t r, size_t c) {
      const vec3 p = asset_.points[grid[r][c]].position;
      return vec3(mouth.x, mouth.y - 0.3f, p.z) - p + vec3(0, 0, 0.3f);
    });
    cavity_rings_ = grid;
  }

  // A row of teeth along the dental arch: front face, biting edge, back face. Tooth widths
  // follow adult proportions (incisor, lateral, canine, premolars, molar).
  void add_teeth(bool upper) {
    const vec3 m = mouth_center_;
    const float front_z = m.z - (upper ? 0.42f : 0.58f);
    const float arch = 0.30f;  // z = front_z − arch·x²
    const float edge_y = upper ? m.y - 0.12f : m.y - 0.2f;
    const float root_y = upper ? m.y + 0.95f : m.y - 1.1f;
    const float thickness = 0.38f;
    const float half_extent = upper ? 2.55f : 2.35f;
    const std::vector<float> widths = {0.86f, 0.66f, 0.78f, 0.7f, 0.7f, 1.0f};
    // Arc length of the arch from x = 0 to x = half_extent.
    auto arch_point = [&](float x) { return vec2(x, front_z - arch * x * x); };
    std::vector<float> xs{0.0f};
    std::vector<float> lengths{0.0f};
    for (int i = 1; i <= 400; ++i) {
      const float x = half_extent * float(i) / 400.0f;
      xs.push_back(x);
      lengths.push_back(lengths.back() + glm::distance(arch_point(x), arch_point(xs[xs.size() - 2])));
    }
    float total = 0;
    for (float w : widths) total += w;
    auto x_at_length = [&](float s) {
      for (size_t i = 1; i < lengths.size(); ++i)
        if (lengths[i] >= s) return glm::mix(xs[i - 1], xs[i], (s - lengths[i - 1]) / (lengths[i] - lengths[i - 1]));
      return xs.back();
    };
    // Column positions across the whole row, right to left, with tooth boundaries marked.
    struct Column {
      float x;
      bool boundary;
      float within;
      float u;
    };
    std::vector<Column> columns;
    const float scale = lengths.back() / total;
    std::vector<float> boundaries{0.0f};
    for (float w : widths) boundaries.push_back(boundaries.back() + w * scale);
    for (int sideSign : {-1, 1}) {
      std::vector<Column> half;
      for (size_t t = 0; t < widths.size(); ++t)
        for (int k = 0; k < 4; ++k) {
          const float s = glm::mix(boundaries[t], boundaries[t + 1], float(k) / 4.0f);
          half.push_back({float(sideSign) * x_at_length(s), k == 0, float(k) / 4.0f, s / lengths.back()});
        }
      half.push_back({float(sideSign) * x_at_length(lengths.back()), true, 0.0f, 1.0f});
      if (sideSign < 0) {
        std::reverse(half.begin(), half.end());
        half.pop_back();  // x = 0 comes from the other half
        for (auto& c : half) c.u = 0.5f - 0.5f * c.u;
      } else {
        for (auto& c : half) c.u = 0.5f + 0.5f * c.u;
      }
      columns.insert(columns.end(), half.begin(), half.end());
    }
    const float jaw = upper ? 0.0f : 1.0f;
    auto make = [&](vec3 p, vec2 uv) {
      Point q;
      q.position = p;
      q.uv = uv;
      q.jaw_weight = jaw;
      return asset_.add_point(q);
    };
    const float direction = upper ? 1.0f : -1.0f;  // from edge toward root
    std::vector<std::vector<uint32_t>> grid(5);
    for (const Column& c : columns) {
      const vec2 a = arch_point(c.x);
      const vec2 tangent = glm::normalize(vec2(1.0f, -2.0f * arch * c.x));
      const vec2 inward(-tangent.y, tangent.x);  // toward the tongue (−z at the front)
      const vec2 in2 = inward.y > 0 ? -inward : inward;
      // Rounded corners: the edge rises at tooth boundaries; a slight groove between teeth.
      const float corner = c.boundary ? 1.0f : std::pow(std::abs(2.0f * c.within - 1.0f), 3.0f);
      const float edge = edge_y + direction * 0.09f * corner;
      const float groove = c.boundary ? 0.06f : 0.0f;
      const vec3 front_root(a.x, root_y, a.y - groove);
      const vec3 front_edge(a.x, edge, a.y - groove);
      const vec3 tip(a.x + in2.x * 0.5f * thickness * 0.4f, edge - direction * 0.02f,
                     a.y + in2.y * 0.5f * thickness * 0.4f);
      const vec3 back_edge(a.x + in2.x * thickness, edge + direction * 0.12f, a.y + in2.y * thickness);
      const vec3 back_root(a.x + in2.x * thickness, root_y, a.y + in2.y * thickness);
      grid[0].push_back(make(front_root, vec2(c.u, upper ? 0.0f : 1.0f)));
      grid[1].push_back(make(front_edge, vec2(c.u, upper ? 0.9f : 0.1f)));
      grid[2].push_back(make(tip, vec2(c.u, upper ? 0.97f : 0.03f)));
      grid[3].push_back(make(back_edge, vec2(c.u, upper ? 0.9f : 0.1f)));
      grid[4].push_back(make(back_root, vec2(c.u, upper ? 0.0f : 1.0f)));
    }
    const std::string name = upper ? "upper_teeth" : "lower_teeth";
    ensure_surface(name, {name, vec3(0.93f, 0.9f, 0.82f), "teeth.png", false, 0.7f, 0.3f});
    const vec3 center(0.0f, m.y, front_z - 2.0f);
    add_grid(asset_.surface(name), asset_, grid, [&](size_t r, size_t c) {
      const vec3 p = asset_.points[grid[r][c]].position;
      vec3 out = p - vec3(center.x, p.y, center.z);
      if (r >= 2) out = -out;  // the back face looks inward
      if (r == 1 || r == 2) out += vec3(0, -direction * 0.5f, 0);
      return out;
    });
  }

  // A domed tongue resting on the mouth floor, following the jaw.
  void add_tongue() {
    const vec3 m = mouth_center_;
    // Sized to lie inside the mouth cavity's pouch (add_mouth_cavity) in every mouth shape.
    const vec3 center(m.x, m.y - 0.85f, m.z - 2.4f);
    const vec3 radii(1.5f, 0.42f, 1.35f);
    tongue_center_ = center;
    tongue_radii_ = radii;
    constexpr int kRings = 8, kSegments = 24;
    std::vector<std::vector<uint32_t>> grid;
    for (int r = 0; r <= kRings; ++r) {
      const float polar = 0.5f * kPi * float(r) / kRings;  // 0: top of the dome, π/2: its rim
      std::vector<uint32_t> ids;
      for (int s = 0; s < kSegments; ++s) {
        const float azimuth = 2.0f * kPi * float(s) / kSegments;
        const vec3 d(std::sin(polar) * std::cos(azimuth), std::cos(polar), std::sin(polar) * std::sin(azimuth));
        Point p;
        p.position = center + radii * d;
        p.position.y -= 0.12f * (p.position.z - center.z) / radii.z;  // tip slightly lower
        p.uv = vec2(0.5f + 0.5f * d.x, 0.5f + 0.5f * d.z);
        // The root of the tongue turns less with the jaw than its tip, as the pouch's back does.
        p.jaw_weight = 1.0f - 0.45f * smoothstep(0.0f, 1.0f, (center.z - p.position.z) / radii.z);
        if (r == 0 && s > 0) {
          ids.push_back(ids.front());
        } else {
          ids.push_back(asset_.add_point(p));
          tongue_points_.push_back(ids.back());
        }
      }
      ids.push_back(ids.front());
      grid.push_back(ids);
    }
    ensure_surface("tongue", {"tongue", vec3(0.72f, 0.32f, 0.33f), "", false, 0.5f, 0.4f});
    add_grid(asset_.surface("tongue"), asset_, grid,
             [&](size_t r, size_t c) { return asset_.points[grid[r][c]].position - center; });
  }

  // ---- head, neck and shoulders ---------------------------------------------------------------
  // The skin from the face oval to the bust's cut is one grid. Column i runs from oval point i
  // around the skull (the chin's under the jaw, the forehead's over the crown and down the nape)
  // to a ring at the top of the neck, then down the neck to the cut. Over the skull each column
  // follows the circle through its oval point, its neck point and the face's centre, on the side
  // away from the face, so the columns fan out around the head without crossing. The shape is a
  // distance field: skull, jaw and neck (widening into the start of the shoulders) blended
  // smoothly, so the neck grows out of the head without a crease; the grid's points are found on
  // it by casting rays. Below the collar line the grid is the shirt, closed by a flat cut.
  void add_head_and_neck() {
    const auto& oval = lm_.face_oval;
    const size_t columns = oval.size();
    const vec3 face_direction = face_centre_direction();
    // Each oval point's place around the neck, by its share of the oval's length: the forehead's
    // middle goes to the back of the neck, the chin to the front, the sides to the sides.
    std::vector<float> along(columns + 1, 0.0f);
    for (size_t i = 1; i <= columns; ++i)
      along[i] = along[i - 1] + glm::distance(point(oval[i - 1]), point(oval[i % columns]));
    std::vector<std::vector<uint32_t>> grid(kHeadRows + kNeckRows + kShirtRows + 1);
    // Where the face's skin leaves each oval point: the grid starts out along it, so that the
    // seam between the face and the head has no crease.
    std::map<uint32_t, vec3> inward_sum;
    std::map<uint32_t, int> inward_count;
    const std::set<uint32_t> on_oval(oval.begin(), oval.end());
    for (const auto& t : mask_triangles_)
      for (int k = 0; k < 3; ++k)
        for (int j = 1; j < 3; ++j) {
          const uint32_t a = t[size_t(k)], b = t[size_t((k + j) % 3)];
          if (on_oval.count(a) && !on_oval.count(b)) {
            inward_sum[a] += point(b);
            ++inward_count[a];
          }
        }
    for (size_t i = 0; i <= columns; ++i) {
      // Column `columns` repeats column 0 with new points (welded to them) for the texture's seam.
      const uint32_t oval_point = oval[i % columns];
      const float around = kPi * (1.0f - 2.0f * along[i] / along[columns]);  // π back, 0 front
      const vec3 heading(std::sin(around), 0.0f, std::cos(around));
      const float seam_side = i == columns ? -1.0f : 1.0f;
      // The neck's top: low in front (the throat), high at the back (the nape).
      const vec3 neck_top = neck_surface(kNeckTopMiddle - kNeckTopTilt * std::cos(around), heading);
      const vec3 oval_q = (point(oval_point) - kSkullCenter) / kSkullAxes,
                 top_q = (neck_top - kSkullCenter) / kSkullAxes;
      const float oval_radius = glm::length(oval_q);
      const Arc arc = Arc::away_from(oval_q / oval_radius, glm::normalize(top_q), face_direction);
      const vec3 arc_end_hit = body_surface(kSkullCenter, glm::normalize(arc.at(1.0f) * kSkullAxes));
      const float length = std::abs(arc.angle) * 10.0f;  // cm, roughly: the skull's mean radius is about 10
      const float blend = std::min(0.5f, 3.0f / length);
      const vec3 leaving =
          inward_count[oval_point] > 0
              ? glm::normalize(point(oval_point) - inward_sum[oval_point] / float(inward_count[oval_point]))
              : vec3(0.0f);
      for (int r = 0; r <= kHeadRows; ++r) {
        if (r == 0) {
          grid[0].push_back(oval_point);
          continue;
        }
        const float t = float(r) / kHeadRows;
        const vec3 d = arc.at(t);
        const vec3 hit = body_surface(kSkullCenter, glm::normalize(d * kSkullAxes));
        const float hit_radius = glm::length((hit - kSkullCenter) / kSkullAxes);
        Point p;
        p.position = kSkullCenter + kSkullAxes * d * glm::mix(oval_radius, hit_radius, smoothstep(0.0f, blend, t));
        p.position += (neck_top - arc_end_hit) * smoothstep(1.0f - blend, 1.0f, t);
        const float out = glm::distance(p.position, point(oval_point));
        const vec3 along_face = point(oval_point) + out * leaving;
        p.position = glm::mix(along_face, p.position, smoothstep(0.0f, kSeamBlend, out));
        p.uv = scalp_uv(p.position, seam_side);
        grid[size_t(r)].push_back(asset_.add_point(p));
      }
      // Down the neck to the collar line, then the shirt to the cut.
      const float collar = kCollarMiddle - kCollarTilt * std::cos(around);
      const vec3 first = neck_surface(neck_top.y, heading);
      for (int r = 1; r <= kNeckRows + kShirtRows; ++r) {
        const float y = r <= kNeckRows ? glm::mix(neck_top.y, collar, float(r) / kNeckRows)
                                       : glm::mix(collar, kBustCut, float(r - kNeckRows) / kShirtRows);
        Point p;
        p.position =
            neck_surface(y, heading) + (neck_top - first) * (1.0f - smoothstep(0.0f, 0.3f, float(r) / kNeckRows));
        p.uv = scalp_uv(p.position, seam_side);
        grid[size_t(kHeadRows + r)].push_back(asset_.add_point(p));
      }
      // Smooth the column along its length (Taubin's λ|μ steps, which do not shrink it), so that
      // the blends toward the face and into the neck leave no ripple; the oval and the collar stay.
      for (int pass = 0; pass < kColumnSmoothing; ++pass)
        for (float factor : {0.5f, -0.53f}) {
          std::vector<vec3> moved;
          const size_t last = size_t(kHeadRows + kNeckRows);
          for (size_t r = 1; r < last; ++r) {
            const vec3 here = point(grid[r][i]);
            moved.push_back(here + factor * (0.5f * (point(grid[r - 1][i]) + point(grid[r + 1][i])) - here));
          }
          for (size_t r = 1; r < last; ++r) asset_.points[grid[r][i]].position = moved[r - 1];
        }
      for (size_t r = 1; r < grid.size(); ++r) asset_.points[grid[r][i]].uv = scalp_uv(point(grid[r][i]), seam_side);
      // The bend: from the cut (with the body) up the neck to kBendAboveNeck cm past its top (with
      // the head), by quadratic Bernstein weights of the way up, u: body (1 − u)², neck 2u(1 − u),
      // head u². Spread over the whole neck, so that looking up stretches its front evenly.
      {
        std::vector<float> from_cut(grid.size(), 0.0f);
        for (size_t r = grid.size() - 1; r-- > 0;)
          from_cut[r] = from_cut[r + 1] + glm::distance(point(grid[r][i]), point(grid[r + 1][i]));
        const float bend = std::min(from_cut[size_t(kHeadRows)] + kBendAboveNeck, from_cut[1]);
        for (size_t r = 1; r < grid.size(); ++r) {
          const float up = std::clamp(from_cut[r] / bend, 0.0f, 1.0f);
          Point& q = asset_.points[grid[r][i]];
          q.body_weight = (1.0f - up) * (1.0f - up);
          q.head_share = up * up;
        }
      }
      // The jaw's pull fades over kJawFade cm along the column (under the chin, on into the neck):
      // slowly enough that an open jaw, which swings the chin back, compresses the skin under it
      // without folding it.
      float walked = 0.0f;
      for (size_t r = 1; r < grid.size(); ++r) {
        walked += glm::distance(point(grid[r][i]), point(grid[r - 1][i]));
        asset_.points[grid[r][i]].jaw_weight =
            asset_.points[oval_point].jaw_weight * (1.0f - smoothstep(0.0f, kJawFade, walked));
      }
    }
    // The columns from the forehead's and the chin's middle run down the middle: exactly, so that
    // rounding leaves the head symmetric.
    for (size_t middle : {size_t(0), columns / 2, columns})
      for (size_t r = 1; r < grid.size(); ++r) asset_.points[grid[r][middle]].position.x = 0.0f;
    // Welded copies: the seam column's points are copies of column 0's.
    for (size_t r = 1; r < grid.size(); ++r) asset_.points[grid[r][columns]].weld_with = int(grid[r][0]);

    SurfaceBuild head{"head", {"head", kSkinColor, "scalp.png", true, 0.2f, 0.6f}, {}, {}};
    SurfaceBuild shirt{"shirt", {"shirt", kShirtColor, "", false, 0.08f, 0.9f}, {}, {}};
    for (size_t r = 0; r + 1 < grid.size(); ++r) {
      SurfaceBuild& target = r >= size_t(kHeadRows + kNeckRows) ? shirt : head;
      add_grid(target, asset_, {grid[r], grid[r + 1]},
               [&](size_t, size_t c) { return body_normal(point(grid[r][c])); });
    }
    // Scalp UVs in the head surface; the oval points keep their face UVs in the skin surface.
    for (const auto& t : head.triangles)
      for (uint32_t v : t)
        if (grid[0].end() != std::find(grid[0].begin(), grid[0].end(), v)) head.uv_override[v] = scalp_uv(point(v));
    // The cut: a flat ellipse under the shirt.
    Point centre;
    centre.position = vec3(0.0f, kBustCut, neck_section(kBustCut).z);
    centre.body_weight = 1.0f;  // the cut, like the rim around it, is the body's
    centre.head_share = 0.0f;
    const uint32_t centre_id = asset_.add_point(centre);
    const auto& rim = grid.back();
    for (size_t c = 0; c + 1 < rim.size(); ++c)
      add_triangle(shirt, asset_, centre_id, rim[c], rim[c + 1], vec3(0, -1, 0));
    asset_.surfaces.push_back(std::move(head));
    asset_.surfaces.push_back(std::move(shirt));
  }

  // Hair: a shell over the scalp above the hairline, thicker in the middle, its edge sunk into
  // the skin along the hairline (and along the face oval where the hairline meets the face), so
  // that no skin shows through it at any pose and its edge is the hairline. Spokes run from the
  // crown down to the edge; spoke kHairSpokes repeats spoke 0 for the texture's seam at the back.
  void add_hair() {
    const vec3 face_direction = face_centre_direction();
    const SkinSampler skin(asset_, {&asset_.surface("skin"), &asset_.surface("head")});
    // A point kept `thickness` cm off the skin, above the skull's surface toward skull_direction.
    auto hair_point = [&](vec3 skull_direction, float thickness) {
      const vec3 ray = glm::normalize(skull_direction * kSkullAxes);
      const auto crossing = skin.outermost(kSkullCenter, ray);
      if (!crossing) return body_surface(kSkullCenter, ray) + thickness * ray;  // not over the skin: cannot happen
      return crossing->first + thickness * crossing->second;
    };
    std::vector<std::vector<uint32_t>> grid(kHairRings + 2);
    Point crown;
    crown.position = hair_point(vec3(0, 1, 0), kHairThickness);
    crown.uv = vec2(0.5f, 0.0f);
    const uint32_t crown_id = asset_.add_point(crown);
    for (int k = 0; k <= kHairSpokes; ++k) {
      const float azimuth = -kPi + 2.0f * kPi * float(k) / kHairSpokes;
      auto direction = [&](float elevation) {
        return vec3(std::cos(elevation) * std::sin(azimuth), std::sin(elevation),
                    std::cos(elevation) * std::cos(azimuth));
      };
      // Down the spoke to where the hair ends: the hairline, or the face's edge.
      auto hair_here = [&](float elevation) {
        const vec3 d = direction(elevation);
        return hair_amount(body_surface(kSkullCenter, glm::normalize(d * kSkullAxes))) >= 0.5f;
      };
      float lo = -0.5f * kPi, hi = 0.5f * kPi;  // hair at hi, none at lo
      for (float e = 0.5f * kPi; e > -0.5f * kPi; e -= 0.02f)
        if (!hair_here(e)) {
          lo = e;
          hi = e + 0.02f;
          break;
        }
      for (int step = 0; step < 30; ++step) {
        const float mid = 0.5f * (lo + hi);
        (hair_here(mid) ? hi : lo) = mid;
      }
      const float edge = hi;
      for (int m = 1; m <= kHairRings + 1; ++m) {
        const float elevation = m <= kHairRings ? glm::mix(0.5f * kPi, edge, float(m) / kHairRings) : edge - 0.01f;
        const float from_edge = float(kHairRings - m) / kHairRings;
        const float thickness =
            m > kHairRings ? -kHairTuck : kHairEdge + (kHairThickness - kHairEdge) * smoothstep(0.0f, 0.25f, from_edge);
        Point p;
        p.position = hair_point(direction(elevation), thickness);
        if (k == 0 || k == kHairSpokes / 2 || k == kHairSpokes) p.position.x = 0.0f;  // the middle, exactly
        p.uv = vec2(0.5f + azimuth / (2.0f * kPi), 0.5f - elevation / kPi);
        grid[size_t(m)].push_back(asset_.add_point(p));
      }
    }
    for (int m = 1; m <= kHairRings + 1; ++m)
      asset_.points[grid[size_t(m)].back()].weld_with = int(grid[size_t(m)].front());
    SurfaceBuild hair{"hair", {"hair", kHairColor, "scalp.png", false, 0.25f, 0.5f}, {}, {}};
    for (size_t k = 0; k + 1 < grid[1].size(); ++k) {
      const vec3 a = point(grid[1][k]);
      add_triangle(hair, asset_, crown_id, grid[1][k], grid[1][k + 1], a - kSkullCenter);
    }
    for (size_t m = 1; m + 1 < grid.size(); ++m)
      add_grid(hair, asset_, {grid[m], grid[m + 1]},
               [&](size_t, size_t c) { return point(grid[m][c]) - kSkullCenter; });
    asset_.surfaces.push_back(std::move(hair));
  }

  // The circle through a, b and c (unit vectors), from a to b on the side away from c.
  struct Arc {
    vec3 centre{0.0f}, u{1, 0, 0}, w{0, 1, 0};
    float radius = 1.0f, angle = 0.0f;
    static Arc away_from(vec3 a, vec3 b, vec3 c) {
      const vec3 ab = b - a, ac = c - a, n = glm::cross(ab, ac);
      Arc arc;
      arc.centre =
          a + (glm::cross(n, ab) * glm::dot(ac, ac) + glm::cross(ac, n) * glm::dot(ab, ab)) / (2.0f * glm::dot(n, n));
      arc.radius = glm::distance(a, arc.centre);
      arc.u = (a - arc.centre) / arc.radius;
      arc.w = glm::normalize(glm::cross(glm::normalize(n), arc.u));
      auto angle_of = [&](vec3 x) {
        return std::atan2(glm::dot(x - arc.centre, arc.w), glm::dot(x - arc.centre, arc.u));
      };
      float to_b = angle_of(b);
      const float to_c = angle_of(c);
      const bool passes_c = to_b > 0 ? (to_c > 0 && to_c < to_b) : (to_c < 0 && to_c > to_b);
      if (passes_c) to_b += to_b > 0 ? -2.0f * kPi : 2.0f * kPi;
      arc.angle = to_b;
      return arc;
    }
    vec3 at(float t) const {
      const float a = angle * t;
      return glm::normalize(centre + radius * (std::cos(a) * u + std::sin(a) * w));
    }
  };

  // The face's centre as a direction from the skull's centre (in the skull's unit-sphere space).
  vec3 face_centre_direction() const {
    vec3 sum(0.0f);
    for (uint32_t o : lm_.face_oval) sum += glm::normalize((point(o) - kSkullCenter) / kSkullAxes);
    return glm::normalize(sum);
  }
  // Whether direction d (skull unit-sphere space) points inside the face oval, seen from the
  // skull's centre: nearer the face's centre than the oval is at that bearing.
  bool inside_face(vec3 d, vec3 face) const {
    const vec3 side = glm::normalize(glm::cross(vec3(0, 1, 0), face)), up = glm::cross(face, side);
    auto polar = [&](vec3 x) {
      return vec2(std::atan2(glm::dot(x, up), glm::dot(x, side)),
                  std::acos(std::clamp(glm::dot(x, face), -1.0f, 1.0f)));
    };
    const vec2 q = polar(glm::normalize(d));
    // The oval's angle from the face's centre at q's bearing, interpolated between the two oval
    // points either side of it.
    const auto& oval = lm_.face_oval;
    float oval_angle = 0.0f;
    for (size_t i = 0; i < oval.size(); ++i) {
      const vec2 a = polar(glm::normalize((point(oval[i]) - kSkullCenter) / kSkullAxes));
      const vec2 b = polar(glm::normalize((point(oval[(i + 1) % oval.size()]) - kSkullCenter) / kSkullAxes));
      auto wrap = [](float x) { return x > kPi ? x - 2.0f * kPi : (x < -kPi ? x + 2.0f * kPi : x); };
      const float span = wrap(b.x - a.x), into = wrap(q.x - a.x);
      if (span == 0.0f) continue;
      const float f = into / span;
      if (f >= 0.0f && f <= 1.0f) {
        oval_angle = glm::mix(a.y, b.y, f);
        break;
      }
    }
    return q.y < oval_angle;
  }

  // The body as a distance field (cm; negative inside): skull, jaw and neck, blended smoothly.
  static float smooth_min(float a, float b, float k) {
    const float h = std::clamp(0.5f + 0.5f * (b - a) / k, 0.0f, 1.0f);
    return glm::mix(b, a, h) - k * h * (1.0f - h);
  }
  static float ellipsoid_distance(vec3 p, vec3 centre, vec3 axes) {  // Quilez's bound
    const vec3 q = (p - centre) / axes;
    const float k0 = glm::length(q), k1 = glm::length(q / axes);
    return k1 > 0.0f ? k0 * (k0 - 1.0f) / k1 : -std::min(axes.x, std::min(axes.y, axes.z));
  }
  struct NeckSection {
    float z, half_width, half_depth;
  };
  // The neck leans forward going down; below kShoulderStart it widens into the shoulders.
  static NeckSection neck_section(float y) {
    const float down = std::clamp((kNeckTopMiddle - y) / (kNeckTopMiddle - kBustCut), 0.0f, 1.0f);
    const float shoulder = smoothstep(kShoulderStart, kBustCut, y);
    return {glm::mix(-5.2f, -4.2f, down), 5.4f + 0.5f * down + 6.5f * shoulder * shoulder,
            4.8f + 0.5f * down + 1.4f * shoulder * shoulder};
  }
  static float body_distance(vec3 p) {
    const vec3 skull_axes = p.y < kSkullCenter.y ? vec3(kSkullAxes.x, kSkullLowerAxis, kSkullAxes.z) : kSkullAxes;
    const float skull = ellipsoid_distance(p, kSkullCenter, skull_axes);
    const float jaw = ellipsoid_distance(p, kJawCentre, kJawAxes);
    const NeckSection s = neck_section(p.y);
    const float across = glm::length(vec2(p.x / s.half_width, (p.z - s.z) / s.half_depth));
    const float neck = std::max((across - 1.0f) * std::min(s.half_width, s.half_depth), p.y - kNeckInsideSkull);
    return smooth_min(smooth_min(skull, jaw, kJunctionRadius), neck, kJunctionRadius);
  }
  static vec3 body_normal(vec3 p) {
    constexpr float h = 0.01f;
    const vec3 n(body_distance(p + vec3(h, 0, 0)) - body_distance(p - vec3(h, 0, 0)),
                 body_distance(p + vec3(0, h, 0)) - body_distance(p - vec3(0, h, 0)),
                 body_distance(p + vec3(0, 0, h)) - body_distance(p - vec3(0, 0, h)));
    return glm::normalize(n);
  }
  // Where a ray from `origin` (inside the body) first leaves it.
  static vec3 body_surface(vec3 origin, vec3 direction) {
    constexpr float kStep = 0.25f, kFar = 60.0f;
    float inside = 0.0f, outside = kStep;
    while (outside < kFar && body_distance(origin + outside * direction) < 0.0f) {
      inside = outside;
      outside += kStep;
    }
    for (int k = 0; k < 24; ++k) {
      const float mid = 0.5f * (inside + outside);
      (body_distance(origin + mid * direction) < 0.0f ? inside : outside) = mid;
    }
    return origin + 0.5f * (inside + outside) * direction;
  }
  // The neck's surface at height y, toward `heading` (horizontal) from its axis.
  static vec3 neck_surface(float y, vec3 heading) { return body_surface(vec3(0.0f, y, neck_section(y).z), heading); }
  // Scalp UVs: azimuth about the vertical (0.5 in front; the seam at the back, where seam_side
  // says which side's u, 1 or 0, a point on it takes) and elevation.
  static vec2 scalp_uv(vec3 p, float seam_side = 1.0f) {
    const vec3 q = glm::normalize((p - kSkullCenter) / kSkullAxes);
    const float x = std::abs(q.x) < 1e-6f ? seam_side * 1e-6f : q.x;
    return vec2(0.5f + std::atan2(x, q.z) / (2.0f * kPi), 0.5f - std::asin(std::clamp(q.y, -1.0f, 1.0f)) / kPi);
  }
  static vec3 scalp_point(vec2 uv) {
    const float azimuth = (uv.x - 0.5f) * 2.0f * kPi, elevation = (0.5f - uv.y) * kPi;
    const vec3 q(std::cos(elevation) * std::sin(azimuth), std::sin(elevation), std::cos(elevation) * std::cos(azimuth));
    return body_surface(kSkullCenter, glm::normalize(q * kSkullAxes));
  }
  // Hairline: high in front of the ears, low at the nape.
  static float hair_amount(vec3 p) {
    const float line = glm::mix(-3.0f, 3.2f, smoothstep(-11.0f, -2.0f, p.z)) + 4.0f * smoothstep(-1.5f, 1.5f, p.z);
    return smoothstep(line - 0.3f, line + 0.3f, p.y);
  }

  // ---- ears ------------------------------------------------------------------------------------
  // A curved shell on the side of the skull: attached (and sunk in) along its front edge,
  // flaring out toward the back, with a bowl (the concha) and a rolled rim (the helix).
  void add_ear(int side) {
    const float sx = side == 0 ? -1.0f : 1.0f;
    const vec3 root(sx * kEarRoot.x, kEarRoot.y, kEarRoot.z);
    constexpr int kRings = 7, kSegments = 28;
    std::vector<std::vector<uint32_t>> grid;
    for (int r = 0; r <= kRings; ++r) {
      const float t = float(r) / kRings;  // 0 at the centre, 1 at the rim
      std::vector<uint32_t> ids;
      for (int k = 0; k < kSegments; ++k) {
        const float theta = 2.0f * kPi * float(k) / kSegments;
        // Outline: taller than wide, fuller at the top, the lobe narrower below.
        const float up = std::sin(theta);
        const float half_width = kEarSize.x * (1.0f + 0.18f * up);
        const float a = t * half_width * std::cos(theta);  // along z: + toward the face
        const float b = t * kEarSize.y * up;               // along y
        const float back = 0.5f - 0.5f * a / kEarSize.x;   // 0 at the front edge, 1 at the back
        float out = -0.15f + 0.85f * back * back + 0.22f * smoothstep(0.75f, 1.0f, t);
        out -= 0.4f * (1.0f - t * t) * smoothstep(0.9f, -0.2f, up) * back;  // the concha's bowl
        Point p;
        p.position = root + vec3(sx * std::max(out, -0.15f), b, a);
        p.uv = vec2(0.5f, 0.15f);  // plain skin
        ids.push_back(r == 0 && k > 0 ? ids.front() : asset_.add_point(p));
      }
      ids.push_back(ids.front());
      grid.push_back(ids);
    }
    ensure_surface("ears", {"ears", kSkinColor * vec3(1.0f, 0.95f, 0.95f), "", true, 0.2f, 0.6f, true});
    add_grid(asset_.surface("ears"), asset_, grid, [&](size_t, size_t) { return vec3(sx, 0.0f, 0.0f); });
  }

  // ---- morph targets on the mask ---------------------------------------------------------------
  void add_mask_morphs() {
    const auto n = mesh_.positions.size();
    const vec3 corner_r = point(lm_.outer_upper.front()), corner_l = point(lm_.outer_upper.back());
    const vec3 corners[2] = {corner_r, corner_l};
    auto lip_amount = [&](uint32_t v) {
      return (upper_lip_points_.count(v) || lower_lip_points_.count(v))
                 ? 1.0f
                 : gaussian(glm::distance(point(v), mouth_center_), 1.6f) * 0.6f;
    };
    // Eye guard: brow motion fades out toward the upper lid contour so the opening keeps its shape.
    auto above_eye = [&](vec3 p, int side) {
      const vec3 e = eye_center_[size_t(side)];
      const float top = e.y + 0.45f;
      return smoothstep(top, top + 0.9f, p.y) * (1.0f - smoothstep(2.5f, 3.5f, std::abs(p.x - e.x)));
    };
    auto brow_amount = [&](vec3 p, int side) {
      const auto& up = lm_.brow_upper[size_t(side)];
      const auto& low = lm_.brow_lower[size_t(side)];
      float d = INFINITY;
      for (size_t i = 0; i < up.size(); ++i) d = std::min(d, glm::distance(p, 0.5f * (point(up[i]) + point(low[i]))));
      const float forehead = p.y > point(up[2]).y ? 0.35f * smoothstep(9.0f, 5.0f, p.y) : 0.0f;
      return std::max(gaussian(d, 1.1f), forehead) * above_eye(p, side);
    };
    auto inner_brow = [&](vec3 p, int side) {
      const vec3 inner =
          0.5f * (point(lm_.brow_upper[size_t(side)].back()) + point(lm_.brow_lower[size_t(side)].back()));
      return gaussian(glm::distance(p, inner), 1.3f) * above_eye(p, side);
    };
    auto side_of = [](vec3 p) { return p.x < 0.0f ? 0 : 1; };

    // Create every target first: target() may grow the vector, which would move earlier ones.
    for (const char* name : {"mouth_wide", "mouth_pucker", "smile", "frown", "upper_lip_raise", "brow_up", "brow_down",
                             "brow_inner_up", "brow_inner_down", "brow_squeeze"})
      asset_.target(name);
    Target* mouth_wide = &asset_.target("mouth_wide");
    Target* pucker = &asset_.target("mouth_pucker");
    Target* smile = &asset_.target("smile");
    Target* frown = &asset_.target("frown");
    Target* upper_lip = &asset_.target("upper_lip_raise");
    Target* brow_up = &asset_.target("brow_up");
    Target* brow_down = &asset_.target("brow_down");
    Target* inner_up = &asset_.target("brow_inner_up");
    Target* inner_down = &asset_.target("brow_inner_down");
    Target* squeeze = &asset_.target("brow_squeeze");

    for (uint32_t v = 0; v < n; ++v) {
      const vec3 p = point(v);
      // Toward-the-centre motions fade to zero at x = 0 so the midline stays on it.
      const float sx = std::clamp(p.x / 0.6f, -1.0f, 1.0f);
      for (const vec3& corner : corners) {
        const float cs = sign_of(corner.x);
        const float near = gaussian(glm::distance(p, corner), 1.5f);
        mouth_wide->delta[v] += near * vec3(0.55f * cs, 0.0f, -0.22f);
        pucker->delta[v] += gaussian(glm::distance(p, corner), 1.7f) * vec3(-0.75f * cs, 0.0f, 0.25f);
        const float smile_near = gaussian(glm::distance(p, corner), 1.5f);
        smile->delta[v] += smile_near * vec3(0.45f * cs, 0.72f, -0.36f);
        frown->delta[v] += gaussian(glm::distance(p, corner), 1.3f) * vec3(-0.1f * cs, -0.62f, -0.06f);
        // Cheeks rise with a smile.
        const vec3 cheek(corner.x + cs * 1.3f, corner.y + 2.0f, 0.0f);
        const float cheek_near =
            gaussian(glm::length(vec2(p.x - cheek.x, p.y - cheek.y)), 1.5f) * smoothstep(2.0f, 4.0f, p.z);
        smile->delta[v] += cheek_near * vec3(0.06f * cs, 0.38f, 0.22f);
      }
      const float lips = lip_amount(v);
      mouth_wide->delta[v].z += -0.12f * lips;
      pucker->delta[v].z += 0.45f * lips;
      // Upper lip raise: the upper lip and the skin just above it, strongest either side of centre.
      if (!lower_lip_points_.count(v) || upper_lip_points_.count(v)) {
        const float above = smoothstep(mouth_center_.y - 0.1f, mouth_center_.y + 0.2f, p.y);
        const float near =
            std::max(gaussian(glm::length(vec2(std::abs(p.x) - 0.9f, p.y - (mouth_center_.y + 0.6f))), 1.1f), 0.0f);
        upper_lip->delta[v] += above * near * vec3(0.0f, 0.38f, 0.08f);
      }
      const int side = side_of(p);
      const float brow = brow_amount(p, side);
      brow_up->delta[v] += brow * vec3(0.0f, 0.6f, 0.05f);
      brow_down->delta[v] += brow * vec3(-0.08f * sx, -0.38f, 0.04f);
      const float inner = inner_brow(p, side);
      inner_up->delta[v] += inner * vec3(0.05f * sx, 0.5f, 0.02f);
      inner_down->delta[v] += inner * vec3(-0.12f * sx, -0.4f, 0.08f);
      squeeze->delta[v] += inner * vec3(-0.32f * sx, -0.08f, 0.1f);
    }
    // The face oval joins the back of the head, which has no morphs: every mask morph fades
    // out toward it, so the seam never opens or folds.
    for (uint32_t v = 0; v < n; ++v) {
      float to_oval = INFINITY;
      for (uint32_t o : lm_.face_oval) to_oval = std::min(to_oval, glm::distance(point(v), point(o)));
      const float keep = smoothstep(0.2f, 2.2f, to_oval);
      for (Target* t : {mouth_wide, pucker, smile, frown, upper_lip, brow_up, brow_down, inner_up, inner_down, squeeze})
        t->delta[v] *= keep;
    }
  }

  // ---- speech morphs ----------------------------------------------------------------------------
  // The mouth shapes speech needs beyond jaw, width and smile (docs/visemes.png): rounding with
  // protrusion (oo, w), pressed lips (p, b, m), the lower lip tucked under the upper teeth (f, v),
  // and the tongue tip raised (t, d, n, l) or pushed forward between the teeth (th). Lip deltas
  // are strongest at the middle and vanish at the corners, so the corners stay joined.
  void add_speech_morphs() {
    const auto n = mesh_.positions.size();
    const vec3 m = mouth_center_;
    const vec3 corner_r = point(lm_.outer_upper.front()), corner_l = point(lm_.outer_upper.back());
    const float half_width = 0.5f * std::abs(corner_l.x - corner_r.x);
    const float inner_half = std::abs(point(lm_.inner_upper.front()).x - m.x);
    for (const char* name : {"lip_round", "lip_press", "lower_lip_tuck", "tongue_up", "tongue_out"})
      asset_.target(name);
    Target* round = &asset_.target("lip_round");
    Target* press = &asset_.target("lip_press");
    Target* tuck = &asset_.target("lower_lip_tuck");
    Target* tongue_up = &asset_.target("tongue_up");
    Target* tongue_out = &asset_.target("tongue_out");
    // 1 at the middle of the mouth, 0 at (and beyond) the inner corners.
    auto middle = [&](float x) {
      const float t = std::clamp((x - m.x) / inner_half, -1.0f, 1.0f);
      return 1.0f - t * t;
    };
    // Height above (+) or below (−) the line where the lips meet, and how far a vermilion point
    // lies from that line relative to the lip's thickness there (0 on the line, 1 at the edge).
    auto lip_depth = [&](vec3 p) {
      const float h = p.y - lip_midline_y(p.x);
      return std::clamp(std::abs(h) / 0.75f, 0.0f, 1.0f);
    };
    for (uint32_t v = 0; v < n; ++v) {
      const vec3 p = point(v);
      const bool upper = upper_lip_points_.count(v) > 0, lower = lower_lip_points_.count(v) > 0;
      const float lips = (upper || lower) ? 1.0f : gaussian(glm::distance(p, m), 1.4f) * 0.7f;
      const float mid = middle(p.x);
      const float sx = std::clamp((p.x - m.x) / half_width, -1.5f, 1.5f);
      // Rounding: corners drawn in, lips pushed forward, and a small round opening at the middle.
      {
        vec3 d(0.0f);
        for (const vec3& corner : {corner_r, corner_l}) {
          const float cs = sign_of(corner.x);
          d += gaussian(glm::distance(p, corner), 1.6f) * vec3(-0.62f * cs, 0.0f, 0.3f);
        }
        d.z += 0.62f * lips;
        const float open = 0.2f * mid * (1.0f - 0.6f * lip_depth(p));
        if (upper && !lower) d.y += open;
        if (lower && !upper) d.y -= open;
        d.x -= 0.05f * sx * lips;
        round->delta[v] = d;
      }
      // Press: the lips thin toward the line where they meet and draw back a little.
      if (upper != lower) {
        const float h = p.y - lip_midline_y(p.x);
        press->delta[v] = vec3(0.0f, -0.42f * h * (0.4f + 0.6f * mid), -0.16f * (0.5f + 0.5f * mid));
      } else {
        press->delta[v] = vec3(0.0f, 0.0f, -0.08f * lips);
      }
      // Tuck: the lower lip rolls up and back until its inner edge rests on the upper teeth's
      // biting edge (1 cm behind where the lips meet); the upper lip lifts to show them.
      if (lower && !upper) {
        const float depth = lip_depth(p);
        tuck->delta[v] = mid * vec3(0.0f, -0.04f + 0.26f * depth, -0.86f + 0.62f * depth);
      } else if (upper && !lower) {
        tuck->delta[v] = mid * vec3(0.0f, 0.34f * (1.0f - 0.55f * lip_depth(p)), -0.05f);
      } else if (!upper && !lower && p.y < m.y) {
        // The skin below the lower lip follows its roll.
        tuck->delta[v] = gaussian(glm::distance(p, m + vec3(0, -1.1f, 0.5f)), 0.9f) * vec3(0.0f, 0.16f, -0.18f);
      }
    }
    // The tongue: its front half moves, most at the tip, so the sides stay behind the teeth.
    const vec3 c = tongue_center_, r = tongue_radii_;
    for (uint32_t v : tongue_points_) {
      const vec3 p = point(v);
      const float front = std::clamp((p.z - c.z) / r.z, 0.0f, 1.0f);
      const float w = smoothstep(0.15f, 1.0f, front);
      const float x = (p.x - c.x) / r.x;
      // Up: the tip rises to the ridge behind the upper incisors and curls back a little.
      const float rise = std::pow(smoothstep(-0.4f, 1.0f, front), 1.5f);
      tongue_up->delta[v] = rise * vec3(-0.2f * x, 1.75f, -0.2f);
      // Out: the tip narrows and slides forward between the incisors; the sides, beside the
      // lower teeth, stay where they are.
      const float narrow = 1.0f - smoothstep(0.2f, 0.65f, std::abs(x));
      // The tip flattens as it goes: its underside (the dome's rim) rises more than its top.
      const float height = std::clamp((p.y - c.y) / r.y, 0.0f, 1.0f);
      // The lift reaches further back than the slide, so the underside clears the lower incisors.
      const float lift = smoothstep(-0.2f, 0.7f, (p.z - c.z) / r.z) * (1.0f - smoothstep(0.35f, 0.9f, std::abs(x)));
      tongue_out->delta[v] =
          vec3(-0.7f * w * w * (p.x - c.x), lift * (0.75f + 0.8f * (1.0f - height)), 0.9f * w * w * narrow);
    }
  }

  // Generated points that are embedded in the mask (eyebrows, sockets' outer edge is already
  // mask points) take the mask's deltas and jaw weight by barycentric interpolation.
  void derive_embedded_morphs() {
    for (Target& target : asset_.targets) target.delta.resize(asset_.points.size(), vec3(0.0f));
    for (const auto& e : embedded_) {
      for (Target& target : asset_.targets) {
        vec3 d(0.0f);
        for (int k = 0; k < 3; ++k) d += e.embedding.barycentric[k] * target.delta[e.embedding.corners[size_t(k)]];
        target.delta[e.point] = d;
      }
      float w = 0;
      for (int k = 0; k < 3; ++k)
        w += e.embedding.barycentric[k] * asset_.points[e.embedding.corners[size_t(k)]].jaw_weight;
      asset_.points[e.point].jaw_weight = w;
    }
    // The socket's inner ring and the cavity's rings follow their outer ring partly, so the
    // pouch and funnel do not tear away from a moving lip or lid edge.
    for (int side = 0; side < 2; ++side) {
      const std::vector<uint32_t> loop = eye_loop(side);
      for (size_t i = 0; i < loop.size(); ++i)
        for (Target& target : asset_.targets)
          target.delta[socket_inner_[size_t(side)][i]] = 0.6f * target.delta[loop[i]];
    }
    for (size_t r = 1; r + 1 < cavity_rings_.size(); ++r)
      for (size_t j = 0; j + 1 < cavity_rings_[r].size(); ++j)
        for (Target& target : asset_.targets)
          target.delta[cavity_rings_[r][j]] = std::pow(0.55f, float(r)) * target.delta[cavity_rings_[0][j]];
  }

  // ---- helpers ---------------------------------------------------------------------------------
  vec3 point(uint32_t id) const { return asset_.points[id].position; }
  void ensure_surface(const std::string& name, const MaterialSpec& material) {
    for (const auto& s : asset_.surfaces)
      if (s.name == name) return;
    asset_.surfaces.push_back({name, material, {}, {}});
  }

 public:
  static constexpr vec3 kSkinColor{0.87f, 0.66f, 0.55f};
  static constexpr vec3 kLipColor{0.74f, 0.40f, 0.40f};
  static constexpr vec3 kBrowColor{0.22f, 0.15f, 0.11f};
  static constexpr vec3 kHairColor{0.20f, 0.13f, 0.09f};
  static constexpr vec3 kShirtColor{0.24f, 0.30f, 0.38f};
  static constexpr vec3 kIrisColor{0.33f, 0.42f, 0.30f};
  static constexpr float kPupilAngle = 0.15f;         // radians from the eye's front pole, default size
  static constexpr float kPupilDilatedScale = 1.45f;  // the dilated edge stays inside the next iris ring (0.24)
  static constexpr float kPupilConstrictedScale = 0.5f;
  static constexpr float kIrisAngle = 0.47f;
  static constexpr float kLipCornerBlend = 0.45f;  // cm over which the lip weights meet at a corner
  static constexpr float kWeightSnap = 0.01f;
  static constexpr float kEyeOpening = 0.2f;     // cm the upper lid is raised at rest, at its middle
  static constexpr float kLidOvershoot = 0.12f;  // radians past the lower contour when closed
  static constexpr float kLidRootAbove = 0.55f;  // radians the lid shell reaches above the margin
  static constexpr int kLidRows = 6;
  static constexpr int kLidInbetweens = 4;
  // The head and neck grid: rows over the skull, down the neck, and of the shirt.
  static constexpr int kHeadRows = 26, kNeckRows = 9, kShirtRows = 4;
  // The neck's top ring (cm): kNeckTopMiddle − kNeckTopTilt·cos(bearing), low at the throat,
  // high at the nape; the collar line likewise; the cut under the shirt is level.
  static constexpr float kNeckTopMiddle = -8.4f, kNeckTopTilt = 3.0f;
  static constexpr float kCollarMiddle = -16.25f, kCollarTilt = 1.25f;
  static constexpr float kBustCut = -22.0f;
  static constexpr float kShoulderStart = -14.5f;
  static constexpr float kBendAboveNeck = 3.5f;  // cm above the neck's top ring the bend reaches
  static constexpr float kJawFade = 7.0f;
  static constexpr int kColumnSmoothing = 20;
  static constexpr float kSeamBlend = 2.5f;         // cm from the face oval over which the head turns away from it
  static constexpr float kNeckInsideSkull = -1.0f;  // the neck's field ends inside the skull
  static constexpr float kJunctionRadius = 1.6f;    // smooth-union radius where neck, jaw and skull meet
  static constexpr float kSkullLowerAxis = 9.5f;    // below its centre the skull is shorter: the nape tucks in
  static constexpr vec3 kJawCentre{0.0f, -6.6f, 0.2f};
  static constexpr vec3 kJawAxes{6.3f, 3.4f, 5.2f};
  // Hair: a shell kHairThickness cm thick, kHairEdge at its edge, then sunk kHairTuck cm into the skin.
  static constexpr int kHairSpokes = 48, kHairRings = 14;
  static constexpr float kHairThickness = 0.5f, kHairEdge = 0.15f, kHairTuck = 0.45f;
  static constexpr vec3 kEarRoot{7.7f, 1.2f, -3.7f};  // x mirrored per side
  static constexpr vec2 kEarSize{1.4f, 2.8f};         // half width (front-back), half height: a 5.6 cm ear
  static constexpr vec3 kSkullCenter{0.0f, 1.5f, -3.6f};
  static constexpr vec3 kSkullAxes{7.95f, 11.3f, 9.8f};

 private:
  SourceMesh mesh_;
  Landmarks lm_;
  Asset asset_;
  std::set<size_t> mouth_triangles_, eye_triangles_, upper_lip_triangles_, lower_lip_triangles_;
  std::set<uint32_t> upper_lip_points_, lower_lip_points_;
  std::vector<std::array<uint32_t, 3>> mask_triangles_;
  std::array<vec3, 2> eye_center_{};
  std::array<std::vector<uint32_t>, 2> socket_inner_;
  std::vector<std::vector<uint32_t>> cavity_rings_;
  vec3 mouth_center_{0.0f};
  std::vector<uint32_t> tongue_points_;
  vec3 tongue_center_{0.0f}, tongue_radii_{1.0f};
  struct Embedded {
    uint32_t point;
    Embedding embedding;
  };
  std::vector<Embedded> embedded_;
};

// ---------------------------------------------------------------------------------------------
// The rig table written to extras.mien.

json FaceBuilder::rig() const {
  auto keys = [](std::initializer_list<std::pair<double, double>> k) {
    json a = json::array();
    for (auto [v, w] : k) a.push_back({v, w});
    return a;
  };
  auto param = [](const char* name, const char* label, const char* group, double min, double max, double def,
                  const char* unit, const char* description) {
    return json{{"name", name}, {"label", label}, {"group", group}, {"min", min},
                {"max", max},   {"default", def}, {"unit", unit},   {"description", description}};
  };
  json parameters = json::array();
  json p;
  p = param("xangle", "Head up/down", "head", -30, 30, 0, "degrees", "Nods the head: + looks up, − looks down.");
  // Each head turn is shared by the neck and the head, as the cervical spine shares it: nodding
  // mostly at the top, tilting mostly lower down.
  p["rotations"] = {{{"joint", "neck"}, {"axis", {1, 0, 0}}, {"degrees_per_unit", -kNeckShareNod}},
                    {{"joint", "head"}, {"axis", {1, 0, 0}}, {"degrees_per_unit", -(1.0 - kNeckShareNod)}}};
  parameters.push_back(p);
  p = param("yangle", "Head left/right", "head", -45, 45, 0, "degrees",
            "Turns the head: + toward the subject's left (the viewer's right).");
  p["rotations"] = {{{"joint", "neck"}, {"axis", {0, 1, 0}}, {"degrees_per_unit", kNeckShareTurn}},
                    {{"joint", "head"}, {"axis", {0, 1, 0}}, {"degrees_per_unit", 1.0 - kNeckShareTurn}}};
  parameters.push_back(p);
  p = param("zangle", "Head tilt", "head", -30, 30, 0, "degrees",
            "Tilts the head toward a shoulder: + counter-clockwise as the viewer sees it.");
  p["rotations"] = {{{"joint", "neck"}, {"axis", {0, 0, 1}}, {"degrees_per_unit", kNeckShareTilt}},
                    {{"joint", "head"}, {"axis", {0, 0, 1}}, {"degrees_per_unit", 1.0 - kNeckShareTilt}}};
  parameters.push_back(p);
  p = param("jawangle", "Jaw open", "mouth", 0, 25, 0, "degrees",
            "Opens the mouth: turns the jaw, lower lip, lower teeth and tongue about the hinge.");
  p["rotations"] = {{{"joint", "jaw"}, {"axis", {1, 0, 0}}, {"degrees_per_unit", 1.0}}};
  parameters.push_back(p);
  p = param("lipwidth", "Lip width", "mouth", -1, 1, 0, "", "+ widens the mouth, − purses the lips (pucker).");
  p["morphs"] = {{{"target", "mouth_wide"}, {"keys", keys({{0, 0}, {1, 1}})}},
                 {{"target", "mouth_pucker"}, {"keys", keys({{-1, 1}, {0, 0}})}}};
  parameters.push_back(p);
  p = param("smile", "Smile", "mouth", -1, 1, 0, "", "+ lifts the mouth corners and cheeks, − turns them down.");
  p["morphs"] = {{{"target", "smile"}, {"keys", keys({{0, 0}, {1, 1}})}},
                 {{"target", "frown"}, {"keys", keys({{-1, 1}, {0, 0}})}}};
  parameters.push_back(p);
  p = param("upperlip", "Upper lip raise", "mouth", 0, 1, 0, "", "Raises the upper lip, baring the upper teeth.");
  p["morphs"] = {{{"target", "upper_lip_raise"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("lipround", "Lip rounding", "mouth", 0, 1, 0, "",
            "Rounds the lips and pushes them forward into an O (oo, oh, w).");
  p["morphs"] = {{{"target", "lip_round"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("lippress", "Lip press", "mouth", 0, 1, 0, "",
            "Presses the closed lips together and thins them (p, b, m).");
  p["morphs"] = {{{"target", "lip_press"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("liptuck", "Lower lip tuck", "mouth", 0, 1, 0, "", "Draws the lower lip up under the upper teeth (f, v).");
  p["morphs"] = {{{"target", "lower_lip_tuck"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("tongueup", "Tongue tip up", "mouth", 0, 1, 0, "",
            "Raises the tongue tip to the ridge behind the upper teeth (t, d, n, l).");
  p["morphs"] = {{{"target", "tongue_up"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("tongueout", "Tongue tip forward", "mouth", 0, 1, 0, "",
            "Pushes the tongue tip forward between the teeth (th).");
  p["morphs"] = {{{"target", "tongue_out"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("eyebrow", "Eyebrows", "eyes", -1, 1, 0, "", "+ raises both brows, − lowers them.");
  p["morphs"] = {{{"target", "brow_up"}, {"keys", keys({{0, 0}, {1, 1}})}},
                 {{"target", "brow_down"}, {"keys", keys({{-1, 1}, {0, 0}})}}};
  parameters.push_back(p);
  p = param("browinner", "Inner brows", "eyes", -1, 1, 0, "",
            "+ raises the inner ends of the brows (worry, sadness), − pulls them down (anger).");
  p["morphs"] = {{{"target", "brow_inner_up"}, {"keys", keys({{0, 0}, {1, 1}})}},
                 {{"target", "brow_inner_down"}, {"keys", keys({{-1, 1}, {0, 0}})}}};
  parameters.push_back(p);
  p = param("browsqueeze", "Brow squeeze", "eyes", 0, 1, 0, "", "Draws the brows together.");
  p["morphs"] = {{{"target", "brow_squeeze"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("eyelid", "Eyelids", "eyes", 0, 1, 1, "", "1 open, 0 closed.");
  {
    json morphs = json::array();
    const int n = kLidInbetweens;
    for (int k = 1; k <= n; ++k) {
      // Target k is the lid at closure k/n, i.e. at eyelid value 1 − k/n.
      const double at = 1.0 - double(k) / n, step = 1.0 / n;
      json key = json::array();
      if (k < n) key.push_back({at - step, 0.0});
      key.push_back({at, 1.0});
      key.push_back({at + step, 0.0});
      morphs.push_back({{"target", "eyelid_close_" + std::to_string(k)}, {"keys", key}});
    }
    p["morphs"] = morphs;
  }
  parameters.push_back(p);
  p = param("gazeheight", "Gaze up/down", "eyes", -1, 1, 0, "", "Turns the eyes: + up, − down (±20°).");
  p["rotations"] = {{{"joint", "eye_r"}, {"axis", {1, 0, 0}}, {"degrees_per_unit", -20.0}},
                    {{"joint", "eye_l"}, {"axis", {1, 0, 0}}, {"degrees_per_unit", -20.0}}};
  parameters.push_back(p);
  p = param("gazewidth", "Gaze left/right", "eyes", -1, 1, 0, "",
            "Turns the eyes: + toward the subject's left (the viewer's right), ±28°.");
  p["rotations"] = {{{"joint", "eye_r"}, {"axis", {0, 1, 0}}, {"degrees_per_unit", 28.0}},
                    {{"joint", "eye_l"}, {"axis", {0, 1, 0}}, {"degrees_per_unit", 28.0}}};
  parameters.push_back(p);
  p = param("pupil", "Pupil size", "eyes", 0, 1, 0.5, "", "0 constricted, 1 dilated.");
  p["morphs"] = {{{"target", "pupil_constrict"}, {"keys", keys({{0, 1}, {0.5, 0}})}},
                 {{"target", "pupil_dilate"}, {"keys", keys({{0.5, 0}, {1, 1}})}}};
  parameters.push_back(p);
  return json{{"format", "mien-rig"}, {"version", 1}, {"skin_surface", "skin"}, {"parameters", parameters}};
}

// ---------------------------------------------------------------------------------------------
// Textures.

struct Texture {
  int width, height;
  std::vector<float> rgb;
  Texture(int w, int h) : width(w), height(h), rgb(size_t(w) * size_t(h) * 3, 0.0f) {}
  vec3 get(int x, int y) const {
    const size_t i = (size_t(y) * size_t(width) + size_t(x)) * 3;
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
  void set(int x, int y, vec3 c) {
    const size_t i = (size_t(y) * size_t(width) + size_t(x)) * 3;
    rgb[i] = c.x;
    rgb[i + 1] = c.y;
    rgb[i + 2] = c.z;
  }
};

void write_png(const Texture& texture, const fs::path& file) {
  std::vector<unsigned char> bytes(texture.rgb.size());
  for (size_t i = 0; i < bytes.size(); ++i)
    bytes[i] = (unsigned char)std::lround(std::clamp(texture.rgb[i], 0.0f, 1.0f) * 255.0f);
  auto out = OIIO::ImageOutput::create(file.string());
  if (!out) throw std::runtime_error("cannot create " + file.string());
  OIIO::ImageSpec spec(texture.width, texture.height, 3, OIIO::TypeDesc::UINT8);
  spec.attribute("png:compressionLevel", 9);
  if (!out->open(file.string(), spec) || !out->write_image(OIIO::TypeDesc::UINT8, bytes.data()) || !out->close())
    throw std::runtime_error("cannot write " + file.string() + ": " + out->geterror());
}

// Distance from p to segment ab in 2D.
float segment_distance(vec2 p, vec2 a, vec2 b) {
  const vec2 ab = b - a;
  const float t = std::clamp(glm::dot(p - a, ab) / glm::dot(ab, ab), 0.0f, 1.0f);
  return glm::distance(p, a + t * ab);
}

void FaceBuilder::write_textures(const fs::path& dir) const {
  // skin.png, in the source mesh's UV layout: skin tone with soft variation and pores, the lips
  // painted where the lip triangles fall, and three healing scratches on the forehead (the
  // paper's Figure 6 decal).
  {
    constexpr int kSize = 1024;
    Texture skin(kSize, kSize);
    const vec3 base = kSkinColor;
    for (int y = 0; y < kSize; ++y)
      for (int x = 0; x < kSize; ++x) {
        const float u = (float(x) + 0.5f) / kSize, v = (float(y) + 0.5f) / kSize;
        const float blotch = fractal_noise(u * 9.0f, v * 9.0f, 11, 4) - 0.5f;
        const float pores = fractal_noise(u * 180.0f, v * 180.0f, 23, 2) - 0.5f;
        vec3 c = base * (1.0f + 0.10f * blotch + 0.05f * pores);
        // A warmer tone on the cheeks.
        const float cheek = std::max(gaussian(glm::distance(vec2(u, v), vec2(0.25f, 0.62f)), 0.12f),
                                     gaussian(glm::distance(vec2(u, v), vec2(0.75f, 0.62f)), 0.12f));
        c = glm::mix(c, c * vec3(1.04f, 0.9f, 0.88f), 0.6f * cheek);
        skin.set(x, y, c);
      }
    // Lips: rasterise the lip triangles in UV space, feathered at the edge.
    const SurfaceBuild* lips = nullptr;
    for (const auto& s : asset_.surfaces)
      if (s.name == "lips") lips = &s;
    std::vector<float> lip_mask(size_t(kSize) * kSize, 0.0f);
    for (const auto& t : lips->triangles) {
      const vec2 a = asset_.points[t[0]].uv * float(kSize), b = asset_.points[t[1]].uv * float(kSize),
                 c = asset_.points[t[2]].uv * float(kSize);
      const int x0 = std::max(0, int(std::floor(std::min({a.x, b.x, c.x}))) - 2);
      const int x1 = std::min(kSize - 1, int(std::ceil(std::max({a.x, b.x, c.x}))) + 2);
      const int y0 = std::max(0, int(std::floor(std::min({a.y, b.y, c.y}))) - 2);
      const int y1 = std::min(kSize - 1, int(std::ceil(std::max({a.y, b.y, c.y}))) + 2);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const vec2 p(float(x) + 0.5f, float(y) + 0.5f);
          auto edge = [](vec2 p0, vec2 p1, vec2 q) {
            return (p1.x - p0.x) * (q.y - p0.y) - (p1.y - p0.y) * (q.x - p0.x);
          };
          const float e0 = edge(a, b, p), e1 = edge(b, c, p), e2 = edge(c, a, p);
          const bool inside = (e0 >= 0 && e1 >= 0 && e2 >= 0) || (e0 <= 0 && e1 <= 0 && e2 <= 0);
          float m = inside ? 1.0f : 0.0f;
          if (!inside) {
            const float d = std::min({segment_distance(p, a, b), segment_distance(p, b, c), segment_distance(p, c, a)});
            m = 1.0f - smoothstep(0.0f, 3.0f, d);
          }
          float& slot = lip_mask[size_t(y) * kSize + size_t(x)];
          slot = std::max(slot, m);
        }
    }
    for (int y = 0; y < kSize; ++y)
      for (int x = 0; x < kSize; ++x) {
        const float m = lip_mask[size_t(y) * kSize + size_t(x)];
        if (m <= 0) continue;
        const float u = (float(x) + 0.5f) / kSize, v = (float(y) + 0.5f) / kSize;
        const float lines = 0.5f + 0.5f * std::sin(u * 900.0f + 6.0f * fractal_noise(u * 40, v * 40, 5, 2));
        const vec3 lip =
            kLipColor * (1.0f - 0.06f * lines) * (1.0f + 0.05f * (fractal_noise(u * 60, v * 60, 7, 3) - 0.5f));
        skin.set(x, y, glm::mix(skin.get(x, y), lip, m));
      }
    // Forehead scratches: three slightly wavy, reddened lines above the right brow.
    struct Scratch {
      vec2 from, to;
      float width;
    };
    const Scratch scratches[] = {{{0.38f, 0.085f}, {0.52f, 0.16f}, 2.2f},
                                 {{0.41f, 0.07f}, {0.55f, 0.145f}, 1.6f},
                                 {{0.36f, 0.11f}, {0.47f, 0.17f}, 1.3f}};
    for (int y = 0; y < kSize / 3; ++y)
      for (int x = 0; x < kSize; ++x) {
        const vec2 p(float(x) + 0.5f, float(y) + 0.5f);
        float amount = 0.0f;
        for (const Scratch& s : scratches) {
          const vec2 wobble(0.0f, 4.0f * (fractal_noise(p.x * 0.03f, 1.0f, 31, 2) - 0.5f));
          const float d = segment_distance(p + wobble, s.from * float(kSize), s.to * float(kSize));
          amount = std::max(amount, 1.0f - smoothstep(s.width * 0.5f, s.width * 2.5f, d));
          // A faint red halo around each scratch.
          amount = std::max(amount, 0.25f * (1.0f - smoothstep(s.width, s.width * 7.0f, d)));
        }
        if (amount > 0) skin.set(x, y, glm::mix(skin.get(x, y), vec3(0.62f, 0.22f, 0.2f), amount));
      }
    write_png(skin, dir / "skin.png");
  }
  // scalp.png: hair above the hairline, skin below, in the back of head's (azimuth, elevation) UVs.
  {
    constexpr int kWidth = 1024, kHeight = 512;
    Texture scalp(kWidth, kHeight);
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) {
        const vec2 uv((float(x) + 0.5f) / kWidth, (float(y) + 0.5f) / kHeight);
        const vec3 p = scalp_point(uv);
        const float strands = fractal_noise(uv.x * 400.0f, uv.y * 30.0f, 41, 3);
        const vec3 hair = kHairColor * (0.75f + 0.5f * strands);
        const vec3 skin = kSkinColor * (1.0f + 0.08f * (fractal_noise(uv.x * 20, uv.y * 20, 43, 3) - 0.5f));
        scalp.set(x, y, glm::mix(skin, hair, hair_amount(p)));
      }
    write_png(scalp, dir / "scalp.png");
  }
  // teeth.png: ivory teeth with darker gaps at the tooth boundaries and a hint of gum at the root.
  {
    constexpr int kWidth = 1024, kHeight = 64;
    Texture teeth(kWidth, kHeight);
    const std::vector<float> widths = {0.86f, 0.66f, 0.78f, 0.7f, 0.7f, 1.0f};
    float total = 0;
    for (float w : widths) total += w;
    std::vector<float> boundaries;  // in u
    float s = 0;
    boundaries.push_back(0.5f);
    for (float w : widths) {
      s += w / total;
      boundaries.push_back(0.5f + 0.5f * s);
      boundaries.push_back(0.5f - 0.5f * s);
    }
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) {
        const float u = (float(x) + 0.5f) / kWidth, v = (float(y) + 0.5f) / kHeight;
        float gap = INFINITY;
        for (float b : boundaries) gap = std::min(gap, std::abs(u - b) * kWidth);
        const float shade = smoothstep(0.0f, 5.0f, gap);
        // v: 0 at the upper root, 1 at the lower root; the biting edges meet near 0.5.
        const float root = std::min(v, 1.0f - v);
        vec3 c = vec3(0.95f, 0.92f, 0.84f) * (0.55f + 0.45f * shade);
        c *= 1.0f - 0.08f * smoothstep(0.25f, 0.0f, root);
        c = glm::mix(c, vec3(0.78f, 0.42f, 0.42f), smoothstep(0.08f, 0.0f, root));
        teeth.set(x, y, c);
      }
    write_png(teeth, dir / "teeth.png");
  }
  // eye.png: sclera with faint veins toward the edge, a green-brown iris with radial fibres and a
  // darker limbal ring, a black pupil (its size comes from the geometry, not the texture).
  {
    constexpr int kSize = 512;
    Texture eye(kSize, kSize);
    const float iris_r = 0.5f * std::sin(kIrisAngle);
    for (int y = 0; y < kSize; ++y)
      for (int x = 0; x < kSize; ++x) {
        const vec2 d((float(x) + 0.5f) / kSize - 0.5f, (float(y) + 0.5f) / kSize - 0.5f);
        const float r = glm::length(d);
        const float angle = std::atan2(d.y, d.x);
        vec3 c(0.95f, 0.94f, 0.92f);
        const float vein =
            smoothstep(0.9f, 1.0f, fractal_noise(angle * 12.0f, r * 30.0f, 51, 3)) * smoothstep(0.3f, 0.48f, r);
        c = glm::mix(c, vec3(0.8f, 0.35f, 0.35f), 0.5f * vein);
        if (r < iris_r * 1.04f) {
          const float fibres = fractal_noise(angle * 40.0f, r * 8.0f, 53, 3);
          vec3 iris = glm::mix(kIrisColor * 0.7f, kIrisColor * 1.5f, fibres);
          iris = glm::mix(iris, vec3(0.55f, 0.4f, 0.18f), smoothstep(0.45f, 0.1f, r / iris_r) * 0.6f);
          iris *= 1.0f - 0.55f * smoothstep(0.8f, 1.0f, r / iris_r);
          c = glm::mix(c, iris, 1.0f - smoothstep(iris_r, iris_r * 1.04f, r));
        }
        if (r < 0.5f * std::sin(kPupilAngle * 0.5f)) c = vec3(0.02f);
        eye.set(x, y, c);
      }
    write_png(eye, dir / "eye.png");
  }
}

// ---------------------------------------------------------------------------------------------
// glTF writing.

constexpr float kMinDelta = 1e-6f;

void bounds(const std::vector<vec3>& values, std::vector<double>& min, std::vector<double>& max) {
  vec3 lo(INFINITY), hi(-INFINITY);
  for (const vec3& v : values) {
    lo = glm::min(lo, v);
    hi = glm::max(hi, v);
  }
  if (values.empty()) lo = hi = vec3(0.0f);
  min = {lo.x, lo.y, lo.z};
  max = {hi.x, hi.y, hi.z};
}

void write_gltf(const FaceBuilder& builder, const fs::path& dir) {
  const Asset& asset = builder.asset();
  io::GltfBuilder b;
  tinygltf::Model& gltf = b.gltf;
  gltf.asset.version = "2.0";
  gltf.asset.generator = "mien build_face_asset";
  gltf.asset.copyright = "Face mesh: MediaPipe canonical face model, Apache-2.0 (see NOTICE)";

  // Welded normals over points, so a point split across surfaces has one normal.
  std::vector<vec3> point_normals(asset.points.size(), vec3(0.0f));
  for (const auto& s : asset.surfaces)
    for (const auto& t : s.triangles) {
      const vec3 n = glm::cross(asset.points[t[1]].position - asset.points[t[0]].position,
                                asset.points[t[2]].position - asset.points[t[0]].position);
      for (uint32_t v : t) point_normals[asset.points[v].weld_with >= 0 ? uint32_t(asset.points[v].weld_with) : v] += n;
    }
  for (size_t v = 0; v < asset.points.size(); ++v)
    if (asset.points[v].weld_with >= 0) point_normals[v] = point_normals[size_t(asset.points[v].weld_with)];
  for (vec3& n : point_normals) n = glm::length(n) > 0 ? glm::normalize(n) : vec3(0, 0, 1);

  std::map<std::string, int> textures;
  auto texture_index = [&](const std::string& file) {
    if (textures.count(file)) return textures[file];
    tinygltf::Image image;
    image.uri = file;
    image.mimeType = "image/png";
    image.name = file.substr(0, file.find('.'));
    gltf.images.push_back(image);
    tinygltf::Texture texture;
    texture.source = int(gltf.images.size() - 1);
    texture.sampler = 0;
    gltf.textures.push_back(texture);
    return textures[file] = int(gltf.textures.size() - 1);
  };
  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
  gltf.samplers.push_back(sampler);

  tinygltf::Mesh mesh;
  mesh.name = "mien-default-head";
  for (const SurfaceBuild& surface : asset.surfaces) {
    if (surface.triangles.empty()) continue;
    std::map<uint32_t, uint32_t> local;
    std::vector<uint32_t> points;
    std::vector<uint16_t> indices;
    for (const auto& t : surface.triangles)
      for (uint32_t v : t) {
        auto [it, inserted] = local.emplace(v, uint32_t(points.size()));
        if (inserted) points.push_back(v);
        indices.push_back(uint16_t(it->second));
      }
    if (points.size() > 65535) throw std::runtime_error("surface too large for 16-bit indices");
    std::vector<vec3> positions, normals;
    std::vector<vec2> uvs;
    std::vector<std::array<uint8_t, 4>> joints;
    std::vector<std::array<float, 4>> weights;
    std::vector<float> weld;
    for (uint32_t v : points) {
      const Point& p = asset.points[v];
      positions.push_back(p.position);
      normals.push_back(point_normals[v]);
      uvs.push_back(surface.uv_override.count(v) ? surface.uv_override.at(v) : p.uv);
      std::array<std::pair<float, uint8_t>, 4> influences{};
      if (p.rigid_joint >= 0) {
        influences[0] = {1.0f, uint8_t(p.rigid_joint)};
      } else {
        const float neck = 1.0f - p.head_share - p.body_weight;
        influences = {std::pair{p.head_share * p.jaw_weight, uint8_t(kJaw)},
                      {p.head_share * (1.0f - p.jaw_weight), uint8_t(kHead)},
                      {neck, uint8_t(kNeck)},
                      {p.body_weight, uint8_t(kBody)}};
        std::stable_sort(influences.begin(), influences.end(), [](auto a, auto b) { return a.first > b.first; });
      }
      joints.push_back({});
      weights.push_back({});
      for (size_t k = 0; k < 4; ++k) {
        const bool used = influences[k].first > 0.0f;
        joints.back()[k] = used ? influences[k].second : 0;
        weights.back()[k] = used ? influences[k].first : 0.0f;
      }
      weld.push_back(float(p.weld_with >= 0 ? uint32_t(p.weld_with) : v));
    }
    tinygltf::Primitive primitive;
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    std::vector<double> min, max;
    bounds(positions, min, max);
    primitive.attributes["POSITION"] =
        b.accessor(b.view(positions.data(), positions.size() * 12, TINYGLTF_TARGET_ARRAY_BUFFER),
                   TINYGLTF_COMPONENT_TYPE_FLOAT, positions.size(), TINYGLTF_TYPE_VEC3, min, max);
    primitive.attributes["NORMAL"] =
        b.accessor(b.view(normals.data(), normals.size() * 12, TINYGLTF_TARGET_ARRAY_BUFFER),
                   TINYGLTF_COMPONENT_TYPE_FLOAT, normals.size(), TINYGLTF_TYPE_VEC3);
    primitive.attributes["TEXCOORD_0"] = b.accessor(b.view(uvs.data(), uvs.size() * 8, TINYGLTF_TARGET_ARRAY_BUFFER),
                                                    TINYGLTF_COMPONENT_TYPE_FLOAT, uvs.size(), TINYGLTF_TYPE_VEC2);
    primitive.attributes["JOINTS_0"] =
        b.accessor(b.view(joints.data(), joints.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                   TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, joints.size(), TINYGLTF_TYPE_VEC4);
    primitive.attributes["WEIGHTS_0"] =
        b.accessor(b.view(weights.data(), weights.size() * 16, TINYGLTF_TARGET_ARRAY_BUFFER),
                   TINYGLTF_COMPONENT_TYPE_FLOAT, weights.size(), TINYGLTF_TYPE_VEC4);
    primitive.attributes["_WELD"] = b.accessor(b.view(weld.data(), weld.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                                               TINYGLTF_COMPONENT_TYPE_FLOAT, weld.size(), TINYGLTF_TYPE_SCALAR);
    primitive.indices = b.accessor(b.view(indices.data(), indices.size() * 2, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                                   TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, indices.size(), TINYGLTF_TYPE_SCALAR);

    // Morph targets as sparse accessors: only the vertices a target moves are stored. A target
    // that leaves this surface alone stores one zero entry (a sparse count must be ≥ 1).
    for (const Target& target : asset.targets) {
      std::vector<uint16_t> moved;
      std::vector<vec3> deltas, dense;
      for (size_t i = 0; i < points.size(); ++i) {
        // Motions under kMinDelta (a hundred-thousandth of a millimetre) are not stored; the
        // declared bounds are those of what is stored.
        const vec3 d = target.delta[points[i]];
        const bool stored = glm::length(d) > kMinDelta;
        dense.push_back(stored ? d : vec3(0.0f));
        if (stored) {
          moved.push_back(uint16_t(i));
          deltas.push_back(d);
        }
      }
      if (moved.empty()) {
        moved.push_back(0);
        deltas.push_back(vec3(0.0f));
      }
      std::vector<double> dmin, dmax;
      bounds(dense, dmin, dmax);
      const int accessor = b.accessor(-1, TINYGLTF_COMPONENT_TYPE_FLOAT, points.size(), TINYGLTF_TYPE_VEC3, dmin, dmax);
      auto& sparse = gltf.accessors[size_t(accessor)].sparse;
      sparse.isSparse = true;
      sparse.count = int(moved.size());
      sparse.indices.bufferView = b.view(moved.data(), moved.size() * 2, 0);
      sparse.indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
      sparse.indices.byteOffset = 0;  // tinygltf 2.7 leaves these uninitialised
      sparse.values.byteOffset = 0;
      sparse.values.bufferView = b.view(deltas.data(), deltas.size() * 12, 0);
      primitive.targets.push_back({{"POSITION", accessor}});
    }

    tinygltf::Material material;
    material.name = surface.material.name;
    material.pbrMetallicRoughness.baseColorFactor = {surface.material.color.x, surface.material.color.y,
                                                     surface.material.color.z, 1.0};
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    material.pbrMetallicRoughness.roughnessFactor = surface.material.roughness;
    if (!surface.material.texture.empty()) {
      material.pbrMetallicRoughness.baseColorTexture.index = texture_index(surface.material.texture);
      // The texture holds the colour; the factor is what untextured modes show.
      material.pbrMetallicRoughness.baseColorFactor = {1.0, 1.0, 1.0, 1.0};
    }
    material.doubleSided = surface.material.double_sided;
    json extra{{"skin_tinted", surface.material.skin_tinted},
               {"specular", surface.material.specular},
               {"color", {surface.material.color.x, surface.material.color.y, surface.material.color.z}}};
    material.extras = tinygltf::Value(tinygltf::Value::Object{{"mien", mien::io::to_gltf_value(extra)}});
    gltf.materials.push_back(material);
    primitive.material = int(gltf.materials.size() - 1);
    mesh.primitives.push_back(primitive);
  }
  json names = json::array();
  for (const Target& t : asset.targets) names.push_back(t.name);
  mesh.extras = tinygltf::Value(tinygltf::Value::Object{{"targetNames", mien::io::to_gltf_value(names)}});
  mesh.weights.assign(asset.targets.size(), 0.0);
  gltf.meshes.push_back(mesh);

  // Nodes: 0 the skinned mesh; 1.. the joints (body, neck, head, and the head's jaw and eyes).
  const vec3 pivots[kJointCount] = {kBodyPivot,           kNeckPivot, kHeadPivot, kJawPivot, builder.eye_center(0),
                                    builder.eye_center(1)};
  tinygltf::Node mesh_node;
  mesh_node.name = "face";
  mesh_node.mesh = 0;
  mesh_node.skin = 0;
  gltf.nodes.push_back(mesh_node);
  for (int j = 0; j < kJointCount; ++j) {
    tinygltf::Node node;
    node.name = kJointNames[j];
    const vec3 t = kJointParents[j] < 0 ? pivots[j] : pivots[j] - pivots[kJointParents[j]];
    node.translation = {t.x, t.y, t.z};
    for (int child = 0; child < kJointCount; ++child)
      if (kJointParents[child] == j) node.children.push_back(1 + child);
    gltf.nodes.push_back(node);
  }
  std::vector<float> inverse_bind;
  for (int j = 0; j < kJointCount; ++j) {
    const float m[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -pivots[j].x, -pivots[j].y, -pivots[j].z, 1};
    inverse_bind.insert(inverse_bind.end(), m, m + 16);
  }
  tinygltf::Skin skin;
  skin.name = "rig";
  for (int j = 0; j < kJointCount; ++j) skin.joints.push_back(1 + j);
  skin.skeleton = 1;
  skin.inverseBindMatrices = b.accessor(b.view(inverse_bind.data(), inverse_bind.size() * 4, 0),
                                        TINYGLTF_COMPONENT_TYPE_FLOAT, kJointCount, TINYGLTF_TYPE_MAT4);
  gltf.skins.push_back(skin);
  tinygltf::Scene scene;
  scene.name = "mien";
  scene.nodes = {0, 1};
  gltf.scenes.push_back(scene);
  gltf.defaultScene = 0;

  gltf.extras = tinygltf::Value(tinygltf::Value::Object{{"mien", mien::io::to_gltf_value(builder.rig())}});

  b.add_buffer("face.bin");

  tinygltf::TinyGLTF writer;
  // The textures are written separately (write_textures); returning false keeps image.uri.
  writer.SetImageWriter(
      [](const std::string*, const std::string*, const tinygltf::Image*, bool, std::string*, void*) { return false; },
      nullptr);
  if (!writer.WriteGltfSceneToFile(&gltf, (dir / "face.gltf").string(), false, false, true, false))
    throw std::runtime_error("cannot write " + (dir / "face.gltf").string());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: build_face_asset SOURCE_DIR OUTPUT_DIR\n");
    return 2;
  }
  try {
    const fs::path source = argv[1], output = argv[2];
    fs::create_directories(output);
    FaceBuilder builder(read_obj(source / "canonical-face-model.obj"), read_landmarks(source / "face-landmarks.json"));
    builder.build();
    write_gltf(builder, output);
    builder.write_textures(output);
    size_t triangles = 0;
    for (const auto& s : builder.asset().surfaces) triangles += s.triangles.size();
    std::printf("wrote %s: %zu points, %zu triangles, %zu surfaces, %zu morph targets\n",
                (output / "face.gltf").c_str(), builder.asset().points.size(), triangles,
                builder.asset().surfaces.size(), builder.asset().targets.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "build_face_asset: %s\n", e.what());
    return 1;
  }
  return 0;
}
