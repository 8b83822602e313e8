// The test avatars are written with Mien's own glTF builder (core/src/io/gltf_builder.hpp);
// this adds an accessor over a vector of any element type, optionally normalised.
#pragma once

#include <utility>
#include <vector>

#include "io/gltf_builder.hpp"

namespace mien::test_avatar {

class Writer : public io::GltfBuilder {
 public:
  using io::GltfBuilder::accessor;

  template <typename T>
  int accessor(const std::vector<T>& data, int component, int type, size_t count, bool normalized = false,
               std::vector<double> min = {}, std::vector<double> max = {}, int target = 0) {
    const int index = accessor(view(data.data(), data.size() * sizeof(T), target), component, count, type,
                               std::move(min), std::move(max));
    gltf.accessors[size_t(index)].normalized = normalized;
    return index;
  }
};

}  // namespace mien::test_avatar
