// A glTF model and its one binary buffer, built view by view: what the test avatars are written
// with (make_test_avatar.cpp, tiny_avatars.cpp).
#pragma once

#include <tiny_gltf.h>

#include <utility>
#include <vector>

namespace mien::test_avatar {

class Writer {
 public:
  tinygltf::Model gltf;
  std::vector<unsigned char> bin;

  int view(const void* bytes, size_t size, int target = 0) {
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
  template <typename T>
  int accessor(const std::vector<T>& data, int component, int type, size_t count, bool normalized = false,
               std::vector<double> min = {}, std::vector<double> max = {}, int target = 0) {
    tinygltf::Accessor a;
    a.bufferView = view(data.data(), data.size() * sizeof(T), target);
    a.componentType = component;
    a.type = type;
    a.count = count;
    a.normalized = normalized;
    a.minValues = std::move(min);
    a.maxValues = std::move(max);
    gltf.accessors.push_back(a);
    return int(gltf.accessors.size() - 1);
  }
};

}  // namespace mien::test_avatar
