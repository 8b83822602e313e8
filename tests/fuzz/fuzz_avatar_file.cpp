// The avatar reader (load_avatar, what POST /api/v1/models and `--model` read) on arbitrary
// bytes: refused with a message, or a model whose deformation runs in its default pose and with
// every parameter at its maximum.
#include <filesystem>

#include "fuzz_support.hpp"
#include "mien/avatar.hpp"
#include "mien/deform.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path textures = std::filesystem::temp_directory_path() / "mien-fuzz-avatar";
  mien::AvatarLimits limits;
  limits.max_vertices = 100000;  // a fuzzer's mesh need not be large to find faults
  auto model = mien::load_avatar({data, size}, mien::fuzz::model(), "fuzzed", textures, limits);
  if (!model.ok()) {
    if (model.error().message.empty()) std::abort();
    return 0;
  }
  const mien::FaceModel& m = **model;
  std::vector<glm::vec3> positions(m.vertex_count()), normals(m.vertex_count());
  mien::ParameterValues values = mien::default_parameters(m);
  if (!mien::deform_into(m, values, positions, normals).ok()) std::abort();
  for (size_t p = 0; p < values.size(); ++p) values[p] = m.parameters[p].max;
  if (!mien::deform_into(m, values, positions, normals).ok()) std::abort();
  return 0;
}
