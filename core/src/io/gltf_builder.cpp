#include "io/gltf_builder.hpp"

#include <utility>

#include <glm/geometric.hpp>

namespace mien::io {
namespace {

void bounds(const std::vector<float>& values, int components, std::vector<double>& min, std::vector<double>& max) {
  min.assign(size_t(components), 0.0);
  max.assign(size_t(components), 0.0);
  for (size_t i = 0; i < values.size(); ++i) {
    const size_t c = i % size_t(components);
    if (i < size_t(components) || values[i] < min[c]) min[c] = values[i];
    if (i < size_t(components) || values[i] > max[c]) max[c] = values[i];
  }
}

}  // namespace

int GltfBuilder::view(const void* bytes, size_t size, int target) {
  while (bin.size() % 4) bin.push_back(0);
  tinygltf::BufferView v;
  v.buffer = 0;
  v.byteOffset = bin.size();
  v.byteLength = size;
  v.target = target;
  bin.insert(bin.end(), static_cast<const unsigned char*>(bytes), static_cast<const unsigned char*>(bytes) + size);
  gltf.bufferViews.push_back(v);
  return int(gltf.bufferViews.size() - 1);
}

int GltfBuilder::accessor(int view, int component_type, size_t count, int type, std::vector<double> min,
                          std::vector<double> max) {
  tinygltf::Accessor a;
  a.bufferView = view;
  a.componentType = component_type;
  a.count = count;
  a.type = type;
  a.minValues = std::move(min);
  a.maxValues = std::move(max);
  gltf.accessors.push_back(a);
  return int(gltf.accessors.size() - 1);
}

int GltfBuilder::floats(const std::vector<float>& values, int components, int type, bool bounded, int target) {
  std::vector<double> min, max;
  if (bounded) bounds(values, components, min, max);
  return accessor(view(values.data(), values.size() * sizeof(float), target), TINYGLTF_COMPONENT_TYPE_FLOAT,
                  values.size() / size_t(components), type, min, max);
}

int GltfBuilder::sparse_vec3(const std::vector<glm::vec3>& dense, float threshold) {
  std::vector<uint32_t> moved;
  std::vector<glm::vec3> stored;
  std::vector<float> all;
  for (size_t i = 0; i < dense.size(); ++i) {
    const bool keep = glm::length(dense[i]) > threshold;
    const glm::vec3 d = keep ? dense[i] : glm::vec3(0.0f);
    all.insert(all.end(), {d.x, d.y, d.z});
    if (keep) {
      moved.push_back(uint32_t(i));
      stored.push_back(d);
    }
  }
  std::vector<double> min, max;
  bounds(all, 3, min, max);
  const int index = accessor(-1, TINYGLTF_COMPONENT_TYPE_FLOAT, dense.size(), TINYGLTF_TYPE_VEC3, min, max);
  if (moved.empty()) return index;  // no bufferView and no sparse: all zeros (glTF §3.6.2.1)
  auto& sparse = gltf.accessors[size_t(index)].sparse;
  sparse.isSparse = true;
  sparse.count = int(moved.size());
  const bool small = dense.size() <= 65536;
  std::vector<uint16_t> short_indices(moved.begin(), moved.end());
  sparse.indices.bufferView =
      small ? view(short_indices.data(), short_indices.size() * 2) : view(moved.data(), moved.size() * 4);
  sparse.indices.componentType = small ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  sparse.indices.byteOffset = 0;  // tinygltf 2.7 leaves these uninitialised
  sparse.values.byteOffset = 0;
  sparse.values.bufferView = view(stored.data(), stored.size() * sizeof(glm::vec3));
  return index;
}

void GltfBuilder::add_buffer(const std::string& uri) {
  tinygltf::Buffer buffer;
  buffer.uri = uri;
  buffer.data = take_buffer();
  gltf.buffers.push_back(std::move(buffer));
}

std::vector<unsigned char> GltfBuilder::take_buffer() {
  while (bin.size() % 4) bin.push_back(0);
  return std::move(bin);
}

}  // namespace mien::io
