// The source: MediaPipe's canonical face mesh (OBJ) and its landmark index lists.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace face_asset {

using glm::vec2;
using glm::vec3;
namespace fs = std::filesystem;

struct SourceMesh {
  std::vector<vec3> positions;
  std::vector<vec2> uvs;  // glTF convention: v grows downward
  std::vector<std::array<uint32_t, 3>> triangles;
};

// The OBJ's positions, texture coordinates and triangles.
SourceMesh read_obj(const fs::path& file);

struct Landmarks {
  std::vector<uint32_t> inner_upper, inner_lower, outer_upper, outer_lower;
  std::array<std::vector<uint32_t>, 2> upper_lid, lower_lid;  // [0] right, [1] left
  std::array<std::vector<uint32_t>, 2> brow_upper, brow_lower;
  std::vector<uint32_t> face_oval;
};

// face-landmarks.json's index lists.
Landmarks read_landmarks(const fs::path& file);

// The edges between consecutive points of a contour, each as (smaller, larger).
std::set<std::pair<uint32_t, uint32_t>> contour_edges(const std::vector<uint32_t>& contour);

// Triangles of `mesh` reachable from `seed` without crossing `walls`.
std::set<size_t> flood_triangles(const SourceMesh& mesh, size_t seed,
                                 const std::set<std::pair<uint32_t, uint32_t>>& walls,
                                 const std::set<size_t>& excluded);

}  // namespace face_asset
