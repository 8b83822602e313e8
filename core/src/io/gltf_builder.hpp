// A glTF model and its one binary buffer, built view by view: how every glTF file Mien makes is
// written (the export, mien/io/gltf_export.hpp; the default face's asset, tools/face_asset; the
// test avatars, tools/test_avatar). Views start on 4-byte boundaries, as accessors of any
// component type need (glTF 2.0 §3.6.2.4).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <tiny_gltf.h>
#include <glm/vec3.hpp>

namespace mien::io {

class GltfBuilder {
 public:
  tinygltf::Model gltf;
  std::vector<unsigned char> bin;  // buffer 0

  // A buffer view of `size` bytes copied to the end of the buffer; its index.
  int view(const void* bytes, size_t size, int target = 0);
  // An accessor of `count` elements in `view` (-1: none, all zeros or sparse); its index.
  int accessor(int view, int component_type, size_t count, int type, std::vector<double> min = {},
               std::vector<double> max = {});
  // Floats, `components` per element, with their bounds when `bounded` (positions and animation
  // inputs must declare them).
  int floats(const std::vector<float>& values, int components, int type, bool bounded, int target = 0);
  // A morph target attribute: only the elements whose delta is longer than `threshold` are
  // stored (sparse).
  int sparse_vec3(const std::vector<glm::vec3>& dense, float threshold);
  // The buffer, padded to a multiple of 4 bytes, moved out.
  std::vector<unsigned char> take_buffer();
  // The buffer as the model's buffer 0 (in a .glb's binary chunk when `uri` is empty).
  void add_buffer(const std::string& uri = "");
};

}  // namespace mien::io
