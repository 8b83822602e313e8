// The glTF face loader (FaceModel::parse, what reads a user's own avatar) on arbitrary text
// beside the default asset's buffers: refused with a message, or a model whose deformation
// runs.
#include "fuzz_support.hpp"
#include "mien/model/deform.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto model = mien::FaceModel::parse(mien::fuzz::text(data, size), mien::default_data_dir() / "fuzzed.gltf");
  if (!model.ok()) return 0;
  const mien::FaceModel& m = **model;
  if (m.vertex_count() > 1000000) return 0;
  std::vector<glm::vec3> positions(m.vertex_count()), normals(m.vertex_count());
  (void)mien::deform_into(m, mien::default_parameters(m), positions, normals);
  return 0;
}
