#include "source_mesh.hpp"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace face_asset {

using nlohmann::json;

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

}  // namespace face_asset
