#include "unit/test_support.hpp"

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <system_error>
#include <utility>
#include <vector>

#include <unistd.h>
#include <glm/geometric.hpp>

namespace mien::test {

std::filesystem::path source_dir() {
  return MIEN_TEST_SOURCE_DIR;
}
std::filesystem::path data_dir() {
  return source_dir() / "core" / "data";
}

std::shared_ptr<const FaceModel> default_model() {
  static const std::shared_ptr<const FaceModel> model = [] {
    auto loaded = FaceModel::load(data_dir() / "face.gltf");
    if (!loaded.ok()) throw std::runtime_error(loaded.error().message);
    return *loaded;
  }();
  return model;
}

const ExpressionLibrary& default_expressions() {
  static const ExpressionLibrary library = [] {
    auto loaded = ExpressionLibrary::load(data_dir() / "expressions.json", *default_model());
    if (!loaded.ok()) throw std::runtime_error(loaded.error().message);
    return *loaded;
  }();
  return library;
}

const ExpressionLibrary& default_visemes() {
  static const ExpressionLibrary library = [] {
    auto loaded = ExpressionLibrary::load_visemes(data_dir() / "visemes.json", *default_model());
    if (!loaded.ok()) throw std::runtime_error(loaded.error().message);
    return *loaded;
  }();
  return library;
}

std::vector<uint32_t> surface_vertices(const FaceModel& model, const std::string& surface) {
  const int index = model.find_surface(surface);
  if (index < 0) throw std::runtime_error("no surface " + surface);
  const Surface& s = model.surfaces[size_t(index)];
  std::vector<uint32_t> ids;
  for (uint32_t v = s.first_vertex; v < s.first_vertex + s.vertex_count; ++v) ids.push_back(v);
  return ids;
}

ParameterValues with(const FaceModel& model, const NamedValues& values) {
  auto result = apply_named_values(model, default_parameters(model), values);
  if (!result.ok()) throw std::runtime_error(result.error().message);
  return *result;
}

std::string first_hit_surface(const FaceModel& model, const std::vector<glm::vec3>& positions, glm::vec3 origin,
                              glm::vec3 direction) {
  float nearest = INFINITY;
  std::string hit;
  for (const Surface& surface : model.surfaces) {
    for (uint32_t i = surface.first_index; i < surface.first_index + surface.index_count; i += 3) {
      // Möller–Trumbore.
      const glm::vec3 a = positions[model.indices[i]], b = positions[model.indices[i + 1]],
                      c = positions[model.indices[i + 2]];
      const glm::vec3 e1 = b - a, e2 = c - a, p = glm::cross(direction, e2);
      const float det = glm::dot(e1, p);
      if (std::abs(det) < 1e-12f) continue;
      const float inv = 1.0f / det;
      const glm::vec3 t0 = origin - a;
      const float u = glm::dot(t0, p) * inv;
      if (u < 0 || u > 1) continue;
      const glm::vec3 q = glm::cross(t0, e1);
      const float v = glm::dot(direction, q) * inv;
      if (v < 0 || u + v > 1) continue;
      const float t = glm::dot(e2, q) * inv;
      if (t > 0 && t < nearest) {
        nearest = t;
        hit = surface.name;
      }
    }
  }
  return hit;
}

namespace {
// Does the open segment p→q pass through the interior of triangle abc? (Möller–Trumbore.)
bool segment_crosses_triangle(glm::vec3 p, glm::vec3 q, glm::vec3 a, glm::vec3 b, glm::vec3 c) {
  constexpr float kMargin = 1e-4f;
  const glm::vec3 d = q - p, e1 = b - a, e2 = c - a, h = glm::cross(d, e2);
  const float det = glm::dot(e1, h);
  if (std::abs(det) < 1e-12f) return false;
  const float inv = 1.0f / det;
  const glm::vec3 s = p - a;
  const float u = glm::dot(s, h) * inv;
  if (u <= kMargin || u >= 1 - kMargin) return false;
  const glm::vec3 r = glm::cross(s, e1);
  const float v = glm::dot(d, r) * inv;
  if (v <= kMargin || u + v >= 1 - kMargin) return false;
  const float t = glm::dot(e2, r) * inv;
  return t > kMargin && t < 1 - kMargin;
}
}  // namespace

int surface_crossings(const FaceModel& model, const std::vector<glm::vec3>& positions, const std::string& piercing,
                      const std::string& pierced) {
  const Surface& a = model.surfaces[size_t(model.find_surface(piercing))];
  const Surface& b = model.surfaces[size_t(model.find_surface(pierced))];
  // Points that coincide (the lips where they meet, a shared seam) touch rather than cross.
  auto touching = [&](glm::vec3 p, glm::vec3 q) { return glm::distance(p, q) < 1e-3f; };
  int crossings = 0;
  for (uint32_t i = a.first_index; i < a.first_index + a.index_count; i += 3)
    for (int k = 0; k < 3; ++k) {
      const uint32_t e0 = model.indices[i + uint32_t(k)], e1 = model.indices[i + uint32_t((k + 1) % 3)];
      if (e0 > e1) continue;  // each edge once (both triangles list it)
      const glm::vec3 p = positions[e0], q = positions[e1];
      for (uint32_t j = b.first_index; j < b.first_index + b.index_count; j += 3) {
        const glm::vec3 ta = positions[model.indices[j]], tb = positions[model.indices[j + 1]],
                        tc = positions[model.indices[j + 2]];
        bool shared = false;
        for (glm::vec3 t : {ta, tb, tc}) shared = shared || touching(t, p) || touching(t, q);
        if (!shared && segment_crosses_triangle(p, q, ta, tb, tc)) ++crossings;
      }
    }
  return crossings;
}

namespace {
// The directories this process made, removed when it exits. A forked child (a death test)
// exits with a copy of the list: it removes only what it made itself, never its parent's.
class MadeDirectories {
 public:
  ~MadeDirectories() {
    std::error_code ignored;  // a directory already gone is no failure
    for (const auto& [maker, dir] : dirs_)
      if (maker == ::getpid()) std::filesystem::remove_all(dir, ignored);
  }
  void add(const std::filesystem::path& dir) {
    const std::lock_guard lock(mutex_);
    dirs_.emplace_back(::getpid(), dir);
  }

 private:
  std::mutex mutex_;
  std::vector<std::pair<pid_t, std::filesystem::path>> dirs_;
};
}  // namespace

std::filesystem::path temporary_directory(const std::string& name) {
  // Made on first use, so it is destroyed after the statics that hold paths into it.
  static MadeDirectories made;
  const auto dir = std::filesystem::temp_directory_path() / ("mien-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  made.add(dir);
  return dir;
}

std::string edited_glb(const std::string& glb, const std::function<void(nlohmann::json&)>& edit) {
  auto u32 = [&](size_t at) {
    uint32_t v = 0;
    if (at + 4 <= glb.size()) std::memcpy(&v, glb.data() + at, 4);
    return v;
  };
  const uint32_t json_length = u32(12);
  if (glb.size() < 20 || 20 + size_t(json_length) > glb.size()) throw std::runtime_error("not a glb");
  nlohmann::json document = nlohmann::json::parse(glb.substr(20, json_length));
  edit(document);
  std::string text = document.dump();
  while (text.size() % 4) text += ' ';
  const std::string rest = glb.substr(20 + json_length);  // the BIN chunk, header and all
  auto put = [](std::string& out, uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
  std::string out = "glTF";
  put(out, 2);
  put(out, uint32_t(12 + 8 + text.size() + rest.size()));
  put(out, uint32_t(text.size()));
  put(out, 0x4E4F534A);
  out += text;
  out += rest;
  return out;
}

std::string glb_with_image_uri(const std::string& glb, const std::string& uri) {
  return edited_glb(glb, [&](nlohmann::json& d) {
    d["images"] = nlohmann::json::array({{{"uri", uri}}});
    d["textures"] = nlohmann::json::array({{{"source", 0}}});
    if (!d.contains("materials") || d["materials"].empty()) {
      d["materials"] = nlohmann::json::array({nlohmann::json::object()});
      for (auto& mesh : d["meshes"])
        for (auto& primitive : mesh["primitives"]) primitive["material"] = 0;
    }
    d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 0}};
  });
}

}  // namespace mien::test
